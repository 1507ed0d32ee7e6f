"""The stability diagnostic predicts what the coupling then does."""

import warnings

import numpy as np
import pytest

from pyibs import ImpulseResponse, InstabilityWarning, check_stability, couple
from pyibs.models import newmark_irf

from conftest import DT, hertz_pulse


def grounded(kernel, n=400):
    """A two-DOF part whose grounded DOF P:1 has exactly ``kernel`` as interface kernel;
    a force at P:2 reaches P:1 through a short cross term."""
    data = np.zeros((2, 2, n))
    data[0, 0, : len(kernel)] = kernel
    data[0, 1, :2] = data[1, 0, :2] = [0.5, 0.2]
    data[1, 1, 0] = 1.0
    labels = ["P:1", "P:2"]
    return [ImpulseResponse(data, 1e-3, labels, labels, "velocity")], [("P:1", None)]


def test_diagonally_dominant_kernel_has_a_positive_margin():
    parts, interface = grounded([1.0, 0.3, -0.2, 0.1])
    verdict = check_stability(parts, interface)
    assert verdict.stable and verdict.margin == pytest.approx(0.4)
    assert "for any horizon" in str(verdict)


def test_minimum_phase_without_dominance_is_still_stable():
    # (1 − 0.7 z⁻¹)(1 − 0.8 z⁻¹): zeros inside the unit circle, margin negative
    parts, interface = grounded([1.0, -1.5, 0.56])
    verdict = check_stability(parts, interface)
    assert verdict.margin < 0 and verdict.stable
    result = couple(parts, interface, {"P:2": np.ones(5)})
    assert result.stable


def test_non_minimum_phase_kernel_is_predicted_to_diverge():
    # (1 − 1.1 z⁻¹)(1 − 0.5 z⁻¹): one zero outside, X grows like 1.1^m
    parts, interface = grounded([1.0, -1.6, 0.55])
    verdict = check_stability(parts, interface)
    assert not verdict.stable and verdict.diverges_at is not None
    with pytest.warns(InstabilityWarning) as record:
        result = couple(parts, interface, {"P:2": np.ones(5)}, check=True)
    assert "predicted to diverge" in str(record[0].message)
    assert not result.stable


@pytest.mark.parametrize("quantity", ["displacement", "velocity", "acceleration"])
def test_newmark_rods_predicted_stable_and_perturbed_ones_not(rods, quantity):
    parts = [newmark_irf(r, DT, 600, quantity) for r in rods]
    interface = [("S1:2", "S2:1")]
    assert check_stability(parts, interface).stable
    data = parts[1].data.copy()
    data[0, 0, 0] = -0.995 * parts[0].entry("S1:2", "S1:2")[0]
    bad = [parts[0], ImpulseResponse(data, DT, parts[1].outputs, parts[1].inputs, quantity)]
    verdict = check_stability(bad, interface, shift=False)
    assert not verdict.stable
    with pytest.warns(InstabilityWarning):
        result = couple(bad, interface, {"S1:1": hertz_pulse(600, 18)}, shift=False)
    assert not result.stable


def test_horizon_is_checked():
    parts, interface = grounded([1.0, 0.5])
    with pytest.raises(ValueError, match="n_steps=401"):
        check_stability(parts, interface, 401)


def test_growth_limit_tightens_the_verdict():
    # Y = (1 − z⁻¹)(1 − 0.9 z⁻¹): X = 1/Y is X[m] = Σ_{i≤m} 0.9^i, rising towards 10 —
    # bounded, within the guard, but past a limit of 5
    parts, interface = grounded([1.0, -1.9, 0.9])
    lenient = check_stability(parts, interface, 200)
    assert lenient.stable and lenient.guard_stable and 5 < lenient.growth < 10
    strict = check_stability(parts, interface, 200, growth_limit=5.0)
    assert not strict.stable and strict.guard_stable and strict.growth == lenient.growth
    # X[m] = (1 − 0.9^(m+1)) / 0.1 exceeds 5 first at m = 6
    assert strict.diverges_at == 6
    assert "of at most 5" in str(strict)
    assert check_stability(parts, interface, 200, growth_limit=20.0).stable
    with pytest.raises(ValueError, match="growth_limit"):
        check_stability(parts, interface, growth_limit=-1.0)


def test_couple_check_takes_a_growth_limit():
    parts, interface = grounded([1.0, -1.9, 0.9])  # X grows towards 10, guard-stable
    load = {"P:2": np.ones(5)}
    for check in (True, 20.0):  # no prediction of divergence (the coupling's own guard,
        # growth 3, stops multipliers that settle at ten times the load: issue 28)
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            couple(parts, interface, load, check=check)
        assert not [w for w in seen if "predicted to diverge" in str(w.message)]
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        couple(parts, interface, load, check=5.0)
    assert any("of at most 5" in str(w.message) for w in seen)
    with pytest.raises(ValueError, match="check"):
        couple(parts, interface, load, check=-1.0)
