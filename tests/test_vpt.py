"""The virtual point transformation: exact on rigid data, consistent, and IBS at VPs.

Truth from construction: the parts of :mod:`vp_parts` carry their sensors and impacts
on a rigid flange, so the channels' IRFs are ``R_u H_q R_fᵀ`` exactly and the VPT must
give back the flange's own IRF ``H_q`` (computed in extended precision), a rigid motion
must come back unchanged, and the consistency indicators must be 1; coupled at their
virtual points, two parts must equal the primal assembly of the two models.

Bounds (the policy of ``tests/tolerance.py``): a first-order rounding analysis of
``T = (Rᵀ W R)⁻¹ Rᵀ W`` and of its products, below (:func:`_side_terms`).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pyibs import ImpulseResponse, check_stability, couple, vpt
from pyibs.models import primal_assembly
from vp_parts import flange_part

import tolerance
from conftest import hertz_pulse
from tolerance import newmark_irf_ld, newmark_response_ld, rel_err, roundoff_bound

DT = 2e-5  # s: well below the parts' highest period (~0.6 ms)
N = 300


@pytest.fixture(scope="module")
def part_a():
    return flange_part("A", np.random.default_rng(11), vp=(0.1, 0.0, 0.02))


@pytest.fixture(scope="module")
def part_b():
    return flange_part("B", np.random.default_rng(12), vp=(0.1, 0.0, 0.02))


def _vpt_of(part, **kw):
    _, sensors, impacts, point, _ = part
    return vpt.transformation([point], sensors, impacts, **kw)


def _channel_irf(part, quantity="velocity", n=N):
    """Exact (extended-precision) IRFs from the impacts to the sensor channels, and the
    flange's own VP IRF."""
    model, sensors, impacts, point, _ = part
    dofs = (*point.labels, *sensors.labels, *impacts.labels)
    full = newmark_irf_ld(model, DT, n, quantity, dofs)
    return full.select(sensors.labels, impacts.labels), full.select(point.labels, point.labels)


# ------------------------------------------------------------- condition numbers
def _side_terms(r: np.ndarray, t: np.ndarray, w: np.ndarray):
    """``|A⁻¹| |Rᵀ W|`` and ``2 |A⁻¹| |Rᵀ| W |R|`` of ``T = A⁻¹ Rᵀ W``, ``A = Rᵀ W R``.

    Forming ``Rᵀ W`` rounds each entry (a relative error u, carried by ``A⁻¹``); forming
    and factoring ``A`` errs by ``|δA| ≲ |Rᵀ| W |R| + |L||U| ≈ 2 |Rᵀ| W |R|`` (LU of an
    SPD 6 × 6), which ``T R = I`` carries as ``A⁻¹ δA`` onto the VP coordinates.
    """
    a_inv = np.abs(np.linalg.inv(r.T @ (w[:, None] * r)))
    return a_inv @ np.abs(r.T * w), 2 * a_inv @ (np.abs(r.T) * w) @ np.abs(r)


def _transform_terms(t: vpt.Transformation, h: np.ndarray, hq: np.ndarray, w_u, w_f):
    """Local rounding terms (multiples of u) of ``T_u H T_f`` against the exact ``H_q``.

    The input H (float64 rounding of an extended-precision reference) errs by u|H|, the
    two products by n u |T_u||H||T_f|; the solves as :func:`_side_terms`.
    """
    tu, tf, h, hq = np.abs(t.displacement), np.abs(t.force), np.abs(h), np.abs(hq)
    rw_u, a_u = _side_terms(t.sensor_modes, t.displacement, w_u)
    rw_f, a_f = _side_terms(t.impact_modes, t.force.T, w_f)
    terms = 2 * np.einsum("qo,oin,ig->qgn", tu, h, tf)
    terms += np.einsum("qo,oin,ig->qgn", rw_u, h, tf) + np.einsum("qo,oin,gi->qgn", tu, h, rw_f)
    terms += np.einsum("qp,pgn->qgn", a_u, hq) + np.einsum("qhn,gh->qgn", hq, a_f)
    return terms


def _output_terms(t: vpt.Transformation, y: np.ndarray, q: np.ndarray, w_u):
    """The sensor side alone: ``T_u y`` for ``y = R q`` formed in float64 (|δy| ≤ γ|R||q|)."""
    tu, r = np.abs(t.displacement), np.abs(t.sensor_modes)
    rw_u, a_u = _side_terms(t.sensor_modes, t.displacement, w_u)
    terms = np.einsum("qo,op,pin->qin", tu, r, np.abs(q)) + np.einsum(
        "qo,oin->qin", tu + rw_u, np.abs(y)
    )
    return terms + np.einsum("qp,pin->qin", a_u, np.abs(q))


def _filter_terms(r: np.ndarray, t: np.ndarray, w: np.ndarray, y: np.ndarray):
    """Local terms (multiples of u) of ``R T y − y`` for data ``y`` (rows: channels) that
    are rigid up to their own rounding u|y|: ``(|R||T| + I)|y|`` from the data,
    ``|R| (|A⁻¹||RᵀW| + |T|) |y| + |R||T y|`` from the products, ``|R| 2|A⁻¹||Rᵀ|W|R| |T y|``
    from the solve."""
    rw, a = _side_terms(r, t, w)
    x = np.abs(np.einsum("qo,oin->qin", t, y))
    ay, ar, at = np.abs(y), np.abs(r), np.abs(t)
    terms = np.einsum("op,pin->oin", ar @ (2 * at + rw), ay) + ay
    return terms + np.einsum("oq,qin->oin", ar @ (a + np.eye(6)), x)


def _consistency_bound(terms: np.ndarray, y: np.ndarray, n: int) -> tuple[np.ndarray, float]:
    """Per-sample and overall bounds on ``|‖ỹ‖/‖y‖ − 1| ≤ ‖ỹ − y‖ / ‖y‖``."""
    gamma = roundoff_bound(1.0, n)
    per = gamma * np.sqrt((terms**2).sum(axis=(0, 1)))
    norm = np.sqrt((y**2).sum(axis=(0, 1)))
    return per / norm, float(gamma * np.sqrt((terms**2).sum()) / np.sqrt((y**2).sum()))


def _frequency_bound(terms: np.ndarray, y: np.ndarray, n: int) -> np.ndarray:
    """Per DFT line: ``‖DFT(ỹ − y)(ω)‖ ≤ Σ_k ‖(ỹ − y)[k]‖``, plus the two FFTs' rounding
    (normwise, λ√log₂N u Σ_k ‖y[k]‖ each), over ``‖Y(ω)‖``."""
    per = roundoff_bound(1.0, n) * np.sqrt((terms**2).sum(axis=(0, 1)))
    norms = np.sqrt((y**2).sum(axis=(0, 1)))
    fft = 2 * roundoff_bound(1.0, math.ceil(math.log2(y.shape[2]))) * norms.sum()
    spec = np.sqrt((np.abs(np.fft.rfft(y, axis=-1)) ** 2).sum(axis=(0, 1)))
    return (per.sum() + fft) / spec


# ---------------------------------------------------------------- rigid exactness
def test_a_rigid_motion_is_reproduced_exactly(part_a, roundoff):
    _, sensors, _, point, _ = part_a
    t = vpt.transformation(
        [vpt.VirtualPoint(point.name, point.position, sensors.labels)], sensors, sensors
    )
    rng = np.random.default_rng(3)
    q = rng.standard_normal((6, 1, 200)) * np.array([1e-3] * 3 + [2e-2] * 3)[:, None, None]
    y = np.einsum("oq,qin->oin", t.sensor_modes, q)  # the channels of the rigid motion
    irf = ImpulseResponse(y, DT, sensors.labels, ["load"], "displacement")
    got = vpt.transform(irf, t, side="outputs")
    assert got.outputs == vpt.vp_labels("A:VP1") and got.inputs == ("load",)
    terms = _output_terms(t, y, q, np.ones(len(sensors)))
    bound = roundoff_bound(float(terms.max() / np.abs(q).max()), len(sensors))
    roundoff.check(rel_err(got.data, q), bound, "rigid motion")
    low = vpt.transform(tolerance.to_float32(irf), t, side="outputs")
    roundoff.fails_in_float32(rel_err(low.data, q), bound, "rigid motion")


@pytest.mark.parametrize("delay", [1, 0])
def test_vpt_of_rigid_channels_is_the_virtual_point_irf(part_a, delay, roundoff):
    h, hq = _channel_irf(part_a)
    h, hq = h.with_delay(delay), hq.with_delay(delay)  # the VPT commutes with both forms
    t = _vpt_of(part_a)
    got = vpt.transform(h, t)
    assert got.outputs == got.inputs == vpt.vp_labels("A:VP1") and got.delay == delay
    ones = np.ones(9)
    terms = _transform_terms(t, h.data, hq.data, ones, ones)
    bound = roundoff_bound(float(terms.max() / np.abs(hq.data).max()), 9)
    roundoff.check(rel_err(got.data, hq.data), bound, "H_q")
    low = vpt.transform(tolerance.to_float32(h), t)
    roundoff.fails_in_float32(rel_err(low.data, hq.data), bound, "H_q")


def test_weights_keep_the_rigid_answer_and_the_force_resultant(part_a, roundoff):
    h, hq = _channel_irf(part_a)
    rng = np.random.default_rng(4)
    w_u, w_f = rng.uniform(0.2, 5.0, 9), rng.uniform(0.2, 5.0, 9)
    _, sensors, _impacts, _, _ = part_a
    t = _vpt_of(
        part_a,
        sensor_weights=dict(zip(sensors.labels, w_u, strict=True)),
        impact_weights=w_f,
    )
    terms = _transform_terms(t, h.data, hq.data, w_u, w_f)
    bound = roundoff_bound(float(terms.max() / np.abs(hq.data).max()), 9)
    roundoff.check(rel_err(vpt.transform(h, t).data, hq.data), bound, "weighted H_q")
    # the forces T_f g have the resultant g: R_fᵀ T_f = I
    resultant = t.impact_modes.T @ t.force
    _, a_f = _side_terms(t.impact_modes, t.force.T, w_f)
    roundoff.check(float(np.abs(resultant - np.eye(6)).max()), roundoff_bound(float(a_f.max()), 9))
    # on data that are not rigid the weights matter
    noisy = h.replace(data=h.data * (1 + 0.05 * rng.standard_normal(h.data.shape)))
    plain = vpt.transform(noisy, _vpt_of(part_a)).data
    assert rel_err(vpt.transform(noisy, t).data, plain) > 1e-6


# -------------------------------------------------------------------- consistency
def test_consistency_is_one_on_rigid_data_and_drops_with_flexibility(part_a, roundoff):
    h, _ = _channel_irf(part_a)
    t = _vpt_of(part_a)
    c = vpt.consistency(h, t)
    ones = np.ones(9)
    y = h.data  # sensor side: channels are rows
    s_terms = _filter_terms(t.sensor_modes, t.displacement, ones, y)
    i_terms = _filter_terms(t.impact_modes, t.force.T, ones, y.transpose(1, 0, 2))
    for side, terms, data in (
        ("sensor", s_terms, y),
        ("impact", i_terms, y.transpose(1, 0, 2)),
    ):
        per, whole = _consistency_bound(terms, data, 9)
        overall = getattr(c, side)["A:VP1"]
        roundoff.check(abs(overall - 1), whole, f"{side} overall")
        over_time = getattr(c, f"{side}_time")["A:VP1"]
        nz = np.sqrt((data**2).sum(axis=(0, 1))) > 0
        roundoff.check(float((np.abs(over_time - 1)[nz] / per[nz]).max()), 1.0, f"{side} time")
        over_f = getattr(c, f"{side}_frequency")["A:VP1"]
        roundoff.check(
            float((np.abs(over_f - 1) / _frequency_bound(terms, data, 9)).max()), 1.0, f"{side} ω"
        )
    assert c.frequencies.size == N // 2 + 1 and c.summary()["A:VP1"]["sensor"] == c.sensor["A:VP1"]
    # a misplaced sensor (2 cm off) is seen by the sensor side only
    _model, sensors, impacts, point, _ = part_a
    moved = vpt.Positions(
        sensors.labels,
        sensors.positions + np.r_[[0.02, 0, 0]] * (np.arange(9) < 3)[:, None],
        sensors.directions,
    )
    off = vpt.consistency(h, vpt.transformation([point], moved, impacts))
    assert off.sensor["A:VP1"] < 0.999 and off.impact["A:VP1"] == c.impact["A:VP1"]


def test_noise_lowers_consistency_below_one(part_a):
    h, _ = _channel_irf(part_a)
    rng = np.random.default_rng(8)
    noisy = h.replace(
        data=h.data + 0.02 * np.abs(h.data).max() * rng.standard_normal(h.data.shape)
    )
    c = vpt.consistency(noisy, _vpt_of(part_a))
    assert 0.5 < c.sensor["A:VP1"] < 1 and 0.5 < c.impact["A:VP1"] < 1


# ------------------------------------------------------------- IBS at virtual points
def _vp_parts(parts, quantity, n):
    """Exact VP IRFs of the parts with the load / response DOFs kept (first point mass)."""
    out = []
    for model, _, _, point, masses in parts:
        out.append(newmark_irf_ld(model, DT, n, quantity, (*point.labels, *masses[:3])))
    return out


@pytest.mark.parametrize("quantity", ["displacement", "velocity", "acceleration"])
def test_ibs_at_virtual_points_equals_the_assembled_model(part_a, part_b, quantity, roundoff):
    interface = vpt.vp_pairs("A:VP1", "B:VP1")
    assert interface[5] == ("A:VP1+RZ", "B:VP1+RZ") and len(interface) == 6
    parts = _vp_parts([part_a, part_b], quantity, N)
    force = {"A:1+Z": hertz_pulse(N, 12), "A:1+X": 0.3 * hertz_pulse(N, 12)}
    truth = newmark_response_ld(
        primal_assembly([part_a[0], part_b[0]], interface), force, DT, N, quantity
    )
    labels = [*vpt.vp_labels("A:VP1"), "A:1+Z", "B:1+X", "B:1+Z"]
    verdict = check_stability(parts, interface, N)
    result = roundoff.coupling(parts, interface, force, truth, labels, check=True)
    assert result.stable and verdict.stable and not result.shifted
    # delay 0: h[0] = 0 exactly, the shift rule brings it back to the same system
    zero = [p.with_delay(0) for p in parts]
    shifted = roundoff.coupling(zero, interface, force, truth, labels, n=N - 1)
    assert shifted.shifted and shifted.delay == 1


def test_vpt_then_ibs_couples_measured_channels(part_a, part_b, roundoff):
    """The chain a user runs: channel IRFs → VPT (keeping the load DOF) → couple."""
    parts = []
    for part in (part_a, part_b):
        model, sensors, impacts, point, masses = part
        dofs = (*sensors.labels, *impacts.labels, masses[2])
        h = newmark_irf_ld(model, DT, N, "velocity", dofs)
        t = vpt.transformation([point], sensors, impacts, keep=[masses[2]])
        parts.append(vpt.transform(h, t))
    assert parts[0].outputs == parts[0].inputs == (*vpt.vp_labels("A:VP1"), "A:1+Z")
    interface = vpt.vp_pairs("A:VP1", "B:VP1")
    force = {"A:1+Z": hertz_pulse(N, 12)}
    result = couple(parts, interface, force)
    assert result.stable and np.abs(result.interface_forces).max() > 0
    for a, b in interface:  # compatibility at the virtual points, within the policy
        roundoff.compatible(parts, force, result, a, b)


# -------------------------------------------------------------------------- errors
def test_bad_input_is_refused_with_the_value(part_a):
    _, sensors, impacts, point, _ = part_a
    with pytest.raises(ValueError, match="has 3 sensor channels"):
        vpt.transformation(
            [vpt.VirtualPoint("P", (0, 0, 0), sensors.labels[:3])], sensors, impacts
        )
    flat = vpt.Positions(sensors.labels, sensors.positions, np.tile([0.0, 0.0, 1.0], (9, 1)))
    with pytest.raises(ValueError, match="do not determine its six DOFs"):
        vpt.transformation([vpt.VirtualPoint("P", (0, 0, 0), sensors.labels)], flat, impacts)
    with pytest.raises(ValueError, match="not in the table"):
        vpt.transformation([vpt.VirtualPoint("P", (0, 0, 0), ("nope+X",))], sensors, impacts)
    with pytest.raises(ValueError, match="sensor_weights must be finite and > 0"):
        _vpt_of(part_a, sensor_weights=[1.0] * 8 + [-1.0])
    with pytest.raises(ValueError, match="more than one virtual point"):
        vpt.transformation(
            [point, vpt.VirtualPoint("Q", (0, 0, 0), sensors.labels)], sensors, impacts
        )
    with pytest.raises(ValueError, match="position of 'P' must be 3 coordinates"):
        vpt.VirtualPoint("P", (0, 0))
    with pytest.raises(ValueError, match="directions of channel 'c' is the zero vector"):
        vpt.Positions(["c"], [[0, 0, 0]], [[0, 0, 0]])
    h, _ = _channel_irf(part_a, n=4)
    with pytest.raises(ValueError, match="does not hold what the VPT needs"):
        vpt.transform(h.select(sensors.labels[:5], impacts.labels), _vpt_of(part_a))
    with pytest.raises(ValueError, match="direction='up'"):
        vpt.direction_vector("up")


# ------------------------------------------------------------------ position tables
def test_position_tables_from_csv_toml_and_uff_agree(tmp_path):
    from pyibs.io import read_positions, read_uff_positions

    csv = tmp_path / "sensors.csv"
    csv.write_text(
        "# one triaxial sensor and an oblique impact\n"
        "channel,node,x [mm],y [mm],z [mm],direction,kind\n"
        "A:101+X,101,20,0,5,+X,sensor\nA:101+Y,101,20,0,5,+Y,sensor\n"
        "A:101+Z,101,20,0,5,+Z,sensor\nA:7+Z,7,-15,12,0,0.6 0 0.8,impact\n",
        encoding="utf-8",
    )
    table = read_positions(csv, kind="sensor")
    assert table.labels == ("A:101+X", "A:101+Y", "A:101+Z") and table.nodes == ("101",) * 3
    np.testing.assert_allclose(table.positions[0], [0.02, 0.0, 0.005], rtol=1e-15)
    hit = read_positions(csv, kind="impact")
    np.testing.assert_allclose(hit.directions[0], [0.6, 0.0, 0.8], rtol=1e-15)
    toml = tmp_path / "sensors.toml"
    toml.write_text(
        'unit = "mm"\n[[channel]]\nchannel = "A:101+X"\nnode = 101\nposition = [20, 0, 5]\n'
        'direction = "+X"\n[[channel]]\nchannel = "A:7+Z"\nx = -15\ny = 12\nz = 0\n'
        "direction = [0.6, 0, 0.8]\n",
        encoding="utf-8",
    )
    both = read_positions(toml)
    np.testing.assert_array_equal(both.positions[0], table.positions[0])
    np.testing.assert_array_equal(both.directions[1], hit.directions[0])
    # UFF: node 101 in a local system rotated 90° about Z and shifted by 0.1 m in x
    import pyuff

    unv = tmp_path / "geometry.unv"
    uff = pyuff.UFF(str(unv))
    uff.write_sets(
        pyuff.prepare_2420(
            Part_UID=1,
            Part_Name="A",
            CS_sys_labels=[5],
            CS_types=[0],
            CS_colors=[8],
            CS_names=["local"],
            CS_matrices=[np.array([[0.0, 1, 0], [-1, 0, 0], [0, 0, 1], [0.1, 0, 0]])],
        ),
        mode="overwrite",
    )
    uff.write_sets(
        pyuff.prepare_2411(
            node_nums=[101], def_cs=[5], disp_cs=[5], color=[1], x=[0.02], y=[0.0], z=[0.005]
        ),
        mode="add",
    )
    got = read_uff_positions(unv, ["A:101+X", "101-Y"])
    np.testing.assert_allclose(got.positions[0], [0.1, 0.02, 0.005], atol=1e-15)
    np.testing.assert_allclose(got.directions, [[0, 1, 0], [1, 0, 0]], atol=1e-15)
    with pytest.raises(ValueError, match="node 102 is not in the file"):
        read_uff_positions(unv, ["102+X"])
    with pytest.raises(ValueError, match="translational direction"):
        read_uff_positions(unv, ["101+RX"])


def test_position_tables_refuse_bad_rows(tmp_path):
    from pyibs.io import read_positions

    bad = tmp_path / "bad.csv"
    bad.write_text("channel,x,y,z,direction\nc1,0,0,0,+W\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"line 2 \(channel 'c1'\).*direction='\+W'"):
        read_positions(bad)
    bad.write_text("channel,x [in],y,z,direction\nc1,0,0,0,+X\n", encoding="utf-8")
    with pytest.raises(ValueError, match="length unit 'in'"):
        read_positions(bad)
    bad.write_text("channel,x,y,z,direction\nc1,0,nan,0,+X\n", encoding="utf-8")
    with pytest.raises(ValueError, match="y = 'nan' must be a finite number"):
        read_positions(bad)
    bad.write_text("channel,x,y,z\nc1,0,0,0\n", encoding="utf-8")
    with pytest.raises(ValueError, match="the direction is missing"):
        read_positions(bad)
