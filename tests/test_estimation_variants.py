"""IRF estimator variants: Tikhonov with GCV / L-curve, total least squares, exponential window.

Truth by construction: known modal IRFs, Hertz-like forces, exact discrete responses,
seeded noise.
"""

import numpy as np
import pytest
from tests.test_estimation import (
    DT,
    frequency_bound,
    hertz_forces,
    make_test,
    modal_irf,
    simulate,
    time_bound,
)

from pyibs import choose_regularization, estimate_irf
from pyibs.estimation import (
    deconvolve_arrays,
    force_lengths,
    normal_equations,
    tls_deconvolve_arrays,
)
from pyibs.regularization import ALPHAS, choose_alpha, residual_norms

from tolerance import normal_solve_float32, rel_err


def rel_error(estimate, truth):
    return np.linalg.norm(estimate - truth, axis=-1) / np.linalg.norm(truth, axis=-1)


@pytest.fixture(scope="module")
def noisy_case():
    rng = np.random.default_rng(1)
    n_rec, q = 1200, 600
    h = np.stack([modal_irf(q), 0.5 * modal_irf(q)])
    f = hertz_forces(10, n_rec, rng)
    y = simulate(h, f, 1)
    return h, f, y, rng


@pytest.mark.parametrize("noise", [1e-3, 1e-2])
def test_gcv_lies_near_the_error_optimal_alpha(noisy_case, noise):
    h, f, y, _ = noisy_case
    q = h.shape[1]
    yn = y + noise * np.abs(y).max() * np.random.default_rng(7).standard_normal(y.shape)
    errors = np.array([rel_error(deconvolve_arrays(f, yn, q, dt=DT, regularization=a), h)
                       for a in ALPHAS])  # fmt: skip
    best = errors.min(axis=0)
    choice = choose_regularization(make_test(f, yn), q)
    assert choice.rule == "gcv" and choice.trace == "exact"
    # the GCV weight is within a factor 10 of the error-optimal one (grid: 5 per decade)
    ratio = choice.alpha / ALPHAS[errors.argmin(axis=0)]
    assert np.all((ratio > 0.1) & (ratio < 10)), ratio
    gcv = estimate_irf(make_test(f, yn), q, regularization="gcv").data[:, 0]
    e_gcv, e_zero = (
        rel_error(gcv, h),
        errors[0] * 0 + rel_error(deconvolve_arrays(f, yn, q, dt=DT), h),
    )
    assert np.all(e_gcv <= 1.5 * best)
    assert np.all(e_gcv < 0.6 * e_zero)


def test_gcv_hutchinson_is_seeded_and_agrees_with_the_exact_trace(noisy_case):
    h, f, y, _ = noisy_case
    q = h.shape[1]
    yn = y + 1e-2 * np.abs(y).max() * np.random.default_rng(8).standard_normal(y.shape)
    ab, rhs = normal_equations(f, yn, q)
    yy, n = residual_norms(yn, force_lengths(f), q, "full", 1)
    _, exact = choose_alpha(ab, rhs, yy, n, trace="exact")
    x_h, hutch = choose_alpha(ab, rhs, yy, n, trace="hutchinson", seed=3)
    x_h2, hutch2 = choose_alpha(ab, rhs, yy, n, trace="hutchinson", seed=3)
    np.testing.assert_array_equal(x_h, x_h2)
    np.testing.assert_array_equal(hutch.criterion, hutch2.criterion)
    assert hutch.trace == "hutchinson"
    # within one grid step (a factor 1.58) of the exact trace's choice
    steps = np.searchsorted(ALPHAS, hutch.alpha) - np.searchsorted(ALPHAS, exact.alpha)
    assert np.all(np.abs(steps) <= 1)


def test_lcurve_chooses_an_interior_alpha_that_helps(noisy_case):
    h, f, y, _ = noisy_case
    q = h.shape[1]
    yn = y + 1e-2 * np.abs(y).max() * np.random.default_rng(9).standard_normal(y.shape)
    test = make_test(f, yn)
    choice = choose_regularization(test, q, rule="lcurve")
    assert np.all((choice.alpha > ALPHAS[0]) & (choice.alpha < ALPHAS[-1]))
    est = estimate_irf(test, q, regularization="lcurve").data[:, 0]
    # the L-curve is the cruder rule (it may stop at a small α for some outputs)
    e_zero = rel_error(deconvolve_arrays(f, yn, q, dt=DT), h)
    assert rel_error(est, h).mean() < 0.5 * e_zero.mean()
    assert np.all(rel_error(est, h) <= e_zero * (1 + 1e-6))


def test_no_regularization_keeps_exact_recovery(noisy_case, roundoff):
    h, f, y, _ = noisy_case
    q = h.shape[1]
    est = estimate_irf(make_test(f, y), q, regularization=None)
    roundoff.check(rel_err(est.data[:, 0], h), time_bound(f, q))
    with pytest.raises(ValueError, match="regularization='aic'"):
        estimate_irf(make_test(f, y), q, regularization="aic")
    with pytest.raises(ValueError, match="method='time' only"):
        estimate_irf(make_test(f, y), q, method="frequency", regularization="gcv")


def force_noise_case(seed, sigma_f_rel=1e-2, sigma_y_rel=1e-5, n_impacts=40):
    rng = np.random.default_rng(seed)
    n_rec, q = 1000, 400
    h = np.stack([modal_irf(q), 0.5 * modal_irf(q)])
    f = hertz_forces(n_impacts, n_rec, np.random.default_rng(2))
    y = simulate(h, f, 1)
    m = force_lengths(f)
    sf, sy = sigma_f_rel * np.abs(f).max(), sigma_y_rel * np.abs(y).max()
    pulse = np.arange(n_rec) < m[:, None]
    fn = f + np.where(pulse, sf * rng.standard_normal(f.shape), 0.0)
    return h, f, y, fn, y + sy * rng.standard_normal(y.shape), sy / sf


def test_tls_reduces_the_force_noise_bias_of_least_squares():
    ls, tls = [], []
    for seed in range(3):
        h, _, _, fn, yn, ratio = force_noise_case(10 + seed)
        q = h.shape[1]
        ls.append(rel_error(deconvolve_arrays(fn, yn, q, dt=DT), h))
        est = estimate_irf(make_test(fn, yn), q, estimator="tls", noise_ratio=ratio)
        tls.append(rel_error(est.data[:, 0], h))
    # least squares shrinks the IRF where the force spectrum is weak (≈ 1.3 % error);
    # TLS removes that bias (≈ 0.8 %)
    assert np.mean(tls) < 0.75 * np.mean(ls)


@pytest.mark.parametrize("form", ["full", "truncated"])
def test_tls_without_noise_is_least_squares(form, roundoff):
    h, f, y, *_ = force_noise_case(0)
    q = h.shape[1]
    ls = deconvolve_arrays(f, y, q, dt=DT, form=form)
    tls = tls_deconvolve_arrays(f, y, q, [1.0, 2.0], dt=DT, form=form)
    bound = time_bound(f, q, form=form, computations=2)
    roundoff.check(rel_err(tls, ls), bound)
    # without noise TLS solves the least-squares normal equations: the same float32 check
    low = normal_solve_float32(f, y, q, form=form, dt=DT)
    roundoff.fails_in_float32(rel_err(low, ls), bound)
    with pytest.raises(ValueError, match="noise_ratio"):
        estimate_irf(make_test(f, y), q, estimator="tls")
    with pytest.raises(ValueError, match="noise_ratio"):
        tls_deconvolve_arrays(f, y, q, -1.0)


def test_exponential_window_is_undone_exactly(roundoff):
    rng = np.random.default_rng(4)
    q = 300
    tau = q * DT / 4
    h = np.stack([modal_irf(q), -modal_irf(q)])
    f = hertz_forces(4, 700, rng)
    # the windowed problem is the plain one with forces × e^{−t/τ}; undoing the window
    # multiplies the estimate's errors by up to e^{Q dt/τ} at its last sample
    windowed = f * np.exp(-np.arange(f.shape[1]) * DT / tau)
    growth = np.exp(q * DT / tau)
    for delay in (0, 1):
        test = make_test(f, simulate(h, f, delay))
        for kw in ({"form": "truncated"}, {"form": "full"}, {"method": "frequency"}):
            plain = estimate_irf(test, q, delay=delay, **kw).data
            win = estimate_irf(test, q, delay=delay, exponential_window=tau, **kw).data
            if "method" in kw:
                bound = growth * frequency_bound(windowed, computations=2)
            else:
                bound = growth * time_bound(
                    windowed, q, form=kw["form"], delay=delay, computations=2
                )
            roundoff.check(rel_err(win, plain), bound, f"delay {delay} {kw}")
    paper = estimate_irf(test, q, method="frequency", index="paper")
    paper_w = estimate_irf(test, q, method="frequency", index="paper", exponential_window=tau)
    bound = growth * frequency_bound(windowed, computations=2)
    roundoff.check(rel_err(paper_w.data, paper.data), bound, "paper index")


def test_exponential_window_cuts_the_truncation_bias_of_the_full_form():
    # the true IRF (4000 samples) is far longer than Q = 300: the full form's rows beyond
    # Q see the missing tail. The window shrinks that tail by a^Q (e^-15 here) and the
    # bias of all but the last samples with it
    rng = np.random.default_rng(3)
    q, n_true = 300, 4000
    h = np.stack([modal_irf(n_true), 0.5 * modal_irf(n_true)])
    f = hertz_forces(5, 600, rng)
    test = make_test(f, simulate(h, f, 1))
    keep = q - 30
    plain = estimate_irf(test, q).data[:, 0, :keep]
    win = estimate_irf(test, q, exponential_window=20 * DT).data[:, 0, :keep]
    e_plain, e_win = rel_error(plain, h[:, :keep]), rel_error(win, h[:, :keep])
    assert np.all(e_win < 0.1 * e_plain), (e_win, e_plain)
