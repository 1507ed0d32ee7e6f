"""Weakened interfaces: IBS with a joint equals the FE model with the same element."""

import numpy as np
import pytest

from pyibs import Joint, couple
from pyibs.models import newmark_irf, primal_assembly

from conftest import DT, hertz_pulse
from tolerance import formula_bound, newmark_irf_ld, newmark_response_ld, rel_err

N = 1000
JOINTS = {
    "spring": Joint(stiffness=2e7),
    "dashpot": Joint(damping=3e3),
    "kelvin-voigt": Joint(stiffness=2e7, damping=3e3),
    "maxwell": Joint(stiffness=2e7, damping=3e3, arrangement="series"),
}


@pytest.mark.parametrize("quantity", ["displacement", "velocity", "acceleration"])
@pytest.mark.parametrize("name", JOINTS)
def test_joint_between_rods_equals_fe_model_with_the_element(rods, quantity, name, roundoff):
    interface = [("S1:2", "S2:1", JOINTS[name])]
    parts = [newmark_irf_ld(r, DT, N, quantity) for r in rods]
    force = {"S1:1": hertz_pulse(N, 18)}
    reference = newmark_response_ld(primal_assembly(rods, interface), force, DT, N, quantity)
    labels = ("S1:1", "S1:2", "S2:1", "S2:2")
    result = roundoff.coupling(parts, interface, force, reference, labels, method="stepping")
    # the joint really is compliant: the interface DOFs move apart
    gap = result.responses["S1:2"] - result.responses["S2:1"]
    assert np.abs(gap).max() > 1e-3 * np.abs(reference["S1:2"].astype(float)).max()


@pytest.mark.parametrize("quantity", ["displacement", "velocity", "acceleration"])
def test_grounding_spring_and_mixed_pairs(rods, quantity, roundoff):
    interface = [("S1:2", "S2:1"), ("S2:2", None, Joint(stiffness=5e6, damping=50.0))]
    parts = [newmark_irf_ld(r, DT, N, quantity) for r in rods]
    force = {"S1:1": hertz_pulse(N, 30)}
    reference = newmark_response_ld(primal_assembly(rods, interface), force, DT, N, quantity)
    roundoff.coupling(parts, interface, force, reference, ("S1:1", "S2:2"))


def test_a_stiff_joint_tends_to_the_rigid_coupling(rods):
    parts = [newmark_irf(r, DT, N, "velocity") for r in rods]
    force = {"S1:1": hertz_pulse(N, 18)}
    rigid = couple(parts, [("S1:2", "S2:1")], force).responses["S2:2"]
    stiffness = (1e10, 1e11, 1e12)  # the rods' element stiffness EA/le is about 1e9 N/m
    errors = [
        rel_err(
            couple(parts, [("S1:2", "S2:1", Joint(stiffness=k))], force).responses["S2:2"], rigid
        )
        for k in stiffness
    ]
    # first order in the compliance 1/k: each decade of stiffness gains a decade
    orders = np.diff(np.log10(errors)) / np.diff(np.log10(stiffness))
    np.testing.assert_allclose(orders, -1.0, atol=0.1)
    assert errors[-1] < 5e-3


def test_a_dashpot_makes_the_leading_coefficient_positive(rods, roundoff):
    """With a dashpot in velocity, Y[0] gains 1/(c dt): a second-kind equation."""
    joint = Joint(damping=100.0)
    z = joint.kernel("velocity", DT, 4)
    # 1/(c dt): two roundings each side
    roundoff.check(rel_err(z, [1 / (100.0 * DT), 0, 0, 0]), formula_bound(2, computations=2))
    spring = Joint(stiffness=1e6).kernel("displacement", DT, 3)
    roundoff.check(rel_err(spring, [1 / (1e6 * DT), 0, 0]), formula_bound(2, computations=2))
    low = np.float32(1) / (np.float32(1e6) * np.float32(DT))
    roundoff.fails_in_float32(
        rel_err(float(low), 1 / (1e6 * DT)), formula_bound(2, computations=2)
    )


def test_bad_joints():
    with pytest.raises(ValueError, match="stiffness, a damping"):
        Joint()
    with pytest.raises(ValueError, match="stiffness=-1"):
        Joint(stiffness=-1)
    with pytest.raises(ValueError, match="arrangement='chain'"):
        Joint(stiffness=1, damping=1, arrangement="chain")
