"""Helpers shared by the format modules: atomic writes, paths, units, optional imports.

Every writer goes through :func:`atomic_write`: the content is written to a temporary
file in the destination folder and moved over the destination with ``os.replace`` only
when the writer returned, so a failed write leaves neither a partial file nor a damaged
previous version.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import numpy as np

from .._files import atomic_write
from ..signals import SI_UNITS, Coupled, ImpactTest, ImpulseResponse

# atomic_write lives in pyibs._files (figures and reports use it too)
__all__ = [
    "atomic_write",
    "check_kind",
    "even_spacing",
    "optional_import",
    "source_path",
    "unit_to_si",
]

#: Container classes a file can hold, by the name stored in the files.
KINDS = {cls.__name__: cls for cls in (ImpactTest, ImpulseResponse, Coupled)}

#: Unit labels understood when reading, as (dimension, factor to SI).
#: Dimensions are "force" or one of the response quantities.
UNITS: dict[str, tuple[str, float]] = {
    "N": ("force", 1.0),
    "kN": ("force", 1e3),
    "lbf": ("force", 4.4482216152605),
    "m": ("displacement", 1.0),
    "mm": ("displacement", 1e-3),
    "um": ("displacement", 1e-6),
    "µm": ("displacement", 1e-6),
    "m/s": ("velocity", 1.0),
    "mm/s": ("velocity", 1e-3),
    "m/s^2": ("acceleration", 1.0),
    "m/s2": ("acceleration", 1.0),
    "m/s²": ("acceleration", 1.0),
    "mm/s^2": ("acceleration", 1e-3),
    "g": ("acceleration", 9.80665),
}

#: Unit label of an IRF of each quantity: response unit per (N·s).
IRF_UNITS = {q: f"({u})/(N*s)" if "/" in u else f"{u}/(N*s)" for q, u in SI_UNITS.items()}


def unit_to_si(unit: str, *, where: str) -> tuple[str, float]:
    """Dimension and SI factor of a unit label; ``where`` names the file and channel."""
    key = unit.strip()
    if key not in UNITS:
        raise ValueError(f"{where}: unknown unit {unit!r}; known units are {tuple(UNITS)}")
    return UNITS[key]


def source_path(path, *, what: str = "file") -> Path:
    """An existing file path (FileNotFoundError naming it otherwise)."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"{what} {str(p)!r} does not exist")
    if not p.is_file():
        raise ValueError(f"{what} {str(p)!r} is not a regular file")
    return p


def check_kind(obj, allowed: tuple[type, ...], *, path, fmt: str) -> None:
    """Refuse an object the format cannot store, before any file is touched."""
    if not isinstance(obj, allowed):
        names = ", ".join(c.__name__ for c in allowed)
        raise ValueError(
            f"cannot write {type(obj).__name__} to {str(path)!r}: the {fmt} format stores {names}"
        )


def optional_import(module: str, extra: str):
    """Import an optional dependency or explain how to install it."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(
            f"this file format needs the optional package {module!r}; "
            f'install it with: pip install "pyibs[{extra}]"'
        ) from exc


def even_spacing(time: np.ndarray, *, where: str, rtol: float = 1e-6) -> float:
    """Sampling interval of an evenly spaced time vector (ValueError otherwise).

    ``rtol`` bounds the deviation of any sample from the straight line through the first
    and last, relative to the largest time.
    """
    t = np.asarray(time, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f"{where}: need a time vector of at least 2 samples, got {t.shape}")
    dt = (t[-1] - t[0]) / (t.size - 1)
    if not np.isfinite(dt) or dt <= 0:
        raise ValueError(f"{where}: time samples do not increase (first {t[0]!r}, last {t[-1]!r})")
    # deviation from the straight line, relative to the largest time: text formats round
    # each time value, not each step
    line = t[0] + np.arange(t.size) * dt
    if np.max(np.abs(t - line)) > rtol * max(np.max(np.abs(t)), dt):
        raise ValueError(f"{where}: time samples are not evenly spaced (mean step {dt!r} s)")
    return float(dt)
