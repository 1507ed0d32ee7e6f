"""IBS coupling: truth is the directly assembled finite-element model (Newmark)."""

import numpy as np
import pytest

from pyibs import ImpulseResponse, InstabilityWarning, assemble_irf, boolean_matrices, couple
from pyibs.models import (
    EN_AW_7075,
    POM_SUSTARIN_C,
    Rod,
    bar,
    newmark_irf,
    primal_assembly,
)

from conftest import DT, hertz_pulse
from tolerance import (
    LAMBDA,
    REFERENCE,
    U,
    coupling_condition,
    formula_bound,
    newmark_irf_ld,
    newmark_response_ld,
    rel_err,
    roundoff_bound,
    to_float32,
)

QUANTITIES = ("displacement", "velocity", "acceleration")
N = 1200


def exact(models, quantity, n=N, **kw):
    """Newmark IRFs of the parts, computed in extended precision (inputs exact to u)."""
    return [newmark_irf_ld(m, DT, n, quantity, **kw) for m in models]


def truth(models, interface, forces, quantity, n=N):
    """The assembled model's Newmark response in extended precision."""
    return newmark_response_ld(primal_assembly(models, interface), forces, DT, n, quantity)


def test_boolean_matrices_of_the_paper_rods(rods):
    s1, s2 = (newmark_irf(r, DT, 8, "velocity") for r in rods)
    b1, b2 = boolean_matrices([s1, s2], [("S1:2", "S2:1")])
    np.testing.assert_array_equal(b1, [[0.0, 1.0]])
    np.testing.assert_array_equal(b2, [[-1.0, 0.0]])


@pytest.mark.parametrize("quantity", QUANTITIES)
def test_two_rods_equal_the_assembled_newmark_model(rods, quantity, roundoff):
    interface = [("S1:2", "S2:1")]
    force = {"S1:1": hertz_pulse(N, 18)}
    ref = truth(rods, interface, force, quantity)
    labels = ["S1:1", "S1:2", "S2:1", "S2:2"]
    result = roundoff.coupling(exact(rods, quantity), interface, force, ref, labels)
    assert result.stable and not result.shifted and result.n_valid == N
    # compatibility holds at every step and the interface force is not trivial
    gap = rel_err(result.responses["S1:2"] - result.responses["S2:1"] + ref["S1:2"], ref["S1:2"])
    kappa = coupling_condition(exact(rods, quantity), interface, force, result)
    roundoff.check(gap, 2 * roundoff_bound(max(kappa["S1:2"], kappa["S2:1"]), N), "gap")
    assert np.abs(result.interface_forces).max() > 10.0
    # the library's own float64 Newmark IRFs: their error against extended precision is
    # an input error of the coupling, which carries it as it carries its own rounding
    parts64 = [newmark_irf(r, DT, N, quantity) for r in rods]
    eps = max(rel_err(p.data, e.data) for p, e in zip(parts64, exact(rods, quantity), strict=True))
    plain = couple(parts64, interface, force)
    kappa = coupling_condition(parts64, interface, force, plain)
    # an input's error is not independent from step to step: carried without cancellation
    carried = coupling_condition(parts64, interface, force, plain, rss=False)
    for lab in labels:
        bound = LAMBDA * np.sqrt(N) * U * kappa[lab] + eps * carried[lab]
        roundoff.check(rel_err(plain.responses[lab], ref[lab]), bound, f"float64 {lab}")


@pytest.mark.parametrize("quantity", QUANTITIES)
def test_chain_of_three_parts_with_two_loads(quantity, roundoff):
    models = [
        bar("A", Rod(EN_AW_7075, 0.3), 8, rayleigh=(1.0, 1e-8)),
        bar("B", Rod(POM_SUSTARIN_C, 0.2), 10, mass="consistent", rayleigh=(1.0, 1e-7)),
        bar("C", Rod(EN_AW_7075, 0.45), 12, rayleigh=(1.0, 1e-8)),
    ]
    interface = [("A:2", "B:1"), ("C:1", "B:2")]
    parts = exact(models, quantity)
    forces = {"A:1": hertz_pulse(N, 20), "C:2": hertz_pulse(N, 40, peak=-60.0, start=150)}
    labels = [lab for p in parts for lab in p.outputs]
    ref = truth(models, interface, forces, quantity)
    result = roundoff.coupling(parts, interface, forces, ref, labels)
    assert result.interface_forces.shape == (2, N)


@pytest.mark.parametrize("quantity", QUANTITIES)
def test_grounded_interface_dof(rods, quantity, roundoff):
    interface = [("S1:2", "S2:1"), ("S2:2", None)]
    force = {"S1:1": hertz_pulse(N, 25)}
    ref = truth(rods, interface, force, quantity)
    parts = exact(rods, quantity)
    result = roundoff.coupling(parts, interface, force, ref, ["S1:1", "S1:2", "S2:1"])
    # the grounded DOF stays at rest to round-off of the scale of the loaded end
    kappa = coupling_condition(parts, interface, force, result)
    rest = np.abs(result.responses["S2:2"]).max() / np.abs(result.responses["S1:1"]).max()
    roundoff.check(rest, roundoff_bound(kappa["S1:1"], N), "S2:2 at rest")


@pytest.mark.parametrize("quantity", QUANTITIES)
def test_multi_dof_interface_closes_a_ring(rods, quantity, roundoff):
    interface = [("S1:2", "S2:1"), ("S2:2", "S1:1")]
    s1, s2 = rods
    dofs = ("S2:1", "S2:n12", "S2:2")
    parts = [newmark_irf_ld(s1, DT, N, quantity), newmark_irf_ld(s2, DT, N, quantity, dofs)]
    force = {"S2:n12": hertz_pulse(N, 15)}
    ref = truth(rods, interface, force, quantity)
    roundoff.coupling(parts, interface, force, ref, ["S1:1", "S1:2", "S2:n12"])


@pytest.mark.parametrize("quantity", QUANTITIES)
def test_assemble_irf_equals_the_assembled_model_irf(rods, quantity, roundoff):
    interface = [("S1:2", "S2:1")]
    n = 600
    parts = exact(rods, quantity, n)
    assembled = assemble_irf(parts, interface, n)
    labels = ("S1:1", "S1:2", "S2:1", "S2:2")
    model = primal_assembly(rods, interface)
    truth_irf = newmark_irf_ld(model, DT, n, quantity, dofs=labels)
    assert assembled.outputs == labels and assembled.delay == 1
    # each column of the assembled IRF is a coupling with a unit impulse at its input
    low = assemble_irf(to_float32(parts), interface, n)
    worst32 = 0.0
    for j, lab in enumerate(labels):
        impulse = {lab: np.r_[1.0 / DT, np.zeros(n - 1)]}
        kappa = coupling_condition(parts, interface, impulse, couple(parts, interface, impulse, n))
        for i, out in enumerate(labels):
            bound = roundoff_bound(kappa[out], n, computations=REFERENCE)
            roundoff.check(
                rel_err(assembled.data[i, j], truth_irf.data[i, j]), bound, f"{out}/{lab}"
            )
            worst32 = max(worst32, rel_err(low.data[i, j], truth_irf.data[i, j]) / bound)
    roundoff.fails_in_float32(worst32, 1.0)


def test_long_horizon_rigid_body_drift_is_not_divergence(rods, roundoff):
    # a sustained force drives the free-free assembly away: displacement grows ~ t²
    interface = [("S1:2", "S2:1")]
    n = 6000
    force = {"S1:1": np.full(n, 5.0)}
    ref = truth(rods, interface, force, "displacement", n)
    result = roundoff.coupling(
        exact(rods, "displacement", n), interface, force, ref, ["S1:1", "S2:2"]
    )
    assert result.stable
    assert ref["S2:2"][-1] > 50 * ref["S2:2"][n // 10]


def _zero_lead(irf):
    """The same IRF sampled one step later, so that h[0] = 0 (Rixen's displacement case)."""
    data = np.concatenate([np.zeros((*irf.data.shape[:2], 1)), irf.data], axis=2)
    return ImpulseResponse(data, irf.dt, irf.outputs, irf.inputs, irf.quantity)


def test_shift_rule_triggers_when_interface_h0_is_not_positive(rods):
    interface = [("S1:2", "S2:1")]
    parts = [newmark_irf(r, DT, 500, "displacement") for r in rods]
    force = {"S1:1": hertz_pulse(500, 18)}
    plain = couple(parts, interface, force, 400)
    assert not plain.shifted and plain.offset == 0

    delayed = [_zero_lead(p) for p in parts]
    shifted = couple(delayed, interface, force, 400)
    assert shifted.shifted
    # shifting h'[j] = h[j+1] recovers the original IRFs: same numbers, one sample later
    for lab in plain.responses:
        np.testing.assert_array_equal(shifted.responses[lab], plain.responses[lab])
    # (k + 1 + 1) dt against (k + 1) dt + dt: a product and a sum on each side
    np.testing.assert_allclose(
        shifted.time, plain.time + DT, rtol=formula_bound(2, computations=2), atol=0
    )
    with pytest.raises(ValueError, match="singular"):
        couple(delayed, interface, force, 400, shift=False)
    assert couple(parts, interface, force, 400, shift=True).shifted


def test_shift_rule_ignores_non_interface_dofs(rods):
    parts = [newmark_irf(r, DT, 300, "velocity") for r in rods]
    data = parts[0].data.copy()
    data[0, 0, 0] = -1.0  # S1:1 is loaded but not on the interface
    parts[0] = ImpulseResponse(data, DT, parts[0].outputs, parts[0].inputs, "velocity")
    result = couple(parts, [("S1:2", "S2:1")], {"S1:1": hertz_pulse(300, 10)})
    assert not result.shifted


def _perturbed(parts, scale):
    data = parts[1].data.copy()
    data[0, 0, 0] *= scale  # S2:1 driving point, on the interface
    return [parts[0], ImpulseResponse(data, DT, parts[1].outputs, parts[1].inputs, "velocity")]


def test_a_diverging_coupling_is_flagged_and_stays_finite(rods):
    parts = [newmark_irf(r, DT, 800, "velocity") for r in rods]
    h_a = parts[0].entry("S1:2", "S1:2")[0]
    h_b = parts[1].entry("S2:1", "S2:1")[0]
    bad = _perturbed(parts, -(h_a / h_b) * 0.995)  # Σ B H[0] Bᵀ tiny but positive
    with pytest.warns(InstabilityWarning, match="diverged at step"):
        result = couple(bad, [("S1:2", "S2:1")], {"S1:1": hertz_pulse(800, 18)}, shift=False)
    assert not result.stable and 0 < result.n_valid < 800
    for arr in (*result.responses.values(), result.interface_forces, result.gaps):
        assert np.all(np.isfinite(arr))
        assert np.all(arr[..., result.n_valid :] == 0.0)


def test_non_positive_multiplier_matrix_warns_before_coupling(rods):
    parts = [newmark_irf(r, DT, 400, "velocity") for r in rods]
    h_a = parts[0].entry("S1:2", "S1:2")[0]
    h_b = parts[1].entry("S2:1", "S2:1")[0]
    bad = _perturbed(parts, -2.0 * h_a / h_b)  # the paper's "∞": negative after the shift
    with pytest.warns(InstabilityWarning) as record:
        result = couple(bad, [("S1:2", "S2:1")], {"S1:1": hertz_pulse(400, 18)}, shift=False)
    messages = " ".join(str(w.message) for w in record)
    assert "not positive definite" in messages and "diverged" in messages
    assert not result.stable


def test_gaps_are_the_predicted_gaps(rods, roundoff):
    parts = [newmark_irf(r, DT, 300, "velocity") for r in rods]
    result = couple(parts, [("S1:2", "S2:1")], {"S1:1": hertz_pulse(300, 18)})
    y0 = parts[0].entry("S1:2", "S1:2")[0] + parts[1].entry("S2:1", "S2:1")[0]
    # the multiplier closes the predicted gap: Y[0] λ dt = −g, one step of forward
    # substitution (a division) against three products
    err = rel_err(-y0 * result.interface_forces * DT, result.gaps)
    roundoff.check(err, formula_bound(4, computations=2))


class TestBadInput:
    @pytest.fixture
    def parts(self, rods):
        return [newmark_irf(r, DT, 200, "velocity") for r in rods]

    def test_mismatched_dt(self, parts, rods):
        other = newmark_irf(rods[1], 2 * DT, 200, "velocity")
        with pytest.raises(ValueError, match=r"substructures\[1\] has dt="):
            couple([parts[0], other], [("S1:2", "S2:1")], {})

    def test_mismatched_quantity_and_delay(self, parts, rods):
        other = newmark_irf(rods[1], DT, 200, "acceleration")
        with pytest.raises(ValueError, match="quantity='acceleration'"):
            couple([parts[0], other], [("S1:2", "S2:1")], {})
        with pytest.raises(ValueError, match="delay=0"):
            couple([parts[0], parts[1].with_delay(0)], [("S1:2", "S2:1")], {})

    def test_unknown_labels(self, parts):
        with pytest.raises(ValueError, match="'S3:1'"):
            couple(parts, [("S1:2", "S3:1")], {})
        with pytest.raises(ValueError, match="'S9:1'"):
            couple(parts, [("S1:2", "S2:1")], {"S9:1": [1.0]})

    def test_duplicate_labels_across_parts(self, parts):
        with pytest.raises(ValueError, match="'S1:1' appears in"):
            couple([parts[0], parts[0]], [("S1:2", "S1:1")], {})

    def test_inconsistent_pairs(self, parts):
        with pytest.raises(ValueError, match="given twice"):
            couple(parts, [("S1:2", "S2:1"), ("S2:1", "S1:2")], {})
        with pytest.raises(ValueError, match="inconsistent"):
            couple(parts, [("S1:2", "S2:1"), ("S1:2", None), ("S2:1", None)], {})
        with pytest.raises(ValueError, match="itself"):
            couple(parts, [("S1:2", "S1:2")], {})

    def test_non_square_irf(self, parts):
        column = parts[0].select(inputs=["S1:1"])
        with pytest.raises(ValueError, match="must be square"):
            couple([column, parts[1]], [("S1:2", "S2:1")], {})

    def test_nan_force_and_too_many_steps(self, parts):
        with pytest.raises(ValueError, match=r"forces\['S1:1'\] contains 1 non-finite"):
            couple(parts, [("S1:2", "S2:1")], {"S1:1": [0.0, np.nan]})
        with pytest.raises(ValueError, match="n_steps=201"):
            couple(parts, [("S1:2", "S2:1")], {}, n_steps=201)
        with pytest.raises(ValueError, match="method='magic'"):
            couple(parts, [("S1:2", "S2:1")], {}, method="magic")

    def test_short_forces_are_zero_padded(self, parts):
        short = couple(parts, [("S1:2", "S2:1")], {"S1:1": [1.0, 2.0]})
        padded = couple(parts, [("S1:2", "S2:1")], {"S1:1": np.r_[1.0, 2.0, np.zeros(198)]})
        np.testing.assert_array_equal(short.responses["S2:2"], padded.responses["S2:2"])
