import numpy as np
import pytest

from pyibs.models import EN_AW_7075, POM_SUSTARIN_C, Rod, bar, foam_stiffness, newmark_irf

from conftest import DT
from tolerance import newmark_condition, rel_err, roundoff_bound

# the paper's Table "expected dynamics" (t in ms, f1 in kHz), printed to 3 significant digits
PAPER_TABLE = {
    ("pom", 0.3): (0.214, 0.427, 2.34),
    ("pom", 0.6): (0.427, 0.855, 1.17),
    ("pom", 0.9): (0.641, 1.28, 0.781),
    ("alu", 0.3): (0.060, 0.119, 8.39),
    ("alu", 0.6): (0.119, 0.238, 4.20),
    ("alu", 0.9): (0.179, 0.357, 2.80),
}


def test_wave_speeds_of_the_paper():
    assert round(EN_AW_7075.c) == 5036
    assert round(POM_SUSTARIN_C.c) == 1404


@pytest.mark.parametrize(("key", "printed"), PAPER_TABLE.items())
def test_material_table_reproduces_the_paper(key, printed):
    material = POM_SUSTARIN_C if key[0] == "pom" else EN_AW_7075
    rod = Rod(material, key[1])
    t_travel, t_return, f1 = printed
    assert f"{rod.t_travel * 1e3:.3f}" == f"{t_travel:.3f}"
    assert float(f"{rod.t_return * 1e3:.3g}") == t_return
    # f1 printed to 3 significant digits, either from the exact c/(2ℓ) or, as the paper
    # did for POM 900 mm, from the rounded t_return
    exact = float(f"{rod.f1 / 1e3:.3g}")
    from_rounded = float(f"{1.0 / t_return:.3g}")
    assert f1 in (exact, from_rounded)


def test_pom_900_mm_first_frequency_is_780_hz():
    rod = Rod(POM_SUSTARIN_C, 0.9)
    assert rod.f1 == pytest.approx(780.0, abs=0.1)
    assert f"{1e-3 / float(f'{rod.t_return:.3g}'):.3g}" == "0.781"


def test_fe_bar_converges_to_the_rod_frequency():
    rod = Rod(EN_AW_7075, 0.6)
    model = bar("R", rod, 60, mass="consistent")
    eig = np.sort(np.linalg.eigvals(np.linalg.solve(model.M, model.K)).real)
    f = np.sqrt(np.clip(eig, 0, None)) / (2 * np.pi)
    assert f[0] < 1e-3 * rod.f1  # rigid-body mode of the free-free bar
    assert f[1] == pytest.approx(rod.f1, rel=1e-3)


def test_foam_support_sets_the_rigid_body_frequency(roundoff):
    rod = Rod(POM_SUSTARIN_C, 0.3)
    model = bar("R", rod, 20, support=foam_stiffness(rod, 10.0))
    eig = np.sort(np.linalg.eigvals(np.linalg.solve(model.M, model.K)).real)
    # an eigenvalue of M⁻¹K errs by u times the largest one (Bauer–Fike, with the
    # condition of its eigenvectors ≈ 1): relative to the smallest, by λ_max / λ_min;
    # the square root halves that
    bound = roundoff_bound(eig[-1] / eig[0], model.K.shape[0]) / 2
    roundoff.check(abs(np.sqrt(eig[0]) / (2 * np.pi) / 10.0 - 1), bound)
    # LAPACK in single precision (numpy keeps float32 through solve and eigvals)
    m32, k32 = model.M.astype(np.float32), model.K.astype(np.float32)
    low = np.sort(np.linalg.eigvals(np.linalg.solve(m32, k32)).real)
    roundoff.fails_in_float32(abs(np.sqrt(float(low[0])) / (2 * np.pi) / 10.0 - 1), bound)


def test_newmark_irfs_start_positive_and_are_reciprocal(roundoff):
    model = bar("R", Rod(EN_AW_7075, 0.3), 10, rayleigh=(1.0, 1e-8))
    for quantity in ("displacement", "velocity", "acceleration"):
        h = newmark_irf(model, DT, 200, quantity)
        assert h.entry("R:1", "R:1")[0] > 0
        # h12 and h21 are two Newmark runs (unit impulses at each end) of one symmetric
        # model: each within its Newmark bound of the exact, reciprocal answer
        kappa = {}
        for j, lab in enumerate(h.inputs):
            loads = np.zeros((len(model.labels), 201))
            loads[model.labels.index(lab), 1] = 1.0 / DT
            kappa[j] = newmark_condition(model, loads, DT, quantity)
        i21 = kappa[0][h.outputs[1]] * np.abs(h.data[1, 0]).max()
        i12 = kappa[1][h.outputs[0]] * np.abs(h.data[0, 1]).max()
        bound = roundoff_bound(max(i21, i12) / np.abs(h.data[1, 0]).max(), 200, computations=2)
        roundoff.check(rel_err(h.data[0, 1], h.data[1, 0]), bound, quantity)


def test_bad_model_input():
    with pytest.raises(ValueError, match="n_elements=0"):
        bar("R", Rod(EN_AW_7075, 0.3), 0)
    with pytest.raises(ValueError, match="mass='diagonal'"):
        bar("R", Rod(EN_AW_7075, 0.3), 3, mass="diagonal")
    with pytest.raises(ValueError, match="length=-1"):
        Rod(EN_AW_7075, -1)
