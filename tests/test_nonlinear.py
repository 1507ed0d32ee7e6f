"""Non-linear interface laws: IBS of Newmark IRFs equals the non-linear Newmark
integration of the assembled model with the same element (the truth), to solver
tolerance; linear laws equal linear joints; contact separates and re-touches at the
same samples; a conservative case keeps its energy."""

import numpy as np
import pytest

from pyibs import (
    Contact,
    ConvergenceError,
    CubicSpring,
    ImpulseResponse,
    InterfaceLaw,
    Joint,
    RegularisedFriction,
    couple,
)
from pyibs.models import (
    EN_AW_7075,
    POM_SUSTARIN_C,
    Rod,
    bar,
    newmark_irf,
    newmark_nonlinear,
)

from conftest import DT, hertz_pulse
from tolerance import (
    LAMBDA,
    U,
    coupling_condition,
    free_response_ld,
    kernel_of,
    linearized,
    newmark_irf_ld,
    nonlinear_bounds,
    rel_err,
    roundoff_bound,
    to_float32,
    volterra_condition,
)

QUANTITIES = ("displacement", "velocity", "acceleration")
N = 800


#: the iteration tolerances of both computations in the exactness tests: 100 u. A
#: residual's own rounding is a few u of its terms, so Newton reaches this on any machine
#: (neither loop has a stagnation exit to fall back on), while the defaults, 1e-12 ≈
#: 4500 u, would let a converged run differ from the exact one by more than rounding.
#: The bounds count it as a local error of that size (tolerance.nonlinear_bounds).
LAW_TOLERANCE = NEWTON_TOLERANCE = 100 * U


def policy(models, parts, interface, forces, result, reference, quantity, **kw):
    """tolerance.nonlinear_bounds with both computations' iteration tolerances."""
    return nonlinear_bounds(
        models, parts, interface, forces, result, reference, quantity,
        law_tolerance=LAW_TOLERANCE, newton_tolerance=NEWTON_TOLERANCE, **kw,
    )  # fmt: skip


@pytest.fixture(scope="module")
def striker_setup():
    """A rod on a grounding spring (bounces back) and a shorter striker arriving at v0."""
    damping = (2.0, 2e-8)
    target = bar("S1", Rod(EN_AW_7075, 0.3), 12, rayleigh=damping, springs={"S1:2": 2e6})
    striker = bar("S2", Rod(EN_AW_7075, 0.2), 8, rayleigh=damping)
    return target, striker


@pytest.mark.parametrize("quantity", QUANTITIES)
@pytest.mark.parametrize(
    ("law", "joint"),
    [
        (CubicSpring(2e7), Joint(stiffness=2e7)),
        (RegularisedFriction(0.0, damping=3e3), Joint(damping=3e3)),
    ],
    ids=["spring", "dashpot"],
)
def test_a_linear_law_equals_the_linear_joint(rods, quantity, law, joint, roundoff):
    parts = [newmark_irf(r, DT, N, quantity) for r in rods]
    force = {"S1:1": hertz_pulse(N, 18)}
    linear = [("S1:2", "S2:1", joint)]
    reference = couple(parts, linear, force, method="stepping")
    kappa = coupling_condition(parts, linear, force, reference)
    for method in ("stepping", "fast"):
        result = couple(parts, [("S1:2", "S2:1", law)], force, method=method)
        assert result.method == method and result.stable
        for lab in ("S1:1", "S2:2"):
            # two computations of one linear system (the law's Newton step is exact for
            # a linear law, so it adds rounding only)
            bound = roundoff_bound(kappa[lab], N, computations=2)
            err = rel_err(result.responses[lab], reference.responses[lab])
            roundoff.check(err, bound, f"{method} {lab}")
    low = couple(to_float32(parts), [("S1:2", "S2:1", law)], to_float32(force))
    worst32 = max(
        rel_err(low.responses[lab], reference.responses[lab])
        / roundoff_bound(kappa[lab], N, computations=2)
        for lab in ("S1:1", "S2:2")
    )
    roundoff.fails_in_float32(worst32, 1.0)


@pytest.mark.parametrize("quantity", QUANTITIES)
@pytest.mark.parametrize("k3", [3e18, -4e17], ids=["hardening", "softening"])
def test_cubic_spring_equals_nonlinear_newmark_of_the_assembled_model(
    rods, quantity, k3, roundoff
):
    law = CubicSpring(2e7, k3)
    interface = [("S1:2", "S2:1", law)]
    parts = [newmark_irf_ld(r, DT, N, quantity) for r in rods]
    force = {"S1:1": hertz_pulse(N, 18)}
    result = couple(parts, interface, force, law_tolerance=LAW_TOLERANCE)
    reference = newmark_nonlinear(rods, interface, force, DT, N, tolerance=NEWTON_TOLERANCE)
    bounds = policy(rods, parts, interface, force, result, reference, quantity)
    low = couple(to_float32(parts), interface, to_float32(force), law_tolerance=LAW_TOLERANCE)
    worst32 = 0.0
    for lab in ("S1:1", "S1:2", "S2:1", "S2:2"):
        truth = reference.response(quantity)[lab]
        roundoff.check(rel_err(result.responses[lab], truth), bounds[lab], lab)
        worst32 = max(worst32, rel_err(low.responses[lab], truth) / bounds[lab])
    roundoff.fails_in_float32(worst32, 1.0)
    err = rel_err(result.interface_forces[0], reference.interface_forces[0])
    roundoff.check(err, bounds["λ"][0], "λ")
    # the cubic term matters: the linear spring alone gives a clearly different answer
    linear = couple(parts, [("S1:2", "S2:1", Joint(stiffness=2e7))], force)
    assert rel_err(linear.responses["S2:2"], result.responses["S2:2"]) > 0.02


def test_fast_and_stepping_agree_with_a_law(rods, roundoff):
    law = CubicSpring(2e7, 3e18)
    parts = [newmark_irf(r, DT, 1500, "velocity") for r in rods]
    force = {"S1:1": hertz_pulse(1500, 18), "S2:2": hertz_pulse(1500, 30, peak=-40, start=400)}
    interface = [("S1:2", "S2:1", law)]
    a = couple(parts, interface, force, method="stepping", law_tolerance=LAW_TOLERANCE)
    b = couple(parts, interface, force, method="fast", law_tolerance=LAW_TOLERANCE)
    # two computations of one system, each within rounding and its law tolerance of it,
    # judged on the system linearised along the gap history (tolerance.linearized)
    history = newmark_nonlinear(rods, interface, force, DT, 1500)
    lin = linearized(interface, history.displacement, history.velocity)
    # each run: its rounding (independent from step to step) and its law tolerance (which
    # may keep its sign), twice
    gamma = LAMBDA * np.sqrt(1500) * U
    kappa = coupling_condition(parts, lin, force, a)
    sign = coupling_condition(parts, lin, force, a, rss=False)
    bound = 2 * (gamma * kappa["S2:2"] + LAW_TOLERANCE * sign["S2:2"])
    roundoff.check(rel_err(b.responses["S2:2"], a.responses["S2:2"]), bound)
    y = kernel_of(parts, lin)
    lam = np.ascontiguousarray(a.interface_forces.T)[:, :, None]
    r = np.einsum("ipq,iqc->ipc", y, lam)
    bound = 2 * (
        gamma * volterra_condition(y, r, lam)
        + LAW_TOLERANCE * volterra_condition(y, r, lam, rss=False)
    )
    roundoff.check(rel_err(b.interface_forces, a.interface_forces), bound, "λ")


def _contact_intervals(lam):
    on = np.flatnonzero(np.diff((lam < 0).astype(int)))
    return on


@pytest.mark.parametrize("delay", [1, 0])
@pytest.mark.parametrize("quantity", QUANTITIES)
def test_contact_separates_and_recontacts_as_the_assembled_integration(
    striker_setup, quantity, delay, roundoff
):
    target, striker = striker_setup
    n, v0 = 600, 0.5
    law = Contact(5e7, gap=2e-5)
    interface = [("S2:2", "S1:1", law)]
    if delay == 1:
        parts = [newmark_irf_ld(m, DT, n, quantity) for m in (target, striker)]
    else:  # numerical_part's delay-0 reading of Newmark, in extended precision
        irfs = [newmark_irf_ld(m, DT, n + 1, quantity).truncated(n) for m in (target, striker)]
        parts = [ImpulseResponse(h.data, DT, h.outputs, h.inputs, quantity, delay=0) for h in irfs]
    free = free_response_ld(striker, DT, n + 1, quantity, v0=v0)
    free = {lab: free[lab] for lab in ("S2:1", "S2:2")}
    gaps = None if quantity == "velocity" else [[0.0, v0]]
    result = couple(
        parts, interface, {}, free_responses=free, initial_gaps=gaps, law_tolerance=LAW_TOLERANCE
    )
    reference = newmark_nonlinear(
        [target, striker], interface, {}, DT, n, initial=[None, (0.0, v0)], delay=delay,
        tolerance=NEWTON_TOLERANCE,
    )  # fmt: skip
    lam, lam_ref = result.interface_forces[0], reference.interface_forces[0]
    edges = _contact_intervals(lam)
    np.testing.assert_array_equal(edges, _contact_intervals(lam_ref))
    # first contact after the clearance is crossed (≈ gap / v0), a separation, a re-contact
    assert edges.size >= 4 and edges[0] == round(2e-5 / v0 / DT) - delay
    assert np.all(lam <= 0) and lam.min() < -500
    v_start = np.r_[np.zeros(target.n_coords), np.full(striker.n_coords, v0)]
    bounds = policy(
        [target, striker], parts, interface, {}, result, reference, quantity,
        free_responses=free, v0=v_start,
    )  # fmt: skip
    roundoff.check(rel_err(lam, lam_ref), bounds["λ"][0], "λ")
    for lab in ("S1:2", "S2:1"):
        err = rel_err(result.responses[lab], reference.response(quantity)[lab])
        roundoff.check(err, bounds[lab], lab)


def test_friction_and_mixed_pairs_equal_the_assembled_integration(roundoff):
    """Three parts: a rigid pair, a friction element and a contact to the ground (the
    Newton path for several law pairs, rigid rows eliminated)."""
    models = [
        bar("A", Rod(EN_AW_7075, 0.3), 6, rayleigh=(1.0, 1e-8)),
        bar("B", Rod(POM_SUSTARIN_C, 0.2), 6, rayleigh=(1.0, 1e-7)),
        bar("C", Rod(EN_AW_7075, 0.25), 6, rayleigh=(1.0, 1e-8)),
    ]
    interface = [
        ("A:2", "B:1"),
        ("B:2", "C:1", RegularisedFriction(40.0, v_reg=2e-3, damping=200.0)),
        ("C:2", None, Contact(3e7, gap=1e-6)),
    ]
    n = 1200
    parts = [newmark_irf_ld(m, DT, n, "velocity") for m in models]
    forces = {"A:1": hertz_pulse(n, 20, peak=300.0)}
    result = couple(parts, interface, forces, law_tolerance=LAW_TOLERANCE)
    reference = newmark_nonlinear(models, interface, forces, DT, n, tolerance=NEWTON_TOLERANCE)
    bounds = policy(models, parts, interface, forces, result, reference, "velocity")
    for k in (1, 2):
        err = rel_err(result.interface_forces[k], reference.interface_forces[k - 1])
        roundoff.check(err, bounds["λ"][k], f"λ {interface[k][:2]}")
    for lab in ("A:1", "B:2", "C:2"):
        roundoff.check(rel_err(result.responses[lab], reference.velocity[lab]), bounds[lab], lab)
    assert reference.interface_forces[1].min() < -1.0  # the contact does touch


def _springs(stiffness):
    """(i, j, k) of the springs of a stiffness matrix with zero row sums (a free bar): its
    strain energy is ½ Σ k (d_i − d_j)², free of the rigid drift that ½ dᵀKd cancels."""
    i, j = np.nonzero(np.triu(stiffness, 1))
    return i, j, -stiffness[i, j]


def test_energy_of_a_conservative_case_stays_constant(roundoff):
    """Undamped bars and a cubic spring: after the load, kinetic + strain + spring energy
    of the coupled response (velocities at every node, displacements by the trapezoidal
    rule Newmark satisfies) stays constant — exactly (round-off) for a linear spring, to
    the average-acceleration rule's own O(dt²) error (< 1 %) with a strong cubic term."""
    s1, s2 = bar("S1", Rod(EN_AW_7075, 0.3), 6), bar("S2", Rod(EN_AW_7075, 0.6), 12)
    n, pulse = 2000, 18
    parts = [newmark_irf_ld(m, DT, n, "velocity", dofs=m.labels) for m in (s1, s2)]
    force = {"S1:1": hertz_pulse(n, pulse)}
    drift, size = {}, {}
    for k3 in (0.0, 3e18):
        law = CubicSpring(2e7, k3)
        res = couple(parts, [("S1:2", "S2:1", law)], force, law_tolerance=LAW_TOLERANCE)
        total = terms = 0.0
        disp = {}
        for m in (s1, s2):
            vel = np.array([res.responses[lab] for lab in m.labels])
            d = np.zeros_like(vel)
            d[:, 1:] = np.cumsum(0.5 * DT * (vel[:, 1:] + vel[:, :-1]), axis=1)
            disp[m.labels[0][:2]] = d
            i, j, k = _springs(m.K)
            strain = 0.5 * np.einsum("e,en->n", k, (d[i] - d[j]) ** 2)
            total = total + 0.5 * np.einsum("in,ij,jn->n", vel, m.M, vel) + strain
            # the size of the energy's terms (all of one sign but the mass's off-diagonals)
            terms = terms + 0.5 * np.einsum("in,ij,jn->n", np.abs(vel), np.abs(m.M), np.abs(vel))
            terms = terms + strain
        gap = disp["S1"][-1] - disp["S2"][0]
        energy = (total + law.potential(gap))[pulse + 2 :]
        drift[k3] = np.abs(energy - energy[0]).max() / energy[0]
        size[k3] = (terms + np.abs(law.potential(gap)))[pulse + 2 :].max() / energy[0]
        if k3:
            assert law.k3 * np.abs(gap).max() ** 2 > 0.5 * law.k1  # strongly non-linear
        else:
            linear = res
    # the velocities err by their coupling bound ε (relative to each DOF's maximum), and
    # the displacements and stretches, running sums of them, by as much relative to
    # theirs; a quadratic energy then errs by 2ε times the size of its terms, plus its
    # own sums' rounding, at each of the two instants compared
    # (a linear law's Newton step is exact: rounding only, as in the first test above)
    joint = [("S1:2", "S2:1", Joint(stiffness=2e7))]
    kappa = coupling_condition(parts, joint, force, linear)
    eps = LAMBDA * np.sqrt(n) * U * max(kappa.values())
    bound = 2 * (2 * eps + roundoff_bound(1.0, n)) * size[0.0]
    roundoff.check(drift[0.0], bound, "linear spring")
    assert drift[3e18] < 1e-2


class _Relay(InterfaceLaw):
    """A discontinuous law: ±F with the sign of the gap (no root once the gap crosses)."""

    def force(self, d, v):
        return -50.0 * np.sign(d + 1e-7)

    def jacobian(self, d, v):
        return 0.0, 0.0


def test_non_convergence_is_reported_with_step_and_residual(rods):
    parts = [newmark_irf(r, DT, 300, "velocity") for r in rods]
    with pytest.raises(ConvergenceError, match=r"step m=\d+") as info:
        couple(parts, [("S1:2", "S2:1", _Relay())], {"S1:1": hertz_pulse(300, 18)})
    assert info.value.step > 0 and info.value.residual > 1.0
    assert isinstance(info.value, ValueError)


def test_bad_laws_and_options(rods):
    with pytest.raises(ValueError, match="k1=-1"):
        CubicSpring(-1.0)
    with pytest.raises(ValueError, match="gap=-1"):
        Contact(1e6, gap=-1.0)
    with pytest.raises(ValueError, match="friction > 0, damping > 0"):
        RegularisedFriction(0.0)
    with pytest.raises(NotImplementedError):
        Contact(1e6, damping=1.0).potential(0.0)
    parts = [newmark_irf(r, DT, 50, "velocity") for r in rods]
    interface = [("S1:2", "S2:1", CubicSpring(1e7))]
    with pytest.raises(ValueError, match="InterfaceLaw"):
        couple(parts, [("S1:2", "S2:1", "spring")], {})
    with pytest.raises(ValueError, match="check=True"):
        couple(parts, interface, {}, check=True)
    with pytest.raises(ValueError, match="law_tolerance"):
        couple(parts, interface, {}, law_tolerance=0.0)
    from pyibs import assemble_irf

    with pytest.raises(ValueError, match="linear interface"):
        assemble_irf(parts, interface, 10)


def test_contact_law_values():
    law = Contact(1e6, gap=1e-3, damping=10.0)
    d = np.array([0.0, 2e-3, 2e-3, 2e-3])
    v = np.array([0.0, 0.0, -500.0, 1.0])
    # −k (d − gap) − c v: three roundings on values chosen to be exact (powers of ten
    # that the products reproduce to the ulp), so compare the bits
    np.testing.assert_array_equal(law.force(d, v), [0.0, -1e6 * (2e-3 - 1e-3), 0.0, -1010.0])
    dd, dv = law.jacobian(d, v)
    np.testing.assert_array_equal(dd, [0.0, -1e6, 0.0, -1e6])
    np.testing.assert_array_equal(dv, [0.0, -10.0, 0.0, -10.0])
    assert law.evaluate(2e-3, 1.0) == (-1010.0, -1e6, -10.0)
