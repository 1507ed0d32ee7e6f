"""The passivity certificate (issue 28): exact parts pass, non-passive kernels fail."""

from __future__ import annotations

import numpy as np
import pytest

import pyibs
from pyibs.models import EN_AW_7075, Rod, bar, newmark_irf
from pyibs.passivity import HEAD, TOEPLITZ_ROWS
from pyibs.prediction import predict_irfs

DT = 1 / 102_400
PAIR = [("S1:2", "S2:1")]


def _rods(n: int, quantity: str = "velocity", *, delay: int = 1, elements: int = 6):
    return [
        newmark_irf(bar(name, Rod(EN_AW_7075, length), elements), DT, n, quantity, delay=delay)
        for name, length in (("S1", 0.3), ("S2", 0.6))
    ]


def _part(label: str, h: np.ndarray) -> pyibs.ImpulseResponse:
    return pyibs.ImpulseResponse(h[None, None, :], DT, (label,), (label,), "velocity")


@pytest.mark.parametrize("quantity", ["displacement", "velocity", "acceleration"])
@pytest.mark.parametrize("delay", [0, 1])
def test_exact_newmark_parts_are_certified_passive(quantity, delay):
    # free-free, undamped, truncated: passive over the horizon in the recursion's form
    # (the bilinear image of the mobility), whatever the quantity and the convention
    cert = pyibs.certify_passivity(_rods(80, quantity, delay=delay), PAIR)
    assert cert.verdict == "certified passive", cert
    assert [p.status for p in cert.parts] == ["passive", "passive"]
    assert [p.part for p in cert.parts] == ["S1", "S2"]
    assert all(p.method == "toeplitz" and p.lower >= -1e-9 for p in cert.parts)


def test_exact_parts_at_two_pairs_and_with_damping():
    # two interface DOFs per part (2 × 2 kernels), Rayleigh damping: still passive
    parts = [
        newmark_irf(bar(n, Rod(EN_AW_7075, length), 6, rayleigh=(300.0, 1e-7)), DT, 120,
                    "velocity")
        for n, length in (("S1", 0.3), ("S2", 0.6))
    ]  # fmt: skip
    cert = pyibs.certify_passivity(parts, [("S1:2", "S2:1"), ("S1:1", "S2:2")])
    assert cert.certified, cert
    assert [p.dofs for p in cert.parts] == [("S1:2", "S1:1"), ("S2:1", "S2:2")]  # pair order


def test_the_grid_certifies_a_strictly_passive_kernel_beyond_its_head():
    # h[j] = a^j: Re 1/(1 − a e^{−iω}) = (1 − a cos ω)/|1 − a e^{−iω}|² > 0; longer
    # than the grid's head, so its tail enters by its norm
    n = HEAD + 500
    assert n > TOEPLITZ_ROWS
    h = 0.99 ** np.arange(n)
    cert = pyibs.certify_passivity([_part("A:1", h), _part("B:1", 2 * h)], [("A:1", "B:1")])
    assert cert.certified, cert
    (a, _) = cert.parts
    assert a.method == "grid" and 0 < a.lower <= a.ratio
    exact = (1 - 0.99) / (1 + 0.99)  # the symbol's minimum, at ω = π, over its maximum
    assert a.ratio == pytest.approx(exact, rel=1e-3)


@pytest.mark.parametrize("n", [60, 1500])
def test_a_delayed_kernel_is_rejected_with_its_band(n):
    # the paper's delay-1 mobility z^{-1} Y(z) of an exact rod: a pure delay is lossless
    # but not positive-real; its failure sits near fs/2, at the interface DOF
    good = _rods(n + 1)
    late = good[0].data[:, :, :-1].copy()
    late[:, :, 1:], late[:, :, 0] = good[0].data[:, :, :-2], 0.05 * good[0].data[:, :, 0]
    bad = good[0].replace(data=late)
    cert = pyibs.certify_passivity([bad, good[1]], PAIR, n)
    assert cert.verdict == "not certified"
    s1 = cert.parts[0]
    assert s1.status == "not passive" and s1.upper < 0 and s1.ratio < -0.1
    assert s1.worst_hz > 0.15 / DT and s1.worst_dofs == ("S1:2",)
    assert "S1: not passive at" in cert.reason and "of the largest" in cert.reason
    assert cert.parts[1].status != "not passive"


def test_a_noisy_kernel_is_rejected():
    rng = np.random.default_rng(0)
    parts = _rods(80)
    h = parts[0].data.copy()
    h += 0.05 * np.abs(h).max() * rng.standard_normal(h.shape)
    cert = pyibs.certify_passivity([parts[0].replace(data=h), parts[1]], PAIR)
    assert cert.parts[0].status == "not passive" and cert.parts[1].passive


def test_the_certificate_joins_the_verdict_and_the_prediction():
    parts = _rods(80)
    verdict = pyibs.check_stability(parts, PAIR, certify=True)
    assert verdict.passivity is not None and verdict.passivity.certified
    assert str(verdict).endswith("certified passive over 80 steps")
    assert pyibs.check_stability(parts, PAIR).passivity is None
    force = {"S1:1": np.hanning(12) * 50.0}
    pred = predict_irfs(parts, PAIR, force, 60, certify=True)
    assert pred.certificate.n_steps == 60 and pred.certificate.certified
    record = pred.to_dict()["passivity"]
    assert record["verdict"] == "certified passive" and len(record["parts"]) == 2
    assert predict_irfs(parts, PAIR, force, 60).certificate is None


def test_bad_arguments_are_refused():
    parts = _rods(40)
    with pytest.raises(ValueError, match="n_steps=41 is longer"):
        pyibs.certify_passivity(parts, PAIR, 41)
    with pytest.raises(ValueError, match="oversample"):
        pyibs.certify_passivity(parts, PAIR, oversample=0)
    with pytest.raises(TypeError):
        pyibs.certify_passivity(parts, PAIR, grid=3)


def test_bounded_oscillatory_growth_is_divergence():
    # a part whose interface kernel has zeros at 1.01 e^{±iπ/5}: its multipliers grow as
    # 1.01^m cos(πm/5) — twentyfold in 300 steps, far below the old guard's 10⁴ — under a
    # load at its second DOF
    r, theta, n = 1.01, np.pi / 5, 600
    data = np.zeros((2, 2, n))
    data[0, 0, :3] = 1.0, -2 * r * np.cos(theta), r**2
    data[0, 1] = data[1, 0] = 0.5 * 0.9 ** np.arange(n)
    data[1, 1, 0] = 1.0
    part = pyibs.ImpulseResponse(data, DT, ("A:1", "A:2"), ("A:1", "A:2"), "velocity")
    with pytest.warns(pyibs.InstabilityWarning, match="diverged at step"):
        res = pyibs.couple([part], [("A:1", None)], {"A:2": np.ones(1)})
    assert not res.stable and res.n_valid < 500
    assert np.abs(res.interface_forces[0, : res.n_valid]).max() < 100  # bounded so far
    cert = pyibs.certify_passivity([part], [("A:1", None)])
    assert cert.parts[0].status == "not passive" and cert.parts[0].dofs == ("A:1",)
