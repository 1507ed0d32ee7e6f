"""Preprocessing on constructed records: alignment, force window, detectors."""

import numpy as np
import pytest

from pyibs import (
    ClippingWarning,
    DoubleImpactWarning,
    ImpactTest,
    align_to_trigger,
    detect_clipping,
    detect_double_impact,
    estimate_irf,
    exclude_impacts,
    force_window,
    lowpass,
)
from pyibs.estimation import force_lengths
from pyibs.preprocess import impulse_bounds

FS = 102_400.0


def pulse(m: int, amp: float = 100.0) -> np.ndarray:
    """Hertz-like half-sine pulse of m samples (zero at both ends excluded)."""
    return amp * np.sin(np.pi * (np.arange(m) + 1) / (m + 1)) ** 1.5


def records(starts, n=400, m=21, amps=None, noise=0.0, seed=0):
    """Forces with a pulse at ``starts[i]``; the response is the force delayed by 3 samples."""
    rng = np.random.default_rng(seed)
    amps = amps or [100.0] * len(starts)
    f = np.zeros((len(starts), n))
    for i, (s, a) in enumerate(zip(starts, amps, strict=True)):
        f[i, s : s + m] = pulse(m, a)
    f += noise * rng.standard_normal(f.shape)
    y = np.stack([np.roll(f, 3, axis=1), -np.roll(f, 5, axis=1)], axis=1)
    return ImpactTest(f, y, FS, ("S1:1", "S1:2"), "S1:1", "velocity")


def test_align_to_trigger_cuts_to_a_common_length():
    test = records([30, 55, 42])
    out = align_to_trigger(test, level=0.05)
    trig = np.argmax(np.abs(test.forces) >= 0.05 * 100, axis=1)
    assert out.n_samples == test.n_samples - trig.max()
    for i, s in enumerate(trig):
        np.testing.assert_array_equal(out.forces[i], test.forces[i, s : s + out.n_samples])
        np.testing.assert_array_equal(
            out.responses[i], test.responses[i, :, s : s + out.n_samples]
        )
    assert np.all(np.abs(out.forces[:, 0]) >= 5.0)  # sample 0 is the trigger
    kept = align_to_trigger(test, level=0.05, pretrigger=10)
    np.testing.assert_array_equal(kept.forces[:, 10], out.forces[:, 0])
    assert kept.n_samples == out.n_samples + 10
    with pytest.raises(ValueError, match="pretrigger=50 exceeds"):
        align_to_trigger(test, pretrigger=50)
    with pytest.raises(ValueError, match=r"level=1\.5"):
        align_to_trigger(test, level=1.5)


def test_force_window_keeps_the_impulse_unaltered():
    test = records([20, 20], noise=0.05, seed=1)
    out = force_window(test, threshold=0.01, padding=0)
    start, end = impulse_bounds(test.forces, threshold=0.01, padding=0)
    for i in range(2):
        inside = np.arange(test.n_samples)
        inside = (inside >= start[i]) & (inside < end[i])
        np.testing.assert_array_equal(out.forces[i, inside], test.forces[i, inside])
        assert not out.forces[i, ~inside].any()
        assert abs(test.forces[i, end[i]]) < 1.0 <= abs(test.forces[i, end[i] - 1])
    assert np.all(end - start >= 18)  # the 21-sample pulse minus its low ends
    np.testing.assert_array_equal(out.responses, test.responses)
    padded = force_window(test, threshold=0.01, padding=3)
    assert np.array_equal(force_lengths(padded.forces), np.minimum(end + 3, test.n_samples))


def test_pipeline_filter_align_window_estimate():
    # the order: bandwidth on raw records, then alignment, then the force window
    test = records([100, 120, 90], n=1200, m=31)
    ready = force_window(align_to_trigger(lowpass(test, 3), level=0.05), threshold=0.01)
    assert force_lengths(ready.forces).max() < 100
    irf = estimate_irf(ready, 300)
    assert irf.n_samples == 300 and np.all(np.isfinite(irf.data))


def test_force_window_errors():
    test = records([20])
    with pytest.raises(ValueError, match="force window not found for impact 0"):
        force_window(test.replace(forces=np.ones((1, 400))))
    with pytest.raises(ValueError, match=r"impact\(s\) \[0\] is zero"):
        force_window(test.replace(forces=np.zeros((1, 400))))
    with pytest.raises(ValueError, match="padding=-1"):
        force_window(test, padding=-1)
    with pytest.raises(ValueError, match="threshold=0"):
        force_window(test, threshold=0)


def test_double_impact_detector():
    single = records([20, 40])
    assert not detect_double_impact(single).any()  # no warning: warnings are errors here
    f = np.array(single.forces)
    f[1, 80:101] += pulse(21, 30.0)  # a second hit of 30 % after the first has decayed
    double = single.replace(forces=f)
    with pytest.warns(DoubleImpactWarning, match=r"impact\(s\) \[1\] of 2"):
        mask = detect_double_impact(double)
    np.testing.assert_array_equal(mask, [False, True])
    # a rebound below `level` is not a double impact
    np.testing.assert_array_equal(detect_double_impact(double, level=0.5), [False, False])
    np.testing.assert_array_equal(detect_double_impact(double, warn=False), [False, True])
    kept = exclude_impacts(double, mask)
    assert kept.n_impacts == 1
    np.testing.assert_array_equal(kept.forces[0], double.forces[0])


def test_clipping_detector():
    clean = records([20, 40, 60], amps=[50.0, 50.0, 100.0])
    assert not detect_clipping(clean).any()
    y = np.array(clean.responses)
    y[2, 1] = np.clip(y[2, 1], -60.0, 60.0)  # the second output saturates at 60
    clipped = clean.replace(responses=y)
    with pytest.warns(ClippingWarning, match=r"\{2: \['S1:2'\]\}"):
        mask = detect_clipping(clipped)
    np.testing.assert_array_equal(mask, [False, False, True])
    # with stated ranges: 100 N on the force is reached only at single peak samples
    lim = {"S1:1": 100.0, "S1:2": 60.0}
    np.testing.assert_array_equal(detect_clipping(clipped, range_limit=lim, warn=False), mask)
    assert not detect_clipping(clipped, range_limit=200.0).any()  # the range was not reached
    with pytest.warns(ClippingWarning):
        all_hit = detect_clipping(clipped, range_limit=40.0)
    assert all_hit.all()
    with pytest.raises(ValueError, match="range_limit names 'X'"):
        detect_clipping(clipped, range_limit={"X": 1.0})
    with pytest.raises(ValueError, match="min_run=0"):
        detect_clipping(clipped, min_run=0)


def test_exclude_impacts_bad_masks():
    test = records([20, 30])
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        exclude_impacts(test, [True])
    with pytest.raises(ValueError, match="excludes all 2"):
        exclude_impacts(test, np.array([True, True]))
