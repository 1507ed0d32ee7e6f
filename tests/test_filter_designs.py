"""Low-pass designs for the bandwidth limitation: passband, stopband, zero phase."""

import numpy as np
import pytest
from scipy import signal

from pyibs import ImpactTest, downsample
from pyibs.filtering import (
    DESIGNS,
    downsample_array,
    filter_design,
    lowpass_array,
    zero_phase_response,
)

from tolerance import (
    LAMBDA,
    db_bound,
    formula_bound,
    rel_err,
    roundoff_bound,
    to_float32,
    zero_phase_condition,
)

# (passband ripple of the zero-phase gain in dB, its attenuation from the new Nyquist
# frequency on in dB): the figures of the filtering module's docstring
SPECS = {"cheby1": (0.1, 45.0), "butter": (6.03, 31.0), "fir": (0.02, 59.0)}
#: the round-off of a gain evaluated section by section (a few dozen roundings), in dB
GAIN_DB = db_bound(formula_bound(64))


def terms(factor, design):
    """The policy's n: a second-order section's update sums 5 terms, an FIR output all taps."""
    return filter_design(factor, "fir").size if design == "fir" else 5


def db(gain):
    return 20 * np.log10(np.maximum(np.abs(gain), 1e-20))


@pytest.mark.parametrize("design", DESIGNS)
@pytest.mark.parametrize("factor", [2, 5, 15])
def test_passband_and_stopband(design, factor):
    ripple, attenuation = SPECS[design]
    passband = zero_phase_response(factor, np.linspace(0, 0.8 / factor, 801), design=design)
    stopband = zero_phase_response(factor, np.linspace(1 / factor, 1, 4001), design=design)
    assert db(passband).max() - db(passband).min() <= ripple + 2 * GAIN_DB
    assert db(passband).max() <= 0.1 + GAIN_DB  # never a gain above the ripple
    assert db(stopband).max() <= -attenuation
    assert zero_phase_response(factor, [0.0], design=design)[0] == pytest.approx(1.0, abs=0.012)


@pytest.mark.parametrize("design", DESIGNS)
def test_zero_phase_and_agreement_with_the_design(design, roundoff):
    factor, n = 4, 4097
    x = np.zeros(n)
    x[n // 2] = 1.0
    y = lowpass_array(x, factor, design=design)
    # zero phase: the impulse response is even about the impulse (edges far away): the
    # two halves are two filterings of one impulse (forward-backward, or one FIR)
    bound = roundoff_bound(
        zero_phase_condition(factor, design, x), terms(factor, design), computations=2
    )
    left, right = y[n // 2 - 500 : n // 2], y[n // 2 + 500 : n // 2 : -1]
    roundoff.check(np.abs(left - right).max() / np.abs(y).max(), bound, "even")
    # and its spectrum is the documented real zero-phase gain: the imaginary part is the
    # DFT of the odd part of y, whose samples are each within the bound above; they add in
    # quadrature (λ √(n/2) of them), plus the FFT's own rounding
    w = np.fft.rfftfreq(n) * 2
    spec = np.fft.rfft(np.roll(y, -(n // 2)))
    scale = np.abs(spec).max()
    odd = LAMBDA * np.sqrt(n / 2) * bound * np.abs(y).max() / scale
    fft = roundoff_bound(np.abs(y).sum() / scale, int(np.log2(n)) + 1)
    roundoff.check(np.abs(spec.imag).max() / scale, odd + fft, "real spectrum")  # fmt: skip
    np.testing.assert_allclose(spec.real, zero_phase_response(factor, w, design=design), atol=2e-6)


def test_a_symmetric_pulse_stays_in_place(roundoff):
    n = 3001
    t = np.arange(n) - n // 2
    x = np.exp(-0.5 * (t / 20.0) ** 2)
    for design in DESIGNS:
        y = lowpass_array(np.stack([x, 3 * x]), 5, design=design, axis=1)
        assert np.argmax(y[0]) == n // 2
        bound = roundoff_bound(
            zero_phase_condition(5, design, x), terms(5, design), computations=2
        )
        roundoff.check(rel_err(y[1], 3 * y[0]), bound, design)
        low = lowpass_array(to_float32(3 * x), 5, design=design)
        roundoff.fails_in_float32(rel_err(low, 3 * y[0]), bound, design)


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
    assert taps.size % 2 == 1
    np.testing.assert_array_equal(taps, taps[::-1])  # a symmetric design, exactly
    test = ImpactTest(x[:1], x[None, 1:], 1e4, ("a",), "a", "velocity")
    np.testing.assert_array_equal(
        downsample(test, 5, design="fir").forces, downsample_array(x[:1], 5, design="fir")
    )
    with pytest.raises(ValueError, match="design='kaiser'"):
        lowpass_array(x, 3, design="kaiser")
