"""Three-dimensional frame parts: beam elements with six DOFs per node and rigid links.

A part is built from four things and nothing else:

- **nodes**: ``{node id: (x, y, z)}`` in m, ids positive integers;
- **members**: straight beams between two nodes, :class:`Member` (or ``(start, end)`` /
  ``(start, end, n_elements)`` tuples), each split into ``n_elements`` equal elements;
- **material and section**: a :class:`~pyibs.models.Material` (``E``, ``rho``) with a
  Poisson ratio (:data:`~pyibs.models.beam.POISSON_RATIOS`, or ``poisson=``) and a
  :class:`~pyibs.models.beam.Section` (area, second moments, torsion constant, shear
  coefficient κ), per frame or per member;
- **rigid links** ``(master, slave)``: the slave node moves with the master as a rigid
  body, ``u_s = u_m + θ_m × (x_s − x_m)``, ``θ_s = θ_m`` (a bolted flange, a sensor
  seat, an offset connection point).

:func:`frame` returns an :class:`~pyibs.models.FEModel`, so that everything the 1-D bars
have works unchanged: :func:`~pyibs.models.newmark_irf` (both conventions, ``delay=``),
:func:`~pyibs.models.newmark_response`, :func:`~pyibs.models.primal_assembly` (the truth
of a coupling), :func:`~pyibs.models.numerical_part`. :func:`frame_nodes` gives the
coordinates of every node, the generated interior ones included. :func:`frame_and_beam`
is the benchmark assembly (two parts bolted at two points, 12 interface pairs).

DOF labels
----------
Every node has six labelled DOFs, ``f"{name}:{node}{direction}"`` with the directions
:data:`DIRECTIONS` ``+X +Y +Z +RX +RY +RZ`` of the *global* axes: ``"A:12+X"`` …
``"A:12+RZ"`` (translations in m, rotations in rad; forces in N, moments in N·m). This is
the UFF label rule of :mod:`pyibs.io.uff` (entity ``name`` of at most 10 characters, an
integer node, a signed direction), so records of these DOFs go to and from UFF files
as they are. Interior nodes of a member with ``n_elements > 1`` are numbered
consecutively from one more than the largest given node id, member by member in the
order given, from the member's start to its end.

Coordinates of the model: the six DOFs of every node that is not a slave, minus the
``fixed`` ones; slaves are observed through the links (``FEModel.observe``). Interface
DOFs of a coupling must be coordinates, i.e. DOFs of master or unlinked nodes.

Elements
--------
Two-node Timoshenko or Euler–Bernoulli beams with consistent mass, in
:mod:`pyibs.models.beam` (which says how they are built); damping is Rayleigh,
``C = α M + β K``, of the reduced matrices.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from .. import _validation as v
from .beam import Section, Theory, beam_element, local_axes, poisson_ratio
from .fe import FEModel
from .materials import EN_AW_7075, STEEL, Material

#: Published by :mod:`pyibs.models`, the one public home of this module's names.
__all__: list[str] = []

#: The six DOF directions of a node, in the order of the model's labels (UFF codes 1–6).
DIRECTIONS = ("+X", "+Y", "+Z", "+RX", "+RY", "+RZ")

_NAME_CHARS = 10  # UFF entity names (record 6) have at most 10 characters


@dataclass(frozen=True)
class Member:
    """A straight beam from node ``start`` to node ``end`` of ``n_elements`` elements.

    ``section`` and ``material`` default to the frame's; ``up`` (3 floats) orients the
    local z axis (default global +Z, or +X for a member along Z).
    """

    start: int
    end: int
    n_elements: int = 1
    section: Section | None = None
    material: Material | None = None
    up: tuple[float, float, float] | None = None

    def __post_init__(self):
        v.positive_int("n_elements", self.n_elements)
        if self.start == self.end:
            raise ValueError(f"Member({self.start}, {self.end}) joins a node to itself")


def dof_label(name: str, node: int, direction: str) -> str:
    """``f"{name}:{node}{direction}"``, e.g. ``dof_label("A", 12, "+RZ") == "A:12+RZ"``."""
    v.choice("direction", direction, DIRECTIONS)
    return f"{_name(name)}:{_node_id('node', node)}{direction}"


def node_labels(name: str, node: int) -> tuple[str, ...]:
    """The six labels of a node, in :data:`DIRECTIONS` order."""
    return tuple(dof_label(name, node, d) for d in DIRECTIONS)


def frame_nodes(
    nodes: Mapping[int, Sequence[float]], members: Sequence[Member | tuple]
) -> dict[int, np.ndarray]:
    """Coordinates (m) of every node of a frame: the given ones, then the generated
    interior nodes of the members (numbered as the module docstring says)."""
    coords, _ = _mesh(nodes, _members(members))
    return coords


def frame(
    name: str,
    nodes: Mapping[int, Sequence[float]],
    members: Sequence[Member | tuple],
    *,
    material: Material,
    section: Section,
    poisson: float | None = None,
    theory: Theory = "timoshenko",
    rayleigh: tuple[float, float] = (0.0, 0.0),
    links: Sequence[tuple[int, int]] = (),
    masses: Mapping[int, float] | None = None,
    springs: Mapping[str, float] | None = None,
    fixed: Sequence[str] = (),
) -> FEModel:
    """Finite-element model of a 3-D frame part (see the module docstring).

    Parameters
    ----------
    name : str
        Part name, the entity of every label (at most 10 characters, no ``:``).
    nodes : dict[int, (x, y, z)]
        Node coordinates in m.
    members : sequence of Member or (start, end[, n_elements])
        The beams.
    material : Material
        Default material of the members (E in Pa, ρ in kg/m³).
    section : Section
        Default cross-section of the members.
    poisson : float, optional
        Poisson ratio ν of every material of the frame; default from
        :data:`~pyibs.models.beam.POISSON_RATIOS` (per material).
    theory : {"timoshenko", "euler-bernoulli"}
        Bending theory of the elements.
    rayleigh : (alpha, beta)
        Damping ``C = α M + β K``, α in 1/s, β in s.
    links : sequence of (master, slave)
        Rigid links between nodes; a slave has one master, and a master is no slave.
    masses : dict[int, float], optional
        Point masses in kg at nodes (translational inertia only).
    springs : dict[str, float], optional
        Grounding springs at labelled DOFs, N/m or N·m/rad.
    fixed : sequence of str
        Labelled DOFs held at zero (removed from the coordinates; observed as 0).

    Returns
    -------
    FEModel
        Labels: the six of every node (given nodes in order, then generated ones).
    """
    name = _name(name)
    v.choice("theory", theory, ("timoshenko", "euler-bernoulli"))
    if not isinstance(material, Material):
        raise ValueError(f"material must be a Material, got {type(material).__name__}")
    if not isinstance(section, Section):
        raise ValueError(f"section must be a Section, got {type(section).__name__}")
    alpha, beta = (float(x) for x in rayleigh)
    if not (alpha >= 0 and beta >= 0 and np.isfinite(alpha + beta)):
        raise ValueError(f"rayleigh={rayleigh!r} coefficients must be finite and >= 0")
    coords, elements = _mesh(nodes, _members(members))
    order = list(coords)
    pos = {node: k for k, node in enumerate(order)}
    n_full = 6 * len(order)
    K = np.zeros((n_full, n_full))
    M = np.zeros((n_full, n_full))
    for i, j, member in elements:
        mat = member.material or material
        nu = poisson_ratio(mat, poisson)
        k_el, m_el = beam_element(coords[i], coords[j], mat, member.section or section, nu, theory)
        rot = local_axes(coords[i], coords[j], member.up)
        t = np.kron(np.eye(4), rot)
        dofs = np.r_[6 * pos[i] : 6 * pos[i] + 6, 6 * pos[j] : 6 * pos[j] + 6]
        K[np.ix_(dofs, dofs)] += t.T @ k_el @ t
        M[np.ix_(dofs, dofs)] += t.T @ m_el @ t
    labels = [lab for node in order for lab in node_labels(name, node)]
    for node, mass in (masses or {}).items():
        if node not in pos:
            raise ValueError(f"masses names node {node!r}, not a node of {name!r}")
        k = 6 * pos[node]
        M[k : k + 3, k : k + 3] += v.positive(f"masses[{node}]", mass) * np.eye(3)
    for lab, stiffness in (springs or {}).items():
        if lab not in labels:
            raise ValueError(f"springs names {lab!r}, not a DOF of {name!r}")
        k = labels.index(lab)
        K[k, k] += v.positive(f"springs[{lab!r}]", stiffness)
    T = _constraints(name, coords, pos, links, fixed, labels, elements)
    K_r, M_r = T.T @ K @ T, T.T @ M @ T
    # exact symmetry: the congruence products round differently on either side
    K_r, M_r = 0.5 * (K_r + K_r.T), 0.5 * (M_r + M_r.T)
    return FEModel(M_r, alpha * M_r + beta * K_r, K_r, tuple(labels), T)


# ---------------------------------------------------------------------------- mesh
def _name(name) -> str:
    if not isinstance(name, str) or not 1 <= len(name) <= _NAME_CHARS:
        raise ValueError(f"name={name!r} must be a string of 1 to {_NAME_CHARS} characters")
    if ":" in name or any(c.isspace() for c in name) or name.upper() == "NONE":
        raise ValueError(f"name={name!r} must not contain ':' or spaces, nor be 'NONE'")
    return name


def _node_id(what: str, node) -> int:
    if isinstance(node, bool) or not isinstance(node, (int, np.integer)) or node < 1:
        raise ValueError(f"{what}={node!r} must be a positive integer (a UFF node number)")
    if node > 999_999_999:
        raise ValueError(f"{what}={node!r} has more than 9 digits (UFF node numbers)")
    return int(node)


def _members(members) -> list[Member]:
    out = []
    for k, m in enumerate(members):
        if isinstance(m, Member):
            out.append(m)
            continue
        try:
            out.append(Member(*m))
        except TypeError as exc:
            raise ValueError(
                f"members[{k}]={m!r} must be a Member or (start, end[, n_elements])"
            ) from exc
    if not out:
        raise ValueError("members must hold at least one member")
    return out


def _mesh(nodes, members):
    """Coordinates of all nodes and the elements ``(i, j, member)``."""
    if not isinstance(nodes, Mapping) or not nodes:
        raise ValueError(f"nodes must be a non-empty dict {{id: (x, y, z)}}, got {nodes!r}")
    coords: dict[int, np.ndarray] = {}
    for node, xyz in nodes.items():
        arr = v.finite_array(f"nodes[{node!r}]", xyz, ndim=1)
        if arr.shape != (3,):
            raise ValueError(f"nodes[{node!r}]={xyz!r} must hold 3 coordinates (m)")
        coords[_node_id("node id", node)] = v.readonly(arr.copy())
    new = max(coords) + 1
    elements = []
    for k, m in enumerate(members):
        for end in (m.start, m.end):
            if end not in coords:
                raise ValueError(f"members[{k}] names node {end!r}, not in nodes")
        xi, xj = coords[m.start], coords[m.end]
        if np.linalg.norm(xj - xi) == 0:
            raise ValueError(f"members[{k}] has zero length: nodes {m.start} and {m.end} coincide")
        chain = [m.start]
        for s in range(1, m.n_elements):
            coords[new] = v.readonly(xi + (xj - xi) * (s / m.n_elements))
            chain.append(new)
            new += 1
        chain.append(m.end)
        elements += [(a, b, m) for a, b in itertools.pairwise(chain)]
    return coords, elements


def _constraints(name, coords, pos, links, fixed, labels, elements) -> np.ndarray:
    """T (6 n_nodes × n_coords): full DOFs from the coordinates, through the rigid links
    (slave rows from their master's) and without the fixed DOFs."""
    master_of: dict[int, int] = {}
    for k, link in enumerate(links):
        try:
            master, slave = link
        except (TypeError, ValueError) as exc:
            raise ValueError(f"links[{k}]={link!r} must be a (master, slave) pair") from exc
        for node in (master, slave):
            if node not in pos:
                raise ValueError(
                    f"links[{k}]={link!r} names node {node!r}, not a node of {name!r}"
                )
        if master == slave or slave in master_of:
            raise ValueError(f"links[{k}]={link!r}: node {slave} is linked twice or to itself")
        master_of[slave] = master
    chained = sorted(set(master_of) & set(master_of.values()))
    if chained:
        raise ValueError(f"links: node(s) {chained} are both master and slave; link to the root")
    used = {n for i, j, _ in elements for n in (i, j)} | set(master_of) | set(master_of.values())
    loose = [n for n in coords if n not in used]
    if loose:
        raise ValueError(f"node(s) {loose} of {name!r} belong to no member and no link")
    order = list(pos)
    n_full = 6 * len(pos)
    full = np.zeros((n_full, n_full))
    for node, k in pos.items():
        if node not in master_of:
            full[6 * k : 6 * k + 6, 6 * k : 6 * k + 6] = np.eye(6)
            continue
        m = pos[master_of[node]]
        r = coords[node] - coords[master_of[node]]
        skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        full[6 * k : 6 * k + 3, 6 * m : 6 * m + 3] = np.eye(3)
        full[6 * k : 6 * k + 3, 6 * m + 3 : 6 * m + 6] = -skew  # θ × r = −[r]× θ
        full[6 * k + 3 : 6 * k + 6, 6 * m + 3 : 6 * m + 6] = np.eye(3)
    drop = set()
    for lab in fixed:
        if lab not in labels:
            raise ValueError(f"fixed names {lab!r}, not a DOF of {name!r}")
        k = labels.index(lab)
        if order[k // 6] in master_of:
            raise ValueError(f"fixed names {lab!r}, a DOF of a linked slave; fix its master")
        drop.add(k)
    slaves = {6 * pos[s] + d for s in master_of for d in range(6)}
    keep = [k for k in range(n_full) if k not in slaves and k not in drop]
    return full[:, keep]


# ------------------------------------------------------------- the benchmark assembly
@dataclass(frozen=True, eq=False)
class FrameAssembly:
    """Parts of a 3-D assembly, their interface and geometry.

    Attributes
    ----------
    models : tuple of FEModel
        The parts (:func:`frame` models).
    interface : tuple of (str, str)
        Six pairs per connection point, ``("A:1+X", "B:1+X")`` … ``+RZ``.
    nodes : dict[str, dict[int, ndarray]]
        Coordinates (m) of every node of every part, by part name.
    connections : tuple of (str, str)
        The connection points as ``"part:node"`` pairs, e.g. ``("A:1", "B:1")``.
    """

    models: tuple[FEModel, ...]
    interface: tuple[tuple[str, str], ...]
    nodes: Mapping[str, Mapping[int, np.ndarray]]
    connections: tuple[tuple[str, str], ...]

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(lab for m in self.models for lab in m.labels)


def frame_and_beam(
    *,
    n_elements: int = 4,
    theory: Theory = "timoshenko",
    rayleigh: tuple[float, float] = (2.0, 2e-8),
) -> FrameAssembly:
    """The benchmark assembly: an L-shaped frame and a diagonal beam bolted at two points.

    Part ``"A"``: aluminium (:data:`~pyibs.models.EN_AW_7075`) L-frame of a 30 × 10 mm
    rectangle (30 mm in the frame's plane), nodes 1 (0, 0, 0), 2 (0.4, 0, 0) (the
    corner) and 3 (0.4, 0.3, 0) m, each leg of ``n_elements`` elements (9 nodes, 54 DOFs
    at the default). Part ``"B"``: steel (:data:`~pyibs.models.STEEL`) round bar of
    16 mm from (0, 0, 0.02) to (0.4, 0.3, 0.02) m (nodes 3 and 4, ``2 n_elements - 1``
    elements), 20 mm above the frame and bolted to it through rigid links from its
    connection nodes 1 (0, 0, 0) and 2 (0.4, 0.3, 0), masters of nodes 3 and 4 (48
    coordinates, 60 labelled DOFs at the default). The connections, A:1 with B:1 and
    A:3 with B:2, tie all six DOFs: 12 interface pairs. Both parts are free; damping
    ``rayleigh`` on both.
    """
    n_el = v.positive_int("n_elements", n_elements)
    a_nodes = {1: (0.0, 0.0, 0.0), 2: (0.4, 0.0, 0.0), 3: (0.4, 0.3, 0.0)}
    a_members = [Member(1, 2, n_el), Member(2, 3, n_el)]
    b_nodes = {
        1: (0.0, 0.0, 0.0),
        2: (0.4, 0.3, 0.0),
        3: (0.0, 0.0, 0.02),
        4: (0.4, 0.3, 0.02),
    }
    b_members = [Member(3, 4, max(1, 2 * n_el - 1))]
    a = frame(
        "A",
        a_nodes,
        a_members,
        material=EN_AW_7075,
        section=Section.rectangle(0.03, 0.01),
        theory=theory,
        rayleigh=rayleigh,
    )
    b = frame(
        "B",
        b_nodes,
        b_members,
        material=STEEL,
        section=Section.circle(0.016),
        theory=theory,
        rayleigh=rayleigh,
        links=[(1, 3), (2, 4)],
    )
    connections = (("A:1", "B:1"), ("A:3", "B:2"))
    interface = tuple((f"{p}{d}", f"{q}{d}") for p, q in connections for d in DIRECTIONS)
    nodes = {"A": frame_nodes(a_nodes, a_members), "B": frame_nodes(b_nodes, b_members)}
    return FrameAssembly((a, b), interface, nodes, connections)
