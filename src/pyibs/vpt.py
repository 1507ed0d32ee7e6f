"""The virtual point transformation (VPT) in the time domain.

A connection of two parts is a small, stiff region: a flange, a bolt, a block. Several
(triaxial) accelerometers measure around it and a hammer hits it in several directions.
The VPT reduces those channels and impacts to the six rigid motions and loads of one
*virtual point* (VP) — three translations and three rotations, three forces and three
moments — so that parts can be coupled at the point with six pairs.

Interface displacement modes (IDMs)
-----------------------------------
A rigid region moves as ``u(p) = u₀ + θ × (p − p₀)`` about its VP ``p₀``. A channel at
position ``p`` measuring along the unit vector ``e`` sees

    e · u(p) = e · u₀ + θ · (r × e),        r = p − p₀,

so its row of the IDM matrix is ``R_i = [eᵀ, (r × e)ᵀ]`` (6 columns: X, Y, Z, RX, RY, RZ).
An impact of force ``F`` along ``e`` at ``p`` loads the VP with the force ``F e`` and the
moment ``F (r × e)``: the same row. For channels ``y`` (n) and impacts ``f`` (m),

    u = R_u q + μ,                 q = T_u y,  T_u = (R_uᵀ W_u R_u)⁻¹ R_uᵀ W_u,
    g = R_fᵀ f,                    f = T_f g,  T_f = W_f R_f (R_fᵀ W_f R_f)⁻¹,

``μ`` being what no rigid motion explains (flexibility of the region, noise, a misplaced
sensor). ``W`` weights the channels (or impacts): diagonal, e.g. inverse noise variances;
identity by default (least squares). ``R_fᵀ T_f = I``: the forces ``T_f g`` have exactly
the resultant ``g``.

The transformation in the time domain
-------------------------------------
An IRF matrix from impacts to channels becomes the VP matrix ``H_q[j] = T_u H[j] T_f``,
sample by sample. This is exact, in either index convention (``delay`` 0 or 1), because
``T_u`` and ``T_f`` are constant matrices: the discrete convolution
``y[k] = Σ_i H[k − delay − i] f[i] dt`` is linear in ``H`` and in ``f`` with coefficients
that do not depend on the matrices, so

    T_u y[k] = Σ_i (T_u H[k − delay − i] T_f) g[i] dt      for the forces f = T_f g;

the transformed IRF is the IRF of the VP for any convention, any length, any ``dt``. The
same holds in the frequency domain, line by line (the DFT is linear too).

Consistency indicators
----------------------
What the VPT cannot explain is measured by projecting the data back onto the IDMs:
``ỹ = R_u T_u y`` (sensor side) and ``Y R_fᵀ``-consistent loads ``f̃ = T_f R_fᵀ f``
(impact side, i.e. ``H̃ = H T_f R_fᵀ``). The *sensor consistency* of a VP is
``‖ỹ‖ / ‖y‖`` over its channels, the *impact consistency* ``‖H̃‖ / ‖H‖`` over its
impacts' columns (Frobenius norms over channels and inputs); :func:`consistency` gives
them per sample (over time), per frequency line (the DFT of the IRF) and overall. Both
are 1 exactly (to round-off) when the sensors and impacts sit on a rigid region; with
unit weights the projections are orthogonal and the indicators ≤ 1, lower values
pointing at flexibility or a wrong position or direction.

Labels
------
The six DOFs of a VP named ``name`` are ``name + d`` for d in ``+X +Y +Z +RX +RY +RZ``
(:func:`vp_labels`): the direction suffixes of the UFF label rule
(:mod:`pyibs.io.uff`). With an integer node, e.g. ``"A:1001"``, the labels
(``"A:1001+RZ"``) are also writable to UFF 58; ``"A:VP1+X"`` is fine for everything else.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from . import _validation as v
from .signals import ImpulseResponse

__all__ = [
    "DIRECTIONS",
    "Consistency",
    "Positions",
    "Transformation",
    "VirtualPoint",
    "consistency",
    "interface_modes",
    "transform",
    "transformation",
    "vp_labels",
    "vp_pairs",
]

#: Direction suffixes of the six DOFs of a virtual point (the UFF label rule's).
DIRECTIONS = ("+X", "+Y", "+Z", "+RX", "+RY", "+RZ")
_AXES = {"X": 0, "Y": 1, "Z": 2}


def vp_labels(name: str) -> tuple[str, ...]:
    """The six DOF labels of the virtual point ``name``: ``name+X`` … ``name+RZ``."""
    if not isinstance(name, str) or not name:
        raise ValueError(f"name={name!r} must be a non-empty string")
    return tuple(name + d for d in DIRECTIONS)


def vp_pairs(a: str, b: str | None) -> list[tuple[str, str | None]]:
    """The six interface pairs that join virtual points ``a`` and ``b`` rigidly.

    ``b=None`` grounds the point. Both points must sit at the same place with the same
    axes (the VPT of each part is defined so): the pairs are then ``(a+X, b+X)`` …
    ``(a+RZ, b+RZ)`` in the convention of :func:`pyibs.couple`.
    """
    left = vp_labels(a)
    right = (None,) * 6 if b is None else vp_labels(b)
    return list(zip(left, right, strict=True))


def direction_vector(direction, *, where: str = "direction") -> np.ndarray:
    """A unit vector from ``"+X"``, ``"-Z"`` … or three components (normalised)."""
    if isinstance(direction, str):
        text = direction.strip().upper()
        if len(text) == 2 and text[0] in "+-" and text[1] in _AXES:
            vec = np.zeros(3)
            vec[_AXES[text[1]]] = 1.0 if text[0] == "+" else -1.0
            return vec
        raise ValueError(f"{where}={direction!r} must be '+X', '-Y', '+Z' … or three components")
    vec = v.finite_array(where, direction, ndim=1)
    norm = float(np.linalg.norm(vec)) if vec.shape == (3,) else 0.0
    if norm == 0.0:
        raise ValueError(f"{where}={direction!r} must be a non-zero 3-vector")
    return vec / norm


# ----------------------------------------------------------------------- containers
@dataclass(frozen=True, eq=False)
class Positions:
    """Positions and directions of labelled channels: sensor channels or impacts.

    Parameters
    ----------
    labels : sequence of str
        DOF labels of the channels, as in the IRF matrices (e.g. ``"A:101+X"``).
    positions : array_like, shape (n, 3)
        Where each channel measures (or each impact hits), in m, global axes.
    directions : array_like, shape (n, 3)
        Measuring (or hitting) direction of each channel, normalised on storage.
    nodes : sequence of str, optional
        The sensor or node each channel belongs to (a triaxial sensor's three channels
        share one); default: the labels.
    """

    labels: tuple[str, ...]
    positions: np.ndarray
    directions: np.ndarray
    nodes: tuple[str, ...] = ()

    def __post_init__(self):
        set_ = object.__setattr__
        pos = v.finite_array("positions", self.positions, ndim=2)
        dirs = v.finite_array("directions", self.directions, ndim=2)
        labels = v.labels("labels", self.labels, pos.shape[0])
        for name, arr in (("positions", pos), ("directions", dirs)):
            if arr.shape != (len(labels), 3):
                raise ValueError(f"{name} must have shape ({len(labels)}, 3), got {arr.shape}")
        norms = np.linalg.norm(dirs, axis=1)
        if np.any(norms == 0):
            bad = labels[int(np.argmin(norms))]
            raise ValueError(f"directions of channel {bad!r} is the zero vector")
        nodes = tuple(self.nodes) if self.nodes else labels
        if len(nodes) != len(labels):
            raise ValueError(f"nodes has {len(nodes)} entries for {len(labels)} labels")
        set_(self, "labels", labels)
        set_(self, "positions", v.readonly(pos))
        set_(self, "directions", v.readonly(dirs / norms[:, None]))
        set_(self, "nodes", tuple(str(n) for n in nodes))

    def __len__(self) -> int:
        return len(self.labels)

    def select(self, labels: Sequence[str]) -> Positions:
        """The channels ``labels``, in that order."""
        pos = {lab: k for k, lab in enumerate(self.labels)}
        missing = [lab for lab in labels if lab not in pos]
        if missing:
            raise ValueError(f"channel(s) {missing} are not in the table; it has {self.labels}")
        idx = [pos[lab] for lab in labels]
        return Positions(
            tuple(labels),
            self.positions[idx],
            self.directions[idx],
            tuple(self.nodes[k] for k in idx),
        )

    @classmethod
    def triaxial(
        cls, node: str, position, orientation=None, *, labels: Sequence[str] | None = None
    ) -> Positions:
        """The three channels of a triaxial sensor at ``position`` (m).

        ``orientation`` (3×3): its columns are the sensor's x, y, z axes in global
        coordinates (identity by default). The channels are labelled ``node+X``,
        ``node+Y``, ``node+Z`` unless ``labels`` names them.
        """
        rot = np.eye(3) if orientation is None else v.finite_array("orientation", orientation)
        if rot.shape != (3, 3):
            raise ValueError(f"orientation must be 3×3, got shape {rot.shape}")
        labs = tuple(labels) if labels is not None else tuple(f"{node}{d}" for d in DIRECTIONS[:3])
        pos = np.broadcast_to(v.finite_array("position", position, ndim=1), (3, 3))
        return cls(labs, pos, rot.T, (node,) * 3)

    @classmethod
    def join(cls, tables: Sequence[Positions]) -> Positions:
        """One table of the channels of several (labels must stay unique)."""
        tables = list(tables)
        if not tables:
            raise ValueError("tables must hold at least one Positions")
        return cls(
            tuple(lab for t in tables for lab in t.labels),
            np.concatenate([t.positions for t in tables]),
            np.concatenate([t.directions for t in tables]),
            tuple(n for t in tables for n in t.nodes),
        )


@dataclass(frozen=True, eq=False)
class VirtualPoint:
    """A virtual point: its name, position and the channels and impacts assigned to it.

    Parameters
    ----------
    name : str
        Label stem of its six DOFs (:func:`vp_labels`), e.g. ``"A:VP1"``.
    position : array_like, shape (3,)
        Its position in m (global axes; its axes are the global ones).
    sensors, impacts : sequence of str
        Labels of the sensor channels and of the impacts that define its motion and
        its load; at least six independent ones of each for a full transformation (a
        side left empty is not transformed for this point).
    """

    name: str
    position: np.ndarray
    sensors: tuple[str, ...] = ()
    impacts: tuple[str, ...] = ()

    def __post_init__(self):
        set_ = object.__setattr__
        vp_labels(self.name)
        pos = v.finite_array("position", self.position, ndim=1)
        if pos.shape != (3,):
            raise ValueError(f"position of {self.name!r} must be 3 coordinates, got {pos}")
        set_(self, "position", v.readonly(pos))
        set_(self, "sensors", v.labels(f"{self.name} sensors", self.sensors))
        set_(self, "impacts", v.labels(f"{self.name} impacts", self.impacts))

    @property
    def labels(self) -> tuple[str, ...]:
        return vp_labels(self.name)


def interface_modes(table: Positions, position) -> np.ndarray:
    """The rigid interface displacement modes ``R`` (n × 6) of channels about a point.

    Row i is ``[e_iᵀ, (r_i × e_i)ᵀ]`` with ``r_i`` the channel's position relative to
    ``position`` (m) and ``e_i`` its direction: the channel's reading of a unit
    translation along X, Y, Z and a unit rotation (rad) about X, Y, Z. The same rows map
    impact forces to the point's force and moment (``g = Rᵀ f``).
    """
    p0 = v.finite_array("position", position, ndim=1)
    if p0.shape != (3,):
        raise ValueError(f"position must be 3 coordinates, got {p0}")
    r = table.positions - p0
    return np.hstack([table.directions, np.cross(r, table.directions)])


# ------------------------------------------------------------------ transformation
@dataclass(frozen=True, eq=False)
class Transformation:
    """The VPT of a part: matrices, labels and the IDMs they came from.

    ``displacement`` (T_u, shape (n_q, n_channels)) maps channels to VP motions,
    ``force`` (T_f, shape (n_impacts, n_g)) VP loads to impact forces; ``sensor_modes``
    (R_u, (n_channels, n_q)) and ``impact_modes`` (R_f, (n_impacts, n_g)) are the
    block IDMs. Channels and impacts named in ``keep`` pass through unchanged (rows and
    columns of the identity), after the VP DOFs.
    """

    points: tuple[VirtualPoint, ...]
    channels: tuple[str, ...]
    impacts: tuple[str, ...]
    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    displacement: np.ndarray
    force: np.ndarray
    sensor_modes: np.ndarray
    impact_modes: np.ndarray
    sensor_groups: dict = field(default_factory=dict)  # VP name -> channel indices
    impact_groups: dict = field(default_factory=dict)  # VP name -> impact indices


def _weights(name: str, weights, labels: Sequence[str]) -> np.ndarray:
    """Diagonal weights per label (``{label: w}``, a sequence, or None for ones)."""
    if weights is None:
        return np.ones(len(labels))
    if isinstance(weights, dict):
        unknown = [k for k in weights if k not in labels]
        if unknown:
            raise ValueError(f"{name} names {unknown}, which are not among {tuple(labels)}")
        w = np.array([float(weights.get(lab, 1.0)) for lab in labels])
    else:
        w = v.finite_array(name, weights, ndim=1)
        if w.size != len(labels):
            raise ValueError(f"{name} has {w.size} entries for {len(labels)} channels")
    if not np.all(np.isfinite(w)) or np.any(w <= 0):
        bad = labels[int(np.argmin(np.where(np.isfinite(w), w, -np.inf)))]
        raise ValueError(f"{name} must be finite and > 0; channel {bad!r} has {w.min()!r}")
    return w


def _projector(point: VirtualPoint, table: Positions, w: np.ndarray, side: str):
    """IDMs ``R`` (n × 6) and the weighted solve ``(Rᵀ W R)⁻¹ Rᵀ W`` (6 × n)."""
    r = interface_modes(table, point.position)
    if len(table) < 6:
        raise ValueError(
            f"virtual point {point.name!r} has {len(table)} {side}; six independent "
            "ones at least determine its six DOFs"
        )
    a = r.T @ (w[:, None] * r)
    cond = np.linalg.cond(a)
    if not np.isfinite(cond) or cond > 1e12:
        raise ValueError(
            f"the {side} of virtual point {point.name!r} {list(table.labels)} do not "
            f"determine its six DOFs (Rᵀ W R has condition number {cond:.3g}): add "
            "channels in other directions or at other positions"
        )
    return r, np.linalg.solve(a, r.T * w[None, :])


def transformation(
    points: Sequence[VirtualPoint],
    sensors: Positions,
    impacts: Positions,
    *,
    sensor_weights=None,
    impact_weights=None,
    keep: Sequence[str] = (),
) -> Transformation:
    """The VPT of a part from its channel and impact positions.

    Parameters
    ----------
    points : sequence of VirtualPoint
        The part's virtual points; each channel and impact belongs to one at most.
    sensors, impacts : Positions
        Positions and directions of the channels named by the points' ``sensors`` and
        ``impacts`` (more may be listed; only the named ones are used).
    sensor_weights, impact_weights : dict[str, float] or sequence, optional
        Diagonal weights ``W_u``, ``W_f`` per channel (> 0, default 1): a channel of
        twice the noise standard deviation gets a quarter of the weight.
    keep : sequence of str
        Labels passed through untransformed (a load or response DOF away from the
        interfaces), appended after the VP DOFs on both sides where they occur.

    Returns
    -------
    Transformation
    """
    points = tuple(points)
    if not points:
        raise ValueError("points must hold at least one VirtualPoint")
    names = [p.name for p in points]
    if len(set(names)) != len(names):
        raise ValueError(f"virtual point names {names} must be unique")
    keep = v.labels("keep", keep) if keep else ()
    channels = tuple(lab for p in points for lab in p.sensors)
    hits = tuple(lab for p in points for lab in p.impacts)
    for what, labs in (("channel", channels), ("impact", hits)):
        seen: set[str] = set()
        dup = [lab for lab in labs if lab in seen or seen.add(lab)]
        if dup:
            raise ValueError(f"{what}(s) {dup} are assigned to more than one virtual point")
        both = [lab for lab in labs if lab in keep]
        if both:
            raise ValueError(f"{what}(s) {both} are assigned to a virtual point and kept")
    w_u = _weights("sensor_weights", sensor_weights, channels)
    w_f = _weights("impact_weights", impact_weights, hits)
    # kept labels: outputs where they are no VP channel, inputs likewise
    keep_out = tuple(keep)
    keep_in = tuple(keep)
    n_ch, n_imp = len(channels) + len(keep_out), len(hits) + len(keep_in)
    n_q = 6 * sum(bool(p.sensors) for p in points) + len(keep_out)
    n_g = 6 * sum(bool(p.impacts) for p in points) + len(keep_in)
    t_u, r_u = np.zeros((n_q, n_ch)), np.zeros((n_ch, n_q))
    t_f, r_f = np.zeros((n_imp, n_g)), np.zeros((n_imp, n_g))
    outputs, inputs, s_groups, i_groups = [], [], {}, {}
    row = col = q = g = 0
    for p in points:
        if p.sensors:
            table = sensors.select(p.sensors)
            r, t = _projector(p, table, w_u[row : row + len(table)], "sensor channels")
            sl = slice(row, row + len(table))
            r_u[sl, q : q + 6], t_u[q : q + 6, sl] = r, t
            s_groups[p.name] = np.arange(row, row + len(table))
            outputs += p.labels
            row, q = row + len(table), q + 6
        if p.impacts:
            table = impacts.select(p.impacts)
            r, t = _projector(p, table, w_f[col : col + len(table)], "impacts")
            sl = slice(col, col + len(table))
            # T_f = W R (Rᵀ W R)⁻¹ is the transpose of the solve above
            r_f[sl, g : g + 6], t_f[sl, g : g + 6] = r, t.T
            i_groups[p.name] = np.arange(col, col + len(table))
            inputs += p.labels
            col, g = col + len(table), g + 6
    for k, _lab in enumerate(keep_out):
        t_u[q + k, row + k] = r_u[row + k, q + k] = 1.0
    for k, _lab in enumerate(keep_in):
        t_f[col + k, g + k] = r_f[col + k, g + k] = 1.0
    return Transformation(
        points=points,
        channels=channels + keep_out,
        impacts=hits + keep_in,
        outputs=tuple(outputs) + keep_out,
        inputs=tuple(inputs) + keep_in,
        displacement=v.readonly(t_u),
        force=v.readonly(t_f),
        sensor_modes=v.readonly(r_u),
        impact_modes=v.readonly(r_f),
        sensor_groups=s_groups,
        impact_groups=i_groups,
    )


def _arranged(irf: ImpulseResponse, vpt: Transformation, side: str) -> ImpulseResponse:
    """``irf`` with the rows and columns the transformation needs, in its order."""
    outs = vpt.channels if side in ("both", "outputs") else irf.outputs
    ins = vpt.impacts if side in ("both", "inputs") else irf.inputs
    try:
        return irf.select(outputs=outs, inputs=ins)
    except ValueError as exc:
        raise ValueError(f"the IRF does not hold what the VPT needs: {exc}") from exc


def transform_arrays(data: np.ndarray, t_u: np.ndarray | None, t_f: np.ndarray | None):
    """``T_u H[j] T_f`` for every sample j of ``data`` (n_out, n_in, n); None skips a side."""
    if t_u is not None:
        data = np.einsum("qo,oin->qin", t_u, data)
    if t_f is not None:
        data = np.einsum("oin,ig->ogn", data, t_f)
    return data


def transform(
    irf: ImpulseResponse,
    vpt: Transformation,
    *,
    side: str = "both",
) -> ImpulseResponse:
    """The IRF matrix at the virtual points: ``H_q[j] = T_u H[j] T_f`` for every j.

    Parameters
    ----------
    irf : ImpulseResponse
        Measured (or computed) IRFs holding at least the transformation's channels as
        outputs and its impacts as inputs (more are ignored), any ``delay``.
    vpt : Transformation
        From :func:`transformation`.
    side : {"both", "outputs", "inputs"}
        Transform both sides (the default; a square VP matrix for coupling when the
        points carry sensors and impacts), or only the responses or only the forces.

    Returns
    -------
    ImpulseResponse
        Outputs ``vpt.outputs`` (or the IRF's), inputs ``vpt.inputs`` (or the IRF's),
        same ``dt``, quantity and ``delay`` (the transformation commutes with the
        convolution, see the module docstring). Rotations are in rad, moments in N·m.
    """
    v.choice("side", side, ("both", "outputs", "inputs"))
    h = _arranged(irf, vpt, side)
    t_u = vpt.displacement if side in ("both", "outputs") else None
    t_f = vpt.force if side in ("both", "inputs") else None
    data = transform_arrays(h.data, t_u, t_f)
    return h.replace(
        data=data,
        outputs=vpt.outputs if t_u is not None else h.outputs,
        inputs=vpt.inputs if t_f is not None else h.inputs,
    )


# ---------------------------------------------------------------------- consistency
@dataclass(frozen=True, eq=False)
class Consistency:
    """Sensor and impact consistency of each virtual point (see the module docstring).

    Attributes
    ----------
    sensor, impact : dict[str, float]
        Overall ``‖ỹ‖ / ‖y‖`` per VP name over the whole IRF (all samples).
    sensor_time, impact_time : dict[str, ndarray], shape (n_samples,)
        The same ratio per sample ``H[j]`` (1 where the IRF sample is zero).
    sensor_frequency, impact_frequency : dict[str, ndarray], shape (n_freqs,)
        Per line of the IRF's DFT (``rfft`` of ``n_fft`` points).
    frequencies : ndarray
        The lines in Hz, ``0 … fs/2``.
    """

    sensor: dict
    impact: dict
    sensor_time: dict
    impact_time: dict
    sensor_frequency: dict
    impact_frequency: dict
    frequencies: np.ndarray

    def summary(self) -> dict:
        """Overall indicators per VP, JSON-ready."""
        return {
            name: {"sensor": self.sensor.get(name), "impact": self.impact.get(name)}
            for name in dict.fromkeys([*self.sensor, *self.impact])
        }


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    """``num / den`` where ``den > 0``; 1 where both vanish (a zero sample is consistent)."""
    out = np.ones_like(den, dtype=float)
    np.divide(num, den, out=out, where=den > 0)
    return out


def _norms(a: np.ndarray, axes: tuple[int, int]) -> np.ndarray:
    return np.sqrt(np.sum(np.abs(a) ** 2, axis=axes))


def consistency(
    irf: ImpulseResponse, vpt: Transformation, *, n_fft: int | None = None
) -> Consistency:
    """Sensor and impact consistency per virtual point, over time and frequency.

    Sensor side: ``ỹ = R_u T_u y`` over the channels of each VP (all inputs of the
    IRF); impact side: ``H̃ = H T_f R_fᵀ`` over the columns of each VP's impacts (all
    outputs of the IRF). Each indicator is ``‖filtered‖ / ‖measured‖`` (Frobenius
    norms), per IRF sample, per DFT line (``n_fft`` points, default the IRF length) and
    over the whole record.
    """
    n_fft = irf.n_samples if n_fft is None else v.positive_int("n_fft", n_fft)
    freqs = np.fft.rfftfreq(n_fft, irf.dt)
    sensor, sensor_time, sensor_freq = {}, {}, {}
    impact, impact_time, impact_freq = {}, {}, {}
    if vpt.sensor_groups:
        h = irf.select(outputs=vpt.channels).data
        filt = np.einsum("oq,qin->oin", vpt.sensor_modes @ vpt.displacement, h)
        spec_h, spec_f = np.fft.rfft(h, n_fft), np.fft.rfft(filt, n_fft)
        for name, idx in vpt.sensor_groups.items():
            sensor[name] = float(_ratio(_norms(filt[idx], (0, 1, 2)), _norms(h[idx], (0, 1, 2))))
            sensor_time[name] = _ratio(_norms(filt[idx], (0, 1)), _norms(h[idx], (0, 1)))
            sensor_freq[name] = _ratio(_norms(spec_f[idx], (0, 1)), _norms(spec_h[idx], (0, 1)))
    if vpt.impact_groups:
        h = irf.select(inputs=vpt.impacts).data
        filt = np.einsum("oin,ij->ojn", h, vpt.force @ vpt.impact_modes.T)
        spec_h, spec_f = np.fft.rfft(h, n_fft), np.fft.rfft(filt, n_fft)
        for name, idx in vpt.impact_groups.items():
            num, den = filt[:, idx], h[:, idx]
            impact[name] = float(_ratio(_norms(num, (0, 1, 2)), _norms(den, (0, 1, 2))))
            impact_time[name] = _ratio(_norms(num, (0, 1)), _norms(den, (0, 1)))
            impact_freq[name] = _ratio(
                _norms(spec_f[:, idx], (0, 1)), _norms(spec_h[:, idx], (0, 1))
            )
    return Consistency(
        sensor=sensor,
        impact=impact,
        sensor_time=sensor_time,
        impact_time=impact_time,
        sensor_frequency=sensor_freq,
        impact_frequency=impact_freq,
        frequencies=freqs,
    )
