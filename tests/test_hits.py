"""Hit quality and selection (pyibs.hits) on constructed series: a linear two-output
part (two damped modes) struck by half-sine pulses of scattered amplitude, with small
measurement noise; each fault is injected into one impact and must be named."""

import numpy as np
import pytest

from hit_series import N_IMPACTS, faulted, series
from pyibs import ImpactTest
from pyibs.hits import hit_quality, select_hits


def _rejected(test: ImpactTest) -> dict[int, tuple[str, ...]]:
    sel = select_hits(hit_quality(test))
    return {int(i): sel.reasons[i] for i in np.flatnonzero(sel.reject)}


def test_clean_series_keeps_every_hit():
    q = hit_quality(series())
    assert q.n_impacts == N_IMPACTS and q.gain_ratio.shape == (N_IMPACTS, 2)
    assert q.similarity.min() > 0.999 and q.pulse_error.max() < 0.01
    assert min(q.coherence.values()) > 0.99
    assert _rejected(series()) == {}


@pytest.mark.parametrize(
    ("kind", "reason"),
    [
        ("double hit", "double hit"),
        ("clipped", "clipped"),
        ("pulse shape", "pulse shape"),
        ("sign flip", "response unlike the series'"),
        ("sensitivity", "P:2 gain 0.1"),
    ],
)
def test_each_fault_is_rejected_with_its_reason(kind, reason):
    rejected = _rejected(faulted(kind))
    assert list(rejected) == [4]
    assert any(r.startswith(reason) for r in rejected[4]), rejected


def test_keep_the_most_similar_and_the_rules():
    q = hit_quality(faulted("sign flip"))
    best = select_hits(q, keep=5)
    assert best.n_rejected == N_IMPACTS - 5 and best.reject[4]
    kept = np.flatnonzero(~best.reject)
    assert q.similarity[kept].min() >= np.sort(q.similarity)[-5]
    assert select_hits(q, "none").n_rejected == 0
    assert select_hits(hit_quality(faulted("double hit")), "double").n_rejected == 1
    assert select_hits(q, "double").n_rejected == 0  # a sign flip is not a double hit
    assert "rejected 1" in repr(select_hits(q)) and len(repr(q)) < 200


def test_bad_input_is_named():
    q = hit_quality(series())
    with pytest.raises(ValueError, match="rule='best'"):
        select_hits(q, "best")
    with pytest.raises(ValueError, match="keep"):
        select_hits(q, keep=0)
    with pytest.raises(TypeError, match="raw must be an ImpactTest"):
        hit_quality(np.zeros((3, 10)))


def test_the_pipeline_drops_what_the_rule_rejects():
    """Settings.hits = "outliers" (and hits_kept) in pyibs.pipeline: every application
    processes its series with the same selection."""
    from pyibs.pipeline import Settings, hit_selection, process_series

    raw = faulted("sign flip")
    settings = Settings(record_length=None, hits="outliers")
    _, kept = process_series(raw, settings)
    assert 4 not in kept and len(kept) == N_IMPACTS - 1
    assert hit_selection(raw, Settings()) is None  # the default: double impacts only
    _, kept = process_series(raw, Settings(record_length=None, hits_kept=5))
    assert len(kept) == 5 and 4 not in kept
    with pytest.raises(ValueError, match="hits='best'"):
        Settings(hits="best")
    with pytest.raises(ValueError, match="hits_kept=0"):
        Settings(hits_kept=0)


def test_review_cases_double_hits_kept_one_impact_and_offsets():
    """From the review: "outliers" keeps double hits where the settings keep them, a
    single (chosen) impact is not selected among, one impact has no coherence, and a
    force offset over the record does not move the gain ratio."""
    from pyibs.gates import coherence_gate
    from pyibs.pipeline import Settings, process_series

    doubled = faulted("double hit")
    keep = Settings(record_length=None, double_impacts="keep", hits="outliers")
    _, kept = process_series(doubled, keep)
    assert 4 in kept
    _, kept = process_series(doubled.select([4]), keep)  # a chosen load impact
    assert list(kept) == [0]
    one = hit_quality(series().select([0]))
    assert all(np.isnan(c) for c in one.coherence.values())
    assert coherence_gate({"S1": one.coherence}).status == "not checked"
    t = series()
    offset = t.replace(forces=t.forces + np.where(np.arange(N_IMPACTS) == 4, 1.0, 0.0)[:, None])
    assert np.abs(hit_quality(offset).gain_ratio[4] - 1).max() < 0.1  # 1 N: was 0.46
    with pytest.raises(ValueError, match="trigger_level=5"):
        hit_quality(t, trigger_level=5)
