import numpy as np
import pytest

from pyibs import ImpactTest, ImpulseResponse


def make(n_out=2, n_in=2, n=8, **kw):
    data = np.arange(n_out * n_in * n, dtype=float).reshape(n_out, n_in, n) + 1
    outs = kw.pop("outputs", [f"A:{k}" for k in range(n_out)])
    ins = kw.pop("inputs", [f"A:{k}" for k in range(n_in)])
    return ImpulseResponse(
        data, kw.pop("dt", 1e-3), outs, ins, kw.pop("quantity", "velocity"), **kw
    )


def test_data_is_a_read_only_copy():
    raw = np.ones((1, 1, 4))
    irf = ImpulseResponse(raw, 0.1, ["a"], ["a"], "displacement")
    raw[0, 0, 0] = 5.0
    assert irf.data[0, 0, 0] == 1.0
    with pytest.raises(ValueError):
        irf.data[0, 0, 0] = 2.0


def test_time_and_shapes_follow_delay():
    irf = make(n=5, dt=0.5)
    assert irf.n_samples == 5 and irf.n_outputs == 2 and irf.n_inputs == 2
    np.testing.assert_allclose(irf.time, [0.5, 1.0, 1.5, 2.0, 2.5])
    np.testing.assert_allclose(make(n=3, dt=0.5, delay=0).time, [0.0, 0.5, 1.0])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(dt=0.0), "dt=0.0"),
        (dict(dt=-1.0), "dt=-1.0"),
        (dict(quantity="force"), "quantity='force'"),
        (dict(delay=2), "delay=2"),
        (dict(outputs=["a", "a"]), "duplicate"),
        (dict(inputs=["x"]), "inputs has 1 label"),
    ],
)
def test_bad_construction_names_the_value(kwargs, match):
    with pytest.raises(ValueError, match=match):
        make(**kwargs)


def test_non_finite_data_refused():
    data = np.ones((1, 1, 3))
    data[0, 0, 1] = np.nan
    with pytest.raises(ValueError, match="data contains 1 non-finite"):
        ImpulseResponse(data, 1.0, ["a"], ["a"], "velocity")


def test_select_entry_and_shift():
    irf = make(n=6)
    sub = irf.select(outputs=["A:1"], inputs=["A:0"])
    np.testing.assert_array_equal(sub.data[0, 0], irf.data[1, 0])
    np.testing.assert_array_equal(irf.entry("A:1", "A:0"), irf.data[1, 0])
    sh = irf.shifted(2)
    np.testing.assert_array_equal(sh.data, irf.data[:, :, 2:])
    assert sh.delay == irf.delay and sh.outputs == irf.outputs
    with pytest.raises(ValueError, match="not found"):
        irf.select(outputs=["B:0"])
    with pytest.raises(ValueError, match="n=6"):
        irf.shifted(6)


def test_delay_conversion_is_exact_only_where_it_can_be():
    irf = make(n=4, delay=1)
    d0 = irf.with_delay(0)
    assert d0.delay == 0 and d0.n_samples == 5
    np.testing.assert_array_equal(d0.data[:, :, 0], 0.0)
    back = d0.with_delay(1)
    np.testing.assert_array_equal(back.data, irf.data)
    with pytest.raises(ValueError, match="direct term"):
        make(delay=0).with_delay(1)


def test_from_blocks_and_symmetry_build_the_rod_matrix():
    h11 = ImpulseResponse(np.full((1, 1, 4), 1.0), 1e-3, ["R:1"], ["R:1"], "acceleration")
    h21 = ImpulseResponse(np.full((1, 1, 5), 2.0), 1e-3, ["R:2"], ["R:1"], "acceleration")
    col = ImpulseResponse.from_blocks([h11, h21])
    assert col.outputs == ("R:1", "R:2") and col.inputs == ("R:1",) and col.n_samples == 4
    full = col.completed_by_symmetry({"R:1": "R:2", "R:2": "R:1"})
    np.testing.assert_array_equal(full.data[:, :, 0], [[1.0, 2.0], [2.0, 1.0]])
    with pytest.raises(ValueError, match="exactly 1"):
        ImpulseResponse.from_blocks([h11, h11])
    other = ImpulseResponse(np.ones((1, 1, 4)), 2e-3, ["R:2"], ["R:2"], "acceleration")
    with pytest.raises(ValueError, match="dt"):
        ImpulseResponse.from_blocks([h11, other])


def test_from_columns_joins_inputs():
    c1 = make(n_out=2, n_in=1, inputs=["A:0"])
    c2 = make(n_out=2, n_in=1, inputs=["A:1"])
    m = ImpulseResponse.from_columns([c1, c2])
    assert m.is_square
    np.testing.assert_array_equal(m.data[:, 1], c2.data[:, 0])


def test_impact_test_validation_and_selection():
    forces = np.ones((3, 10))
    resp = np.zeros((3, 2, 10))
    t = ImpactTest(forces, resp, 1000.0, ["a", "b"], "a", "velocity")
    assert t.n_averages == 3 and t.dt == 1e-3 and t.units["response"] == "m/s"
    assert t.select([True, False, True]).n_impacts == 2
    assert t.first(2).n_impacts == 2
    with pytest.raises(ValueError, match="responses hold 2 impact"):
        ImpactTest(forces, resp[:2], 1000.0, ["a", "b"], "a", "velocity")
    with pytest.raises(ValueError, match="fs=0"):
        ImpactTest(forces, resp, 0, ["a", "b"], "a", "velocity")
    with pytest.raises(ValueError, match="n=4"):
        t.first(4)
