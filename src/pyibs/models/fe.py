"""Finite-element bars (linear elements, axial DOFs) and their primal assembly.

A :class:`FEModel` holds mass, damping and stiffness matrices in its own coordinates and
an observation matrix that maps them onto labelled DOFs, so that an assembled model
(whose coordinates merge interface DOFs) still answers at every part's labels.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .. import _validation as v
from .materials import Rod

#: Published by :mod:`pyibs.models`, the one public home of this module's names.
__all__: list[str] = []


@dataclass(frozen=True, eq=False)
class FEModel:
    """Linear structural model ``M q̈ + C q̇ + K q = Pᵀ f`` observed as ``y = P q``.

    Parameters
    ----------
    M, C, K : ndarray, shape (n, n)
        Mass (kg), damping (N·s/m) and stiffness (N/m) matrices.
    labels : tuple of str
        Labelled DOFs at which forces act and responses are read.
    observe : ndarray, shape (len(labels), n), optional
        ``P``; identity by default (each coordinate is a labelled DOF).
    """

    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    labels: tuple[str, ...]
    observe: np.ndarray | None = None

    def __post_init__(self):
        n = np.asarray(self.M).shape[0]
        set_ = object.__setattr__
        for name in ("M", "C", "K"):
            arr = v.finite_array(name, getattr(self, name), ndim=2)
            if arr.shape != (n, n):
                raise ValueError(f"{name} must be ({n}, {n}), got {arr.shape}")
            set_(self, name, v.readonly(arr))
        obs = np.eye(n) if self.observe is None else v.finite_array("observe", self.observe)
        set_(self, "labels", v.labels("labels", self.labels, obs.shape[0]))
        if obs.shape[1] != n:
            raise ValueError(f"observe must have {n} columns, got shape {obs.shape}")
        set_(self, "observe", v.readonly(obs))

    @property
    def n_coords(self) -> int:
        return self.M.shape[0]

    def index(self, labels: Sequence[str]) -> list[int]:
        pos = {lab: k for k, lab in enumerate(self.labels)}
        missing = [lab for lab in labels if lab not in pos]
        if missing:
            raise ValueError(f"DOF label(s) {missing} not in the model; known: {self.labels}")
        return [pos[lab] for lab in labels]


def foam_stiffness(rod: Rod, f_rigid: float) -> float:
    """Distributed support stiffness (N/m per m) giving a rigid-body frequency ``f_rigid``.

    A rigid rod on a uniform elastic bed of stiffness ``k'`` per unit length oscillates
    at ``ω² = k' / (ρ A)``.
    """
    v.positive("f_rigid", f_rigid)
    return rod.material.rho * rod.area * (2 * np.pi * f_rigid) ** 2


def bar(
    name: str,
    rod: Rod,
    n_elements: int,
    *,
    mass: Literal["lumped", "consistent"] = "lumped",
    rayleigh: tuple[float, float] = (0.0, 0.0),
    support: float = 0.0,
    springs: Mapping[str, float] | None = None,
) -> FEModel:
    """Axial finite-element model of a rod with linear two-node elements.

    Parameters
    ----------
    name : str
        Substructure name; the end nodes are labelled ``f"{name}:1"`` and
        ``f"{name}:2"``, interior nodes ``f"{name}:n<k>"`` (k = 1 .. n_elements-1).
    rod : Rod
        Material, length and cross-section.
    n_elements : int
        Number of equal elements.
    mass : {"lumped", "consistent"}
        Mass matrix formulation.
    rayleigh : (alpha, beta)
        Damping ``C = α M + β K`` with α in 1/s and β in s.
    support : float
        Distributed grounding stiffness in N/m per m of rod (a foam bed, see
        :func:`foam_stiffness`), integrated with the same shape functions as the mass.
    springs : dict[str, float], optional
        Grounding springs in N/m at labelled nodes.

    Returns
    -------
    FEModel

    Examples
    --------
    The paper's rod S1, 300 mm of EN AW-7075, in 20 elements: 21 nodes, the ends
    labelled for coupling, the rod's mass in the lumped mass matrix.

    >>> from pyibs.models import EN_AW_7075, Rod, bar
    >>> rod = Rod(EN_AW_7075, 0.3)
    >>> model = bar("S1", rod, 20)
    >>> model.n_coords, model.labels[:2], model.labels[-1]
    (21, ('S1:1', 'S1:n1'), 'S1:2')
    >>> round(float(model.M.sum()) / rod.mass, 9)
    1.0
    """
    n_el = v.positive_int("n_elements", n_elements)
    v.choice("mass", mass, ("lumped", "consistent"))
    alpha, beta = (float(x) for x in rayleigh)
    if alpha < 0 or beta < 0:
        raise ValueError(f"rayleigh={rayleigh!r} coefficients must be >= 0")
    if support < 0:
        raise ValueError(f"support={support!r} must be >= 0")
    le = rod.length / n_el
    ea = rod.material.E * rod.area
    rho_a = rod.material.rho * rod.area
    shape = (
        np.array([[0.5, 0.0], [0.0, 0.5]])
        if mass == "lumped"
        else np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    )
    k_el = ea / le * np.array([[1.0, -1.0], [-1.0, 1.0]]) + support * le * shape
    m_el = rho_a * le * shape
    n = n_el + 1
    M = np.zeros((n, n))
    K = np.zeros((n, n))
    for e in range(n_el):
        sl = slice(e, e + 2)
        M[sl, sl] += m_el
        K[sl, sl] += k_el
    labels = [f"{name}:1", *(f"{name}:n{k}" for k in range(1, n_el)), f"{name}:2"]
    for lab, k in (springs or {}).items():
        if lab not in labels:
            raise ValueError(f"springs names {lab!r}, not a node of {name!r}")
        K[labels.index(lab), labels.index(lab)] += float(k)
    return FEModel(M, alpha * M + beta * K, K, tuple(labels))


def primal_assembly(models: Sequence[FEModel], interface: Sequence[tuple]) -> FEModel:
    """Assemble models by merging paired DOFs and removing grounded ones.

    ``interface`` uses the IBS convention (``(a, b)`` ties a to b, ``(a, None)`` grounds
    a). A pair with a third entry, a :class:`pyibs.joints.Joint`, is not merged: its
    spring and dashpot become elements between a and b (or the ground); a series joint
    gets an internal massless node between its spring and its dashpot. The result
    observes every label of every part, so it answers at the same DOFs as the coupled
    IRFs. Pairs must name labelled DOFs that are coordinates of their model.
    """
    labels = [lab for m in models for lab in m.labels]
    rigid = [pair[:2] for pair in interface if len(pair) == 2]
    joints = [pair for pair in interface if len(pair) == 3]
    n_parts = sum(m.n_coords for m in models)
    n_inner = sum(1 for *_, j in joints if j.arrangement == "series" and _both(j))
    n_total = n_parts + n_inner
    obs = np.zeros((len(labels), n_total))
    r = c = 0
    for m in models:
        obs[r : r + len(m.labels), c : c + m.n_coords] = m.observe
        r, c = r + len(m.labels), c + m.n_coords
    M = _block_diag([m.M for m in models], n_total)
    C = _block_diag([m.C for m in models], n_total)
    K = _block_diag([m.K for m in models], n_total)

    def coord(lab):
        if lab is None:
            return None
        if lab not in labels:
            raise ValueError(f"interface names unknown DOF {lab!r}")
        row = obs[labels.index(lab)]
        (nz,) = np.nonzero(row)
        if nz.size != 1 or row[nz[0]] != 1.0:
            raise ValueError(f"DOF {lab!r} is not a coordinate of its model")
        return int(nz[0])

    inner = iter(range(n_parts, n_total))
    for a, b, joint in joints:
        ia, ib = coord(a), coord(b)
        if _both(joint) and joint.arrangement == "series":
            im = next(inner)
            _element(K, ia, im, joint.stiffness)
            _element(C, im, ib, joint.damping)
        else:
            _element(K, ia, ib, joint.stiffness or 0.0)
            _element(C, ia, ib, joint.damping or 0.0)
    L = _localisation(n_total, [(coord(a), coord(b)) for a, b in rigid])
    return FEModel(L.T @ M @ L, L.T @ C @ L, L.T @ K @ L, tuple(labels), obs @ L)


def _both(joint) -> bool:
    return joint.stiffness is not None and joint.damping is not None


def _element(mat: np.ndarray, i: int, j: int | None, value: float) -> None:
    """Add a two-node element of coefficient ``value`` between coordinates i and j."""
    mat[i, i] += value
    if j is not None:
        mat[j, j] += value
        mat[i, j] -= value
        mat[j, i] -= value


def _localisation(n: int, pairs: Sequence[tuple[int, int | None]]) -> np.ndarray:
    """Boolean matrix L (n × n_kept): merged coordinates share a column, grounded ones
    have none (union-find with the ground as an extra root)."""
    parent = list(range(n + 1))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b in pairs:
        lo, hi = sorted((find(a), find(n if b is None else b)))
        if lo != hi:
            # the ground (index n) stays a root; otherwise the smaller index wins
            if hi == n:
                parent[lo] = hi
            else:
                parent[hi] = lo
    roots = sorted({find(i) for i in range(n)} - {find(n)})
    col = {root: k for k, root in enumerate(roots)}
    L = np.zeros((n, len(roots)))
    for i in range(n):
        if find(i) in col:
            L[i, col[find(i)]] = 1.0
    return L


def _block_diag(mats, n: int):
    out = np.zeros((n, n))
    k = 0
    for m in mats:
        out[k : k + m.shape[0], k : k + m.shape[0]] = m
        k += m.shape[0]
    return out
