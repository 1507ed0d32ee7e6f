"""Atomic file output: write next to the target, then rename over it.

A failed or interrupted write never leaves half a file, and never replaces a previous
good one. Every writer of pyibs (formats, figures, reports) goes through here.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
from collections.abc import Callable
from pathlib import Path

import numpy as np

__all__ = ["RESULTS_VERSION", "atomic_write", "write_json", "write_text"]

#: Version of the layout of ``results.json`` (the study's and the jobs'), described by
#: ``docs/results.schema.json``; raise it with any change of a field's meaning or type.
RESULTS_VERSION = 1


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


def _atomic(path: Path, write) -> Path:
    def writer(tmp: Path) -> None:
        with open(tmp, "w", encoding="utf-8") as fh:
            write(fh)

    return atomic_write(path, writer, parents=True)


def write_text(path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    return _atomic(Path(path), lambda fh: fh.write(text))


def write_json(path, obj) -> Path:
    """Write ``obj`` as indented JSON atomically (NaN and infinity become null)."""
    return _atomic(Path(path), lambda fh: json.dump(_clean(obj), fh, indent=1, allow_nan=False))


def _clean(obj):
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj
