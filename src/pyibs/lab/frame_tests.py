"""Virtual hammer tests on three-dimensional FE parts (issue 19, item 3).

The truth
---------
The structure *is* its finite-element model (:func:`pyibs.models.frame`, or any
:class:`~pyibs.models.FEModel` with six labelled DOFs per node, ``"A:12+X"`` …
``"A:12+RZ"``): its continuous receptance ``H(s) = P (s² M + s C + K)⁻¹ Pᵀ``, evaluated
exactly through its undamped modes. No time stepping enters the records; the Newmark
IRFs of the same model are the discrete truth the couplings are compared with.
Damping must be Rayleigh, ``C = α M + β K`` of the *instrumented* model (the sensors'
masses take part in the mass-proportional term: a stated assumption), so that the
modes decouple and ``H(s) = Φ diag(1 / (s² + (α + β ω_r²) s + ω_r²)) Φᵀ``.

Instrumentation
---------------
:class:`Triaxial` sensors and :class:`Hit` points sit rigidly on a node (``"A:3"``) at
their own positions, i.e. on a rigid link: a channel along ``e`` at ``p`` reads
``e · (u_n + θ_n × (p − x_n))``, and a hit of force ``F`` along ``e`` at ``p`` loads the
node with ``F e`` and the moment ``F (p − x_n) × e``. :func:`instrument` adds each
sensor's mass (``LabConfig.accelerometer_mass``, translational, at its position) to
the model and labels the channels (``"A:101+X"``) and hits (``"A:201+Z"``) as DOFs of
the returned model, which is then both the tested structure and, through
:func:`pyibs.models.primal_assembly`, the assembled truth.

The route and the chain
-----------------------
As for the rods (:mod:`pyibs.lab.experiment`): each record is computed on the damped
line ``s = σ + iω`` of a period 1.5 records long, σ · period = 15, and multiplied by
``e^{σt}``; the force is the Hertz pulse (:mod:`pyibs.lab.hammer`, contact of the tip
with the part's material, reduced mass of hammer and part) seen through the analyser's
anti-alias filter (:func:`~pyibs.lab.acquisition.analyser_response`) and, on the force
channel, the hammer's tip resonance; accelerations through the accelerometer's mounted
resonance. Each impact is tilted (``angle_scatter``) and misses its point
(``offset_scatter``, across the direction); each channel has a cross-axis sensitivity
(≤ ``cross_axis``, a random direction across its axis); double impacts as for the rods.
Tilt and miss are switched off with the rods' ``bending`` effect (on a rod they are
what excites bending).
Then band-limited noise (``force_noise``, ``accelerometer_noise``), ranges and the
24-bit converter (:func:`~pyibs.lab.acquisition.clip`,
:func:`~pyibs.lab.acquisition.quantise`). Switching the effects off
(``LabConfig.without(*EFFECTS)``) leaves records that a VPT explains exactly.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
from scipy import fft as sfft

from .. import _validation as v
from ..models.beam import poisson_ratio
from ..models.fe import FEModel
from ..models.materials import Material
from ..signals import ImpactTest
from ..vpt import Positions, direction_vector
from . import hammer as hm
from .acquisition import analyser_response, band_noise_spectrum, clip, quantise, second_order
from .config import LabConfig, TipName

__all__ = ["Hit", "Instrumented", "Triaxial", "assembled"]

_AXES = ("+X", "+Y", "+Z")
_SIX = ("+X", "+Y", "+Z", "+RX", "+RY", "+RZ")
_PADDING = 1.5  # the damped line's period in records (as pyibs.lab.experiment)
_DAMPED_LINE = 15.0  # σ · period


@dataclass(frozen=True, eq=False)
class Triaxial:
    """A triaxial accelerometer: channels ``name+X/+Y/+Z`` along its own axes.

    ``node`` (``"A:3"``) is the node it is glued to, rigidly; ``position`` in m;
    ``orientation`` (3×3) holds its x, y, z axes in global coordinates as columns.
    """

    name: str
    node: str
    position: tuple
    orientation: np.ndarray | None = None

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(self.name + d for d in _AXES)

    def table(self) -> Positions:
        """Its three channels, whose ``nodes`` name the FE node it sits on."""
        t = Positions.triaxial(self.name, self.position, self.orientation, labels=self.labels)
        return Positions(t.labels, t.positions, t.directions, (self.node,) * 3)


@dataclass(frozen=True, eq=False)
class Hit:
    """An impact point: label (``"A:201+Z"``), node, position (m) and direction."""

    label: str
    node: str
    position: tuple
    direction: object


@dataclass(frozen=True, eq=False)
class Instrumented:
    """A part with its sensors and hit points (:func:`instrument`).

    Attributes
    ----------
    model : FEModel
        With the sensors' masses; labels: the part's, then channels, then hits.
    sensors, impacts : Positions
        Nominal positions and directions of the channels and of the hits.
    nodes : dict[str, ndarray]
        Position of the node of every channel and hit, by node name.
    material : Material
        Of the hit surfaces (Hertz contact).
    rayleigh : (alpha, beta)
    dofs : tuple of str
        The FE model's own labels (the six of every node).
    """

    model: FEModel
    sensors: Positions
    impacts: Positions
    nodes: Mapping[str, np.ndarray]
    material: Material
    rayleigh: tuple[float, float]
    dofs: tuple[str, ...] = ()


def _rigid(r: np.ndarray) -> np.ndarray:
    """3 × 6: the displacement at offset ``r`` from a node's six DOFs, ``u + θ × r``."""
    skew = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    return np.hstack([np.eye(3), -skew])


def _node_rows(model: FEModel, node: str) -> np.ndarray:
    try:
        idx = model.index([node + d for d in _SIX])
    except ValueError as exc:
        raise ValueError(f"node {node!r} has no six DOFs in the model: {exc}") from exc
    return model.observe[idx]


def _point_rows(model, coords, node, position, directions) -> np.ndarray:
    """Rows ``eᵀ A(p − x_n) P_n`` (one per direction) mapping coordinates to readings."""
    if node not in coords:
        raise ValueError(f"node {node!r} has no coordinates in nodes")
    r = v.finite_array("position", position, ndim=1) - coords[node]
    return np.atleast_2d(directions) @ _rigid(r) @ _node_rows(model, node)


def instrument(
    model: FEModel,
    nodes: Mapping[str, Sequence[float]],
    sensors: Sequence[Triaxial],
    hits: Sequence[Hit],
    *,
    material: Material,
    rayleigh: tuple[float, float],
    config: LabConfig | None = None,
) -> Instrumented:
    """The part as tested: sensors' masses added, channels and hits labelled.

    Parameters
    ----------
    model : FEModel
        A part with six labelled DOFs at the sensors' and hits' nodes.
    nodes : dict[str, (x, y, z)]
        Position in m of each node named by a sensor or hit (``"A:3"``).
    sensors, hits : sequence of Triaxial, Hit
    material : Material
        The part's material at the hit points.
    rayleigh : (alpha, beta)
        Damping of the instrumented model, ``C = α M + β K`` (1/s, s).
    config : LabConfig, optional
        ``accelerometer_mass`` in kg per sensor.
    """
    cfg = LabConfig() if config is None else config
    coords = {str(k): v.finite_array(f"nodes[{k!r}]", x, ndim=1) for k, x in nodes.items()}
    alpha, beta = (float(x) for x in rayleigh)
    if not (alpha >= 0 and beta >= 0 and np.isfinite(alpha + beta)):
        raise ValueError(f"rayleigh={rayleigh!r} coefficients must be finite and >= 0")
    M = np.array(model.M)
    rows, labels = [model.observe], list(model.labels)

    def rows_of(k):
        return np.vstack(rows)[k]

    for s in sensors:
        table = s.table()
        rows.append(_point_rows(model, coords, s.node, s.position, table.directions))
        labels += table.labels
        a = _rigid(table.positions[0] - coords[s.node]) @ _node_rows(model, s.node)
        M += cfg.accelerometer_mass * (a.T @ a)
    hit_table = Positions(
        [h.label for h in hits],
        np.array([h.position for h in hits], dtype=float).reshape(-1, 3),
        np.array(
            [direction_vector(h.direction, where=f"{h.label} direction") for h in hits]
        ).reshape(-1, 3),
        [h.node for h in hits],
    )
    for h, e in zip(hits, hit_table.directions, strict=True):
        row = _point_rows(model, coords, h.node, h.position, e)
        if h.label in labels:  # a hit at a channel's place and direction: the same DOF
            same = rows_of(labels.index(h.label))
            if not np.allclose(row, same, rtol=1e-12, atol=1e-12 * np.abs(same).max()):
                raise ValueError(
                    f"hit {h.label!r} has the label of a channel but not its place or direction"
                )
            continue
        rows.append(row)
        labels.append(h.label)
    sensor_table = Positions.join([s.table() for s in sensors]) if sensors else None
    M = 0.5 * (M + M.T)
    loaded = FEModel(M, alpha * M + beta * model.K, model.K, tuple(labels), np.vstack(rows))
    used = {s.node for s in sensors} | {h.node for h in hits}
    return Instrumented(
        loaded,
        sensor_table,
        hit_table,
        {k: coords[k] for k in used},
        material,
        (alpha, beta),
        tuple(model.labels),
    )


# ---------------------------------------------------------------------- the records
def _stream(seed: int, *keys) -> np.random.Generator:
    key = tuple(zlib.crc32(str(k).encode()) for k in keys)
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=key))


def _modes(model: FEModel, rayleigh) -> tuple[np.ndarray, np.ndarray]:
    """Mass-normalised modes Φ and the modal polynomials' coefficients (ω², ζ-term)."""
    w2, phi = sla.eigh(model.K, model.M)
    w2 = np.maximum(w2, 0.0)  # rigid-body modes: −1e-9 round-off to 0
    alpha, beta = rayleigh
    return phi, np.stack([w2, alpha + beta * w2])


def _part_mass(model: FEModel, dofs: Sequence[str]) -> float:
    """The part's mass in kg: twice the kinetic energy of a unit translation along X
    (``dofs``: the node DOFs, the six of every node)."""
    idx = model.index(dofs)
    target = np.array([lab.endswith("+X") for lab in dofs], float)
    q = np.linalg.lstsq(model.observe[idx], target, rcond=None)[0]
    return float(q @ model.M @ q)


def _draw(cfg: LabConfig, tip: TipName, material: Material, mass: float, rng, n: int):
    """Hertz pulses of ``n`` impacts (velocity and geometry scatter, double impacts)."""
    e_t, nu_t = cfg.tip_modulus(tip)
    e_star = hm.effective_modulus(e_t, nu_t, material.E, poisson_ratio(material, None))
    m = cfg.hammer_mass * mass / (cfg.hammer_mass + mass)
    r = cfg.tip_radius
    vel = cfg.impact_velocity(tip) * np.exp(cfg.velocity_scatter * rng.standard_normal(n))
    geometry = np.exp(cfg.duration_scatter * rng.standard_normal(n))
    t1 = hm.contact_time(m, r, e_star, vel) * geometry
    p1 = hm.peak_force(m, r, e_star, vel) / geometry
    double = rng.random(n) < cfg.double_impact_rate(tip)
    ratio = rng.uniform(*cfg.rebound_ratio, size=n)
    gap = rng.uniform(*cfg.double_impact_gap, size=n)
    t2 = hm.contact_time(m, r, e_star, ratio * vel) * geometry
    p2 = np.where(double, hm.peak_force(m, r, e_star, ratio * vel) / geometry, 0.0)
    nu = cfg.pulse_exponent
    rise = t1 / np.pi * np.arcsin(np.minimum(cfg.trigger_level / p1, 1.0) ** (1.0 / nu))
    s1 = (cfg.n_pretrigger - rng.random(n)) / cfg.fs - rise
    return hm.Impacts(
        peak=np.stack([p1, p2], axis=1),
        duration=np.stack([t1, np.where(double, t2, t1)], axis=1),
        start=np.stack([s1, s1 + t1 + gap], axis=1),
        velocity=vel,
        exponent=nu,
    )


def _across(rng, e: np.ndarray, size: float) -> np.ndarray:
    """A random vector of length ``size`` across the unit vector ``e``."""
    a = rng.standard_normal(3)
    a -= (a @ e) * e
    return size * a / np.linalg.norm(a)


def measure_frame(
    part: Instrumented,
    *,
    hits: Sequence[str] | None = None,
    channels: Sequence[str] | None = None,
    config: LabConfig | None = None,
    tip: TipName = "steel",
    seed: int = 0,
) -> dict[str, ImpactTest]:
    """Hammer tests of an instrumented part: one series per hit point and direction.

    Parameters
    ----------
    part : Instrumented
        From :func:`instrument` (or an assembly of instrumented models, see
        :func:`instrument`'s fields).
    hits : sequence of str, optional
        Hit labels to test (default: all of ``part.impacts``).
    channels : sequence of str, optional
        Channels recorded (default: all of ``part.sensors``).
    config : LabConfig
        fs, duration, pretrigger, n_impacts, analyser, noise, ranges, bits, hammer.
    tip : {"steel", "plastic", "vinyl"}
    seed : int
        Each series draws from its own stream of (seed, hit label).

    Returns
    -------
    dict[str, ImpactTest]
        Hit label → raw acceleration records (m/s², forces in N) of ``config.n_impacts``
        impacts at all channels, pre-trigger included.
    """
    cfg = LabConfig() if config is None else config
    seed = v.positive_int("seed", seed, minimum=0)
    hit_labels = part.impacts.labels if hits is None else tuple(hits)
    ch_labels = part.sensors.labels if channels is None else tuple(channels)
    ch = part.sensors.select(ch_labels)
    model = part.model
    phi, poly = _modes(model, part.rayleigh)
    n, fs = cfg.n_samples, float(cfg.fs)
    n_fft = sfft.next_fast_len(int(np.ceil(_PADDING * n)), real=True)
    n_fft += n_fft % 2
    sigma = _DAMPED_LINE * fs / n_fft
    omega = 2 * np.pi * sfft.rfftfreq(n_fft, 1 / fs)
    s = sigma + 1j * omega
    g_iw = analyser_response(1j * omega, fs, cfg.analyser)
    t = np.arange(n_fft) / fs
    down, up = np.exp(-sigma * t), np.exp(sigma * t[:n])
    modal = 1.0 / (s[None, :] ** 2 + poly[1][:, None] * s[None, :] + poly[0][:, None])
    accel = s**2
    if cfg.accelerometer_resonance is not None:
        accel = accel * second_order(s, cfg.accelerometer_resonance, cfg.accelerometer_damping)
    hammer = cfg.force_sensor(tip)
    noise_fft = n + n % 2
    noise_gain = np.abs(
        analyser_response(2j * np.pi * sfft.rfftfreq(noise_fft, 1 / fs), fs, cfg.analyser)
    )
    mass = _part_mass(model, part.dofs)
    # channels: nominal directions plus a cross-axis part, a property of each sensor
    # (the same in every series: its own stream of the seed and the channel's label)
    reads = []
    for j, lab in enumerate(ch.labels):
        e = ch.directions[j]
        if cfg.cross_axis:
            own = _stream(seed, "cross-axis", lab)
            e = e + _across(own, e, cfg.cross_axis * own.random())
        reads.append(_point_rows(model, part.nodes, ch.nodes[j], ch.positions[j], e)[0])
    reads = np.array(reads)
    out = {}
    for label in hit_labels:
        k = part.impacts.labels.index(label) if label in part.impacts.labels else None
        if k is None:
            raise ValueError(f"hits names {label!r}, not a hit of the part {part.impacts.labels}")
        rng = _stream(seed, "frame", label)
        imp = _draw(cfg, tip, part.material, mass, rng, cfg.n_impacts)
        node = part.impacts.nodes[k]
        e0, p0 = part.impacts.directions[k], part.impacts.positions[k]
        # per impact: a tilted direction and a missed point -> its load row
        loads = []
        for _ in range(cfg.n_impacts):
            e, p = e0, p0
            if cfg.bending:  # the rods' bending effect: the hand's tilt and miss
                tilt = np.tan(cfg.angle_scatter / np.sqrt(2) * abs(rng.standard_normal()))
                e = e0 + _across(rng, e0, tilt)
                e = e / np.linalg.norm(e)
                miss = cfg.offset_scatter / np.sqrt(2) * abs(rng.standard_normal())
                p = p0 + _across(rng, e0, miss)
            loads.append(_point_rows(model, part.nodes, node, p, e)[0])
        c_phi = reads @ phi  # (n_ch, n_modes)
        b_phi = np.array(loads) @ phi  # (n_imp, n_modes)
        pulse = sfft.irfft(imp.spectrum(omega) * (g_iw * fs), n=n_fft, axis=-1)
        x = sfft.rfft(pulse * down, axis=-1)  # fs G F on the damped line
        h = np.einsum("cm,im,mw->icw", c_phi, b_phi, modal)
        y = sfft.irfft(h * (x * accel)[:, None, :], n=n_fft, axis=-1)[..., :n] * up
        f_spec = x if hammer is None else x * second_order(s, *hammer)
        f = sfft.irfft(f_spec, n=n_fft, axis=-1)[:, :n] * up
        if cfg.force_noise:
            spec = band_noise_spectrum(rng, f.shape[:1], noise_gain, noise_fft, cfg.force_noise)
            f = f + sfft.irfft(spec, n=noise_fft, axis=-1)[:, :n]
        if cfg.accelerometer_noise:
            spec = band_noise_spectrum(
                rng, y.shape[:2], noise_gain, noise_fft, cfg.accelerometer_noise
            )
            y = y + sfft.irfft(spec, n=noise_fft, axis=-1)[..., :n]
        f = quantise(clip(f, cfg.force_range), cfg.force_range, cfg.adc_bits)
        lim = cfg.accelerometer_range
        y = quantise(clip(y, lim), lim, cfg.adc_bits)
        out[label] = ImpactTest(f, y, fs, ch.labels, label, "acceleration")
    return out


# -------------------------------------------------------- the benchmark's test set-up
def assembled(parts: Sequence[Instrumented], interface: Sequence[tuple]) -> Instrumented:
    """The assembly of instrumented parts as one tested structure (the truth's tests).

    Its model is :func:`pyibs.models.primal_assembly` of the parts' models (sensor masses
    included), its channels, hits and nodes those of all parts; hits keep the first
    part's material. The parts must share their Rayleigh coefficients.
    """
    from ..models.fe import primal_assembly

    parts = list(parts)
    rayleigh = [p.rayleigh for p in parts]
    if not np.allclose(rayleigh, rayleigh[0], rtol=1e-9, atol=0):
        raise ValueError(f"the parts' rayleigh coefficients {rayleigh} differ")
    model = primal_assembly([p.model for p in parts], interface)
    nodes = {k: x for p in parts for k, x in p.nodes.items()}
    return Instrumented(
        model,
        Positions.join([p.sensors for p in parts]),
        Positions.join([p.impacts for p in parts]),
        nodes,
        parts[0].material,
        parts[0].rayleigh,
        tuple(lab for p in parts for lab in p.dofs),
    )


#: Offsets (m) of the three triaxials around a connection and their turns about Z.
_SENSOR_OFFSETS = ((0.015, 0.0, 0.006), (0.0, 0.015, 0.006), (-0.011, -0.011, 0.006))
_SENSOR_TURNS = (0.0, 90.0, 45.0)
#: Offsets (m) and directions of the nine hits around a connection.
_HIT_OFFSETS = (
    (0.02, 0.0, 0.0),
    (0.0, 0.02, 0.0),
    (0.0, 0.0, 0.012),
    (0.02, 0.006, 0.0),
    (0.006, 0.02, 0.0),
    (0.01, 0.0, 0.012),
    (0.0, 0.01, 0.012),
    (-0.02, 0.0, 0.0),
    (0.0, -0.02, 0.0),
)
_HIT_DIRECTIONS = ("-X", "-Y", "-Z", "-X", "-Y", "-Z", "-Z", "+X", "+Y")


def _turn(deg: float) -> np.ndarray:
    c, s = np.cos(np.deg2rad(deg)), np.sin(np.deg2rad(deg))
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True, eq=False)
class FrameSetup:
    """The instrumented benchmark (:func:`frame_and_beam_setup`).

    ``parts``: part name → :class:`Instrumented`; ``points``: part name → its
    :class:`~pyibs.vpt.VirtualPoint` s; ``load``, ``response``: the kept DOFs (a
    channel that is also hit), ``interface``: the VP pairs; ``node_interface``: the
    assembly's pairs of FE DOFs (for the truth).
    """

    parts: Mapping[str, Instrumented]
    points: Mapping[str, tuple]
    load: str
    response: str
    interface: tuple
    node_interface: tuple


def frame_and_beam_setup(assembly, *, config: LabConfig | None = None) -> FrameSetup:
    """Sensors and hits for :func:`pyibs.models.frame_and_beam`'s two parts.

    Around each connection point three triaxials (15 mm away, 6 mm up, turned by 0°,
    90°, 45° about Z) and nine hits (X, Y and Z at three places each), all on the
    connection node (rigid links); a triaxial at A's corner (node A:2, hit there in
    +Z: the load ``"A:301+Z"``) and one at B's middle node (hit in +Z: the response
    ``"B:311+Z"``). Virtual points ``"A:1001"``, ``"A:1002"``, ``"B:1001"``,
    ``"B:1002"`` at the connection nodes, global axes.
    """
    from ..models.materials import EN_AW_7075, STEEL
    from ..vpt import VirtualPoint, vp_pairs

    cfg = LabConfig() if config is None else config
    models = {m.labels[0].split(":")[0]: m for m in assembly.models}
    material = {"A": EN_AW_7075, "B": STEEL}
    b_nodes = assembly.nodes["B"]
    mid = min(b_nodes, key=lambda k: np.linalg.norm(b_nodes[k] - [0.2, 0.15, 0.02]))
    extra = {"A": ("A:2", (0.0, 0.0, 0.006)), "B": ("B:" + str(mid), (0.0, 0.0, 0.008))}
    parts, points = {}, {}
    for name, model in models.items():
        coords = {f"{name}:{k}": x for k, x in assembly.nodes[name].items()}
        sensors, hits, vps = [], [], []
        conns = [c[0] if c[0].startswith(name) else c[1] for c in assembly.connections]
        for j, node in enumerate(conns):
            x0 = coords[node]
            for k, (off, turn) in enumerate(zip(_SENSOR_OFFSETS, _SENSOR_TURNS, strict=True)):
                stem = f"{name}:{101 + 10 * j + k}"
                sensors.append(Triaxial(stem, node, tuple(x0 + off), _turn(turn)))
            labels = []
            for k, (off, d) in enumerate(zip(_HIT_OFFSETS, _HIT_DIRECTIONS, strict=True)):
                lab = f"{name}:{201 + 10 * j + k}{d}"
                hits.append(Hit(lab, node, tuple(x0 + off), d))
                labels.append(lab)
            vp_sensors = tuple(lab for s in sensors[-3:] for lab in s.labels)
            vps.append(VirtualPoint(f"{name}:{1001 + j}", x0, vp_sensors, tuple(labels)))
        node, off = extra[name]
        stem = f"{name}:301" if name == "A" else f"{name}:311"
        sensors.append(Triaxial(stem, node, tuple(coords[node] + off)))
        hits.append(Hit(stem + "+Z", node, tuple(coords[node] + off), "+Z"))
        parts[name] = instrument(
            model,
            coords,
            sensors,
            hits,
            material=material[name],
            rayleigh=_rayleigh_of(model),
            config=cfg,
        )
        points[name] = tuple(vps)
    interface = tuple(
        pair
        for j in range(len(assembly.connections))
        for pair in vp_pairs(f"A:{1001 + j}", f"B:{1001 + j}")
    )
    return FrameSetup(parts, points, "A:301+Z", "B:311+Z", interface, tuple(assembly.interface))


def _rayleigh_of(model: FEModel) -> tuple[float, float]:
    """``(α, β)`` with ``C = α M + β K`` (least squares over the matrices)."""
    a = np.stack([model.M.ravel(), model.K.ravel()], axis=1)
    scale = np.abs(a).max(axis=0)
    coef = np.linalg.lstsq(a / scale, model.C.ravel(), rcond=None)[0] / scale
    resid = np.abs(a @ coef - model.C.ravel()).max()
    if resid > 1e-9 * np.abs(model.C).max():
        raise ValueError("the model's damping is not Rayleigh (C = α M + β K)")
    return float(coef[0]), float(coef[1])
