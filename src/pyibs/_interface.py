"""Interface of an IBS coupling: validated parts, pairs and signed Boolean matrices.

Private helpers of :mod:`pyibs.assembly` (which re-exports :func:`boolean_matrices` and
:func:`interface_kernel`). A pair is ``(a, b)`` (rigid), ``(a, b, Joint)`` (a linear
joint, :mod:`pyibs.joints`) or ``(a, b, InterfaceLaw)`` (a non-linear element,
:mod:`pyibs.laws`); ``b`` may be None for the ground.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np

from . import _validation as v
from .joints import Joint
from .laws import InterfaceLaw
from .signals import ImpulseResponse

__all__ = ["boolean_matrices", "interface_kernel"]

Pair = tuple[str, "str | None"]  # or (a, b, Joint) / (a, b, InterfaceLaw)
Element = Joint | InterfaceLaw


@dataclass(frozen=True, eq=False)
class System:
    """Validated parts, interface and signed Boolean matrices, ready for the kernels."""

    parts: tuple[ImpulseResponse, ...]
    pairs: tuple[Pair, ...]
    booleans: tuple[np.ndarray, ...]  # B^(s), (n_pairs, n_dofs(s))
    joints: tuple[Element | None, ...]  # per pair; None is rigid
    shifted: bool
    offset: int

    @property
    def laws(self) -> tuple[InterfaceLaw | None, ...]:
        """The non-linear law of each pair (None for rigid pairs and linear joints)."""
        return tuple(j if isinstance(j, InterfaceLaw) else None for j in self.joints)

    @property
    def nonlinear(self) -> bool:
        return any(law is not None for law in self.laws)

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
    owner = _owners(substructures)
    pairs, _ = _pairs(interface, owner)
    return _booleans(substructures, pairs, owner)


def _owners(substructures) -> dict[str, tuple[int, int]]:
    """``{label: (part index, DOF index)}``, refusing a label used by two parts."""
    owner: dict[str, tuple[int, int]] = {}
    for s, part in enumerate(substructures):
        for k, lab in enumerate(part.inputs):
            if lab in owner:
                raise ValueError(
                    f"DOF label {lab!r} appears in substructures[{owner[lab][0]}] and "
                    f"substructures[{s}]; labels must be unique across a coupling"
                )
            owner[lab] = (s, k)
    return owner


def _booleans(substructures, pairs, owner) -> list[np.ndarray]:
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


def _pairs(interface, owner) -> tuple[tuple[Pair, ...], tuple[Element | None, ...]]:
    """Validated ``(a, b)`` pairs and the element of each (None for a rigid pair)."""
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
        if len(pair) not in (2, 3) or (
            len(pair) == 3 and not isinstance(pair[2], (Joint, InterfaceLaw))
        ):
            raise ValueError(
                f"interface pair {pair!r} must be (a, b or None), (a, b or None, Joint) "
                "or (a, b or None, InterfaceLaw)"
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


def build_system(substructures, interface, shift) -> System:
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
    owner = _owners(parts)
    pairs, joints = _pairs(interface, owner)
    booleans = tuple(_booleans(parts, pairs, owner))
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
            parts = tuple(p.shifted(1).replace(delay=1) for p in parts)
    return System(parts, pairs, booleans, joints, bool(shift), offset)


def _driving_points(parts, pairs) -> np.ndarray:
    """``H[0]`` of every interface DOF at its own driving point."""
    values = []
    for part in parts:
        for a, b in pairs:
            for lab in (a, b):
                if lab is not None and lab in part.inputs:
                    values.append(part.entry(lab, lab)[0])
    return np.asarray(values)


#: Steps of the kernel gathered at a time by :func:`interface_kernel`: its IRF entries
#: are read along time and written time-first, a transposition that runs at memory
#: speed only in blocks that stay in cache (4096 steps of 12 × 12 entries: 4.5 MiB).
KERNEL_BLOCK = 4096


def interface_kernel(system_parts, booleans, n: int) -> np.ndarray:
    """``Y[j] = Σ_s B^(s) H^(s)[j] B^(s)ᵀ`` for j < n, shape (n, p, p).

    A part that enters each pair with at most one DOF (every pair between two parts, or
    to the ground) contributes signed entries of its IRF matrix: they are gathered, not
    multiplied, in blocks of :data:`KERNEL_BLOCK` steps (the same numbers as the
    products, without a pass over the whole matrix per pair).
    """
    p = booleans[0].shape[0]
    y = np.zeros((n, p, p))
    gathers = []
    for part, b in zip(system_parts, booleans, strict=True):
        touched = np.flatnonzero(np.any(b != 0, axis=1))
        if np.all(np.count_nonzero(b[touched], axis=1) == 1):
            dof = np.argmax(np.abs(b[touched]), axis=1)
            sign = b[touched, dof]
            every = touched.size == p and np.array_equal(touched, np.arange(p))
            gathers.append((part.data, touched, dof, np.outer(sign, sign), every))
            continue
        cols = np.flatnonzero(np.any(b != 0, axis=0))
        bc = b[:, cols]
        h = part.data[np.ix_(cols, cols)][:, :, :n]
        y[: h.shape[2]] += np.einsum("pa,abj,qb->jpq", bc, h, bc, optimize=True)
    for k0 in range(0, n, KERNEL_BLOCK):
        for data, touched, dof, signs, every in gathers:
            k1 = min(k0 + KERNEL_BLOCK, n, data.shape[2])
            if k1 <= k0:
                continue
            block = data[dof[:, None], dof[None, :], k0:k1].transpose(2, 0, 1) * signs
            if every:
                y[k0:k1] += block
            else:
                y[k0:k1, touched[:, None], touched[None, :]] += block
    return y


def system_kernel(system: System, n: int) -> np.ndarray:
    """The Volterra kernel of a system: parts' interface kernel plus joint compliances."""
    y = interface_kernel(system.parts, system.booleans, n)
    for r, joint in enumerate(system.joints):
        if isinstance(joint, Joint):
            y[:, r, r] += joint.kernel(system.parts[0].quantity, system.dt, n)
    return y


def free_matrix(free_responses, labels, n: int, offset: int) -> np.ndarray | None:
    """Free responses as (n_labels, n) rows in ``labels`` order, or None.

    ``n`` samples are taken from ``offset`` on (after a shift, sample k of the coupling
    is sample k + 1 of the data); DOFs without a free response are zero.
    """
    if free_responses is None:
        return None
    if not isinstance(free_responses, Mapping):
        raise ValueError(
            f"free_responses must be a dict of label -> samples, got "
            f"{type(free_responses).__name__}"
        )
    pos = {lab: k for k, lab in enumerate(labels)}
    out = np.zeros((len(labels), n))
    for lab, y in free_responses.items():
        if lab not in pos:
            raise ValueError(f"free_responses names unknown DOF {lab!r}; known: {tuple(labels)}")
        arr = v.finite_array(f"free_responses[{lab!r}]", y, ndim=1)
        if arr.size < n + offset:
            raise ValueError(
                f"free_responses[{lab!r}] has {arr.size} samples; the coupling needs "
                f"{n + offset} (n_steps + delay{' + 1 for the shift' if offset else ''})"
            )
        out[pos[lab]] = arr[offset : offset + n]
    return out


@dataclass(frozen=True)
class _JointLaw(InterfaceLaw):
    """A parallel linear :class:`~pyibs.joints.Joint` as a law, ``λ = −k d − c v``.

    Used when the parts start from initial conditions: the joint's compliance kernel
    assumes a gap at rest before sample 0, the law closure starts from the actual gap.
    """

    joint: Joint

    def force(self, d, v):
        return -(self.joint.stiffness or 0.0) * d - (self.joint.damping or 0.0) * v

    def jacobian(self, d, v):
        return -(self.joint.stiffness or 0.0) + 0.0 * d, -(self.joint.damping or 0.0) + 0.0 * v


def with_joint_laws(system: System) -> System:
    """``system`` with its linear joints closed as laws (for free responses)."""
    elements = []
    for pair, joint in zip(system.pairs, system.joints, strict=True):
        if isinstance(joint, Joint):
            both = joint.stiffness is not None and joint.damping is not None
            if both and joint.arrangement == "series":
                raise ValueError(
                    f"interface pair {pair!r}: a series Joint cannot start from initial "
                    "conditions (free_responses); its internal node has no initial state"
                )
            joint = _JointLaw(joint)
        elements.append(joint)
    return replace(system, joints=tuple(elements))
