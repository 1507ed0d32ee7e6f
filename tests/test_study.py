"""The study runner and its report on the quick grid of the virtual laboratory."""

import json

import numpy as np
import pytest

from pyibs import report
from pyibs._study_runner import Runner
from pyibs.estimation import estimate_irf
from pyibs.lab import LabConfig, paper_experiment
from pyibs.study import Case, StudyConfig, run_paper_study, run_study

LAB = LabConfig(duration=0.1)
OUTCOMES = {"unstable", "coupling", "none", "peaks"}
FIELDS = {
    "material", "tip", "quantity", "domain", "bandwidth", "factor", "n_avg", "delay",
    "outcome", "peaks", "peaks_15", "initial_peak_wrong", "error_rms", "error_max",
    "error_rms_unfiltered", "far_error_rms", "irf_time_s", "ibs_time_s", "run_time_s",
}  # fmt: skip


@pytest.fixture(scope="module")
def quick():
    return run_paper_study(StudyConfig.quick(), lab_config=LAB, seed=3)


def test_paper_grid_has_the_papers_cases():
    cases = StudyConfig().cases()
    # per tip, aluminium: 3 quantities × (2 time + 2 frequency + 1 paper-literal) + 2
    # bandwidth variants × 4 factors × 3 × 2 delays + 5 n_avg × 2 delays; POM 7 factors
    assert len(cases) == 2 * (15 + 48 + 10) + 2 * (15 + 84)
    assert len(set(cases)) == len(cases)
    assert {c.delay for c in cases} == {0, 1}
    assert not [c for c in cases if c.domain == "frequency-paper" and c.delay == 0]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"delays": (2,)}, "delays"),
        ({"domains": ("wavelet",)}, "domains"),
        ({"bandwidths": ("resample",)}, "bandwidths"),
        ({"materials": ("steel",)}, "windows"),
    ],
)
def test_bad_config_names_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        StudyConfig(**kwargs)


def test_quick_study_records_are_complete_and_valid_json(quick, tmp_path):
    recs = quick.records()
    assert len(recs) == len(StudyConfig.quick().cases())
    path = report.write_json(tmp_path / "r.json", {"cases": recs})
    loaded = json.loads(path.read_text())["cases"]
    assert len(loaded) == len(recs)
    for rec in loaded:
        assert set(rec) >= FIELDS
        assert rec["outcome"] in OUTCOMES
        assert rec["bandwidth"] in {"original", "downsample", "lowpass"}
        assert rec["delay"] in (0, 1)
        assert 0 <= rec["peaks"] <= rec["peaks_15"] <= rec["n_reference_peaks"]
        scored = rec["outcome"] not in ("unstable", "coupling")
        assert (rec["outcome"] == "none") == (scored and rec["peaks"] == 0)
    # the reference has the wave returns of the 900 mm rod in its window
    assert all(r["n_reference_peaks"] >= 4 for r in loaded)


def test_quick_study_tables(quick):
    tabs = report.tables(quick.records())
    assert {"full_delay1", "full_delay0", "reduced_delay1", "averaging", "delays"} <= set(tabs)
    full = tabs["full_delay1"]
    assert [r[0] for r in full.rows] == ["Displacement", "Velocity", "Acceleration"]
    assert len(full.header) == 1 + 2 * 2  # two groups × two domains
    assert all(c != "–" for row in full.rows for c in row[1:])
    red = tabs["reduced_delay1"]
    assert all(report.HINDSIGHT in c for row in red.rows for c in row[2::2])
    md = report.to_markdown(full)
    assert md.startswith("**Full measurement bandwidth") and md.count("\n|") >= 5
    delays = tabs["delays"]
    assert [r[0] for r in delays.rows] == ["Displacement", "Velocity", "Acceleration"]


def test_study_is_deterministic_for_a_seed():
    cfg = StudyConfig(
        materials=("aluminium",),
        tips=("steel",),
        quantities=("velocity",),
        domains=("time",),
        bandwidths=(),
        averages=(),
        irf_duration=0.02,
    )
    a = run_paper_study(cfg, lab_config=LAB, seed=5).records()
    b = run_paper_study(cfg, lab_config=LAB, seed=5).records()
    keys = ("outcome", "peaks", "peaks_15", "error_rms", "h0_drive")
    assert [[r[k] for k in keys] for r in a] == [[r[k] for k in keys] for r in b]


def test_run_study_refuses_missing_experiments():
    with pytest.raises(ValueError, match="experiments lacks"):
        run_study({}, StudyConfig.quick())


@pytest.fixture(scope="module")
def runner():
    exp = paper_experiment("aluminium", "steel", seed=1, config=LAB)
    return Runner({("aluminium", "steel"): exp}, StudyConfig.quick())


@pytest.mark.parametrize(
    ("domain", "delay", "index"),
    [("frequency", 1, "correct"), ("frequency", 0, "correct"), ("frequency-paper", 1, "paper")],
)
def test_shared_frequency_estimate_equals_estimate_irf(runner, domain, delay, index):
    """The three index readings come from one IFFT(H1); check against the estimator."""
    irf = runner.irf(Case("aluminium", "steel", "acceleration", domain, delay=delay), "S1")
    test = runner.processed("aluminium", "steel", "S1", "acceleration", 0, domain, "original", 1)
    direct = estimate_irf(test, irf.n_samples, method="frequency", delay=delay, index=index)
    assert irf.delay == direct.delay == delay
    np.testing.assert_allclose(
        irf.select(outputs=test.outputs, inputs=(test.input,)).data,
        direct.data,
        rtol=1e-10,
        atol=1e-12 * np.abs(direct.data).max(),
    )


def test_irf_matrices_are_symmetric_and_estimated_per_delay(runner):
    h1 = runner.irf(Case("aluminium", "steel", "acceleration", delay=1), "S1")
    h0 = runner.irf(Case("aluminium", "steel", "acceleration", delay=0), "S1")
    assert (h1.delay, h0.delay) == (1, 0)
    np.testing.assert_array_equal(h1.entry("S1:1", "S1:1"), h1.entry("S1:2", "S1:2"))
    np.testing.assert_array_equal(h1.entry("S1:2", "S1:1"), h1.entry("S1:1", "S1:2"))
    # a separate estimate, not a relabelled copy: the direct term differs
    assert h0.entry("S1:1", "S1:1")[0] != h1.entry("S1:1", "S1:1")[0]


def test_bandwidth_variant_scores_against_the_filtered_reference(runner):
    res = runner.run(Case("aluminium", "steel", "velocity", "time", "downsample", 2))
    assert res.info["fs"] == pytest.approx(LAB.fs / 2)
    assert res.traces.drive_ref.size == res.info["n_steps"]
    # the unfiltered reference is a different signal from the filtered one
    assert not np.allclose(res.traces.drive_raw, res.traces.drive_ref)
    assert np.isfinite(res.errors["error_rms_unfiltered"])


def test_plotting_panels_return_their_axes_and_save_atomically(tmp_path):
    from pyibs import plotting

    t = np.arange(50) * 1e-5
    ax = plotting.responses(t, np.sin(t * 1e4), {"ibs": (t, 1.1 * np.sin(t * 1e4))})
    assert ax.figure is not None and len(ax.lines) == 2
    lo, hi = ax.get_ylim()
    assert hi - lo == pytest.approx(plotting.REFERENCE_YLIM * np.ptp(np.sin(t * 1e4)))
    _fig, axes = plotting.grid(2, 3)
    assert axes.shape == (2, 3)
    path = plotting.save(ax.figure, tmp_path / "sub" / "f.png")
    assert path.read_bytes()[:4] == b"\x89PNG" and [p.name for p in path.parent.iterdir()] == [
        "f.png"
    ]
