"""Hybrid couplings: numerical parts matched to experimental IRFs, free responses."""

import numpy as np
import pytest

from pyibs import Contact, CubicSpring, ImpactTest, ImpulseResponse, Joint, couple, estimate_irf
from pyibs.models import (
    EN_AW_7075,
    FEModel,
    Rod,
    bar,
    check_compatible,
    newmark_free_response,
    newmark_irf,
    newmark_nonlinear,
    numerical_part,
)
from pyibs.models.newmark import newmark_run

from conftest import DT, hertz_pulse
from tolerance import (
    U,
    free_response_ld,
    newmark_condition,
    newmark_irf_ld,
    nonlinear_bounds,
    rel_err,
    roundoff_bound,
)

#: both iterations converged to rounding (as in tests/test_nonlinear.py)
TOLERANCE = 100 * U


def _two_masses():
    k = 1e8
    K = np.array([[k, -k], [-k, 2 * k]])
    return FEModel(np.eye(2), 1e-6 * K, K, ("A", "B"))


@pytest.mark.parametrize("quantity", ["displacement", "velocity"])
def test_numerical_part_has_the_timing_of_an_estimated_irf(quantity):
    """Records of a slow 2-DOF model, integrated on a 16× finer grid and sampled at dt,
    give estimated IRFs whose timing numerical_part reproduces: delay 0 the Newmark
    samples, delay 1 one sample later; the other alignment is several times worse."""
    model, r, n = _two_masses(), 16, 400
    t = np.arange(n * r) * DT / r
    f = np.where(t < 3e-4, np.sin(np.pi * (t + DT / 2) / (3e-4 + DT)) ** 2, 0.0) * 100.0
    f[0] = 0.0
    loads = np.zeros((2, 1, n * r))
    loads[0, 0] = f
    y = newmark_run(model, loads, DT / r)[quantity][:, 0, r::r]
    test = ImpactTest(
        forces=f[r::r][None], responses=y[None], fs=1 / DT, outputs=("A", "B"), input="A",
        quantity=quantity,
    )  # fmt: skip
    for delay in (0, 1):
        est = estimate_irf(test, 250, delay=delay, form="truncated")
        like = ImpulseResponse(np.zeros((2, 2, 250)), DT, ("A", "B"), ("A", "B"), quantity, delay)
        part = numerical_part(model, like, dofs=("A", "B"))
        assert part.delay == delay and part.n_samples == 250 and part.quantity == quantity
        other = numerical_part(model, like, dofs=("A", "B"), timing="newmark").data
        if delay == 0:
            other = newmark_irf(model, DT, 251, quantity, ("A", "B")).data[:, :, 1:]
            np.testing.assert_array_equal(
                numerical_part(model, like, ("A", "B"), timing="newmark").data, part.data
            )
        good = rel_err(est.data[1, 0, 5:200], part.data[1, 0, 5:200])
        bad = rel_err(est.data[1, 0, 5:200], other[1, 0, 5:200])
        assert good < 0.05 and bad > 4 * good


def test_check_compatible_names_the_difference(rods):
    a = newmark_irf(rods[0], DT, 50, "velocity")
    check_compatible([a, numerical_part(rods[1], a)])
    with pytest.raises(ValueError, match=r"parts\[1\] has dt=.*numerical_part"):
        check_compatible([a, newmark_irf(rods[1], 2 * DT, 50, "velocity")])
    with pytest.raises(ValueError, match=r"quantity='acceleration'"):
        check_compatible([a, newmark_irf(rods[1], DT, 50, "acceleration")])
    with pytest.raises(ValueError, match=r"delay=0"):
        check_compatible([a, a.replace(delay=0, outputs=("x", "y"), inputs=("x", "y"))])
    with pytest.raises(ValueError, match="like must be an ImpulseResponse"):
        numerical_part(rods[0], "irf")


def test_experimental_and_numerical_parts_in_one_coupling(rods, roundoff):
    """An 'experimental' delay-0 IRF (here: measured without noise, i.e. the model's own
    samples as data) and a numerical part built to match it, joined by a cubic spring,
    equal the non-linear Newmark integration in the delay-0 timing."""
    s1, s2 = rods
    n = 700
    experimental = ImpulseResponse(
        numerical_part(s1, newmark_irf(s1, DT, n, "velocity").replace(delay=0)).data,
        DT, ("S1:1", "S1:2"), ("S1:1", "S1:2"), "velocity", delay=0,
    )  # fmt: skip
    numerical = numerical_part(s2, like=experimental)
    law = CubicSpring(2e7, 3e18)
    force = {"S1:1": hertz_pulse(n, 18)}
    interface = [("S1:2", "S2:1", law)]
    parts = [experimental, numerical]
    result = couple(parts, interface, force, law_tolerance=TOLERANCE)
    reference = newmark_nonlinear(rods, interface, force, DT, n, delay=0, tolerance=TOLERANCE)
    # the parts are float64 Newmark runs: their own error against extended precision is
    # an input error of the coupling, which carries it like its rounding
    exact = [newmark_irf_ld(r, DT, n + 1, "velocity").data[:, :, :n] for r in rods]
    eps = max(rel_err(p.data, e) for p, e in zip(parts, exact, strict=True))
    bounds = nonlinear_bounds(
        rods, parts, interface, force, result, reference, "velocity",
        law_tolerance=TOLERANCE + eps, newton_tolerance=TOLERANCE,
    )  # fmt: skip
    for lab in ("S1:1", "S2:2"):
        err = rel_err(result.responses[lab], reference.velocity[lab])
        roundoff.check(err, bounds[lab], lab)


@pytest.mark.parametrize("quantity", ["displacement", "velocity", "acceleration"])
def test_free_response_of_a_moving_rod_through_a_linear_joint(rods, quantity, roundoff):
    """A rod already moving (v0) pulls a rod at rest through a spring: the linear
    coupling with its free response equals the assembled Newmark from the same initial
    conditions (exact while the element force vanishes at the initial state, as the IRF
    form has no force at sample 0: a dashpot would carry −c v0 at t = 0)."""
    s2 = rods[1]
    n, v0 = 600, 0.3
    joint = Joint(stiffness=2e7)
    parts = [newmark_irf_ld(r, DT, n, quantity) for r in rods]
    free = free_response_ld(s2, DT, n + 1, quantity, v0=-v0)
    gaps = [[0.0, v0]] if quantity == "acceleration" else None  # y_S1:2 − y_S2:1 at t = 0
    result = couple(
        parts,
        [("S1:2", "S2:1", joint)],
        {},
        free_responses={k: free[k] for k in ("S2:1", "S2:2")},
        initial_gaps=gaps,
    )
    reference = newmark_nonlinear(
        rods, [("S1:2", "S2:1", joint)], {}, DT, n, initial=[None, (0.0, -v0)]
    )
    v_start = np.r_[np.zeros(rods[0].n_coords), np.full(s2.n_coords, -v0)]
    bounds = nonlinear_bounds(
        rods, parts, [("S1:2", "S2:1", joint)], {}, result, reference, quantity,
        free_responses=free, v0=v_start, law_tolerance=0.0, newton_tolerance=0.0,
    )  # fmt: skip
    for lab in ("S1:1", "S2:2"):
        err = rel_err(result.responses[lab], reference.response(quantity)[lab])
        roundoff.check(err, bounds[lab], lab)
    # the free response itself: the library's float64 run against extended precision
    lib = newmark_free_response(s2, DT, n + 1, quantity, v0=-v0)
    loads = np.zeros((len(s2.labels), n + 1))
    kappa = newmark_condition(s2, loads, DT, quantity, v0=-v0)
    low = free_response_ld(s2, DT, n + 1, quantity, v0=-v0, dtype=np.float32)
    worst32 = 0.0
    for lab in ("S2:1", "S2:2"):
        bound = roundoff_bound(kappa[lab], n)
        roundoff.check(rel_err(lib[lab], free[lab]), bound, f"free {lab}")
        worst32 = max(worst32, rel_err(low[lab], free[lab]) / bound)
    roundoff.fails_in_float32(worst32, 1.0, "free response")
    assert np.abs(result.responses["S1:1"]).max() > 1e-3 * np.abs(free["S2:2"]).max()


def test_free_response_translates_rigidly(roundoff):
    model = bar("R", Rod(EN_AW_7075, 0.2), 4)
    free = newmark_free_response(model, DT, 20, "displacement", v0=0.5)
    kappa = newmark_condition(model, np.zeros((len(model.labels), 20)), DT, "displacement", v0=0.5)
    truth = 0.5 * DT * np.arange(20)
    roundoff.check(rel_err(free["R:1"], truth), roundoff_bound(kappa["R:1"], 20))
    vel = newmark_free_response(model, DT, 5, "velocity", v0=0.5, d0=0.0)
    loads = np.zeros((len(model.labels), 5))
    kappa = newmark_condition(model, loads, DT, "velocity", v0=0.5)
    roundoff.check(rel_err(vel["R:2"], np.full(5, 0.5)), roundoff_bound(kappa["R:2"], 5), "v0")


def test_bad_free_responses_and_initial_gaps(rods):
    parts = [newmark_irf(r, DT, 40, "velocity") for r in rods]
    interface = [("S1:2", "S2:1", Contact(1e7))]
    with pytest.raises(ValueError, match="unknown DOF 'X:1'"):
        couple(parts, interface, {}, free_responses={"X:1": np.zeros(41)})
    with pytest.raises(ValueError, match=r"free_responses\['S2:1'\] has 40 samples.*41"):
        couple(parts, interface, {}, free_responses={"S2:1": np.ones(40)})
    with pytest.raises(ValueError, match=r"initial_gaps must be 2-D"):
        couple(parts, interface, {}, initial_gaps=[0.0, 1.0])
    with pytest.raises(ValueError, match="must agree"):
        couple(parts, interface, {}, free_responses={"S2:1": np.ones(41)}, initial_gaps=[[0, 0]])
    with pytest.raises(ValueError, match="initial needs one entry per model"):
        newmark_nonlinear(rods, interface, {}, DT, 10, initial=[None])


def test_laboratory_contact_case(tmp_path):
    """The measured S1 struck by a numerical rod: the prediction from estimated IRFs
    matches the fully numerical reference's first contact (peak, separation)."""
    from pyibs.study.contact import run_contact_case, write_contact_section

    result = run_contact_case(seed=0, n_steps=400)
    dt = result.time[1] - result.time[0]
    assert result.peak_reference > 100.0
    assert abs(result.peak - result.peak_reference) < 0.01 * result.peak_reference
    assert abs(result.contact_time - result.contact_time_reference) <= dt
    assert abs(result.separation_time - result.separation_time_reference) <= 2 * dt
    text = write_contact_section(tmp_path, result)
    assert (tmp_path / "contact_case.png").stat().st_size > 1000
    assert f"{result.peak:.1f}" in text and "separation" in text
