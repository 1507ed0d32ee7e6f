"""Atomic file output: write next to the target, then rename over it.

A failed or interrupted write never leaves half a file, and never replaces a previous
good one. Every writer of pyibs (formats, figures, reports) goes through here.

A set of outputs (a job's folder) is replaced as one unit by :func:`commit_outputs`:
the files are staged in a hidden folder, then the previous run's files (those its
manifest, ``manifest.json``, lists) are moved aside, the new ones moved in and the
manifest written; any exception or interrupt on the way moves the previous files back,
so the folder holds either the previous result or the new one, never a mix, and files
the manifest does not list (the user's own) are never touched.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import secrets
import shutil
import signal
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path, PurePosixPath

import numpy as np

__all__ = [
    "MANIFEST",
    "RESULTS_VERSION",
    "add_outputs",
    "atomic_write",
    "commit_outputs",
    "discard_stage",
    "interrupts_deferred",
    "pause_point",
    "previous_outputs",
    "stage_folder",
    "write_json",
    "write_text",
]

#: Version of the layout of ``results.json`` (the study's and the jobs'), described by
#: ``docs/results.schema.json``; raise it with any change of a field's meaning or type.
RESULTS_VERSION = 2  # 2: the job's meta.passivity (issue 28)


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


# ---------------------------------------------------------------- output sets
#: Name of the manifest in an output folder: the files pyibs wrote there last.
MANIFEST = "manifest.json"
#: Layout version of the manifest.
MANIFEST_VERSION = 1
#: Test hook (used by the test suite only): ``"<point>:<marker file>"`` makes
#: :func:`pause_point` ``point`` create the marker and wait, so that a test can interrupt
#: a real run exactly there.
PAUSE_ENV = "PYIBS_TEST_PAUSE"


def pause_point(point: str, *, seconds: float = 60.0) -> None:
    """Wait at ``point`` when the test hook :data:`PAUSE_ENV` names it (else return at once).

    The marker file is written first, so the test knows the run has arrived; the wait
    ends after ``seconds`` or with the signal the test sends (``KeyboardInterrupt``).
    """
    spec = os.environ.get(PAUSE_ENV)
    if not spec:
        return
    name, _, marker = spec.partition(":")
    if name != point or not marker:
        return
    Path(marker).write_text(point, encoding="utf-8")
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        time.sleep(0.01)


@contextlib.contextmanager
def interrupts_deferred():
    """Hold back Ctrl-C (SIGINT) for the duration of the block, then deliver it.

    Used where stopping half-way would do harm (undoing a commit, removing a staging
    folder). Outside the main thread, where signal handlers cannot be set, it does
    nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    try:
        old = signal.signal(signal.SIGINT, lambda sig, frame: caught.append(sig))
    except ValueError:  # pragma: no cover - e.g. an embedding without signals
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)
        if caught:
            if callable(old):
                old(signal.SIGINT, None)
            elif old != signal.SIG_IGN:
                raise KeyboardInterrupt


def stage_folder(folder) -> Path:
    """A fresh hidden staging folder inside ``folder`` (created, with its parents)."""
    out = Path(folder)
    if out.exists() and not out.is_dir():
        raise ValueError(f"output folder {str(out)!r} exists and is not a folder")
    out.mkdir(parents=True, exist_ok=True)
    while True:
        stage = out / f".pyibs-stage-{secrets.token_hex(4)}"
        try:
            stage.mkdir()
            return stage
        except FileExistsError:  # pragma: no cover - 32 random bits collided
            continue


def discard_stage(stage) -> None:
    """Remove a staging folder and what is left in it (Ctrl-C held back meanwhile)."""
    with interrupts_deferred():
        shutil.rmtree(stage, ignore_errors=True)


def _relative(folder: Path, rel: str, *, where: str) -> Path:
    """``folder / rel`` for a relative POSIX name inside ``folder`` (ValueError otherwise)."""
    pure = PurePosixPath(rel)
    if pure.is_absolute() or not pure.parts or ".." in pure.parts or "\\" in rel:
        raise ValueError(f"{where}: {rel!r} is not a file name inside the folder")
    return folder.joinpath(*pure.parts)


def previous_outputs(folder) -> list[str]:
    """The files pyibs wrote into ``folder`` last (relative names, as in its manifest).

    Read from :data:`MANIFEST`; a folder written before manifests existed is described
    by its ``results.json`` (the ``files`` list of a job's results). Empty for a folder
    pyibs has not written.
    """
    out = Path(folder)
    path = out / MANIFEST
    if path.is_file():
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            files = list(data["files"])
        except (ValueError, KeyError, TypeError) as exc:
            raise ValueError(
                f"{str(path)!r} is not a pyibs manifest ({exc}); move it away or delete it"
            ) from exc
    else:
        try:
            data = json.loads((out / "results.json").read_text(encoding="utf-8"))
            files = list(data.get("files", [])) if isinstance(data, dict) else []
        except (OSError, ValueError):
            return []
    names = []
    for rel in files:
        if not isinstance(rel, str):
            raise ValueError(f"{str(path)!r}: file entry {rel!r} is not a name")
        _relative(out, rel, where=str(path))
        names.append(rel)
    return names


def _digest(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _write_manifest(folder: Path, names: Iterable[str], *, by: str) -> Path:
    from ._version import __version__

    entries = {}
    for rel in sorted(set(names)):
        path = _relative(folder, rel, where=MANIFEST)
        entries[rel] = {"bytes": path.stat().st_size, "sha256": _digest(path)}
    content = {
        "pyibs_manifest": MANIFEST_VERSION,
        "pyibs_version": __version__,
        "written_by": by,
        "files": entries,
    }
    return write_json(folder / MANIFEST, content)


def _remove_empty_parents(folder: Path, path: Path) -> None:
    parent = path.parent
    while parent != folder and folder in parent.parents:
        try:
            parent.rmdir()
        except OSError:  # not empty (the user's own files), or gone
            return
        parent = parent.parent


def commit_outputs(stage, folder, names: Sequence[str], *, by: str = "pyibs") -> dict[str, Path]:
    """Move the staged files ``names`` into ``folder`` as one unit and write its manifest.

    Every file the previous manifest lists and the new set does not hold is removed, so
    no stale output of an earlier run survives; files the manifest does not list are
    left alone. The previous files are first moved into a hidden folder; an exception
    or interrupt before the new manifest is complete moves them back (Ctrl-C held back
    meanwhile), so ``folder`` then holds exactly what it held before.

    Parameters
    ----------
    stage : path-like
        Folder holding the new files under their relative names (from :func:`stage_folder`).
    folder : path-like
        The output folder.
    names : sequence of str
        Relative POSIX names of the new files (``"figures/irfs.png"``).
    by : str
        What wrote them (kept in the manifest).

    Returns
    -------
    dict
        ``{relative name: final path}``.
    """
    stage, out = Path(stage), Path(folder)
    names = list(dict.fromkeys(names))
    if MANIFEST in names:
        raise ValueError(f"{MANIFEST!r} is written by commit_outputs itself")
    for rel in names:
        if not _relative(stage, rel, where="staged outputs").is_file():
            raise ValueError(f"staged output {rel!r} is missing from {str(stage)!r}")
    previous = previous_outputs(out)
    replaced = [
        rel for rel in dict.fromkeys([*previous, *names, MANIFEST]) if (out / rel).is_file()
    ]
    backup = out / f".pyibs-previous-{secrets.token_hex(4)}"
    moved: list[str] = []
    placed: list[Path] = []
    made: list[Path] = []
    try:
        backup.mkdir()
        for rel in replaced:  # the previous result steps aside ...
            keep = _relative(backup, rel, where="backup")
            keep.parent.mkdir(parents=True, exist_ok=True)
            os.replace(_relative(out, rel, where="outputs"), keep)
            moved.append(rel)
        for k, rel in enumerate(names):  # ... the new one moves in ...
            dest = _relative(out, rel, where="outputs")
            if not dest.parent.is_dir():
                missing = [p for p in (dest.parent, *dest.parent.parents) if not p.exists()]
                dest.parent.mkdir(parents=True)
                made.extend(missing)
            os.replace(stage / rel, dest)
            placed.append(dest)
            if k == 0:
                pause_point("commit")
        placed.append(out / MANIFEST)
        _write_manifest(out, names, by=by)  # ... and the manifest seals it
    except BaseException:
        with interrupts_deferred():
            for dest in placed:
                with contextlib.suppress(OSError):
                    dest.unlink()
            for rel in moved:
                os.replace(backup / rel, out / rel)
            for d in sorted(made, key=lambda p: len(p.parts), reverse=True):
                with contextlib.suppress(OSError):
                    d.rmdir()
            shutil.rmtree(backup, ignore_errors=True)
        raise
    with interrupts_deferred():  # the new result is complete: drop the old one
        shutil.rmtree(backup, ignore_errors=True)
        for rel in previous:
            if rel not in names:
                _remove_empty_parents(out, out / rel)
    return {rel: out / rel for rel in names}


def add_outputs(folder, names: Sequence[str], *, by: str = "pyibs") -> Path:
    """Add files just written into ``folder`` (each atomically) to its manifest.

    For outputs added after the main commit (a job's bootstrap): the next run that does
    not write them removes them like any other stale output.
    """
    out = Path(folder)
    return _write_manifest(out, [*previous_outputs(out), *names], by=by)
