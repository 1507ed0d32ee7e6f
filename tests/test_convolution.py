import numpy as np
import pytest

from pyibs import ImpulseResponse, convolve
from pyibs.convolution import convolve_arrays

from tolerance import convolution_condition, rel_err, roundoff_bound, to_float32


def irf(rng, delay=1, n=300, n_out=2, n_in=2, dt=1e-4):
    data = rng.standard_normal((n_out, n_in, n)) * np.exp(-np.arange(n) / 80)
    labels = [f"S:{k}" for k in range(max(n_out, n_in))]
    return ImpulseResponse(data, dt, labels[:n_out], labels[:n_in], "velocity", delay=delay)


@pytest.mark.parametrize("delay", [0, 1])
def test_unit_impulse_reproduces_the_irf(rng, delay, roundoff):
    h = irf(rng, delay)
    f = np.zeros(h.n_samples)
    f[0] = 1.0 / h.dt
    y = convolve(h, {"S:1": f}, h.n_samples)
    kappa, n = convolution_condition(h.data[:, 1:2], f[None, None], h.n_samples)
    for r, out in enumerate(h.outputs):
        expected = h.data[r, 1] if delay == 0 else np.r_[0.0, h.data[r, 1, :-1]]
        # one product per sample, and the 1/dt · dt of the impulse
        roundoff.check(rel_err(y[out], expected), roundoff_bound(kappa, n, computations=2), out)


def test_delay_one_is_the_cauchy_product(rng, roundoff):
    h = irf(rng, 1, n=20, n_out=1, n_in=1)
    f = rng.standard_normal(20)
    y = convolve(h, {"S:0": f}, 20)["S:0"]
    ref = [sum(h.data[0, 0, k - 1 - i] * f[i] for i in range(k)) * h.dt for k in range(20)]
    kappa, n = convolution_condition(h.data, f[None, None], 20)
    bound = roundoff_bound(kappa, n, computations=2)
    roundoff.check(rel_err(y, ref), bound)
    low = convolve(to_float32(h), {"S:0": to_float32(f)}, 20)["S:0"]
    roundoff.fails_in_float32(rel_err(low, ref), bound)
    assert y[0] == 0.0


def test_linearity_and_causality(rng, roundoff):
    h = irf(rng)
    f1, f2 = rng.standard_normal((2, h.n_samples))
    y1 = convolve(h, {"S:0": f1})
    y2 = convolve(h, {"S:1": f2})
    y12 = convolve(h, {"S:0": 2 * f1, "S:1": -3 * f2})
    loads = np.stack([2 * f1, -3 * f2])[:, None, :]
    kappa, n = convolution_condition(h.data, loads, h.n_samples)
    for out in h.outputs:
        # y12 and the combination of y1, y2 are three convolutions of the same terms
        bound = roundoff_bound(kappa, n, computations=3)
        roundoff.check(rel_err(2 * y1[out] - 3 * y2[out], y12[out]), bound, out)
    late = np.zeros(h.n_samples)
    late[100:] = f1[100:]
    y = convolve(h, {"S:0": late})
    assert all(np.all(y[out][:101] == 0.0) for out in h.outputs)


@pytest.mark.parametrize("delay", [0, 1])
def test_fft_equals_direct(rng, delay, roundoff):
    h = rng.standard_normal((2, 3, 700))
    f = rng.standard_normal((3, 2, 650))
    direct = convolve_arrays(h, f, 900, dt=0.1, delay=delay, method="direct")
    fast = convolve_arrays(h, f, 900, dt=0.1, delay=delay, method="fft")
    bound = roundoff_bound(*convolution_condition(h, f, 900)) + roundoff_bound(
        *convolution_condition(h, f, 900, method="fft")
    )
    roundoff.check(rel_err(fast, direct), bound)
    low = convolve_arrays(to_float32(h), to_float32(f), 900, dt=0.1, delay=delay, method="fft")
    roundoff.fails_in_float32(rel_err(low, direct), bound)


def test_forces_are_zero_padded_and_checked(rng):
    h = irf(rng)
    y = convolve(h, {"S:0": [1.0, 2.0]}, 50)
    assert y["S:0"].shape == (50,)
    with pytest.raises(ValueError, match="'X:9'"):
        convolve(h, {"X:9": [1.0]})
    with pytest.raises(ValueError, match="non-finite"):
        convolve(h, {"S:0": [1.0, np.inf]})
    with pytest.raises(ValueError, match="n_steps=302"):
        convolve(h, {"S:0": [1.0]}, 302)
