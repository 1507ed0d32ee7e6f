"""Atomic file output: write next to the target, then rename over it.

A failed or interrupted write never leaves half a file, and never replaces a previous
good one. Every writer of pyibs (formats, figures, reports) goes through here.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Callable
from pathlib import Path

__all__ = ["atomic_write"]


def atomic_write(path, writer: Callable[[Path], None], *, parents: bool = False) -> Path:
    """Call ``writer(tmp)`` on a temporary file next to ``path``, then rename it to ``path``.

    The temporary file keeps the suffix of ``path`` (some writers append one otherwise)
    and is removed when ``writer`` raises; an existing ``path`` is then left untouched.
    With ``parents=True`` a missing folder is created first. Returns ``path`` as a
    :class:`~pathlib.Path`.
    """
    dest = Path(path)
    folder = dest.parent
    if parents:
        folder.mkdir(parents=True, exist_ok=True)
    if not folder.is_dir():
        raise FileNotFoundError(f"folder {str(folder)!r} of output {str(dest)!r} does not exist")
    # created with open(..., "x") rather than mkstemp so that the umask applies (mkstemp
    # files are private, 0600)
    while True:
        tmp = folder / f".{dest.name}.{secrets.token_hex(4)}.tmp{dest.suffix}"
        try:
            with open(tmp, "xb"):
                break
        except FileExistsError:  # pragma: no cover - 32 random bits collided
            continue
    try:
        writer(tmp)
        os.replace(tmp, dest)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    return dest
