"""The quality gates (pyibs.gates) on constructed inputs: each passes on clean data,
fails on a fault it is meant to see, says what to do, and "not checked" without data."""

from types import SimpleNamespace

import numpy as np
import pytest

from hit_series import faulted, series
from pyibs import ImpulseResponse
from pyibs import gates as g
from pyibs.hits import hit_quality, select_hits


def test_hit_gate_names_the_worst_series_and_its_reasons():
    clean = select_hits(hit_quality(series()))
    assert g.hit_gate({"S1": [clean]}).status == "pass"
    bad = [select_hits(hit_quality(faulted(k))) for k in ("sign flip", "double hit")]
    many = hit_quality(faulted("sign flip"))
    worst = select_hits(many, keep=6)  # half the series rejected
    gate = g.hit_gate({"S1": [clean, *bad], "S2": [worst]})
    assert gate.status == "fail" and gate.figure.startswith("S2 series 1: 6 of 12 hits")
    assert "response unlike the series'" in gate.figure and "re-measure" in gate.advice
    one = g.hit_gate({"S1": bad})  # 1 of 12: between pass (0) and fail (20 %)
    assert one.status == "warn" and one.advice
    assert g.hit_gate({"S2": [worst]}, dropped=True).status == "warn"  # half left
    assert g.hit_gate({"S1": bad}, dropped=True).status == "pass"
    assert g.hit_gate({}).status == "not checked"


def _selection(*reasons):
    from pyibs.hits import HitSelection

    rows = [tuple(r) for r in reasons] + [()] * (16 - len(reasons))
    return HitSelection(np.array([bool(r) for r in rows]), tuple(rows), "outliers", None)


def test_a_lone_statistical_outlier_passes_the_hit_gate():
    """One outlier of 16 by the z-score alone is what clean series give by chance (5 of
    336 on bench_faults' development set; none had two): named, not counted; two count,
    and one double hit or clipped hit counts alone."""
    lone = g.hit_gate({"S1": [_selection(["pulse shape (error 0.4, median 0.1)"])]})
    assert lone.status == "pass" and g.MIN_OUTLIERS == 2
    two = _selection(["pulse shape (error 0.4)"], ["response unlike the series' (x)"])
    assert g.hit_gate({"S1": [two]}).status == "warn"
    assert g.hit_gate({"S1": [_selection(["clipped"])]}).status == "warn"
    assert g.hit_gate({"S1": [_selection(["double hit"])]}, ("double hit",)).status == "pass"


def test_coherence_gate_judges_the_lowest_output():
    assert g.coherence_gate({"S1": hit_quality(series()).coherence}).status == "pass"
    gate = g.coherence_gate({"S1": {"S1:1": 0.99}, "S2": {"S2:1": 0.6}})
    assert gate.status == "warn" and gate.figure.startswith("S2 S2:1: coherence 0.6")


def _irf(asymmetry: float) -> ImpulseResponse:
    rng = np.random.default_rng(7)
    h = rng.standard_normal((2, 2, 64))
    h[1, 0] = h[0, 1] * (1 + asymmetry)
    return ImpulseResponse(h, 1e-4, ("P:1", "P:2"), ("P:1", "P:2"), "velocity")


@pytest.mark.parametrize(("asymmetry", "status"), [(0.0, "pass"), (0.2, "warn"), (1.0, "fail")])
def test_reciprocity_gate(asymmetry, status):
    gate = g.reciprocity_gate({"S1": _irf(asymmetry)})
    assert gate.status == status and gate.figure.startswith("S1 P:1/P:2")
    assert g.reciprocity({"S1": _irf(asymmetry)}["S1"])[("P:1", "P:2")] == pytest.approx(
        asymmetry / (1 + asymmetry)
    )


def test_reciprocity_needs_both_directions():
    one_way = ImpulseResponse(np.ones((2, 1, 8)), 1e-4, ("P:1", "P:2"), ("P:1",), "velocity")
    assert g.reciprocity_gate({"S1": one_way}).status == "not checked"


def test_consistency_gate_names_the_point():
    c = {"A:1001": {"sensor": 0.99, "impact": 0.5}, "A:1002": {"sensor": 0.97, "impact": None}}
    gate = g.consistency_gate({"A": c})
    assert gate.status == "fail" and "A:1001: impact consistency 0.5" in gate.figure
    assert "position table" in gate.advice
    assert g.consistency_gate({}).status == "not checked"


def test_certificate_band_and_overall():
    assert g.certificate_gate(None).status == "not checked"
    cert = SimpleNamespace(certified=False, summary="S1: -0.3 of the largest at 12 kHz")
    gate = g.certificate_gate(cert)
    assert gate.status == "warn" and gate.figure == cert.summary and gate.advice
    band = SimpleNamespace(method="conformal", dof="S1:1", level=0.9, info={"stale": True})
    assert g.band_gate(band).status == "warn"
    assert g.band_gate(None).status == "not checked"
    gates = [g.band_gate(None), g.coherence_gate({"S1": {"S1:1": 0.99}}), gate]
    assert g.overall(gates) == "warn"
    assert g.overall([g.band_gate(None)]) == "not checked"
    assert gate.as_dict()["status"] == "warn"


def test_hits_the_job_drops_and_columns_completed_by_symmetry_do_not_count():
    doubled = select_hits(hit_quality(faulted("double hit")))
    assert g.hit_gate({"S1": [doubled]}).status == "warn"
    gate = g.hit_gate({"S1": [doubled]}, handled=("double hit",))
    assert gate.status == "pass" and "double hit: dropped by the job" in gate.figure
    h = _irf(1.0)
    assert g.reciprocity_gate({"S1": h}, {"S1": {"P:1"}}).status == "not checked"
    assert g.reciprocity_gate({"S1": h}, {"S1": {"P:1", "P:2"}}).status == "fail"


def test_coupling_and_band_against_the_reference():
    """From a fresh reader's trial: a diverged coupling fails its gate, and a band that
    misses the reference at more peaks than its level makes likely warns."""
    stable = SimpleNamespace(stable=True, n_steps=200, n_valid=200, dt=1e-5)
    assert g.coupling_gate(stable).status == "pass"
    broke = SimpleNamespace(stable=False, n_steps=200, n_valid=64, dt=1e-5)
    gate = g.coupling_gate(broke)
    assert gate.status == "fail" and "diverged at step 64 of 200 (0.64 ms)" in gate.figure
    band = SimpleNamespace(method="conformal", dof="S1:1", level=0.9, info={})
    assert g.band_gate(band, inside=[True] * 5 + [False]).status == "pass"  # 1 of 6: 47 %
    miss = g.band_gate(band, inside=[True, True, True, False, False, False])
    assert miss.status == "warn" and "inside at 3 of the band's 6 peaks" in miss.figure
    assert "diverged" in g.band_gate(None, reason="the coupling diverged").figure
