"""SEP-005 channel dictionaries (pyibs.io.sep005), validated with sdypy-sep005."""

import numpy as np
import pytest
from sdypy_sep005 import Sep005Data
from sdypy_sep005.sep005 import assert_sep005

from pyibs import ImpactTest, io

from tolerance import formula_bound

FS = 102_400.0


def series(n_impacts=3, seed=4):
    rng = np.random.default_rng(seed)
    return ImpactTest(
        rng.uniform(0, 90, (n_impacts, 32)),
        rng.normal(size=(n_impacts, 2, 32)),
        FS,
        ("S1:1", "S1:2"),
        "S1:1",
        "acceleration",
    )


def test_channels_are_valid_sep005():
    channels = io.to_sep005(series())
    assert len(channels) == 3 * 3
    assert_sep005(channels)
    for ch in channels:
        model = Sep005Data.model_validate(ch)
        assert model.fs == FS and model.data.dtype == np.float64
    first = channels[0]
    assert (first["name"], first["quantity"], first["unit_str"], first["group"]) == (
        "S1:1",
        "f",
        "N",
        "impact 1",
    )
    assert (channels[4]["name"], channels[4]["quantity"], channels[4]["unit_str"]) == (
        "S1:1",
        "a",
        "m/s^2",
    )


def test_round_trip_is_exact():
    test = series()
    back = io.from_sep005(io.to_sep005(test))
    assert (back.outputs, back.input, back.quantity, back.fs) == (
        test.outputs,
        test.input,
        test.quantity,
        test.fs,
    )
    assert np.array_equal(back.forces, test.forces)
    assert np.array_equal(back.responses, test.responses)


def test_channels_from_another_tool(roundoff):
    # one impact, no group, time vector instead of fs, mm/s, the force named explicitly
    n = 50
    time = list(np.arange(n) / 2000.0)
    channels = [
        {"data": np.hanning(n), "name": "Hammer", "unit_str": "kN", "time": time},
        {"data": np.ones(n), "name": "Tip", "unit_str": "mm/s", "time": time, "quantity": "v"},
    ]
    for ch in channels:
        Sep005Data.model_validate(ch)
    test = io.from_sep005(channels, force="Hammer", input="S1:1")
    assert test.input == "S1:1" and test.outputs == ("Tip",) and test.n_impacts == 1
    # fs from the time stamps' mean spacing (n roundings); kN → N and mm/s → m/s round once
    assert test.fs == pytest.approx(2000.0, rel=formula_bound(n, computations=2))
    assert test.quantity == "velocity"
    # the reader multiplies each value by its unit's scale: the same doubles here
    np.testing.assert_array_equal(test.forces[0], np.hanning(n) * 1e3)
    np.testing.assert_array_equal(test.responses[0, 0], np.ones(n) * 1e-3)


def test_errors_name_the_channel_or_group():
    channels = io.to_sep005(series(n_impacts=2))
    with pytest.raises(ValueError, match=r"group 'impact 1' has 0 force channels"):
        io.from_sep005([c for c in channels if c["quantity"] != "f" or c["group"] != "impact 1"])
    with pytest.raises(ValueError, match=r"group 'impact 2' has responses \['S1:1'\]"):
        io.from_sep005(channels[:-1])
    bad = dict(channels[1])
    del bad["unit_str"]
    with pytest.raises(
        ValueError, match=r"channels\[0\] lacks the SEP-005 key\(s\) \['unit_str'\]"
    ):
        io.from_sep005([bad])
    bad = {**channels[1], "quantity": "d"}
    with pytest.raises(ValueError, match=r"channels\[1\] \('S1:1'\): quantity 'd' does not match"):
        io.from_sep005([channels[0], bad])
    with pytest.raises(ValueError, match="quantity='velocity' but the unit says acceleration"):
        io.from_sep005(channels, quantity="velocity")
    with pytest.raises(ValueError, match="test must be an ImpactTest"):
        io.to_sep005(channels)
