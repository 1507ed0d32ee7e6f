"""The multiplier step of IBS with non-linear interface laws.

The discrete Volterra system of :mod:`pyibs._volterra` stays linear in the history: the
gap that ``λ[m]`` closes (sample ``n = m + delay``) is

    g[n] = g_pred + dt Y[0] λ[m],      g_pred = −dt ρ[m],

with ``ρ[m] = r[m] − Σ_{i<m} Y[m−i] λ[i]`` the residual the solvers already compute. Rigid
pairs (and pairs with a linear :class:`~pyibs.joints.Joint`, whose compliance is in
``Y``) keep ``g_r + …  = 0``; a pair with a law instead satisfies ``λ_l = law(g_d, g_v)``.
Only the closure of each step is non-linear: the divide-and-conquer of
:func:`~pyibs._volterra.solve_fast` subtracts the history of solved multipliers exactly
as before, and a leaf steps through its steps solving the law at each
(:class:`NonlinearLeaf`).

Gap in displacement and velocity. The law needs ``g_d`` and ``g_v`` while the parts give
the gap in their own quantity. They follow from it by the trapezoidal relations that
Newmark's average acceleration satisfies (those of :mod:`pyibs.joints`),

    d[n] − d[n−1] = dt (v[n] + v[n−1]) / 2,     v[n] − v[n−1] = dt (a[n] + a[n−1]) / 2,

applied separately to the part of the gap due to forces (which starts at rest: zero at
sample 0 for delay 1, before sample 0 for delay 0, as the IRF form does) and to the part
due to the parts' free responses (which starts from the initial gap ``(d0, v0)`` at
sample 0). Each relation is affine in ``g[n]``, so ``g_d = α_d g + β_d``, ``g_v = α_v g + β_v``
with the β's from the previous sample's state. With Newmark IRFs the coupled result is
the Newmark integration of the assembled model with the element, to solver tolerance.

Per-step solve. The rigid rows are eliminated once (Schur complement of ``Y[0]``), which
leaves ``R(λ_l) = λ_l − law(g(λ_l)) = 0`` in the law pairs only, in newtons. One law pair:
a safeguarded Newton iteration (bisection once the root is bracketed, backtracking before);
for a passive law (``∂λ/∂d, ∂λ/∂v ≤ 0``) and a positive leading coefficient ``R' ≥ 1``, so
the root is unique and bracketed after one step. Several: Newton with a backtracking
line search on ``|R|²``. Converged when ``|R| ≤ rtol · max(|λ|, scale)`` (``scale``: the
largest force so far) or the update is below ``rtol`` of it; otherwise
:class:`~pyibs.laws.ConvergenceError` names the step and residual.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from . import _validation as _val
from ._threads import one_thread
from ._volterra import (
    DivergenceGuard,
    Stepper,
    VolterraSolution,
    leaf_steps,
    solve_fast,
    solve_stepping,
)
from .laws import ConvergenceError, InterfaceLaw

__all__ = ["LawCloser", "NonlinearLeaf", "law_closer", "solve_nonlinear"]

#: Relative tolerance of the per-step solve.
RTOL = 1e-12
#: Iterations allowed per step.
MAX_ITERATIONS = 60
_EPS = np.finfo(float).eps


# ------------------------------------------------------------------- gap bookkeeping
def _coefficients(quantity: str, dt: float) -> tuple[float, float]:
    """``(α_d, α_v)``: how ``g_d`` and ``g_v`` change with the coupled quantity's gap."""
    return {
        "displacement": (1.0, 2.0 / dt),
        "velocity": (0.5 * dt, 1.0),
        "acceleration": (0.25 * dt * dt, 0.5 * dt),
    }[quantity]


def _advance(quantity: str, dt: float, q: float, prev: tuple[float, float, float]):
    """``(q, d, v)`` at a sample from its coupled-quantity value and the previous state."""
    q0, d0, v0 = prev
    if quantity == "displacement":
        return q, q, 2.0 * (q - d0) / dt - v0
    if quantity == "velocity":
        return q, d0 + 0.5 * dt * (q + v0), q
    vel = v0 + 0.5 * dt * (q + q0)
    return q, d0 + 0.5 * dt * (vel + v0), vel


@dataclass(eq=False)
class LawCloser:
    """Closes step m of the Volterra system with the interface laws (stateful).

    Called in time order with the step's residual ``ρ[m]`` (p, 1); writes ``λ[m]``.

    Parameters
    ----------
    y0 : ndarray, shape (p, p)
        Leading coefficient ``Y[0]`` (joint compliances included).
    laws : tuple of InterfaceLaw or None
        Per pair; None for rigid pairs and linear joints.
    quantity : str
        Quantity of the coupled gap.
    dt : float
    delay : int
        ``λ[m]`` closes sample ``m + delay``.
    free_gap : ndarray, shape (n_laws, n) or None
        Free-response gap of each law pair in the coupled quantity, sample 0 onwards.
    initial : ndarray, shape (n_laws, 2)
        Displacement and velocity gap of each law pair at sample 0 (from the free
        responses; zero at rest).
    scale : float
        Force scale in N for the convergence test (the largest applied force).
    """

    y0: np.ndarray
    laws: tuple[InterfaceLaw | None, ...]
    quantity: str
    dt: float
    delay: int
    free_gap: np.ndarray | None
    initial: np.ndarray
    scale: float
    rtol: float = RTOL
    max_iterations: int = MAX_ITERATIONS
    iterations: int = 0  # total Newton iterations so far
    _state: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        p = self.y0.shape[0]
        law_rows = [r for r, law in enumerate(self.laws) if law is not None]
        rigid = [r for r in range(p) if r not in law_rows]
        self.law_rows, self.rigid_rows = np.array(law_rows), np.array(rigid, dtype=int)
        self.law_objects = tuple(self.laws[r] for r in law_rows)
        y0 = self.y0
        L, R = self.law_rows, self.rigid_rows
        if R.size:
            yrr = y0[np.ix_(R, R)]
            cond = np.linalg.cond(yrr)
            if not np.isfinite(cond) or cond > 1e12:
                raise ValueError(
                    "the rigid rows of the multiplier matrix Σ B H[0] Bᵀ are singular "
                    f"(condition number {cond:.3g}); check the interface DOFs' H[0]"
                )
            a = sla.solve(yrr, np.eye(R.size))
            self._a, self._ay = a, a @ y0[np.ix_(R, L)]
            self._c = y0[np.ix_(L, R)] @ a
            self.schur = y0[np.ix_(L, L)] - self._c @ y0[np.ix_(R, L)]
        else:
            self.schur = y0.copy()
        self.alpha = _coefficients(self.quantity, self.dt)
        n_law = L.size
        zero = (0.0, 0.0, 0.0)
        self._forced = [zero] * n_law  # (q, d, v) of the forced gap at the previous sample
        self._free = [zero] * n_law
        self._lam = np.zeros(n_law)
        self._peak = 0.0
        if self.delay == 1:  # the first step closes sample 1: start from sample 0
            self._free = self._free_state(0)

    def free_force_scale(self) -> float:
        """Largest ``|law(g_d, g_v)|`` along the free gap of each law pair (0 without one):
        the force scale of a coupling driven by initial conditions."""
        if self.free_gap is None:
            return 0.0
        n = self.free_gap.shape[1]
        d, vel = np.empty_like(self.free_gap), np.empty_like(self.free_gap)
        for j in range(self.free_gap.shape[0]):
            state = (float(self.free_gap[j, 0]), *map(float, self.initial[j]))
            d[j, 0], vel[j, 0] = state[1], state[2]
            for k in range(1, n):
                state = _advance(self.quantity, self.dt, float(self.free_gap[j, k]), state)
                d[j, k], vel[j, k] = state[1], state[2]
        with np.errstate(all="ignore"):
            forces = [np.abs(law.force(d[j], vel[j])) for j, law in enumerate(self.law_objects)]
        peak = float(np.nanmax(np.concatenate(forces)))
        return peak if np.isfinite(peak) else 0.0

    # -- gap states ------------------------------------------------------------------
    def _free_state(self, n: int) -> list:
        """Free-gap state ``(q, d, v)`` of each law pair at sample n (n ≥ 0)."""
        if self.free_gap is None:
            return [(0.0, 0.0, 0.0)] * self.law_rows.size
        q = self.free_gap[:, n]
        if n == 0:
            return [(float(q[j]), *map(float, self.initial[j])) for j in range(q.size)]
        return [
            _advance(self.quantity, self.dt, float(q[j]), self._free[j]) for j in range(q.size)
        ]

    # -- one step --------------------------------------------------------------------
    def __call__(self, m: int, rho: np.ndarray, x: np.ndarray) -> None:
        n = m + self.delay
        rho = rho[:, 0]
        L, R = self.law_rows, self.rigid_rows
        if not np.all(np.isfinite(rho)):
            x[:, 0] = np.nan  # the divergence guard stops here
            return
        rho_l = rho[L] - self._c @ rho[R] if R.size else rho[L]
        free = self._free_state(n)
        ad, av = self.alpha
        # g_d = ad g_forced + b_d with g = dt (S λ − ρ̃) the total coupled-quantity gap
        b_d, b_v = [], []
        for j, (fq, fd, fv) in enumerate(free):
            _, d_f, v_f = _advance(self.quantity, self.dt, 0.0, self._forced[j])
            b_d.append(fd + d_f - ad * fq)
            b_v.append(fv + v_f - av * fq)
        lam, _ = self._solve(m, rho_l, np.array(b_d), np.array(b_v))
        g = self.dt * (self.schur @ lam - rho_l)
        for j, (fq, _, _) in enumerate(free):
            self._forced[j] = _advance(self.quantity, self.dt, g[j] - fq, self._forced[j])
        self._free = free
        self._lam = lam
        self._peak = max(self._peak, float(np.abs(lam).max()))
        out = np.empty(self.y0.shape[0])
        out[L] = lam
        if R.size:
            out[R] = self._a @ rho[R] - self._ay @ lam
        x[:, 0] = out

    def _residual(self, lam, rho_l, b_d, b_v):
        """``R(λ)`` and its Jacobian for the law pairs."""
        g = self.dt * (self.schur @ lam - rho_l)
        ad, av = self.alpha
        r = np.empty_like(lam)
        slope = np.empty_like(lam)
        for j, law in enumerate(self.law_objects):
            f, fd, fv = law.evaluate(ad * g[j] + b_d[j], av * g[j] + b_v[j])
            r[j] = lam[j] - f
            slope[j] = fd * ad + fv * av
        jac = np.eye(lam.size) - self.dt * slope[:, None] * self.schur
        return r, jac

    def _solve(self, m, rho_l, b_d, b_v):
        if rho_l.size == 1:
            return self._solve_scalar(m, float(rho_l[0]), float(b_d[0]), float(b_v[0]))
        return self._solve_newton(m, rho_l, b_d, b_v)

    def _fail(self, m, residual, how):
        raise ConvergenceError(
            f"the interface law(s) {self.law_objects} did not converge at step m={m} "
            f"(λ[{m}], sample {m + self.delay}): {how}, residual {residual:.3g} N",
            step=m,
            residual=residual,
        )

    def _solve_scalar(self, m, rho, b_d, b_v):
        """Safeguarded Newton for one law pair, on Python floats."""
        law = self.law_objects[0]
        ad, av = self.alpha
        ds = self.dt * float(self.schur[0, 0])
        rtol, scale = self.rtol, max(self.scale, self._peak)

        def phi(lam):
            g = ds * lam - self.dt * rho
            f, fd, fv = law.evaluate(ad * g + b_d, av * g + b_v)
            return lam - float(f), 1.0 - ds * (float(fd) * ad + float(fv) * av)

        lam = float(self._lam[0])
        f, df = phi(lam)
        neg = pos = None  # iterates with R < 0 and R > 0: the root lies between
        for it in range(self.max_iterations):
            size = max(abs(lam), scale)
            if not math.isfinite(f):
                self._fail(m, f, "the law returned a non-finite force")
            if abs(f) <= rtol * size:
                self.iterations += it
                return np.array([lam]), f
            if f < 0:
                neg = lam
            else:
                pos = lam
            new = lam - f / df if df != 0 and math.isfinite(df) else math.nan
            if neg is not None and pos is not None:
                lo, hi = min(neg, pos), max(neg, pos)
                if not lo < new < hi:
                    new = 0.5 * (lo + hi)
                fn, dfn = phi(new)
                if abs(fn) > 0.5 * abs(f):  # slow Newton step: bisect the bracket instead
                    mid = 0.5 * (lo + hi)
                    if new != mid:
                        fm, dfm = phi(mid)
                        if abs(fm) < abs(fn):
                            new, fn, dfn = mid, fm, dfm
            else:
                if not math.isfinite(new):
                    self._fail(m, abs(f), "the Newton slope is zero or not finite")
                step = new - lam
                fn, dfn = phi(new)
                t = 1.0
                while abs(fn) > (1.0 - 1e-4 * t) * abs(f) and t > 1e-12:
                    if (fn < 0) != (f < 0):  # a sign change brackets the root: keep it
                        break
                    t *= 0.5
                    new = lam + t * step
                    fn, dfn = phi(new)
            if abs(new - lam) <= 4 * _EPS * max(abs(new), scale):
                if abs(fn) > 1e-6 * max(abs(new), scale):  # collapsed on a jump
                    self._fail(m, abs(fn), "the law is discontinuous at the root")
                self.iterations += it + 1
                return np.array([new]), fn
            lam, f, df = new, fn, dfn
        self._fail(m, abs(f), f"no convergence in {self.max_iterations} iterations")

    def _solve_newton(self, m, rho_l, b_d, b_v):
        """Newton with a backtracking line search for several law pairs."""
        lam = self._lam.copy()
        scale = max(self.scale, self._peak)
        r, jac = self._residual(lam, rho_l, b_d, b_v)
        for it in range(self.max_iterations):
            size = max(float(np.abs(lam).max()), scale)
            norm = float(np.abs(r).max())
            if not np.isfinite(norm):
                self._fail(m, norm, "the laws returned a non-finite force")
            if norm <= self.rtol * size:
                self.iterations += it
                return lam, norm
            try:
                step = np.linalg.solve(jac, -r)
            except np.linalg.LinAlgError:
                self._fail(m, norm, "the Newton matrix is singular")
            t, merit = 1.0, float(r @ r)
            while True:
                new = lam + t * step
                rn, jn = self._residual(new, rho_l, b_d, b_v)
                if float(rn @ rn) <= (1.0 - 1e-4 * t) * merit or t < 1e-10:
                    break
                t *= 0.5
            if float(np.abs(new - lam).max()) <= 4 * _EPS * max(size, 1e-300):
                if float(np.abs(rn).max()) > 1e-6 * size:
                    self._fail(m, float(np.abs(rn).max()), "the Newton iteration stalled")
                self.iterations += it + 1
                return new, float(np.abs(rn).max())
            lam, r, jac = new, rn, jn
        how = f"no convergence in {self.max_iterations} iterations"
        self._fail(m, float(np.abs(r).max()), how)


def law_closer(
    system, y0: np.ndarray, free_gap, initial_gaps, scale: float, rtol: float = RTOL
) -> LawCloser:
    """:class:`LawCloser` of a validated coupling (``pyibs._interface.System``).

    ``free_gap`` (p, n) is the gap of the free responses or None; ``initial_gaps``
    (p, 2) the displacement and velocity gap at sample 0 or None (at rest). The entry of
    the coupled quantity itself is the free gap's sample 0; a different value given in
    ``initial_gaps`` is an error.
    """
    laws = system.laws
    quantity = system.parts[0].quantity
    rows = [r for r, law in enumerate(laws) if law is not None]
    initial = np.zeros((len(rows), 2))
    if initial_gaps is not None:
        initial[:] = initial_gaps[rows]
    own = {"displacement": 0, "velocity": 1}.get(quantity)
    if own is not None:
        start = np.zeros(len(rows)) if free_gap is None else free_gap[rows, 0]
        given = initial[:, own]
        if initial_gaps is not None and not np.allclose(given, start, rtol=1e-9, atol=0.0):
            raise ValueError(
                f"initial_gaps gives the {quantity} gap {given.tolist()} at sample 0 but the "
                f"free responses give {start.tolist()}; they must agree"
            )
        initial[:, own] = start
    return LawCloser(
        y0,
        laws,
        quantity,
        system.dt,
        system.delay,
        None if free_gap is None else np.ascontiguousarray(free_gap[rows]),
        initial,
        scale,
        rtol=_val.positive("law_tolerance", rtol),
    )


# --------------------------------------------------------------------------- solvers
@dataclass(eq=False)
class NonlinearLeaf:
    """Leaf solver of :func:`~pyibs._volterra.solve_fast` for interface laws.

    Steps through its steps with the blocked forward substitution of
    :class:`~pyibs._volterra.Stepper` (history within the leaf) and closes each with
    ``closer``. Leaves are closed in time order, once each; the leaf counts the steps
    it has seen to give the closer global step indices.
    """

    stepper: Stepper = field(repr=False)
    size: int
    closer: LawCloser
    offset: int = 0

    def __call__(self, w: np.ndarray, x: np.ndarray, residual: np.ndarray) -> None:
        lo = self.offset
        closer = self.closer
        self.stepper.run(w, x, residual, close=lambda m, rho, xm: closer(lo + m, rho, xm))
        self.offset += w.shape[0]


def nonlinear_leaf(y: np.ndarray, closer: LawCloser, size: int | None = None) -> NonlinearLeaf:
    """:class:`NonlinearLeaf` for kernel ``y`` (K, p, p), leaves of ``size`` steps."""
    size = max(1, min(leaf_steps(y.shape[1]) if size is None else size, y.shape[0]))
    return NonlinearLeaf(Stepper(y[:size]), size, closer)


def solve_nonlinear(
    method: str, y: np.ndarray, r: np.ndarray, guard: DivergenceGuard, closer: LawCloser
) -> VolterraSolution:
    """The Volterra system with per-step law closures, by ``method`` ("stepping"/"fast")."""
    if r.shape[2] != 1:
        raise ValueError("interface laws need a single load case")
    if method == "stepping":
        return solve_stepping(y, r, guard, close=closer)
    with one_thread():
        leaf = nonlinear_leaf(y, closer)
    return solve_fast(y, r, guard, leaf=leaf)
