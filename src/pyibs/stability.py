"""Will a coupling diverge? A verdict from the IRFs alone, before coupling.

Linear IBS solves ``Σ_{i≤m} Y[m-i] λ[i] dt = −g₀`` (see :mod:`pyibs.assembly`), so the
multipliers are the gap history filtered by the *reciprocal series* ``X`` of the kernel,
``Σ_{i≤m} Y[m-i] X[i] = δ[m] I``. The coupling is stable over a horizon exactly when
``X`` stays bounded there — when ``Y(z)`` is minimum phase as far as K steps can tell.

Two figures come out:

- ``margin`` — the cheap sufficient test ``1 − ‖Y[0]⁻¹‖ Σ_{j≥1} ‖Y[j]‖`` (spectral norms):
  positive means the kernel is diagonally dominant, hence minimum phase, hence stable
  for every horizon. Negative proves nothing (most real kernels are).
- ``growth`` — ``max |X|`` over the horizon divided by ``|X[0]|``; the verdict applies the
  coupling's own :class:`~pyibs._volterra.DivergenceGuard` to ``X``, so "predicted to
  diverge" means the same rule that would stop :func:`pyibs.couple`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from . import _validation as v
from ._interface import _kernel, _system
from ._volterra import DivergenceGuard
from .assembly import _solver
from .signals import ImpulseResponse

__all__ = ["StabilityVerdict", "check_stability"]


@dataclass(frozen=True)
class StabilityVerdict:
    """Outcome of :func:`check_stability`.

    Attributes
    ----------
    stable : bool
        True when the reciprocal series stays within the divergence guard over the
        horizon.
    diverges_at : int or None
        First step at which the guard trips, if it does.
    growth : float
        ``max_m |X[m]| / |X[0]|`` over the valid part of the horizon.
    margin : float
        Diagonal-dominance margin; ``> 0`` guarantees stability for any horizon.
    n_steps : int
        Horizon checked.
    shifted : bool
        Whether the shift rule applied (the verdict is for the shifted IRFs).
    """

    stable: bool
    diverges_at: int | None
    growth: float
    margin: float
    n_steps: int
    shifted: bool

    def __str__(self) -> str:
        if self.stable:
            word = "stable" + (" for any horizon" if self.margin > 0 else "")
        else:
            word = f"diverges at step {self.diverges_at}"
        return (
            f"{word} (growth {self.growth:.3g}, margin {self.margin:.3g}, "
            f"{self.n_steps} steps{', shifted' if self.shifted else ''})"
        )


def check_stability(
    substructures: Sequence[ImpulseResponse],
    interface: Sequence[tuple],
    n_steps: int | None = None,
    *,
    shift: Literal["auto"] | bool = "auto",
) -> StabilityVerdict:
    """Predict from the IRFs whether coupling them diverges within ``n_steps``.

    Parameters
    ----------
    substructures, interface, shift
        As for :func:`pyibs.couple` (joints included).
    n_steps : int, optional
        Horizon; default and maximum the IRF length.
    """
    system = _system(substructures, interface, shift)
    n = system.n_samples if n_steps is None else v.positive_int("n_steps", n_steps)
    if n > system.n_samples:
        raise ValueError(f"n_steps={n} is longer than the IRFs ({system.n_samples} samples)")
    return verdict_of(system, n)


def verdict_of(system, n: int) -> StabilityVerdict:
    """The verdict for an already validated system (see :func:`check_stability`)."""
    y = _kernel(system, n)
    p = y.shape[1]
    y0inv = np.linalg.inv(y[0])
    tail = np.linalg.norm(y[1:], ord=2, axis=(1, 2)).sum() if n > 1 else 0.0
    margin = float(1.0 - np.linalg.norm(y0inv, ord=2) * tail)
    delta = np.zeros((n, p, p))
    delta[0] = np.eye(p)
    x0 = float(np.abs(y0inv).max())
    _, solver = _solver("auto", n, p)
    sol = solver(y, delta, DivergenceGuard(floor=x0))
    valid = sol.x[: max(sol.n_valid, 1)]
    growth = float(np.abs(valid).max() / x0)
    return StabilityVerdict(
        stable=sol.stable,
        diverges_at=None if sol.stable else sol.n_valid,
        growth=growth,
        margin=margin,
        n_steps=n,
        shifted=system.shifted,
    )
