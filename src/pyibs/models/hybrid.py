"""Numerical parts for hybrid couplings, free responses and the non-linear Newmark reference.

- :func:`numerical_part`: the Newmark IRF of an FE model (any ``M``, ``C``, ``K``) built to
  match an experimental IRF's ``dt``, length, quantity and index convention, so that both
  enter one :func:`pyibs.couple` call; :func:`check_compatible` names what differs.
- :func:`newmark_free_response`: the response of a model from initial conditions alone,
  the predictor term a moving part adds to :func:`pyibs.couple` (``free_responses``).
- :func:`newmark_nonlinear`: Newmark integration of the assembled model with non-linear
  interface elements (:mod:`pyibs.laws`), Newton iterations per step: the truth for IBS
  with interface laws.

Timing (see :mod:`pyibs.models.newmark` and ``docs/conventions.md``). The Newmark IRF
``h[j] = y_N[j+1]`` of a load at step 1 samples the continuous IRF at ``j dt`` (the
trapezoidal rule's direct term included). An *estimated* IRF samples it at ``j dt`` in
delay 0 and at ``(j + 1) dt`` in delay 1 (``h[0]`` is the response one sample after the
force). :func:`numerical_part` therefore returns, for a delay-0 part, the Newmark
samples as they are (the Newmark recursion with the force sample k as the load of step
k, from rest a step before); for a delay-1 part with ``timing="estimate"`` (default) the
samples one step later (``h[j] = y_N[j+2]``, the response one sample after the force, as
the estimate has it), and with ``timing="newmark"`` the plain :func:`newmark_irf` (the
assembled Newmark driven by ``f_N[k] = f[k−1]``, exact against :func:`newmark_nonlinear`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.linalg as sla

from .. import _validation as v
from ..joints import Joint
from ..laws import ConvergenceError, InterfaceLaw
from ..signals import ImpulseResponse, Quantity
from .fe import FEModel, primal_assembly
from .newmark import BETA, GAMMA, newmark_irf

#: Published by :mod:`pyibs.models`, the one public home of this module's names.
__all__: list[str] = []

Timing = Literal["estimate", "newmark"]


# ------------------------------------------------------------------- numerical parts
def numerical_part(
    model: FEModel,
    like: ImpulseResponse,
    dofs: Sequence[str] | None = None,
    *,
    timing: Timing = "estimate",
) -> ImpulseResponse:
    """Newmark IRF of ``model`` matching the experimental IRF ``like``.

    Parameters
    ----------
    model : FEModel
        Any linear model (FE bar, or user ``M``, ``C``, ``K``).
    like : ImpulseResponse
        The part it is coupled with: its ``dt``, ``n_samples``, ``quantity`` and ``delay``
        are taken over.
    dofs : sequence of str, optional
        Labelled DOFs of the square IRF; default the rod ends ``:1``/``:2``.
    timing : {"estimate", "newmark"}
        Delay 1 only: "estimate" aligns the samples with an estimated IRF (``h[0]`` one
        sample after the force); "newmark" is :func:`newmark_irf` as is. See the module
        docstring. Delay-0 parts have one reading.
    """
    if not isinstance(like, ImpulseResponse):
        raise ValueError(f"like must be an ImpulseResponse, got {type(like).__name__}")
    v.choice("timing", timing, ("estimate", "newmark"))
    n = like.n_samples
    irf = newmark_irf(model, like.dt, n + 1, like.quantity, dofs)
    skip = 1 if (like.delay == 1 and timing == "estimate") else 0
    return irf.replace(data=irf.data[:, :, skip : skip + n], delay=like.delay)


def check_compatible(parts: Sequence[ImpulseResponse], *, rtol: float = 1e-9) -> None:
    """Refuse parts that cannot be coupled together, naming the first difference.

    Checks ``dt`` (to ``rtol``), quantity and delay against ``parts[0]``; the message
    says how to build a matching numerical part (:func:`numerical_part`). Lengths may
    differ (the coupling uses the shortest).
    """
    parts = list(parts)
    if not parts:
        raise ValueError("parts must hold at least one ImpulseResponse")
    for s, part in enumerate(parts):
        if not isinstance(part, ImpulseResponse):
            raise ValueError(f"parts[{s}] must be an ImpulseResponse, got {type(part).__name__}")
    ref = parts[0]
    hint = "; build numerical parts with pyibs.models.numerical_part(model, like=parts[0])"
    for s, part in enumerate(parts[1:], start=1):
        if not np.isclose(part.dt, ref.dt, rtol=rtol, atol=0.0):
            raise ValueError(
                f"parts[{s}] has dt={part.dt!r} s, parts[0] dt={ref.dt!r} s (fs "
                f"{1 / part.dt:g} vs {1 / ref.dt:g} Hz){hint}, or resample the records"
            )
        if part.quantity != ref.quantity:
            raise ValueError(
                f"parts[{s}] has quantity={part.quantity!r}, parts[0] {ref.quantity!r}{hint}"
            )
        if part.delay != ref.delay:
            raise ValueError(f"parts[{s}] has delay={part.delay}, parts[0] {ref.delay}{hint}")


# --------------------------------------------------------------------- integration
def _initial(model: FEModel, value, name: str) -> np.ndarray:
    arr = np.broadcast_to(v.finite_array(name, 0.0 if value is None else value), model.n_coords)
    return np.array(arr, dtype=float)


def _integrate(M, C, K, loads, dt, q0, v0, elements=(), tol=1e-12, max_iterations=50):
    """Average-acceleration Newmark from ``(q0, v0)`` with loads ``(n, n_q)`` per step.

    ``elements`` are ``(b, law)`` with ``b`` the signed coordinate vector of a pair;
    their force ``b λ(bᵀd, bᵀv)`` joins the load, solved by Newton per step. Returns
    ``d, v, a`` of shape (n, n_q), the element forces (n_el, n) and the iterations.
    """
    n, n_q = loads.shape
    d, vel, acc = (np.zeros((n, n_q)) for _ in range(3))
    lam = np.zeros((len(elements), n))
    bmat = np.array([b for b, _ in elements]).reshape(len(elements), n_q)
    laws = [law for _, law in elements]

    def internal(dn, vn):
        out = np.zeros(len(laws))
        dd, dv = np.zeros(len(laws)), np.zeros(len(laws))
        for e, law in enumerate(laws):
            f, fd, fv = law.evaluate(float(bmat[e] @ dn), float(bmat[e] @ vn))
            out[e], dd[e], dv[e] = f, fd, fv
        return out, dd, dv

    d[0], vel[0] = q0, v0
    f0, _, _ = internal(q0, v0)
    lam[:, 0] = f0
    acc[0] = np.linalg.lstsq(M, loads[0] + bmat.T @ f0 - C @ v0 - K @ q0, rcond=None)[0]
    keff = M + GAMMA * dt * C + BETA * dt**2 * K
    lu = sla.lu_factor(keff)
    iterations = 0
    for k in range(n - 1):
        dp = d[k] + dt * vel[k] + (0.5 - BETA) * dt**2 * acc[k]
        vp = vel[k] + (1 - GAMMA) * dt * acc[k]
        rhs = loads[k + 1] - C @ vp - K @ dp
        if not laws:
            acc[k + 1] = sla.lu_solve(lu, rhs, check_finite=False)
        else:
            a = acc[k].copy()
            scale = float(np.abs(rhs).max()) + float(np.abs(lam[:, k]).max())
            for _ in range(max_iterations):
                iterations += 1
                dn, vn = dp + BETA * dt**2 * a, vp + GAMMA * dt * a
                f, fd, fv = internal(dn, vn)
                res = keff @ a - rhs - bmat.T @ f
                size = max(scale, float(np.abs(f).max()), float(np.abs(M @ a).max()))
                if float(np.abs(res).max()) <= tol * size:
                    break
                jac = keff - bmat.T @ ((fd * BETA * dt**2 + fv * GAMMA * dt)[:, None] * bmat)
                step = np.linalg.solve(jac, -res)
                merit, t = float(res @ res), 1.0
                while t > 1e-10:  # backtracking on |R|²
                    trial = a + t * step
                    ft = internal(dp + BETA * dt**2 * trial, vp + GAMMA * dt * trial)[0]
                    rt = keff @ trial - rhs - bmat.T @ ft
                    if float(rt @ rt) <= (1 - 1e-4 * t) * merit:
                        break
                    t *= 0.5
                a = a + t * step
                if float(np.abs(t * step).max()) <= 4e-16 * max(float(np.abs(a).max()), 1e-300):
                    break
            else:
                raise ConvergenceError(
                    f"newmark_nonlinear: Newton did not converge at step {k + 1}, "
                    f"residual {float(np.abs(res).max()):.3g} N",
                    step=k + 1,
                    residual=float(np.abs(res).max()),
                )
            acc[k + 1] = a
        d[k + 1] = dp + BETA * dt**2 * acc[k + 1]
        vel[k + 1] = vp + GAMMA * dt * acc[k + 1]
        if laws:
            lam[:, k + 1] = internal(d[k + 1], vel[k + 1])[0]
    return d, vel, acc, lam, iterations


def newmark_free_response(
    model: FEModel,
    dt: float,
    n_steps: int,
    quantity: Quantity,
    *,
    d0=None,
    v0=None,
) -> dict[str, np.ndarray]:
    """Response of ``model`` to its initial conditions alone (no load), by Newmark.

    ``y[k]`` is the state at ``t = k dt`` with ``y[0]`` the initial condition (the initial
    acceleration from equilibrium, ``M a0 = −C v0 − K d0``): the ``free_responses`` a part
    started in motion adds to :func:`pyibs.couple`.

    Parameters
    ----------
    model : FEModel
    dt : float
        Step in s.
    n_steps : int
        Samples.
    quantity : {"displacement", "velocity", "acceleration"}
    d0, v0 : float or array_like, shape (n_coords,), optional
        Initial displacement (m) and velocity (m/s) of the model's coordinates; a scalar
        applies to all of them (e.g. a rod translating at ``v0``). Default 0.

    Returns
    -------
    dict[str, ndarray]
        ``{label: y[0 .. n_steps-1]}`` for every labelled DOF.
    """
    dt = v.positive("dt", dt)
    n = v.positive_int("n_steps", n_steps)
    v.choice("quantity", quantity, v.QUANTITIES)
    q0, vq0 = _initial(model, d0, "d0"), _initial(model, v0, "v0")
    d, vel, acc, _, _ = _integrate(
        model.M, model.C, model.K, np.zeros((n, model.n_coords)), dt, q0, vq0
    )
    y = {"displacement": d, "velocity": vel, "acceleration": acc}[quantity] @ model.observe.T
    return {lab: y[:, k].copy() for k, lab in enumerate(model.labels)}


@dataclass(frozen=True, eq=False)
class NonlinearRun:
    """Result of :func:`newmark_nonlinear`, sampled like :func:`pyibs.couple`'s result.

    Attributes
    ----------
    displacement, velocity, acceleration : dict[str, ndarray]
        ``{label: y[0 .. n_steps-1]}`` at every labelled DOF of every model.
    interface_forces : ndarray, shape (n_laws, n_steps)
        Force ``λ[m]`` of each law element (in interface order), aligned with
        :attr:`pyibs.Coupled.interface_forces` of the same convention.
    iterations : int
        Newton iterations in all.
    """

    displacement: Mapping[str, np.ndarray]
    velocity: Mapping[str, np.ndarray]
    acceleration: Mapping[str, np.ndarray]
    interface_forces: np.ndarray
    iterations: int

    def response(self, quantity: Quantity) -> Mapping[str, np.ndarray]:
        """The responses in ``quantity``."""
        v.choice("quantity", quantity, v.QUANTITIES)
        return getattr(self, quantity)


def _split_interface(interface: Sequence[tuple]) -> tuple[list[tuple], list[tuple]]:
    """The linear pairs (rigid or :class:`Joint`) and the :class:`InterfaceLaw` pairs."""
    linear, law_pairs = [], []
    for pair in interface:
        pair = tuple(pair)
        if len(pair) == 3 and isinstance(pair[2], InterfaceLaw):
            law_pairs.append(pair)
        elif len(pair) == 2 or (len(pair) == 3 and isinstance(pair[2], Joint)):
            linear.append(pair)
        else:
            raise ValueError(f"interface pair {pair!r} is not (a, b[, Joint | InterfaceLaw])")
    return linear, law_pairs


def _element_vector(model: FEModel, a: str, b: str | None) -> np.ndarray:
    """The coordinates' signs of an element's gap ``d_a − d_b`` (b None: the ground)."""
    labels = model.labels
    out = np.zeros(model.n_coords)
    for lab, sign in ((a, 1.0), (b, -1.0)):
        if lab is None:
            continue
        if lab not in labels:
            raise ValueError(f"interface names unknown DOF {lab!r}")
        row = model.observe[labels.index(lab)]
        (nz,) = np.nonzero(row)
        if nz.size != 1 or row[nz[0]] != 1.0:
            raise ValueError(f"DOF {lab!r} is not a coordinate of the assembled model")
        out[nz[0]] += sign
    return out


def _initial_state(model: FEModel, models, initial, q0: np.ndarray, vq0: np.ndarray) -> None:
    """Fill the assembled coordinates' ``q0`` and ``vq0`` from the parts' conditions."""
    parts_d, parts_v = [], []
    for m, cond in zip(models, initial, strict=True):
        d0, v0 = (None, None) if cond is None else cond
        parts_d.append(m.observe @ _initial(m, d0, "d0"))
        parts_v.append(m.observe @ _initial(m, v0, "v0"))
    for target, values, name in ((q0, parts_d, "d0"), (vq0, parts_v, "v0")):
        y = np.concatenate(values)
        sol = np.linalg.lstsq(model.observe, y, rcond=None)[0]
        if not np.allclose(model.observe @ sol, y, rtol=1e-9, atol=1e-14):
            raise ValueError(f"initial {name} differ at merged DOFs")
        target[:] = sol


def _loads(model: FEModel, forces: Mapping[str, np.ndarray], n_run: int, lag: int):
    """The coordinates' loads per step, shape (n_run, n_coords): ``f[s − lag]`` at step s."""
    labels = model.labels
    f_lab = np.zeros((len(labels), n_run))
    for lab, f in forces.items():
        if lab not in labels:
            raise ValueError(f"forces names unknown DOF {lab!r}")
        arr = v.finite_array(f"forces[{lab!r}]", f, ndim=1)[: n_run - lag]
        f_lab[labels.index(lab), lag : lag + arr.size] = arr
    if lag == 0 and np.any(f_lab[:, 0] != 0):
        raise ValueError("with initial conditions and delay=0 the forces at sample 0 must be 0")
    return (model.observe.T @ f_lab).T


def newmark_nonlinear(
    models: Sequence[FEModel],
    interface: Sequence[tuple],
    forces: Mapping[str, np.ndarray],
    dt: float,
    n_steps: int,
    *,
    initial: Sequence[tuple | None] | None = None,
    delay: int = 1,
    tolerance: float = 1e-12,
    max_iterations: int = 50,
) -> NonlinearRun:
    """Newmark integration of the assembled model with non-linear interface elements.

    Rigid pairs and :class:`~pyibs.joints.Joint` pairs are assembled by
    :func:`primal_assembly`; a pair ``(a, b, law)`` becomes an element with force
    ``+λ`` on a and ``−λ`` on b, ``λ = law(d_a − d_b, v_a − v_b)``, solved with the
    accelerations by Newton iterations with a backtracking line search each step
    (converged to ``tolerance`` relative to the step's forces).

    Parameters
    ----------
    models : sequence of FEModel
    interface : sequence of pairs
        As for :func:`pyibs.couple`.
    forces : dict[str, array_like]
        External force samples ``f[k]`` in N per label.
    dt : float
    n_steps : int
    initial : sequence of (d0, v0) or None, optional
        Initial conditions per model (see :func:`newmark_free_response`); merged DOFs
        must agree.
    delay : {0, 1}
        The IBS convention to match. 1: driven with ``f_N[k] = f[k−1]`` (as
        :func:`~pyibs.models.newmark_response`), ``λ[m]`` is the element force of step
        ``m + 1``: equals IBS of :func:`newmark_irf` parts. 0: ``λ[m]`` and the force
        sample m act at step m (IBS of :func:`numerical_part` delay-0 parts); from rest
        the run starts a step earlier, from initial conditions ``f[0]`` must be zero.
    """
    dt = v.positive("dt", dt)
    n = v.positive_int("n_steps", n_steps)
    if delay not in (0, 1) or isinstance(delay, bool):
        raise ValueError(f"delay={delay!r} must be 0 or 1")
    models = list(models)
    linear, law_pairs = _split_interface(interface)
    model = primal_assembly(models, linear)
    labels = model.labels
    elements = [(_element_vector(model, a, b), law) for a, b, law in law_pairs]
    if initial is not None and len(initial) != len(models):
        raise ValueError(f"initial needs one entry per model ({len(models)}), got {len(initial)}")
    has_initial = initial is not None and any(c is not None for c in initial)
    q0 = np.zeros(model.n_coords)
    vq0 = np.zeros(model.n_coords)
    if has_initial:
        _initial_state(model, models, initial, q0, vq0)
    # step s of the run <-> sample s - start of the result; load of step s: f[s - lag]
    lag, start = (0, 0) if (delay == 0 and has_initial) else (1, 1 - delay)
    loads = _loads(model, forces, n + 1, lag)
    d, vel, acc, lam, its = _integrate(
        model.M, model.C, model.K, loads, dt, q0, vq0, elements, tolerance, max_iterations
    )
    out = {}
    for name, arr in (("displacement", d), ("velocity", vel), ("acceleration", acc)):
        y = arr[start : start + n] @ model.observe.T
        out[name] = {lab: y[:, k].copy() for k, lab in enumerate(labels)}
    # λ[m] is the element force of the step that force sample m loads: step m + lag
    return NonlinearRun(**out, interface_forces=lam[:, lag : lag + n], iterations=its)
