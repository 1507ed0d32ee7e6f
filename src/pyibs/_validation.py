"""Boundary checks shared by the public functions.

Every check raises ``ValueError`` with a message that names the argument and shows the
offending value, so that a user reading a traceback knows what to change.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal, get_args

import numpy as np

#: The response quantities (docs/conventions.md); the one place they are written.
Quantity = Literal["displacement", "velocity", "acceleration"]
QUANTITIES: tuple[str, ...] = get_args(Quantity)


def finite_array(name: str, value, *, ndim: int | None = None, dtype=float) -> np.ndarray:
    """Return ``value`` as an array, checking dimensionality and finiteness."""
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric, got {type(value).__name__}") from exc
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must be {ndim}-D, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.flatnonzero(~np.isfinite(arr.ravel()))
        raise ValueError(
            f"{name} contains {bad.size} non-finite value(s) (first at flat index {bad[0]})"
        )
    return arr


def positive(name: str, value) -> float:
    """A finite, strictly positive float."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}={value!r} must be a positive number") from exc
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"{name}={value!r} must be a positive finite number")
    return v


def positive_int(name: str, value, *, minimum: int = 1) -> int:
    """An integer ≥ ``minimum`` (booleans and floats with a fraction are refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        if isinstance(value, (float, np.floating)) and float(value).is_integer():
            value = int(value)
        else:
            raise ValueError(f"{name}={value!r} must be an integer >= {minimum}")
    if value < minimum:
        raise ValueError(f"{name}={value!r} must be an integer >= {minimum}")
    return int(value)


def labels(name: str, value: Sequence[str], count: int | None = None) -> tuple[str, ...]:
    """A tuple of unique, non-empty string labels (optionally of a given count)."""
    if isinstance(value, str):
        value = (value,)
    out = tuple(value)
    for lab in out:
        if not isinstance(lab, str) or not lab:
            raise ValueError(f"{name} must hold non-empty strings, got {lab!r}")
    if count is not None and len(out) != count:
        raise ValueError(f"{name} has {len(out)} label(s) but the data have {count}: {out}")
    seen: set[str] = set()
    dup = [lab for lab in out if lab in seen or seen.add(lab)]
    if dup:
        raise ValueError(f"{name} holds duplicate label(s) {sorted(set(dup))}")
    return out


def choice(name: str, value, options: Sequence) -> object:
    """One of ``options``."""
    if value not in options:
        raise ValueError(f"{name}={value!r} must be one of {tuple(options)}")
    return value


def readonly(arr: np.ndarray) -> np.ndarray:
    """A read-only copy of ``arr``."""
    out = np.array(arr, copy=True)
    out.setflags(write=False)
    return out
