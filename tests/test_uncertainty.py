"""Prediction bands (issue 20): the conformal arithmetic against a hand computation, the
order statistic, the peak definition, and the band of a job in its outputs."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

import pyibs
import pyibs.job as pj
from pyibs import metrics
from pyibs import uncertainty as u
from pyibs.job.report import records as job_records
from pyibs.lab import LabConfig, paper_experiment
from pyibs.lab.export import export_experiment
from pyibs.models import EN_AW_7075, Rod, bar, newmark_irf


@pytest.fixture(scope="module")
def coupled():
    """The README's two aluminium rods (Newmark IRFs), coupled under a Hann force."""
    dt = 1 / 102_400
    parts = [
        newmark_irf(bar(name, Rod(EN_AW_7075, length), 20), dt, 1024, "velocity")
        for name, length in (("S1", 0.3), ("S2", 0.6))
    ]
    force = np.hanning(20) * 100.0
    return pyibs.couple(parts, [("S1:2", "S2:1")], {"S1:1": force}, 400)


def _made_up() -> u.Calibration:
    # 19 scores 0.01 … 0.19 per peak (peak k shifted by k/100); time constants per level
    rows = tuple(tuple((j + k) / 100 for j in range(1, 20)) for k in range(5))
    return u.Calibration({"velocity": rows}, {"velocity": {0.9: 0.05, 0.8: 0.03}}, {})


def test_a_made_up_calibration_file_reads_back(tmp_path):
    text = """[meta]
scale = "window"
[conformal.recommended.velocity]
peak_scores = [[0.3, 0.1, 0.2], [0.1], [0.1], [0.1], [0.1]]
time_levels = [0.9]
time_constants = [0.05]
"""
    (tmp_path / "cal.toml").write_text(text, encoding="utf-8")
    cal = u.load_calibration(tmp_path / "cal.toml")
    assert cal.peak_constant("velocity", 1, 0.5) == 0.2  # ⌈4 · 0.5⌉ = 2nd of 0.1, 0.2, 0.3
    assert cal.time_constant("velocity", 0.9) == 0.05
    (tmp_path / "bad.toml").write_text(text.replace("window", "peak"), encoding="utf-8")
    with pytest.raises(ValueError, match=r"bad.toml: meta.scale must be"):
        u.load_calibration(tmp_path / "bad.toml")
    with pytest.raises(ValueError, match=r"recipe='paper': .*cal.toml calibrates the pred"):
        u.load_calibration(tmp_path / "cal.toml", recipe="paper")


def test_order_statistic_is_the_split_conformal_rank():
    assert u.order_statistic([3.0, 1.0, 2.0], 0.5) == 2.0  # ⌈4 · 0.5⌉ = 2nd
    assert u.order_statistic([3.0, 1.0, 2.0], 0.8) == math.inf  # ⌈3.2⌉ = 4 > 3
    scores = np.arange(24.0)  # n = 24 at 90 %: the ⌈25 · 0.9⌉ = 23rd smallest
    assert u.order_statistic(scores[::-1], 0.9) == 22.0
    with pytest.raises(ValueError, match=r"level=1.2 must be a number in \(0, 1\)"):
        u.order_statistic(scores, 1.2)


def test_calibrated_band_against_a_hand_computation(coupled):
    band = u.calibrated_band(coupled, "S1:1", level=0.9, calibration=_made_up())
    y = np.asarray(coupled.response("S1:1"))
    # by hand: the reference-peak rule of metrics.score on the prediction (velocity: the
    # frame as it is), its first five; half-width = the 18th of 19 scores × |ŷ_k|
    hi_range = metrics.PEAK_PROMINENCE * np.ptp(y)
    x = metrics.find_extrema(y, hi_range)
    big = np.abs(y[x.indices]) >= metrics.PEAK_LEVEL * np.abs(y).max()
    idx = x.indices[big][:5]
    assert [p.index for p in band.peaks] == idx.tolist() and len(idx) == 5
    top = np.abs(y).max()
    for k, (p, i) in enumerate(zip(band.peaks, idx, strict=True)):
        c = (18 + k) / 100
        assert p.number == k + 1 and p.value == y[i] and p.time == coupled.time[i]
        np.testing.assert_allclose([p.lower, p.upper], [y[i] - c * top, y[i] + c * top])
    half_t = 0.05 * top
    np.testing.assert_allclose(band.upper - band.prediction, half_t)
    np.testing.assert_allclose(band.prediction - band.lower, half_t)
    with pytest.raises(ValueError, match=r"level=0.95: the time-domain band is calibrated"):
        u.calibrated_band(coupled, "S1:1", level=0.95, calibration=_made_up())


def test_band_coverage_reads_the_truth_at_the_predicted_peaks(coupled):
    band = u.calibrated_band(coupled, "S1:1", level=0.9, calibration=_made_up())
    y = np.asarray(coupled.response("S1:1"))
    inside, samples = band.coverage(y, 2 * coupled.dt)  # the prediction itself: all inside
    assert inside.all() and samples == 1.0
    far = y + 10 * np.abs(y).max()
    inside, samples = band.coverage(far, 2 * coupled.dt)
    assert not inside.any() and samples == 0.0
    # the truth at a peak: the same kind's extreme within the tolerance, not the sample
    i, kind = band.peaks[0].index, band.peaks[0].kind
    moved = np.roll(y, 1)
    window = moved[i - 1 : i + 2]
    assert u.peak_values(moved, [i], [kind], 1)[0] == kind * (kind * window).max()
    low = next(p for p in band.peaks if p.kind == -1)  # a minimum: the lowest nearby
    window = moved[low.index - 1 : low.index + 2]
    assert u.peak_values(moved, [low.index], [-1], 1)[0] == window.min()


def test_committed_calibration_matches_its_set_and_the_installed_rules():
    """The committed constants are of the calibration set and of the rules installed:
    a rule changed without recalibrating fails here (and the band says it is stale)."""
    from pyibs.lab import set_hash
    from pyibs.prediction import rules_hash

    for recipe in u.CALIBRATED_RECIPES:
        cal = u.load_calibration(recipe=recipe)
        assert cal.meta["set"] == "calibration" and cal.meta["recipe"] == recipe
        assert cal.meta["set_hash"] == set_hash("calibration")
        assert cal.meta["rules_hash"] == rules_hash()
        assert cal.meta["coupling_growth"] == u.guard_signature()
        for q in ("displacement", "velocity", "acceleration"):
            assert len(cal.peaks[q]) == u.N_PEAKS
            assert sorted(cal.time[q]) == [0.8, 0.9, 0.95]
            assert all(list(r) == sorted(r) for r in cal.peaks[q])
        # the paper recipe's full-bandwidth accelerations diverge in all but 2 of the 24
        # calibration scenarios under the coupling's guard (issue 28): no band for them
        banded = ("displacement", "velocity", "acceleration")[: 3 if recipe != "paper" else 2]
        assert all(0.9 in u.finite_levels(cal, q) for q in banded), recipe
        if recipe == "paper":
            assert u.finite_levels(cal, "acceleration") == ()


def test_a_stale_calibration_says_so(coupled):
    from pyibs.prediction import rules_hash

    cal = dataclasses.replace(_made_up(), meta={"rules_hash": "0" * 16, "recipe": "paper"})
    band = u.calibrated_band(coupled, "S1:1", level=0.9, calibration=cal)
    assert band.info["stale"] and band.info["recipe"] == "paper"
    assert "WARNING: calibrated with rules 0000000000000000" in band.meaning
    # the same rules under another divergence guard: stale too
    meta = {"rules_hash": rules_hash(), "coupling_growth": "displacement 1e4", "recipe": "paper"}
    band = u.calibrated_band(
        coupled, "S1:1", level=0.9, calibration=dataclasses.replace(cal, meta=meta)
    )
    assert band.info["stale"] and "guard 'displacement 1e4'" in band.meaning


# ------------------------------------------------------------------------------ jobs
@pytest.fixture(scope="module")
def lab():
    """The laboratory's paper experiment, short records of 3 impacts."""
    return paper_experiment(
        "aluminium", "steel", seed=2, config=LabConfig(duration=0.08, n_impacts=3)
    )


def test_choices_and_bootstrap_bands_of_a_prediction(lab):
    series = lab.series
    tests = {p: series[p]["velocity"] for p in ("S1", "S2")}
    sym = {p: {f"{p}:1": f"{p}:2", f"{p}:2": f"{p}:1"} for p in tests}
    load = {"S1:1": series["S0"]["velocity"][0]}
    kw = {"symmetry": sym, "duration": 0.002}
    pred = pyibs.predict(tests, [("S1:2", "S2:1")], load, **kw)
    y = np.asarray(pred.coupled.response("S1:1"))
    for method in ("choices", "bootstrap"):
        if method == "choices":
            b = u.band(pred, tests, [("S1:2", "S2:1")], load, method=method, **kw)
        else:  # the prediction keeps its records, interface and symmetry
            b = u.band(pred, method=method, resamples=2, seed=1)
        assert b.method == method and b.dof == "S1:1" and len(b.peaks) >= 1
        np.testing.assert_array_equal(b.prediction, y)
        for p in b.peaks:  # the prediction lies in its own band
            assert p.lower <= p.value <= p.upper and p.value == y[p.index]
        assert np.all(b.lower <= b.upper)
    assert b.info["resamples"] == 2 and b.info["seed"] == 1
    with pytest.raises(ValueError, match="method='magic' must be one of"):
        u.band(pred, method="magic")
    with pytest.raises(ValueError, match="method='choices' needs the tests"):
        u.band(pred, method="choices")
    with pytest.raises(ValueError, match="method='bootstrap' takes the prediction alone"):
        u.band(pred, method="bootstrap", **kw)
    with pytest.raises(ValueError, match=r"alone .*\['tests', 'load'\] are for method='choices'"):
        u.band(pred, tests, None, load, method="conformal")


def test_the_bootstrap_band_runs_in_parallel_and_resumes(lab, tmp_path):
    # one bootstrap (pyibs._resampling, the job's too): a resample's draw depends on the
    # seed and its index only, so a process pool gives the serial band to the bit, and a
    # store gives back the resamples it holds
    series = lab.series
    tests = {p: series[p]["velocity"] for p in ("S1", "S2")}
    sym = {p: {f"{p}:1": f"{p}:2", f"{p}:2": f"{p}:1"} for p in tests}
    load = {"S1:1": series["S0"]["velocity"][0]}
    pred = pyibs.predict(tests, [("S1:2", "S2:1")], load, symmetry=sym, duration=0.002)
    serial = u.bootstrap_band(pred, resamples=3, seed=4)
    pooled = u.bootstrap_band(pred, resamples=3, seed=4, jobs=2)
    np.testing.assert_array_equal(serial.lower, pooled.lower)
    np.testing.assert_array_equal(serial.upper, pooled.upper)
    first = u.bootstrap_band(pred, resamples=2, seed=4, store=tmp_path)
    again = u.bootstrap_band(pred, resamples=3, seed=4, store=tmp_path)
    assert first.info["cached"] == 0 and again.info["cached"] == 2
    np.testing.assert_array_equal(again.upper, serial.upper)
    with pytest.raises(ValueError, match="made from IRFs"):
        u.bootstrap_band(dataclasses.replace(pred, plan=None), resamples=2)


@pytest.fixture(scope="module")
def exported(lab, tmp_path_factory):
    """The laboratory's velocity series as native files, and their job."""
    exp = lab
    folder = tmp_path_factory.mktemp("lab")
    export_experiment(exp, folder, format="native", quantities=("velocity",), record_length=0.05)
    return folder


def _job(folder, tmp_path, extra: str = ""):
    text = (folder / "job.toml").read_text(encoding="utf-8")
    assert "results-velocity" in text
    path = folder / f"job-{tmp_path.name}.toml"
    path.write_text(text.replace("results-velocity", str(tmp_path / "out")) + extra, "utf-8")
    return pj.load_job(path)


@pytest.fixture(scope="module")
def ran(exported, tmp_path_factory):
    """The job run once (the default band), its files written; the PNGs left out (4 s),
    the figure is checked in memory."""
    tmp = tmp_path_factory.mktemp("run")
    job = _job(exported, tmp)
    job = dataclasses.replace(job, output=dataclasses.replace(job.output, figures=False))
    return pj.run_job(job), tmp / "out"


def _num(x, sign=1):
    return sign * math.inf if x is None else x  # JSON writes a non-finite bound as null


def test_a_job_reports_the_calibrated_band(ran):
    result, out = ran
    assert result.job.uncertainty.method == "conformal" and result.job.uncertainty.level == 0.9
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    unc = data["uncertainty"]
    assert unc["method"] == "conformal" and unc["dof"] == "S1:1" and unc["level"] == 0.9
    assert 1 <= len(unc["peaks"]) <= u.N_PEAKS
    recipe = result.recipe.name
    assert result.recipe.calibrated and unc["recipe"] == recipe == "paper"
    expected = u.calibrated_band(result.coupled, "S1:1", recipe=recipe, level=0.9)
    for p, b in zip(unc["peaks"], expected.peaks, strict=True):
        assert _num(p["lower"], -1) == b.lower <= p["value"] == b.value <= _num(p["upper"])
        assert _num(p["upper"]) == b.upper
        assert p["reference_inside"] == bool(b.lower <= p["reference"] <= b.upper)
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "## Prediction band" in report and "What it means and assumes" in report


def test_the_band_is_numbered_as_the_reference_peaks(ran):
    """The outputs name each band peak by the score's reference peak it falls on (the
    bootstrap's numbering) and leave out the prediction's other extrema (a trough near
    zero between two pulses that the reference's peak rule drops)."""
    from types import SimpleNamespace as NS

    from pyibs.job.peaks import band_numbers, comparison_tolerance, reference_peaks
    from pyibs.job.uncertainty_table import numbered_peaks

    score = NS(reference_peak_times=(0.2, 0.5, 0.8), reference_peak_kinds=(1, -1, 1))
    c = NS(time=np.arange(10) * 0.1, reference=np.arange(10.0), score=score, time_tolerance=0.1)
    peaks = [NS(index=i, kind=k) for i, k in ((2, 1), (3, -1), (4, -1), (7, -1), (10, 1))]
    # 3: a trough two samples from peak 2 (tolerance 1); 4: peak 2; 7: a minimum, peak 3 is
    # a maximum; 10: beyond the tolerance of peak 3
    assert band_numbers(NS(peaks=peaks), c) == [1, None, 2, None, None]
    # the closest pair first: a trough one sample before a reference peak does not take
    # its number from the band's extremum on it (band order would have given [1, None])
    near = [NS(index=4, kind=-1), NS(index=5, kind=-1)]
    c5 = NS(**{**vars(c), "score": NS(reference_peak_times=(0.5,), reference_peak_kinds=(-1,))})
    assert band_numbers(NS(peaks=near), c5) == [None, 1]

    result, out = ran
    c = next(c for c in result.comparisons if c.dof == result.band.dof)
    ref, named = reference_peaks(c), numbered_peaks(result)
    assert named and all(name.startswith("reference peak ") for name, _ in named)
    for name, p in named:
        n = int(name.split()[-1])
        assert ref.kinds[n - 1] == p.kind
        assert abs(ref.indices[n - 1] - p.index) <= comparison_tolerance(c)
    report = (out / "report.md").read_text(encoding="utf-8").split("## Prediction band")[1]
    rows = [line for line in report.split("## ")[0].splitlines() if line.startswith("| ")]
    assert len(rows) == len(named) + 1  # the header


def test_results_json_and_the_band_gate_name_the_reference_peaks_as_the_report(ran):
    """results.json names each band peak's reference peak as the report's band table
    does; the band's gate judges every peak of the band (its claim is about each predicted
    peak) and says how many fall on the reference's peaks; the verdict in results.json is
    the report's."""
    _, out = ran
    data = json.loads((out / "results.json").read_text(encoding="utf-8"))
    peaks = data["uncertainty"]["peaks"]
    report = (out / "report.md").read_text(encoding="utf-8")
    table = report.split("## Prediction band")[1].split("## ")[0]
    rows = [line for line in table.splitlines() if "imum) |" in line]  # (maximum), (minimum)
    named = [int(row.split("|")[1].split()[0]) for row in rows]  # "| 2 (maximum) | …"
    assert named and [p["reference_peak"] for p in peaks if p["reference_peak"]] == named
    assert len(named) < len(peaks)  # extrema of the prediction on no reference peak
    (gate,) = [g for g in data["meta"]["gates"]["gates"] if g["gate"] == "band"]
    inside = sum(p["reference_inside"] for p in peaks)
    assert (f"inside at {inside} of the band's {len(peaks)} peaks ({len(named)} on the "
            "reference's peaks") in gate["figure"]  # fmt: skip
    words = {"pass": "**Yes", "warn": "**With care", "fail": "**No"}
    verdict = data["meta"]["gates"]["verdict"]
    assert report.split("## Can this data be trusted?")[1].lstrip().startswith(words[verdict])


def test_the_figure_shows_the_band(ran):
    import matplotlib.pyplot as plt

    from pyibs.job.report import figures

    result, _ = ran
    fig = figures(result)["coupled_vs_reference.png"]
    ax = fig.axes[0]
    assert "90% band (conformal)" in ax.get_legend_handles_labels()[1]
    # the shaded band spans the window on the panel's time axis (ms, as the traces)
    spans = [c.get_paths()[0].vertices[:, 0] for c in ax.collections if c.get_paths()]
    line_t = ax.get_lines()[0].get_xdata()
    assert any(np.isclose(v.max(), line_t.max()) and v.min() <= line_t.min() for v in spans)
    # error bars at the peaks the table lists, not at the extrema it leaves out
    from matplotlib.collections import LineCollection

    from pyibs.job.uncertainty_table import numbered_peaks

    bars = [x for b in ax.collections if isinstance(b, LineCollection) for x in b.get_segments()]
    at = sorted(float(seg[0][0]) for seg in bars)
    assert np.allclose(at, sorted(1e3 * p.time for _, p in numbered_peaks(result)))
    plt.close("all")


def test_uncertainty_none_reports_no_band(exported, tmp_path):
    job = _job(exported, tmp_path, '\n[uncertainty]\nmethod = "none"\n')
    result = pj.run_job(job, write=False)
    assert result.band is None
    rec = job_records(result)["uncertainty"]
    assert rec["method"] == "none" and rec["peaks"] == []


def test_a_job_processed_otherwise_than_its_recipe_gets_no_calibrated_band(exported, tmp_path):
    """The band describes the errors of the recipe's own processing: a job that states
    another bandwidth gets no band, and the note names the key."""
    text = "\n[uncertainty]\nlevel = 0.9\n"
    job = _job(exported, tmp_path, text)
    job = dataclasses.replace(job, bandwidth=pj.Bandwidth("downsample", 2))
    result = pj.run_job(job, write=False)
    assert result.band is None and result.recipe.calibrated is False
    rec = job_records(result)["uncertainty"]
    assert rec["peaks"] == []
    assert "bandwidth.mode = 'downsample' (the recipe's: 'original')" in rec["note"]


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ('method = "magic"', "uncertainty.method = 'magic' must be one of"),
        ("level = 1.5", r"uncertainty.level = 1.5 must be a number in \(0, 1\)"),
        ("level = 0.85", r"uncertainty.level = 0.85: the conformal band is calibrated, with"),
        ("level = 0.95", r"with a finite band at every peak, at \[0.8, 0.9\] only"),
        ('method = "bootstrap"\nresamples = 1', "uncertainty.resamples = 1 must be an integer"),
        ("resamples = 50", 'uncertainty.resamples is for method = "bootstrap" only'),
        ("colour = 1", "unknown key 'uncertainty.colour'"),
    ],
)
def test_bad_uncertainty_table_names_the_key(table, message):
    from pyibs.job.config import tomllib
    from pyibs.job.uncertainty_table import parse_uncertainty

    with pytest.raises(ValueError, match=message):
        parse_uncertainty(tomllib.loads(table), "job.toml")


def test_uncertainty_bootstrap_runs_the_impact_bootstrap(exported, tmp_path):
    from pyibs.cli import main

    table = '\n[uncertainty]\nmethod = "bootstrap"\nlevel = 0.8\nresamples = 2\n'
    job = _job(exported, tmp_path, table)
    assert job.uncertainty == pj.UncertaintySettings("bootstrap", 0.8, 2)
    assert main(["run", str(job.source), "--no-figures", "-q"]) == 0
    boot = json.loads((tmp_path / "out" / "bootstrap.json").read_text(encoding="utf-8"))
    data = json.loads((tmp_path / "out" / "results.json").read_text(encoding="utf-8"))
    assert data["uncertainty"]["method"] == "bootstrap" and data["uncertainty"]["peaks"] == []
    assert boot["level"] == 0.8 and boot["n_resamples"] == 2


def test_a_recommended_export_runs_the_recipe_and_gets_its_band(lab, tmp_path):
    """`pyibs lab export --recipe recommended`: the job leaves delay, record length and
    bandwidth to the rules, and its band is the recommended recipe's calibration."""
    folder = tmp_path / "lab"
    export_experiment(lab, folder, format="native", quantities=("velocity",), recipe="recommended")
    text = (folder / "job.toml").read_text(encoding="utf-8")
    assert 'recipe = "recommended"' in text
    assert "\ndelay =" not in text and "[bandwidth]" not in text
    result = pj.run_job(_job(folder, tmp_path), write=False)
    rec = result.recipe
    assert rec.name == "recommended" and rec.calibrated and rec.applied
    assert result.band is not None and result.band.info["recipe"] == "recommended"
    with pytest.raises(ValueError, match="recipe='magic' must be 'paper' or 'recommended'"):
        export_experiment(lab, tmp_path / "x", format="native", recipe="magic")


def test_every_processing_key_counts_and_downsampling_by_one_is_the_original(exported, tmp_path):
    """A preprocessing key off the recipe's (here the trigger level) withholds the band;
    ``factor = "auto"`` that picks 1 with mode "downsample" processes as the original
    bandwidth, so the band is given."""
    job = _job(exported, tmp_path)
    other = dataclasses.replace(job.preprocess, trigger_level=0.2)
    result = pj.run_job(dataclasses.replace(job, preprocess=other), write=False)
    assert result.band is None
    note = job_records(result)["uncertainty"]["note"]
    assert "preprocess.trigger_level = 0.2 (the recipe's: 0.05)" in note
    assert "state the recipe's value" in note  # the paper recipe decides nothing
    auto = dataclasses.replace(job, bandwidth=pj.Bandwidth("downsample", "auto"))
    result = pj.run_job(auto, write=False)
    assert result.job.bandwidth.factor == 1 and result.band is not None


def test_a_recommended_export_keeps_a_record_length_asked_for(lab, tmp_path):
    export_experiment(
        lab, tmp_path, format="native", quantities=("velocity",), record_length=0.04,
        recipe="recommended",
    )  # fmt: skip
    assert "record_length = 0.04" in (tmp_path / "job.toml").read_text(encoding="utf-8")
