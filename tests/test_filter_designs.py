"""Low-pass designs for the bandwidth limitation: passband, stopband, zero phase."""

import numpy as np
import pytest
from scipy import signal

from pyibs.filtering import (
    DESIGNS,
    downsample,
    downsample_array,
    filter_design,
    lowpass_array,
    zero_phase_response,
)
from pyibs.signals import ImpactTest

# (passband ripple of the zero-phase gain in dB, its attenuation from the new Nyquist
# frequency on in dB): the figures of the filtering module's docstring
SPECS = {"cheby1": (0.1 + 1e-6, 45.0), "butter": (6.03, 31.0), "fir": (0.02, 59.0)}


def db(gain):
    return 20 * np.log10(np.maximum(np.abs(gain), 1e-20))


@pytest.mark.parametrize("design", DESIGNS)
@pytest.mark.parametrize("factor", [2, 5, 15])
def test_passband_and_stopband(design, factor):
    ripple, attenuation = SPECS[design]
    passband = zero_phase_response(factor, np.linspace(0, 0.8 / factor, 801), design=design)
    stopband = zero_phase_response(factor, np.linspace(1 / factor, 1, 4001), design=design)
    assert db(passband).max() - db(passband).min() <= ripple
    assert db(passband).max() <= 0.1 + 1e-9  # never a gain above the ripple
    assert db(stopband).max() <= -attenuation
    assert zero_phase_response(factor, [0.0], design=design)[0] == pytest.approx(1.0, abs=0.012)


@pytest.mark.parametrize("design", DESIGNS)
def test_zero_phase_and_agreement_with_the_design(design):
    factor, n = 4, 4097
    x = np.zeros(n)
    x[n // 2] = 1.0
    y = lowpass_array(x, factor, design=design)
    # zero phase: the impulse response is even about the impulse (edges far away)
    np.testing.assert_allclose(y[n // 2 - 500 : n // 2], y[n // 2 + 500 : n // 2 : -1], atol=1e-12)
    # and its spectrum is the documented real zero-phase gain
    w = np.fft.rfftfreq(n) * 2
    spec = np.fft.rfft(np.roll(y, -(n // 2)))
    np.testing.assert_allclose(spec.imag, 0, atol=1e-9)
    np.testing.assert_allclose(spec.real, zero_phase_response(factor, w, design=design), atol=2e-6)


def test_a_symmetric_pulse_stays_in_place():
    n = 3001
    t = np.arange(n) - n // 2
    x = np.exp(-0.5 * (t / 20.0) ** 2)
    for design in DESIGNS:
        y = lowpass_array(np.stack([x, 3 * x]), 5, design=design, axis=1)
        assert np.argmax(y[0]) == n // 2
        np.testing.assert_allclose(y[1], 3 * y[0], rtol=1e-12, atol=1e-14)


def test_cheby1_stays_scipy_decimate_and_designs_differ():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((2, 3000))
    np.testing.assert_array_equal(
        downsample_array(x, 5, design="cheby1"),
        signal.decimate(x, 5, ftype="iir", zero_phase=True),
    )
    np.testing.assert_array_equal(
        filter_design(5, "cheby1"), signal.cheby1(8, 0.05, 0.16, output="sos")
    )
    outs = [downsample_array(x, 5, design=d) for d in DESIGNS]
    assert all(o.shape == (2, 600) for o in outs)
    assert not np.allclose(outs[0], outs[1]) and not np.allclose(outs[0], outs[2])
    taps = filter_design(5, "fir")
    assert taps.size % 2 == 1 and np.allclose(taps, taps[::-1])
    test = ImpactTest(x[:1], x[None, 1:], 1e4, ("a",), "a", "velocity")
    np.testing.assert_array_equal(
        downsample(test, 5, design="fir").forces, downsample_array(x[:1], 5, design="fir")
    )
    with pytest.raises(ValueError, match="design='kaiser'"):
        lowpass_array(x, 3, design="kaiser")
