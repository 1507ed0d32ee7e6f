"""Dual assembly of substructure IRFs: Impulse-Based Substructuring (``METHOD.md`` §2).

Interface pairs ``(a, b)`` enforce ``y_a − y_b = 0`` with a force ``+λ`` on ``a`` and
``−λ`` on ``b``; ``(a, None)`` grounds ``a``. Coupling reduces to the discrete Volterra
system of :mod:`pyibs._volterra` in the multipliers,

    delay 1:  Σ_{i≤m} Y[m-i] λ[i] dt = −g₀[m+1]      (λ[m] closes the gap at step m+1)
    delay 0:  Σ_{i≤m} Y[m-i] λ[i] dt = −g₀[m]        (λ[m] closes the gap at step m)

with ``Y[j] = Σ_s B^(s) H^(s)[j] B^(s)ᵀ`` and ``g₀ = Σ_s B^(s) u^(s)`` the gap of the
uncoupled responses ``u^(s)``. Its forward substitution is exactly the paper's
predictor / gap / multiplier / corrector loop: the residual that step m closes is the
predicted gap, and ``Y[0] = Σ B H[0] Bᵀ`` is the multiplier matrix, factored once. The
responses follow as ``y^(s) = u^(s) + H^(s) ∗ (B^(s)ᵀ λ)``.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from . import _validation as v
from ._volterra import DivergenceGuard, VolterraSolution, solve_fast, solve_stepping
from .convolution import convolve_arrays, force_matrix
from .joints import Joint
from .signals import Coupled, ImpulseResponse

__all__ = [
    "InstabilityWarning",
    "assemble_irf",
    "boolean_matrices",
    "couple",
    "interface_kernel",
]

Pair = tuple[str, "str | None"]  # or (a, b, Joint) for a weakened pair, see pyibs.joints
Method = Literal["auto", "stepping", "fast"]

#: ``method="auto"`` uses :func:`~pyibs._volterra.solve_fast` from this many steps on.
#: Measured with the setup of ``benchmarks/bench_couple.py`` (2 cores, ``couple`` wall
#: time): fast is ahead from 128 steps for 1 pair, 256 for 3, 384 for 12, and 1.5–3.5×
#: faster at 1024.
FAST_MIN_STEPS = 256

#: Condition number of ``Σ B H[0] Bᵀ`` above which it counts as singular.
SINGULAR_CONDITION = 1e12


class InstabilityWarning(UserWarning):
    """The coupling is expected to diverge, or did."""


@dataclass(frozen=True, eq=False)
class _System:
    """Validated parts, interface and signed Boolean matrices, ready for the kernels."""

    parts: tuple[ImpulseResponse, ...]
    pairs: tuple[Pair, ...]
    booleans: tuple[np.ndarray, ...]  # B^(s), (n_pairs, n_dofs(s))
    joints: tuple[Joint | None, ...]  # per pair; None is rigid
    shifted: bool
    offset: int

    @property
    def dt(self) -> float:
        return self.parts[0].dt

    @property
    def delay(self) -> int:
        return self.parts[0].delay

    @property
    def n_samples(self) -> int:
        return min(p.n_samples for p in self.parts)

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(lab for p in self.parts for lab in p.outputs)


# --------------------------------------------------------------------------- interface
def boolean_matrices(
    substructures: Sequence[ImpulseResponse], interface: Sequence[Pair]
) -> list[np.ndarray]:
    """Signed Boolean matrices ``B^(s)`` of an interface, one per substructure.

    Row r belongs to pair r: ``+1`` at its first DOF, ``−1`` at its second (absent for a
    grounded DOF). For the paper's rods, ``[("S1:2", "S2:1")]`` gives ``B1 = [0 1]`` and
    ``B2 = [-1 0]``.
    """
    owner: dict[str, tuple[int, int]] = {}
    for s, part in enumerate(substructures):
        for k, lab in enumerate(part.inputs):
            if lab in owner:
                raise ValueError(
                    f"DOF label {lab!r} appears in substructures[{owner[lab][0]}] and "
                    f"substructures[{s}]; labels must be unique across a coupling"
                )
            owner[lab] = (s, k)
    pairs, _ = _pairs(interface, owner)
    mats = [np.zeros((len(pairs), p.n_inputs)) for p in substructures]
    for r, (a, b) in enumerate(pairs):
        s, k = owner[a]
        mats[s][r, k] += 1.0
        if b is not None:
            s, k = owner[b]
            mats[s][r, k] -= 1.0
    full = np.concatenate(mats, axis=1)
    if np.linalg.matrix_rank(full) < len(pairs):
        raise ValueError(
            f"interface={list(pairs)} is inconsistent: its constraints are linearly "
            "dependent (a DOF is tied to the same partner twice, or pairs form a loop)"
        )
    return mats


def _pairs(interface, owner) -> tuple[tuple[Pair, ...], tuple[Joint | None, ...]]:
    """Validated ``(a, b)`` pairs and the joint of each (None for a rigid pair)."""
    try:
        entries = [tuple(p) for p in interface]
    except TypeError as exc:
        raise ValueError(
            f"interface must be a sequence of (a, b) pairs, got {interface!r}"
        ) from exc
    if not entries:
        raise ValueError("interface must hold at least one pair")
    seen: set[frozenset] = set()
    pairs, joints = [], []
    for pair in entries:
        if len(pair) not in (2, 3) or (len(pair) == 3 and not isinstance(pair[2], Joint)):
            raise ValueError(
                f"interface pair {pair!r} must be (a, b or None) or (a, b or None, Joint)"
            )
        a, b = pair[:2]
        pairs.append((a, b))
        joints.append(pair[2] if len(pair) == 3 else None)
        for lab in (a, b) if b is not None else (a,):
            if lab not in owner:
                raise ValueError(
                    f"interface pair {pair!r} names unknown DOF {lab!r}; known: {tuple(owner)}"
                )
        if a == b:
            raise ValueError(f"interface pair {pair!r} ties a DOF to itself")
        key = frozenset((a, b))
        if key in seen:
            raise ValueError(f"interface pair {pair!r} is given twice")
        seen.add(key)
    return tuple(pairs), tuple(joints)


def _system(substructures, interface, shift) -> _System:
    parts = tuple(substructures)
    if not parts:
        raise ValueError("substructures must hold at least one ImpulseResponse")
    for s, part in enumerate(parts):
        if not isinstance(part, ImpulseResponse):
            raise ValueError(
                f"substructures[{s}] must be an ImpulseResponse, got {type(part).__name__}"
            )
        if not part.is_square:
            raise ValueError(
                f"substructures[{s}] must be square with identical input and output labels, "
                f"got outputs={part.outputs}, inputs={part.inputs}"
            )
    ref = parts[0]
    for s, part in enumerate(parts[1:], start=1):
        if not np.isclose(part.dt, ref.dt, rtol=1e-12, atol=0):
            raise ValueError(f"substructures[{s}] has dt={part.dt!r}, substructures[0] {ref.dt!r}")
        if part.quantity != ref.quantity:
            raise ValueError(
                f"substructures[{s}] has quantity={part.quantity!r}, "
                f"substructures[0] {ref.quantity!r}"
            )
        if part.delay != ref.delay:
            raise ValueError(
                f"substructures[{s}] has delay={part.delay}, substructures[0] delay={ref.delay}; "
                "all parts of one coupling must share the index convention"
            )
    booleans = tuple(boolean_matrices(parts, interface))
    pairs, joints = _pairs(interface, {lab: 0 for p in parts for lab in p.inputs})
    if shift == "auto":
        shift = bool(np.any(_driving_points(parts, pairs) <= 0))
    elif not isinstance(shift, bool):
        raise ValueError(f"shift={shift!r} must be 'auto', True or False")
    offset = 0
    if shift:
        if ref.delay == 1:
            # h'[j] = h[j+1]: the response comes out one sample early
            parts = tuple(p.shifted(1) for p in parts)
            offset = 1
        else:
            # a delay-0 IRF without its direct term is a delay-1 IRF at the same time
            parts = tuple(p.shifted(1)._replace(delay=1) for p in parts)
    return _System(parts, pairs, booleans, joints, bool(shift), offset)


def _driving_points(parts, pairs) -> np.ndarray:
    """``H[0]`` of every interface DOF at its own driving point."""
    values = []
    for part in parts:
        for a, b in pairs:
            for lab in (a, b):
                if lab is not None and lab in part.inputs:
                    values.append(part.entry(lab, lab)[0])
    return np.asarray(values)


def interface_kernel(system_parts, booleans, n: int) -> np.ndarray:
    """``Y[j] = Σ_s B^(s) H^(s)[j] B^(s)ᵀ`` for j < n, shape (n, p, p)."""
    return sum(
        np.einsum("pa,abj,qb->jpq", b, part.data[:, :, :n], b, optimize=True)
        for part, b in zip(system_parts, booleans, strict=True)
    )


def _kernel(system: _System, n: int) -> np.ndarray:
    """The Volterra kernel of a system: parts' interface kernel plus joint compliances."""
    y = interface_kernel(system.parts, system.booleans, n)
    for r, joint in enumerate(system.joints):
        if joint is not None:
            y[:, r, r] += joint.kernel(system.parts[0].quantity, system.dt, n)
    return y


# ------------------------------------------------------------------------------ kernel
def _solver(method: str, n_steps: int, n_pairs: int):
    """The Volterra solver for ``method``, with the name :attr:`Coupled.method` reports."""
    if method == "auto":
        method = "fast" if n_steps >= FAST_MIN_STEPS else "stepping"
    solvers = {"stepping": solve_stepping, "fast": solve_fast}
    if method not in solvers:
        raise ValueError(f"method={method!r} must be one of ('auto', 'stepping', 'fast')")
    return method, solvers[method]


def _multiplier_matrix(y0: np.ndarray, pairs) -> None:
    """Refuse a singular ``Σ B H[0] Bᵀ``; warn when it is not positive definite."""
    cond = np.linalg.cond(y0)
    if not np.isfinite(cond) or cond > SINGULAR_CONDITION:
        raise ValueError(
            f"the multiplier matrix Σ B H[0] Bᵀ of interface={list(pairs)} is singular "
            f"(condition number {cond:.3g}); check the interface DOFs' H[0]"
        )
    eig = np.linalg.eigvalsh(0.5 * (y0 + y0.T))
    if np.any(eig <= 0):
        warnings.warn(
            f"the multiplier matrix Σ B H[0] Bᵀ is not positive definite (smallest "
            f"eigenvalue {eig.min():.3g}); the coupling will usually diverge",
            InstabilityWarning,
            stacklevel=3,
        )


def _solve(system: _System, forces: np.ndarray, n_lambda: int, n_resp: int, method: str):
    """Multipliers and responses for stacked load cases.

    ``forces`` is (n_dofs_total, n_cases, L). Returns the method name, the Volterra
    solution (λ as (n_lambda, p, n_cases)) and responses (n_dofs_total, n_cases, n_resp).
    """
    dt, d = system.dt, system.delay
    name, solver = _solver(method, n_lambda, len(system.pairs))
    splits = np.cumsum([p.n_inputs for p in system.parts])[:-1]
    f_parts = np.split(forces, splits, axis=0)
    # the gap of the uncoupled parts needs only their interface rows B H
    g0 = sum(
        convolve_arrays(np.einsum("pa,abn->pbn", b, p.data), f, n_lambda + d, dt=dt, delay=d)
        for p, b, f in zip(system.parts, system.booleans, f_parts, strict=True)
    )  # (p, c, n)
    y = _kernel(system, n_lambda)
    _multiplier_matrix(y[0], system.pairs)
    rhs = np.ascontiguousarray(-g0[:, :, d : d + n_lambda].transpose(2, 0, 1)) / dt  # (n, p, c)
    guard = DivergenceGuard(floor=float(np.abs(forces).max()))
    sol: VolterraSolution = solver(y, rhs, guard)
    lam = sol.x.transpose(1, 2, 0)  # (p, c, n)
    # each part answers its external and interface forces together: one convolution
    n_load = max(forces.shape[2], n_lambda)
    responses = []
    for part, b, f in zip(system.parts, system.booleans, f_parts, strict=True):
        load = np.zeros((part.n_inputs, forces.shape[1], n_load))
        load[:, :, : f.shape[2]] = f
        load[:, :, :n_lambda] += np.einsum("pa,pcn->acn", b, lam)
        responses.append(convolve_arrays(part.data, load, n_resp, dt=dt, delay=d))
    resp = np.concatenate(responses, axis=0)
    return name, sol, resp


# ------------------------------------------------------------------------------ public
def couple(
    substructures: Sequence[ImpulseResponse],
    interface: Sequence[Pair],
    forces: Mapping[str, np.ndarray],
    n_steps: int | None = None,
    *,
    method: Method = "auto",
    shift: Literal["auto"] | bool = "auto",
    check: bool = False,
) -> Coupled:
    """Couple substructure IRFs with interface forces (Impulse-Based Substructuring).

    Parameters
    ----------
    substructures : sequence of ImpulseResponse
        Square IRF matrices (outputs == inputs) of one quantity, ``dt`` and ``delay``; DOF
        labels unique across all parts. The quantity is also the one in which
        compatibility is enforced.
    interface : sequence of (str, str | None) or (str, str | None, Joint)
        Pairs ``(a, b)`` meaning ``y_a − y_b = 0`` (force ``+λ`` on a, ``−λ`` on b);
        ``(a, None)`` grounds a. A third entry, a :class:`pyibs.joints.Joint`, weakens the
        pair to a spring and/or dashpot between a and b (or the ground).
    forces : dict[str, array_like]
        External force samples ``f[0..]`` in N per DOF label; shorter ones are
        zero-padded to ``n_steps``.
    n_steps : int, optional
        Steps K to compute; default and maximum: the shortest IRF length (one less
        after a shift).
    method : {"auto", "stepping", "fast"}
        Volterra solver; "auto" picks by size.
    shift : "auto" or bool
        The one-sample shift rule: "auto" shifts all IRFs back one sample when any
        interface driving-point ``H[0]`` is ≤ 0.
    check : bool
        Run :func:`pyibs.stability.check_stability` first and warn with
        :class:`InstabilityWarning` when it predicts divergence within ``n_steps``.

    Returns
    -------
    Coupled
        Responses at every DOF, interface forces, gaps and the stability verdict. A
        diverging coupling (see :class:`pyibs._volterra.DivergenceGuard`) stops, warns
        with :class:`InstabilityWarning` and returns zeros after ``n_valid``.
    """
    system = _system(substructures, interface, shift)
    limit = system.n_samples
    n = limit if n_steps is None else v.positive_int("n_steps", n_steps)
    if n > limit:
        raise ValueError(
            f"n_steps={n} is longer than the IRFs allow ({limit} samples"
            f"{' after the shift' if system.shifted else ''})"
        )
    if check:
        from .stability import check_stability  # the diagnostic builds on this module

        verdict = check_stability(substructures, interface, n, shift=shift)
        if not verdict.stable:
            warnings.warn(
                f"the coupling is predicted to diverge: {verdict}",
                InstabilityWarning,
                stacklevel=2,
            )
    f = force_matrix(forces, system.labels, n + system.delay)
    name, sol, resp = _solve(system, f[:, None, :], n, n, method)
    if not sol.stable:
        resp[:, :, sol.n_valid :] = 0.0
        warnings.warn(
            f"the coupling diverged at step {sol.n_valid} of {n}; results after it are zero",
            InstabilityWarning,
            stacklevel=2,
        )
    lam = sol.x[:, :, 0].T
    # the residual a step closes is −(predicted gap)/dt
    gaps = -sol.residual[:, :, 0].T * system.dt
    return Coupled(
        responses={lab: resp[k, 0] for k, lab in enumerate(system.labels)},
        interface_forces=lam,
        gaps=gaps,
        dt=system.dt,
        quantity=system.parts[0].quantity,
        delay=system.delay,
        interface=system.pairs,
        shifted=system.shifted,
        stable=sol.stable,
        n_valid=sol.n_valid,
        method=name,
        offset=system.offset,
    )


def assemble_irf(
    substructures: Sequence[ImpulseResponse],
    interface: Sequence[Pair],
    n_samples: int,
    *,
    method: Method = "auto",
    shift: Literal["auto"] | bool = "auto",
) -> ImpulseResponse:
    """IRF matrix of the assembled structure by IBS.

    Each DOF in turn receives a unit impulse at k = 0 (``f[0] = 1/dt``); the coupled
    responses, read in the parts' index convention, are the columns of the assembled
    IRF. All DOFs of all parts are kept (interface DOFs appear once per side).

    Parameters
    ----------
    substructures, interface, method, shift
        As for :func:`couple`.
    n_samples : int
        Length of the assembled IRF; at most the parts' length.
    """
    system = _system(substructures, interface, shift)
    n = v.positive_int("n_samples", n_samples)
    if n > system.n_samples:
        raise ValueError(f"n_samples={n} is longer than the IRFs ({system.n_samples} samples)")
    d, labels = system.delay, system.labels
    impulses = np.zeros((len(labels), len(labels), 1))
    impulses[np.arange(len(labels)), np.arange(len(labels)), 0] = 1.0 / system.dt
    _, sol, resp = _solve(system, impulses, n, n + d, method)
    if not sol.stable:
        warnings.warn(
            f"the assembly diverged at sample {sol.n_valid} of {n}; the IRF is zero after it",
            InstabilityWarning,
            stacklevel=2,
        )
        resp[:, :, sol.n_valid + d :] = 0.0
    return ImpulseResponse(
        resp[:, :, d : d + n], system.dt, labels, labels, system.parts[0].quantity, delay=d
    )
