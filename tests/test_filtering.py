"""Bandwidth limiting: scipy.signal.decimate semantics, zero phase, same passband."""

import numpy as np
import pytest
from scipy import signal

from pyibs import BandwidthWarning, ImpactTest, cutoff_frequency, downsample, lowpass
from pyibs.filtering import decimation_filter, downsample_array, lowpass_array

from tolerance import db_bound, formula_bound

FS = 102_400.0


def random_test(seed=0, n_impacts=3, n_samples=2001):
    rng = np.random.default_rng(seed)
    return ImpactTest(
        rng.standard_normal((n_impacts, n_samples)),
        rng.standard_normal((n_impacts, 2, n_samples)),
        FS,
        ("S1:1", "S1:2"),
        "S1:1",
        "acceleration",
    )


@pytest.mark.parametrize("factor", [2, 3, 5, 15])
def test_downsample_equals_scipy_decimate(factor):
    test = random_test(factor)
    out = downsample(test, factor)
    ref_f = signal.decimate(test.forces, factor, ftype="iir", zero_phase=True)
    ref_y = signal.decimate(test.responses, factor, ftype="iir", zero_phase=True)
    np.testing.assert_array_equal(out.forces, ref_f)
    np.testing.assert_array_equal(out.responses, ref_y)
    assert out.fs == FS / factor and out.n_samples == -(-test.n_samples // factor)
    assert (out.outputs, out.input, out.quantity) == (test.outputs, test.input, test.quantity)
    x = test.responses[0].T  # time along axis 0
    np.testing.assert_array_equal(
        downsample_array(x, factor, axis=0),
        signal.decimate(x, factor, ftype="iir", zero_phase=True, axis=0),
    )


def test_filter_is_the_documented_chebyshev():
    sos = decimation_filter(5)
    np.testing.assert_array_equal(sos, signal.cheby1(8, 0.05, 0.8 / 5, output="sos"))
    assert cutoff_frequency(FS, 5) == pytest.approx(
        0.8 * FS / 10, rel=formula_bound(3, computations=2)
    )
    _, resp = signal.sosfreqz(sos, worN=[0.8 / 5 * np.pi * 0.999], fs=2 * np.pi)
    # corner: end of the ripple band, within the round-off of a gain over 4 sections
    assert abs(20 * np.log10(abs(resp[0]))) <= 0.05 + db_bound(formula_bound(64))


def test_lowpass_keeps_fs_and_the_passband():
    factor = 4
    n = 8192
    t = np.arange(n) / FS
    f_pass, f_stop = 0.3 * FS / (2 * factor), 2.0 * FS / (2 * factor)
    x = np.sin(2 * np.pi * f_pass * t) + np.sin(2 * np.pi * f_stop * t)
    test = ImpactTest(x[None], np.stack([x, 2 * x])[None], FS, ("a", "b"), "a", "velocity")
    out = lowpass(test, factor)
    assert out.fs == FS and out.n_samples == n
    mid = slice(1000, n - 1000)  # away from the edge transients
    # zero phase: the passband tone passes in place (ripple 0.05 dB, twice: ≤ 1.2 %)
    np.testing.assert_allclose(out.forces[0, mid], np.sin(2 * np.pi * f_pass * t[mid]), atol=0.012)
    # doubling is exact in binary arithmetic, through every operation of the filter
    np.testing.assert_array_equal(out.responses[0, 1], 2 * out.forces[0])
    # same filter as downsample: every factor-th sample coincides
    np.testing.assert_array_equal(out.forces[:, ::factor], downsample(test, factor).forces)
    np.testing.assert_array_equal(lowpass_array(x, factor), out.forces[0])


def test_factor_one_returns_the_data_unchanged():
    test = random_test(1)
    assert downsample(test, 1) is test and lowpass(test, 1) is test
    x = np.arange(5.0)
    np.testing.assert_array_equal(downsample_array(x, 1), x)
    np.testing.assert_array_equal(lowpass_array(x, 1), x)


@pytest.mark.parametrize("factor", [0, -2, 2.5, "3", True])
def test_bad_factor_names_the_value(factor):
    test = random_test(2, n_samples=200)
    for fn in (downsample, lowpass):
        with pytest.raises(ValueError, match=f"factor={factor!r}".replace("(", r"\(")):
            fn(test, factor)
    with pytest.raises(ValueError, match="factor="):
        downsample_array(np.zeros(100), factor)


def test_low_nyquist_warns_against_keep_above():
    test = random_test(3, n_samples=600)
    # POM 900 mm: f1 = 780 Hz; factor 70 puts the new Nyquist at 731 Hz
    with pytest.warns(BandwidthWarning, match="factor=70.*keep_above=780"):
        downsample(test, 70, keep_above=780.0)
    with pytest.warns(BandwidthWarning, match="factor=70"):
        lowpass(test, 70, keep_above=780.0)
    downsample(test, 15, keep_above=780.0)  # 3.4 kHz Nyquist: no warning (errors in tests)
    with pytest.raises(ValueError, match="keep_above=-1"):
        downsample(test, 2, keep_above=-1)
