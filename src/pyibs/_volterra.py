"""Solvers for the discrete Volterra system of linear IBS.

Linear IBS reduces to a lower-triangular block-Toeplitz system in the multipliers
(``METHOD.md`` §2): for m = 0 .. K-1

    Σ_{i=0}^{m} Y[m-i] x[i] = r[m],

with ``Y[j] = Σ_s B H^(s)[j] Bᵀ`` (p × p) and ``c`` right-hand-side columns per step.
:func:`solve_stepping` is its forward substitution — the paper's time stepping, one step
at a time. Both solvers share :class:`DivergenceGuard`, so they stop at the same step.

Array layout: ``Y`` is (K, p, p), ``r`` and ``x`` are (K, p, c) — time first, because the
recursions walk over it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

__all__ = ["DivergenceGuard", "VolterraSolution", "solve_stepping"]


@dataclass(frozen=True)
class DivergenceGuard:
    """When the unknowns are declared diverging.

    Step m diverges when ``|x[m]|`` (max over pairs and columns) is not finite, exceeds
    ``hard_limit``, or exceeds ``growth`` times ``max(floor, max_{i ≤ m//2} |x[i]|)``.
    Comparing with the first half of the history tolerates polynomial growth of any
    degree below ``log2(growth)`` (rigid-body drift, resonant build-up under a sustained
    load) while an exponential instability ``e^{σ m}`` trips it once ``σ m / 2`` exceeds
    ``ln(growth)``. ``floor`` (the largest applied force) keeps the start of the history,
    where the multipliers rise from zero, from counting as growth.
    """

    floor: float
    growth: float = 1e4
    hard_limit: float = 1e150

    def first_violation(self, norms: np.ndarray, running_max: np.ndarray, start: int) -> int:
        """First index ≥ ``start`` that diverges, or ``len(norms)`` when none.

        ``norms[m]`` is ``|x[m]|`` and ``running_max[m] = max(norms[:m+1])`` for every m
        up to the end of the block being checked.
        """
        m = np.arange(start, norms.size)
        hits = np.flatnonzero(self.diverged(norms[m], running_max[m // 2]))
        return int(m[hits[0]]) if hits.size else norms.size

    def diverged(self, norm, half_history_max):
        """The rule itself, for a scalar or an array of steps (NaN counts as diverged)."""
        ref = np.maximum(self.floor, half_history_max)
        return ~((norm <= self.hard_limit) & (norm <= self.growth * ref))


@dataclass(frozen=True, eq=False)
class VolterraSolution:
    """Unknowns ``x`` (K, p, c), the residual ``r[m] - Σ_{i<m} Y[m-i] x[i]`` each step
    closed, and the number of valid steps (``x`` and ``residual`` are zero after it)."""

    x: np.ndarray
    residual: np.ndarray
    n_valid: int

    @property
    def stable(self) -> bool:
        return self.n_valid == self.x.shape[0]


def lead_inverse(y0: np.ndarray) -> np.ndarray:
    """Inverse of the leading coefficient ``Y[0]``, factored once."""
    lu = sla.lu_factor(y0, check_finite=False)
    return sla.lu_solve(lu, np.eye(y0.shape[0]), check_finite=False)


def solve_stepping(y: np.ndarray, r: np.ndarray, guard: DivergenceGuard) -> VolterraSolution:
    """Forward substitution, one step at a time (the reference, O(K²)).

    The history sum of step m is one matrix product over all earlier steps, taken from
    preallocated buffers; nothing is allocated per step.
    """
    n, p, c = r.shape
    y0inv = lead_inverse(y[0])
    # block row m of the history is  [Y[m] Y[m-1] … Y[1]] @ [x[0]; …; x[m-1]];
    # with yrow[:, j*p:(j+1)*p] = Y[n-1-j] that row is a contiguous slice of yrow.
    yrow = np.ascontiguousarray(y[::-1].transpose(1, 0, 2).reshape(p, n * p))
    x = np.zeros((n, p, c))
    x2 = x.reshape(n * p, c)
    residual = np.zeros((n, p, c))
    hist = np.zeros((p, c))
    norms = np.zeros(n)
    running = np.zeros(n)
    for m in range(n):
        if m:
            np.dot(yrow[:, (n - 1 - m) * p : (n - 1) * p], x2[: m * p], out=hist)
            np.subtract(r[m], hist, out=residual[m])
        else:
            residual[0] = r[0]
        np.dot(y0inv, residual[m], out=x[m])
        norms[m] = np.abs(x[m]).max()
        running[m] = max(norms[m], running[m - 1]) if m else norms[m]
        if guard.diverged(norms[m], running[m // 2]):
            x[m:] = 0.0
            residual[m:] = 0.0
            return VolterraSolution(x, residual, m)
    return VolterraSolution(x, residual, n)
