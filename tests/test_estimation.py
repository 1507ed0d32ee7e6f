"""IRF identification: known IRFs recovered, equations checked against dense algebra."""

import warnings

import numpy as np
import pytest
import scipy.linalg as sla
from scipy import fft as sfft

from pyibs import (
    BackConvolution,
    ImpactTest,
    ImpulseResponse,
    back_convolution,
    estimate_frf,
    estimate_irf,
)
from pyibs.convolution import convolve_arrays
from pyibs.estimation import deconvolve_arrays, force_lengths, normal_equations
from pyibs.models import POM_SUSTARIN_C, Rod, bar, foam_stiffness, newmark_irf

from tolerance import (
    normal_condition,
    normal_solve_float32,
    rel_err,
    roundoff_bound,
    spectral_condition,
    to_float32,
)

FS = 102_400.0
DT = 1 / FS


def time_bound(forces, q, *, form="full", delay=1, computations=1):
    """The round-off policy's bound for the time-domain estimator (tests/tolerance.py)."""
    kappa, n = normal_condition(forces, q, form=form, delay=delay)
    return roundoff_bound(kappa, n, computations=computations)


def frequency_bound(forces, *, computations=1):
    """The policy's bound for the H1 estimator of ``estimate_irf(method="frequency")``."""
    n_lin = 2 * forces.shape[1] - 1
    kappa, n = spectral_condition(forces, sfft.next_fast_len(n_lin, real=True))
    return roundoff_bound(kappa, n, computations=computations)


def bound_for(method, forces, q, **kw):
    if method == "time":
        return time_bound(forces, q, **kw)
    return frequency_bound(forces, computations=kw.get("computations", 1))


def modal_irf(n: int) -> np.ndarray:
    """A damped three-mode velocity-like IRF (frequencies in Hz, damping ratios)."""
    t = np.arange(n) * DT
    modes = [(1.0, 1200, 0.01, 0.3), (0.5, 5300, 0.02, 1.0), (0.3, 11000, 0.01, 0.1)]
    return sum(
        a * np.exp(-z * 2 * np.pi * f * t) * np.sin(2 * np.pi * f * t + ph)
        for a, f, z, ph in modes
    )


def hertz_forces(n_impacts: int, n_rec: int, rng, *, offset: float = 0.0) -> np.ndarray:
    """Hertz-like pulses ``A sin^1.5`` of 20–29 samples with random amplitude and shape.

    ``offset`` lifts every pulse sample (a larger ``f[0]`` conditions the square form).
    """
    f = np.zeros((n_impacts, n_rec))
    for i in range(n_impacts):
        m = int(rng.integers(20, 30))
        k = np.arange(m)
        f[i, :m] = rng.uniform(50, 200) * (np.sin(np.pi * (k + 0.5) / m) ** 1.5 + offset)
        f[i, :m] *= 1 + 0.1 * rng.random(m)
    return f


def simulate(h: np.ndarray, forces: np.ndarray, delay: int) -> np.ndarray:
    """Responses (n_impacts, n_outputs, n_rec) of IRFs h (n_outputs, n_h) to forces."""
    y = convolve_arrays(h[:, None, :], forces[None], forces.shape[1], dt=DT, delay=delay)
    return np.moveaxis(y, 1, 0)


def make_test(forces, responses, outputs=("S1:1", "S1:2"), input="S1:1"):
    return ImpactTest(forces, responses, FS, outputs, input, "velocity")


def two_output_case(seed=0, *, n_rec=900, n_true=300, delay=1, offset=0.3, n_impacts=4):
    rng = np.random.default_rng(seed)
    h = np.stack([modal_irf(n_true), -0.7 * modal_irf(n_true)[::-1] * np.hanning(n_true)])
    f = hertz_forces(n_impacts, n_rec, rng, offset=offset)
    return h, make_test(f, simulate(h, f, delay))


# -- noise-free recovery ------------------------------------------------------------------


@pytest.mark.parametrize("form", ["full", "truncated"])
@pytest.mark.parametrize("delay", [0, 1])
def test_noise_free_recovery(form, delay, roundoff):
    h, test = two_output_case(1, delay=delay)
    irf = estimate_irf(test, 300, form=form, delay=delay)
    assert irf.delay == delay and irf.data.shape == (2, 1, 300)
    assert irf.outputs == test.outputs and irf.inputs == (test.input,)
    assert irf.quantity == "velocity" and irf.dt == DT
    bound = time_bound(test.forces, 300, form=form, delay=delay)
    roundoff.check(rel_err(irf.data[:, 0], h), bound)
    low = normal_solve_float32(test.forces, test.responses, 300, form=form, delay=delay, dt=DT)
    roundoff.fails_in_float32(rel_err(low, h), bound)


def test_full_form_truncation_bias_stays_at_the_end(roundoff):
    # the true IRF is 3× longer than Q: the full form's rows beyond Q see the missing tail
    rng = np.random.default_rng(2)
    h = modal_irf(900)
    f = hertz_forces(3, 2000, rng)
    test = make_test(f, simulate(h[None], f, 1), outputs=("S1:1",))
    err = np.abs(estimate_irf(test, 300).data[0, 0] - h[:300]) / np.abs(h).max()
    m = int(force_lengths(f).max())
    assert np.argmax(err) >= 300 - m
    assert err[:m].max() < 1e-3 * err[-m:].max()
    assert err[:m].max() < 1e-3
    # the square form sees only rows that h[:Q] determines: no bias at all
    exact = estimate_irf(test, 300, form="truncated").data[0, 0]
    roundoff.check(
        np.abs(exact - h[:300]).max() / np.abs(h).max(), time_bound(f, 300, form="truncated")
    )


@pytest.mark.parametrize("delay", [0, 1])
def test_frequency_domain_noise_free_and_paper_index(delay, roundoff):
    h, test = two_output_case(3, delay=delay)
    irf = estimate_irf(test, 300, method="frequency", delay=delay)
    assert irf.delay == delay
    bound = frequency_bound(test.forces)
    roundoff.check(rel_err(irf.data[:, 0], h), bound)
    low = make_test(to_float32(test.forces), to_float32(test.responses))
    low_irf = estimate_irf(low, 300, method="frequency", delay=delay)
    roundoff.fails_in_float32(rel_err(low_irf.data[:, 0], h), bound)
    if delay == 1:
        paper = estimate_irf(test, 300, method="frequency", index="paper")
        # the literal h[j] = IFFT(H1)[j] / dt is one sample early, labelled delay 1
        assert paper.delay == 1
        lead = np.abs(paper.data[:, 0, 0]).max() / np.abs(h).max()  # IFFT[0] ≈ 0
        roundoff.check(lead, bound, "IFFT[0]")
        err = rel_err(paper.data[:, 0, 1:], irf.data[:, 0, :-1])
        roundoff.check(err, frequency_bound(test.forces, computations=2), "paper index")


def test_frequency_domain_recovers_the_excited_band_under_noise():
    rng = np.random.default_rng(4)
    h = modal_irf(3000)  # decays within the record: no leakage
    f = hertz_forces(10, 4000, rng)
    y = simulate(h[None], f, 1)
    y += 1e-3 * np.abs(y).max() * rng.standard_normal(y.shape)
    test = make_test(f, y, outputs=("S1:1",))
    est = estimate_irf(test, 3000, method="frequency").data[0, 0]
    spec_f = np.abs(np.fft.rfft(f, 8000)).mean(axis=0)
    band = spec_f > 0.2 * spec_f.max()  # the excited band, below ≈ 5 kHz here
    assert band.sum() > 300 and not band[-1]
    true_frf, est_frf = np.fft.rfft(h, 8000), np.fft.rfft(est, 8000)
    rel = np.abs(est_frf - true_frf) / np.abs(true_frf).max()
    assert rel[band].max() < 0.02
    # out of band the noise dominates: the check above is not trivially satisfied
    assert rel[~band].max() > 10 * rel[band].max()


# -- equations against dense references ---------------------------------------------------


@pytest.mark.parametrize("delay", [0, 1])
def test_full_form_equals_dense_lstsq(delay, roundoff):
    rng = np.random.default_rng(5)
    q, n_rec = 40, 120
    f = hertz_forces(3, n_rec, rng)
    f[1, :5] = 0.0  # leading zeros (pre-trigger kept) are allowed
    y = rng.standard_normal((3, 2, n_rec))  # not a convolution: a true least squares
    rows, rhs = [], []
    for fi, yi, mi in zip(f, y, force_lengths(f), strict=True):
        n = q + mi - 1
        rows.append(sla.toeplitz(fi[:n], np.zeros(q)))
        rhs.append(yi[:, delay : delay + n].T)
    ref = np.linalg.lstsq(np.vstack(rows), np.vstack(rhs), rcond=None)[0].T / DT
    est = deconvolve_arrays(f, y, q, dt=DT, form="full", delay=delay)
    bound = time_bound(f, q, delay=delay, computations=2)
    roundoff.check(rel_err(est, ref), bound)
    low = normal_solve_float32(f, y, q, delay=delay, dt=DT)
    roundoff.fails_in_float32(rel_err(low, ref), bound)


def test_normal_matrix_is_toeplitz_in_full_form_and_not_in_truncated():
    rng = np.random.default_rng(6)
    f = hertz_forces(2, 200, rng)
    y = rng.standard_normal((2, 1, 200))
    ab_full, _ = normal_equations(f, y, 50, form="full")
    ab_trunc, _ = normal_equations(f, y, 50, form="truncated")
    u = ab_full.shape[0] - 1
    assert u == force_lengths(f).max() - 1
    for d in range(u + 1):
        assert np.ptp(ab_full[u - d, d:]) == 0
    assert np.ptp(ab_trunc[u, :]) > 0  # the diagonal loses products near the end


def test_truncated_form_equals_openirf_default(roundoff):
    openirf = pytest.importorskip("openirf")
    rng = np.random.default_rng(7)
    n_rec, q = 240, 80
    f = hertz_forces(3, n_rec, rng, offset=0.3)
    y = rng.standard_normal((3, 2, n_rec))
    test = make_test(f, y)
    ours = estimate_irf(test, q, form="truncated", delay=0)
    assert ours.delay == 0
    # OpenIRF's layout: y (n_resp, n_exc, n_avg, n_t), f (n_exc, n_avg, n_t)
    t = np.arange(n_rec) * DT
    exp = openirf.ExperimentalIRF(np.moveaxis(y, 0, 1)[:, None], f[None], t)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # OpenIRF's own deprecation noise, not ours
        exp.calculate_IRF(q * DT, extract_impulse=False, verbose=False)
    ref = np.asarray(exp.H)[:, 0, :]
    assert ref.shape == (2, q)
    bound = time_bound(f, q, form="truncated", delay=0, computations=2)
    roundoff.check(rel_err(ours.data[:, 0], ref), bound)


def test_regularization_is_tikhonov_relative_to_the_mean_diagonal(roundoff):
    rng = np.random.default_rng(8)
    q, n_rec = 30, 100
    f = hertz_forces(2, n_rec, rng)
    y = rng.standard_normal((2, 1, n_rec))
    test = make_test(f, y, outputs=("S1:1",))
    rows = [
        sla.toeplitz(fi[: q + m - 1], np.zeros(q))
        for fi, m in zip(f, force_lengths(f), strict=True)
    ]
    rhs = [yi[0, 1 : q + m] for yi, m in zip(y, force_lengths(f), strict=True)]
    r = sum(a.T @ a for a in rows)
    b = sum(a.T @ c for a, c in zip(rows, rhs, strict=True))
    alpha = 0.05
    regularised = r + alpha * np.trace(r) / q * np.eye(q)
    ref = np.linalg.solve(regularised, b) / DT
    est = estimate_irf(test, q, regularization=alpha).data[0, 0]
    bound = roundoff_bound(np.linalg.cond(regularised), f.size, computations=2)
    roundoff.check(rel_err(est, ref), bound)
    none = estimate_irf(test, q).data
    np.testing.assert_array_equal(estimate_irf(test, q, regularization=0.0).data, none)
    assert np.linalg.norm(est) < np.linalg.norm(none)


# -- invariants -----------------------------------------------------------------------------


@pytest.mark.parametrize("method", ["time", "frequency"])
def test_linearity_in_the_response(method, roundoff):
    rng = np.random.default_rng(9)
    f = hertz_forces(3, 400, rng)
    y1, y2 = rng.standard_normal((2, 3, 1, 400))
    est = {
        k: estimate_irf(make_test(f, y, ("S1:1",)), 100, method=method).data
        for k, y in (("1", y1), ("2", y2), ("sum", y1 - 3.0 * y2))
    }
    # est["1"] − 3 est["2"] carries 1 + 3 estimates' errors, est["sum"] one more
    bound = bound_for(method, f, 100, computations=5)
    roundoff.check(rel_err(est["1"] - 3.0 * est["2"], est["sum"]), bound)


@pytest.mark.parametrize("method", ["time", "frequency"])
def test_force_scaling(method, roundoff):
    rng = np.random.default_rng(10)
    f = hertz_forces(3, 400, rng)
    y = rng.standard_normal((3, 2, 400))
    base = estimate_irf(make_test(f, y), 100, method=method).data
    both = estimate_irf(make_test(7.5 * f, 7.5 * y), 100, method=method).data
    force_only = estimate_irf(make_test(4.0 * f, y), 100, method=method).data
    bound = bound_for(method, f, 100, computations=2)
    roundoff.check(rel_err(both, base), bound, "forces and responses scaled")
    roundoff.check(rel_err(force_only, base / 4.0), bound, "forces scaled")


@pytest.mark.parametrize("method", ["time", "frequency"])
def test_averaging_identical_impacts_equals_one_impact(method, roundoff):
    rng = np.random.default_rng(11)
    f = hertz_forces(1, 400, rng)
    y = rng.standard_normal((1, 2, 400))
    one = estimate_irf(make_test(f, y), 120, method=method).data
    five = estimate_irf(make_test(np.repeat(f, 5, 0), np.repeat(y, 5, 0)), 120, method=method)
    five_forces = np.repeat(f, 5, 0)
    roundoff.check(rel_err(five.data, one), bound_for(method, five_forces, 120, computations=2))


def test_n_averages_uses_the_first_impacts():
    _, test = two_output_case(12, n_impacts=6)
    test = test.replace(
        responses=test.responses + np.random.default_rng(0).normal(size=(6, 2, 900))
    )
    a = estimate_irf(test, 200, n_averages=3).data
    b = estimate_irf(test.first(3), 200).data
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, estimate_irf(test, 200).data)


def _pom_bar():
    rod = Rod(POM_SUSTARIN_C, 0.3)
    return bar("S1", rod, 8, rayleigh=(20.0, 2e-7), support=foam_stiffness(rod, 10.0))


def test_reciprocity_from_impacts_at_both_ends():
    # simulate a symmetric FE rod, hit each end with different forces, identify each column
    rng = np.random.default_rng(13)
    n_rec, q = 1100, 1000
    # the rod rings longer than Q: simulate with the first Q samples (no truncation bias)
    true = newmark_irf(_pom_bar(), DT, q, "velocity", dofs=("S1:1", "S1:2"))
    columns = []
    for col, drive in enumerate(("S1:1", "S1:2")):
        f = hertz_forces(5, n_rec, rng)
        y = simulate(true.data[:, col], f, 1)
        y += 1e-5 * np.abs(y).max() * rng.standard_normal(y.shape)
        test = ImpactTest(f, y, FS, ("S1:1", "S1:2"), drive, "velocity")
        columns.append(estimate_irf(test, q))
    h = ImpulseResponse.from_columns(columns)
    assert h.outputs == h.inputs == ("S1:1", "S1:2")
    h12, h21 = h.entry("S1:1", "S1:2"), h.entry("S1:2", "S1:1")
    scale = np.abs(h21).max()
    assert np.abs(h12 - h21).max() < 0.01 * scale
    # the check has teeth: each estimate sits near the truth, not near zero
    np.testing.assert_allclose(h21, true.entry("S1:2", "S1:1"), atol=0.01 * scale)


def test_matrix_completed_by_symmetry_and_from_blocks(roundoff):
    true = newmark_irf(_pom_bar(), DT, 400, "velocity", dofs=("S1:1", "S1:2"))
    rng = np.random.default_rng(14)
    f = hertz_forces(3, 700, rng)
    test = ImpactTest(f, simulate(true.data[:, 0], f, 1), FS, ("S1:1", "S1:2"), "S1:1", "velocity")
    column = estimate_irf(test, 400)
    full = column.completed_by_symmetry({"S1:1": "S1:2", "S1:2": "S1:1"})
    bound = time_bound(f, 400)
    roundoff.check(rel_err(full.data[:, 0], true.data[:, 0]), bound, "measured column")
    # the completed column copies the measured one: exact where the truth is symmetric
    np.testing.assert_array_equal(full.data[:, 1], full.data[::-1, 0])
    # a column measured in two series (one rod end each) joins by from_blocks
    parts = [estimate_irf(test.select(outputs=[o]), 400) for o in ("S1:2", "S1:1")]
    joined = ImpulseResponse.from_blocks(parts).select(outputs=("S1:1", "S1:2"))
    roundoff.check(rel_err(joined.data, column.data), time_bound(f, 400, computations=2), "joined")
    with pytest.raises(ValueError, match="exactly 1"):
        ImpulseResponse.from_blocks([column, column])


# -- FRF and back-convolution ---------------------------------------------------------------


@pytest.mark.parametrize("estimator", ["H1", "H2", "Hv"])
def test_frf_estimators_agree_on_noise_free_data(estimator, roundoff):
    rng = np.random.default_rng(15)
    h = modal_irf(2000)
    f = hertz_forces(4, 4000, rng)
    test = make_test(f, simulate(h[None], f, 1), ("S1:1",))
    freqs, frf = estimate_frf(test, estimator=estimator, n_fft=8000)
    assert freqs.shape == (4001,) and freqs[-1] == FS / 2 and frf.shape == (1, 4001)
    # the record holds the whole response: Y/F is dt · DFT(h) · e^{-iω dt} (delay 1)
    ref = DT * np.fft.rfft(h, 8000) * np.exp(-2j * np.pi * freqs * DT)
    kappa, n = spectral_condition(f, 8000)
    roundoff.check(rel_err(frf[0], ref), roundoff_bound(kappa, n, computations=2))


def test_back_convolution_error_normalised_to_the_measured_maximum(roundoff):
    _, test = two_output_case(16)
    irf = estimate_irf(test, 300)
    exact = back_convolution(irf, test)
    assert isinstance(exact, BackConvolution)
    assert exact.predicted.shape == (4, 2, 301) and exact.n_steps == 301
    # noise-free: what is left is the estimate's round-off, convolved back
    bound = time_bound(test.forces, 300)
    roundoff.check(max(exact.summary.values()), bound, "noise-free")
    # a known IRF error: δ at sample 10 of output 1 adds dt · δ · f[k - 11]
    bad = irf.data.copy()
    bad[0, 0, 10] += 1.0 / DT
    res = back_convolution(irf.replace(data=bad), test, n_steps=200)
    expect = np.abs(test.forces).max(axis=1) / np.abs(test.responses[:, 0, :200]).max(axis=1)
    roundoff.check(rel_err(res.peak_error[:, 0], expect), bound, "a known IRF error")
    roundoff.check(res.peak_error[:, 1].max(), bound, "the output without it")
    assert set(res.summary) == {"S1:1", "S1:2"}
    with pytest.raises(ValueError, match="n_steps=400"):
        back_convolution(irf, test, n_steps=400)


# -- bad input ------------------------------------------------------------------------------


def test_bad_inputs_name_the_value():
    _, test = two_output_case(17)
    f, y = np.array(test.forces), np.array(test.responses)
    bad = y.copy()
    bad[1, 0, 5] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        make_test(f, bad)
    with pytest.raises(ValueError, match="3 impact"):
        make_test(f, y[:3])
    with pytest.raises(ValueError, match="has 1 label"):
        make_test(f, y, outputs=("S1:1",))
    zero = f.copy()
    zero[2] = 0.0
    with pytest.raises(ValueError, match=r"impact\(s\) \[2\] is zero"):
        estimate_irf(make_test(zero, y), 100)
    with pytest.raises(ValueError, match="zero everywhere"):
        estimate_irf(make_test(zero, y), 100, method="frequency")
    noisy = f + 1e-3 * np.random.default_rng(0).standard_normal(f.shape)
    with pytest.raises(ValueError, match="force_window"):
        estimate_irf(make_test(noisy, y), 100)
    m = int(force_lengths(f).max())
    with pytest.raises(ValueError, match=f"too short for n_samples=900.*= {900 + m}"):
        estimate_irf(test, 900)
    with pytest.raises(ValueError, match="too short"):
        estimate_irf(test, 900, form="truncated")
    for kw, text in [
        ({"method": "wavelet"}, "method='wavelet'"),
        ({"form": "square"}, "form='square'"),
        ({"delay": 2}, "delay=2"),
        ({"index": "paper"}, "index='paper'"),
        ({"regularization": -1.0}, "regularization=-1.0"),
        ({"method": "frequency", "form": "truncated"}, "form='truncated'"),
        ({"method": "frequency", "index": "paper", "delay": 0}, "delay=0"),
        ({"n_averages": 9}, "n=9"),
    ]:
        with pytest.raises(ValueError, match=text.replace("(", r"\(")):
            estimate_irf(test, 100, **kw)
    with pytest.raises(ValueError, match=r"n_samples=2\.5"):
        estimate_irf(test, 2.5)
    with pytest.raises(ValueError, match="estimator='H3'"):
        estimate_frf(test, estimator="H3")
