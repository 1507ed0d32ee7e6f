"""Scoring on constructed signals whose peaks, divergence and coupling are known."""

import numpy as np
import pytest

from pyibs import metrics as m

from tolerance import formula_bound, rel_err, score_margin

DT = 1e-5
N = 400  # 4 ms window
T_RETURN = 0.5e-3  # peak spacing of the constructed "assembled structure", s
TOL = m.time_tolerance(T_RETURN, DT)


def pulse_train(n=N, heights=None, shift=0.0, width=2.5e-5):
    """Alternating Gaussian pulses, one every T_RETURN/2 from 0.2 ms: known extrema."""
    t = np.arange(n) * DT
    centres = 0.2e-3 + np.arange(8) * T_RETURN / 2
    heights = np.ones(8) if heights is None else np.asarray(heights, float)
    y = np.zeros(n)
    for k, (c, h) in enumerate(zip(centres, heights, strict=True)):
        y += (-1) ** k * h * np.exp(-0.5 * ((t - c - shift) / width) ** 2)
    return y


#: Round-off of a constructed pulse train: 8 Gaussians of 6 roundings each (exp and the
#: quotient differ in the last bits between SIMD kernels), made on two machines.
SIGNAL_BOUND = formula_bound(8 * 6, computations=2)


def holds_anywhere(roundoff, reference, prediction, **kw):
    """The count asserted after this is no knife edge: every comparison of the score lies
    farther from its threshold than the signals' round-off (tests/tolerance.py)."""
    margin = score_margin(reference, prediction, DT, time_tol=TOL, **kw)
    roundoff.margin(margin, SIGNAL_BOUND, "score")


def force(n=N, peak=100.0):
    f = np.zeros(n)
    f[:10] = peak * np.sin(np.pi * (np.arange(10) + 0.5) / 10)
    return f


def coupled_lambda(n=N):
    return 0.8 * force(n)  # a transmitted interface force of the same order as applied


def test_reference_peaks_are_the_constructed_pulses():
    ref = pulse_train()
    ext = m.find_extrema(ref, m.PEAK_PROMINENCE * np.ptp(ref))
    assert len(ext) == 8
    expected = np.round((0.2e-3 + np.arange(8) * T_RETURN / 2) / DT).astype(int)
    np.testing.assert_array_equal(ext.indices, expected)
    np.testing.assert_array_equal(ext.kinds, [1, -1] * 4)


def test_exact_prediction_predicts_every_peak(roundoff):
    ref = pulse_train()
    kw = {"interface_force": coupled_lambda(), "applied_force": force()}
    s = m.score(ref, ref, DT, time_tol=TOL, **kw)
    holds_anywhere(roundoff, ref, ref, **kw)
    assert (s.outcome, s.peaks, s.peaks_15, s.n_reference_peaks) == ("peaks", 8, 8, 8)
    assert not s.initial_peak_wrong
    assert s.error_rms == 0 and s.error_max == 0
    assert s.symbol == "✓✓✓✓+"


def test_amplitude_tolerance_ends_the_count_at_the_first_miss(roundoff):
    ref = pulse_train()
    heights = np.ones(8)
    heights[2] = 1.12  # 12 % off: outside ±10 %, inside ±15 %
    heights[5] = 1.3  # outside both
    s = m.score(ref, pulse_train(heights=heights), DT, time_tol=TOL)
    holds_anywhere(roundoff, ref, pulse_train(heights=heights))
    assert s.peaks == 2
    assert s.peaks_15 == 5
    assert s.matched == (True, True, False, True, True, False, True, True)


def test_time_tolerance_is_enforced(roundoff):
    ref = pulse_train()
    late = pulse_train(shift=2 * TOL)
    s = m.score(ref, late, DT, time_tol=TOL)
    assert (s.outcome, s.peaks) == ("none", 0)
    assert s.initial_peak_wrong
    assert s.symbol == "O¹"
    near = m.score(ref, pulse_train(shift=0.5 * TOL), DT, time_tol=TOL)
    assert near.peaks == 8
    holds_anywhere(roundoff, ref, pulse_train(shift=0.5 * TOL))


def test_divergence_before_the_first_peak_is_unstable():
    ref = pulse_train()
    t = np.arange(N) * DT
    pred = ref + 1e-3 * np.exp(t / 1.5e-5) * np.sin(2 * np.pi * 2e4 * t)
    s = m.score(ref, pred, DT, time_tol=TOL)
    assert s.outcome == "unstable"
    assert s.diverged_at is not None and s.diverged_at < 0.2e-3
    assert s.symbol == "∞"


def test_a_stopped_coupling_before_the_first_peak_is_unstable():
    ref = pulse_train()
    pred = ref.copy()
    pred[5:] = 0.0
    assert m.score(ref, pred, DT, time_tol=TOL, n_valid=5).outcome == "unstable"


def test_later_divergence_only_ends_the_count(roundoff):
    ref = pulse_train()
    t = np.arange(N) * DT
    onset = 0.2e-3 + 3.5 * T_RETURN / 2  # between the 4th and 5th peak
    pred = ref + np.where(t > onset, 1e-3 * np.exp((t - onset) / 1e-5), 0.0)
    s = m.score(ref, pred, DT, time_tol=TOL)
    assert (s.outcome, s.peaks) == ("peaks", 4)
    holds_anywhere(roundoff, ref, pred)
    assert s.diverged_at == pytest.approx(onset, abs=0.2e-3)


def test_interface_force_far_below_the_applied_force_is_a_coupling_issue():
    ref = pulse_train()
    s = m.score(ref, ref, DT, time_tol=TOL, interface_force=0.01 * force(), applied_force=force())
    assert s.outcome == "coupling" and s.coupling_rule == "interface force"
    assert s.force_ratio == pytest.approx(0.01)
    assert s.symbol == "×"


def test_a_response_that_stays_the_unassembled_part_is_a_coupling_issue():
    # the unassembled short part returns its wave twice as often
    t = np.arange(N) * DT
    ref = pulse_train()
    part = np.sin(2 * np.pi * t / (T_RETURN / 2)) * np.exp(-t / 2e-3)
    s = m.score(
        ref,
        part,
        DT,
        time_tol=TOL,
        interface_force=coupled_lambda(),
        applied_force=force(),
        uncoupled=part,
    )
    assert s.outcome == "coupling" and s.coupling_rule == "unassembled response"
    # the same prediction without the unassembled response to compare with is scored
    assert m.score(ref, part, DT, time_tol=TOL).outcome in ("none", "peaks")


def test_wrong_initial_peak_is_flagged(roundoff):
    heights = np.ones(8)
    heights[0] = 1.6
    s = m.score(pulse_train(), pulse_train(heights=heights), DT, time_tol=TOL)
    assert s.initial_peak_wrong and s.peaks == 0 and s.outcome == "none"
    # the same sampled pulse scaled by 1.6 (neighbours' tails are e^{-50} below): the
    # peaks' ratio minus one, a few roundings on each side
    roundoff.close(s.initial_peak_error, 0.6, formula_bound(8, computations=2))


def staircase(step_scale=1.0, n=N):
    """Driving-point displacement of a free rod: a step at every wave return."""
    t = np.arange(n) * DT
    y = np.zeros(n)
    for k in range(7):
        h = (1.0 if k == 0 else 2.0) * (step_scale if k >= 3 else 1.0)
        y += h * 0.5 * (1 + np.tanh((t - 0.1e-3 - k * T_RETURN) / 2e-5))
    return y


def test_displacement_staircase_is_scored_on_its_steps():
    ref = staircase()
    assert len(m.find_extrema(ref, m.PEAK_PROMINENCE * ref.max())) == 0
    s = m.score(ref, ref, DT, time_tol=TOL, quantity="displacement")
    assert s.n_reference_peaks >= 6 and s.peaks == s.n_reference_peaks
    wrong = m.score(ref, staircase(1.3), DT, time_tol=TOL, quantity="displacement")
    assert 0 < wrong.peaks < s.peaks


def test_errors_and_tolerance_helpers():
    ref = np.array([0.0, 1.0, -2.0, 1.0])
    assert m.rms_error(ref, ref) == 0
    assert m.rms_error(2 * ref, ref) == pytest.approx(1.0)
    assert m.max_error(ref + 0.2, ref) == pytest.approx(0.1)
    assert m.time_tolerance(1e-3, 1e-5) == pytest.approx(1e-4)
    assert m.time_tolerance(1e-4, 1e-5) == pytest.approx(2e-5)
    assert m.symbol("peaks", 2, True) == "✓✓¹"
    assert m.symbol("unstable", 0, True) == "∞"


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"quantity": "jerk"}, "quantity"),
        ({"time_tol": -1.0}, "time_tol"),
    ],
)
def test_bad_arguments_name_themselves(kwargs, match):
    ref = pulse_train()
    opts = {"time_tol": TOL} | kwargs
    with pytest.raises(ValueError, match=match):
        m.score(ref, ref, DT, **opts)


def test_zero_reference_and_shape_mismatch_are_refused():
    with pytest.raises(ValueError, match="reference is zero"):
        m.score(np.zeros(10), np.zeros(10), DT, time_tol=TOL)
    with pytest.raises(ValueError, match="shape"):
        m.score(np.ones(10), np.ones(9), DT, time_tol=TOL)


def test_rests_near_zero_are_not_peaks():
    """Driving-point velocity: one pulse per wave return, rest (≈ 0 with ripple) between."""
    t = np.arange(N) * DT
    ref = sum(
        h * np.exp(-0.5 * ((t - c) / 3e-5) ** 2)
        for h, c in zip([0.5, 1, 1, 1, 1, 1, 1], 0.1e-3 + np.arange(7) * T_RETURN / 2, strict=True)
    )
    ref = ref + 0.01 * np.sin(2 * np.pi * 4e4 * t)  # ripple on the rests, 1 % of the pulses
    s = m.score(ref, ref, DT, time_tol=TOL, quantity="velocity")
    assert s.n_reference_peaks == 7 and s.peaks == 7
    # a small ripple next to a predicted peak does not stand in for it
    pred = ref + 0.03 * np.sin(2 * np.pi * 1.5e5 * t)
    assert m.score(ref, pred, DT, time_tol=TOL, quantity="velocity").peaks == 7


def test_rigid_body_motion_is_exact_for_a_held_force(roundoff):
    f = np.full(50, 3.0)
    x = m.rigid_body_motion(f, 2.0, DT, 50)
    t = np.arange(50) * DT
    # running sums of 50 terms of one sign, twice, against a closed formula
    bound = formula_bound(2 * 50, computations=2)
    roundoff.check(rel_err(x, 3.0 * t**2 / (2 * 2.0)), bound, "displacement")
    v = m.rigid_body_motion(f, 2.0, DT, 50, "velocity")
    roundoff.check(rel_err(v, 1.5 * t), bound, "velocity")
    with pytest.raises(ValueError, match="mass"):
        m.rigid_body_motion(f, 0.0, DT, 50)
    with pytest.raises(ValueError, match="quantity"):
        m.rigid_body_motion(f, 2.0, DT, 50, "acceleration")


def test_long_pulse_displacement_is_scored_in_the_elastic_frame():
    """A free aluminium rod struck by a 0.8 ms pulse (the vinyl tip): the driving-point
    displacement rises without interior extrema, and its straight line leaves at most
    one; about the rigid-body motion every wave return is a feature."""
    from pyibs import convolve
    from pyibs.models import EN_AW_7075, Rod, bar, newmark_irf

    rod = Rod(EN_AW_7075, 0.9)
    dt, n = 1.0 / 102_400, 205  # the study's 2 ms window
    irf = newmark_irf(bar("S0", rod, 90), dt, n + 1, "displacement")
    k = np.arange(n)
    width = round(0.8e-3 / dt)
    f = 300.0 * np.sin(np.pi * np.clip(k / width, 0, 1)) ** 1.5
    y = convolve(irf, {"S0:1": f}, n)["S0:1"]
    rigid = m.rigid_body_motion(f, rod.mass, dt, n)
    tol = m.time_tolerance(2 * rod.length / rod.material.c, dt)
    linear = m.score(y, y, dt, time_tol=tol, quantity="displacement")
    assert linear.n_reference_peaks <= 1
    s = m.score(y, y, dt, time_tol=tol, quantity="displacement", rigid_body=rigid)
    assert s.n_reference_peaks >= 5 and s.peaks == s.n_reference_peaks
    # values are compared in the original frame: the rigid-body motion alone has no
    # features, and a 25 % lighter assembly drifts out of the tolerance
    alone = m.score(y, rigid, dt, time_tol=tol, quantity="displacement", rigid_body=rigid)
    assert alone.peaks == 0
    light = m.score(y, y + 0.25 * rigid, dt, time_tol=tol, quantity="displacement",
                    rigid_body=rigid)  # fmt: skip
    assert light.peaks < s.peaks
    with pytest.raises(ValueError, match="rigid_body"):
        m.score(y, y, dt, time_tol=tol, quantity="displacement", rigid_body=rigid[:-1])


def test_a_count_on_a_knife_edge_is_caught():
    """The margin check fails where the count could flip: a peak 10 % off, exactly at the
    tolerance, is counted or not by the last bit of its amplitude."""
    ref = pulse_train()
    heights = np.ones(8)
    heights[2] = 1.1
    assert score_margin(ref, pulse_train(heights=heights), DT, time_tol=TOL) < SIGNAL_BOUND


# -- the paper's count -------------------------------------------------------------------
def ringing_returns(n=N, lag=0.0, heights=None, ring=0.6):
    """Unipolar pulses, one per T_RETURN from 0.3 ms, each carrying a ringing of ``ring``
    of its height at 1/(0.12 T_RETURN): several same-sign extrema inside the time
    tolerance of every peak, the largest at the pulse's centre."""
    t = np.arange(n) * DT
    heights = np.ones(8) if heights is None else np.asarray(heights, float)
    y = np.zeros(n)
    for k, h in enumerate(heights):
        c = 0.3e-3 + k * T_RETURN + lag
        y += (
            h
            * np.exp(-0.5 * ((t - c) / 3e-5) ** 2)
            * (1 + ring * np.cos(2 * np.pi * (t - c) / (0.12 * T_RETURN)))
        )
    return y


def test_paper_peaks_are_one_per_return():
    ref = ringing_returns()
    peaks = m.paper_peaks(ref, DT, T_RETURN)
    expected = np.round((0.3e-3 + np.arange(8) * T_RETURN) / DT).astype(int)
    window_returns = N * DT / T_RETURN  # 8 returns in the 4 ms window
    assert len(peaks) == window_returns
    np.testing.assert_array_equal(peaks.indices, expected[: len(peaks)])
    assert set(peaks.kinds) == {1}
    # the raw rule counts the ringing's extrema too
    assert len(m.find_extrema(ref, m.PEAK_PROMINENCE * np.ptp(ref))) > 3 * len(peaks)


def test_paper_score_cannot_pick_a_neighbour():
    """A same-sign extremum 30 % above the peak, three samples after it (inside the time
    tolerance): the raw rule's most extreme candidate is that neighbour and misses every
    peak; the nearest one is the peak itself. Against itself every peak is matched."""
    ref = ringing_returns()
    same = m.paper_score(ref, ref, DT, t_return=T_RETURN)
    assert same.peaks == same.n_reference_peaks == 8 and not same.initial_peak_wrong
    assert all(lag == 0 for lag in same.time_lags)
    pred = ref.copy()
    for i in same.reference_peak_times:
        k = round(i / DT) + 3
        pred[k] = 1.3 * ref[k - 3]
    assert TOL / DT >= 3
    assert m.paper_score(ref, pred, DT, t_return=T_RETURN).peaks == 8
    assert m.score(ref, pred, DT, time_tol=TOL).peaks == 0


def test_paper_count_runs_from_the_second_peak_when_the_first_is_wrong():
    """5 % low everywhere, the first peak 30 % low: counted from the second (the paper's ✓¹)."""
    ref = ringing_returns()
    pred = 0.95 * ref
    pred[: round(0.45e-3 / DT)] *= 0.7
    s = m.paper_score(ref, pred, DT, t_return=T_RETURN)
    assert s.initial_peak_wrong and s.matched[0] is False
    assert s.peaks == 7 and s.n_matched == 7


def test_paper_score_time_tolerance_and_divergence():
    ref = ringing_returns(ring=0.0)
    late = ringing_returns(ring=0.0, lag=2 * TOL)  # beyond the time tolerance
    assert m.paper_score(ref, late, DT, t_return=T_RETURN).n_matched == 0
    near = ringing_returns(ring=0.0, lag=0.5 * TOL)
    assert m.paper_score(ref, near, DT, t_return=T_RETURN).peaks == 8
    bad = ref.copy()
    bad[round(2.05e-3 / DT) :] = 1e3  # diverges after the fourth peak
    s = m.paper_score(ref, bad, DT, t_return=T_RETURN)
    assert s.peaks == 4 and s.matched[4:] == (False,) * 4
    # a coupling stopped by its guard at 1 ms: the peaks at 0.3 and 0.8 ms count
    assert m.paper_score(ref, ref, DT, t_return=T_RETURN, n_valid=100).peaks == 2


def test_paper_score_refuses_bad_arguments():
    ref = ringing_returns()
    with pytest.raises(ValueError, match="t_return"):
        m.paper_score(ref, ref, DT, t_return=-1.0)
    with pytest.raises(ValueError, match="quantity"):
        m.paper_peaks(ref, DT, T_RETURN, quantity="strain")
    with pytest.raises(ValueError, match="shape"):
        m.paper_score(ref, ref[:-1], DT, t_return=T_RETURN)
