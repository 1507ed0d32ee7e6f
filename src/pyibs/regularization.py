"""Tikhonov regularisation of the banded time-domain IRF solve, with an automatic weight.

The regularised estimate solves ``(R + λ I) h dt = b`` (``R = Σ F_iᵀF_i``, ``b = Σ F_iᵀȳ_i``
from :func:`pyibs.estimation.normal_equations`); ``λ = α · mean(diag R)`` with a
dimensionless α. Two rules choose α per output from the data alone:

- ``"gcv"``, generalised cross-validation (Golub, Heath & Wahba 1979): minimise
  ``G(λ) = r²(λ) / (n − T(λ))²`` with the residual ``r² = ‖ȳ − F h dt‖²`` over the
  ``n`` rows of all impacts and the effective number of parameters
  ``T(λ) = tr(R (R + λI)⁻¹) = Σ_k σ_k / (σ_k + λ)``.
- ``"lcurve"``: the corner of ``(log r², log ‖h‖²)`` over the grid, the point of maximum
  curvature (Hansen 1992).

Cost. Each grid point needs one banded Cholesky factorisation and solve, O(Q·u²) with
``u = max M_i − 1``; the residual follows without forming F from
``r² = ȳᵀȳ − bᵀx − λ‖x‖²`` (``x = h dt``; it uses ``Rx = b − λx``; the difference loses
``eps · ȳᵀȳ`` to rounding, negligible against any noise the rule can see). The trace
``T(λ)`` comes from the eigenvalues ``σ_k`` of the banded R (``scipy.linalg.eig_banded``,
O(Q²·u) once: 0.05 s at Q = 1000, 3.7 s at Q = 5086 on one core) for
``Q ≤ EXACT_TRACE_MAX``, and above from Hutchinson's estimator
``tr((R+λI)⁻¹) ≈ mean_k z_kᵀ(R+λI)⁻¹z_k`` with :data:`N_PROBES` seeded Rademacher vectors
solved with the same factorisation (``T = Q − λ tr((R+λI)⁻¹)``), O(N_PROBES·Q·u) per λ.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg as sla

from . import _validation as v
from ._threads import one_thread

__all__ = ["ALPHAS", "RegularizationChoice", "choose_alpha", "residual_norms"]

Rule = Literal["gcv", "lcurve"]
Trace = Literal["auto", "exact", "hutchinson"]

#: Default α grid: 5 per decade from 1e-10 to 1 (neighbours a factor 1.58 apart).
ALPHAS = np.logspace(-10, 0, 51)
#: Largest Q whose trace is computed from the exact eigenvalues with ``trace="auto"``.
EXACT_TRACE_MAX = 2048
#: Rademacher probes of the Hutchinson trace estimator.
N_PROBES = 32


@dataclass(frozen=True, eq=False)
class RegularizationChoice:
    """The automatic Tikhonov weight of each output and the curves it came from.

    Attributes
    ----------
    alpha : ndarray, shape (n_outputs,)
        Chosen dimensionless α per output (``λ = α · mean(diag R)``).
    alphas : ndarray, shape (n_alphas,)
        The grid.
    criterion : ndarray, shape (n_alphas, n_outputs)
        GCV function (rule "gcv") or L-curve curvature (rule "lcurve") on the grid.
    residual : ndarray, shape (n_alphas, n_outputs)
        ``r²(λ)`` in response units² (times dt²·N² scaling of the rows).
    solution_norm : ndarray, shape (n_alphas, n_outputs)
        ``‖h dt‖²``.
    rule : str
    trace : {"exact", "hutchinson"}
    """

    alpha: np.ndarray
    alphas: np.ndarray
    criterion: np.ndarray
    residual: np.ndarray
    solution_norm: np.ndarray
    rule: str
    trace: str


def residual_norms(responses: np.ndarray, m: np.ndarray, q: int, form: str, delay: int):
    """``ȳᵀȳ`` per output and the number of rows n of the time-domain least squares.

    Parameters
    ----------
    responses : ndarray, shape (n_impacts, n_outputs, n_rec)
    m : ndarray of int, shape (n_impacts,)
        Force lengths ``M_i``.
    q : int
        IRF length Q.
    form : {"full", "truncated"}
    delay : {0, 1}

    Returns
    -------
    yy : ndarray, shape (n_outputs,)
    n_rows : int
    """
    yy = np.zeros(responses.shape[1])
    n_rows = 0
    for yi, mi in zip(responses, m, strict=True):
        rows = q + int(mi) - 1 if form == "full" else q
        seg = yi[:, delay : delay + rows]
        yy += np.einsum("ij,ij->i", seg, seg)
        n_rows += rows
    return yy, n_rows


def _trace_exact(ab: np.ndarray):
    sigma = sla.eig_banded(ab, lower=False, eigvals_only=True, check_finite=False)
    sigma = np.clip(sigma, 0.0, None)
    return lambda lam, chol: float(np.sum(sigma / (sigma + lam)))


def _trace_hutchinson(q: int, seed):
    z = np.random.default_rng(seed).choice([-1.0, 1.0], size=(q, N_PROBES))

    def trace(lam, chol):
        x = sla.cho_solve_banded((chol, False), z, check_finite=False)
        return float(q - lam * np.mean(np.einsum("ij,ij->j", z, x)))

    return trace


def _curvature(x: np.ndarray, y: np.ndarray, t: np.ndarray) -> np.ndarray:
    dx, dy = np.gradient(x, t, axis=0), np.gradient(y, t, axis=0)
    ddx, ddy = np.gradient(dx, t, axis=0), np.gradient(dy, t, axis=0)
    kappa = (dx * ddy - ddx * dy) / np.maximum(dx**2 + dy**2, 1e-300) ** 1.5
    kappa[[0, -1]] = -np.inf  # a corner needs neighbours on both sides
    return kappa


def choose_alpha(
    ab: np.ndarray,
    rhs: np.ndarray,
    yy: np.ndarray,
    n_rows: int,
    *,
    rule: Rule = "gcv",
    alphas=None,
    trace: Trace = "auto",
    seed: int | None = 0,
) -> tuple[np.ndarray, RegularizationChoice]:
    """Tikhonov solutions ``x = h dt`` with α chosen per output by ``rule``.

    Parameters
    ----------
    ab : ndarray, shape (u + 1, Q)
        ``R`` in upper banded storage (:func:`pyibs.estimation.normal_equations`).
    rhs : ndarray, shape (n_outputs, Q)
        ``b``.
    yy : ndarray, shape (n_outputs,)
        ``ȳᵀȳ`` over the rows (:func:`residual_norms`).
    n_rows : int
        Rows n of the stacked least squares.
    rule : {"gcv", "lcurve"}
    alphas : array_like, optional
        Grid of α > 0 (default :data:`ALPHAS`).
    trace : {"auto", "exact", "hutchinson"}
        How GCV's trace is computed (module docstring); "auto" is exact up to
        :data:`EXACT_TRACE_MAX` unknowns.
    seed : int, optional
        Seed of the Hutchinson probes.

    Returns
    -------
    x : ndarray, shape (n_outputs, Q)
    choice : RegularizationChoice
    """

    with one_thread():
        return _choose_alpha(ab, rhs, yy, n_rows, rule, alphas, trace, seed)


def _choose_alpha(ab, rhs, yy, n_rows, rule, alphas, trace, seed):
    v.choice("rule", rule, ("gcv", "lcurve"))
    v.choice("trace", trace, ("auto", "exact", "hutchinson"))
    grid = ALPHAS if alphas is None else np.sort(v.finite_array("alphas", alphas, ndim=1))
    if grid.size < 3 or grid[0] <= 0:
        raise ValueError(f"alphas must hold at least 3 values > 0, got {grid!r}")
    q = ab.shape[1]
    scale = float(ab[-1].mean())
    if rule == "gcv":
        method = ("exact" if q <= EXACT_TRACE_MAX else "hutchinson") if trace == "auto" else trace
        tr = _trace_exact(ab) if method == "exact" else _trace_hutchinson(q, seed)
    else:
        method = "exact"
    n_out = rhs.shape[0]
    sols = np.empty((grid.size, n_out, q))
    res = np.empty((grid.size, n_out))
    norm = np.empty((grid.size, n_out))
    crit = np.empty((grid.size, n_out))
    floor = np.finfo(float).eps * yy
    for i, a in enumerate(grid):
        lam = a * scale
        shifted = ab.copy()
        shifted[-1] += lam
        try:
            chol = sla.cholesky_banded(shifted, lower=False, check_finite=False)
        except np.linalg.LinAlgError:  # too little α for a singular R: never chosen
            sols[i], norm[i], res[i], crit[i] = 0.0, np.inf, np.inf, np.inf
            continue
        x = sla.cho_solve_banded((chol, False), rhs.T, check_finite=False).T
        sols[i] = x
        norm[i] = np.einsum("ij,ij->i", x, x)
        res[i] = np.maximum(yy - np.einsum("ij,ij->i", rhs, x) - lam * norm[i], floor)
        if rule == "gcv":
            crit[i] = res[i] / (n_rows - tr(lam, chol)) ** 2
    if rule == "lcurve":
        if not np.all(np.isfinite(res)):
            raise ValueError("the L-curve needs R + λI positive definite at every α of the grid")
        crit = _curvature(np.log(res), np.log(np.maximum(norm, 1e-300)), np.log(grid))
        best = np.argmax(crit, axis=0)
    else:
        best = np.argmin(crit, axis=0)
    x = sols[best, np.arange(n_out)]
    choice = RegularizationChoice(
        alpha=v.readonly(grid[best]),
        alphas=v.readonly(grid),
        criterion=v.readonly(crit),
        residual=v.readonly(res),
        solution_norm=v.readonly(norm),
        rule=rule,
        trace=method,
    )
    return x, choice
