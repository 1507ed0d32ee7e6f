"""Bootstrap bands of a coupling job, on the virtual laboratory.

Truth by construction: the full-data prediction is what the resamples scatter around,
so the bands must contain it (nearly) everywhere in the window, and averaging more
impacts must narrow them (the estimate's noise falls like 1/√n). The laboratory's hand
is steady here (no impact angle or offset scatter, no double impact), so that the
impacts differ by their noise and their force level only, the premise of that 1/√n.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import pyibs.job.bootstrap as pb
from pyibs._resampling import draw_of
from pyibs.cli import main
from pyibs.job import load_job, run_job
from pyibs.lab import LabConfig, paper_experiment
from pyibs.lab.export import export_experiment


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    """The laboratory's velocity job: aluminium, steel tip, 12 impacts of 60 ms."""
    steady = LabConfig(
        duration=0.06,
        n_impacts=12,
        angle_scatter=0.0,
        offset_scatter=0.0,
        double_impact_rate_steel=0.0,
    )
    exp = paper_experiment("aluminium", "steel", seed=3, config=steady)
    folder = tmp_path_factory.mktemp("lab")
    export_experiment(exp, folder, format="native", quantities=("velocity",), record_length=0.02)
    return load_job(folder / "job.toml")


@pytest.fixture(scope="module")
def full(job):
    """The job's result on all its data (a frozen JobResult: the tests only read it)."""
    return run_job(job, write=False)


def _averaging(job, n):
    return dataclasses.replace(job, irf=dataclasses.replace(job.irf, n_averages=n))


@pytest.fixture(scope="module")
def few(job):
    return pb.bootstrap(_averaging(job, 3), 40, seed=5)


@pytest.fixture(scope="module")
def many(job):
    return pb.bootstrap(_averaging(job, 12), 40, seed=5)


@pytest.mark.slow  # the first user of the module's bootstrap fixtures (about 6 s)
def test_bands_contain_the_full_data_estimate(few, many):
    for boot in (few, many):
        assert boot.n_failed == 0 and boot.n_stable > 0.9 * boot.n_resamples
        for dof in boot.lower:
            assert boot.coverage(dof) >= 0.95, dof
            assert np.all(boot.lower[dof] <= boot.upper[dof])
        y = boot.full.coupled.interface_forces
        inside = (y >= boot.interface_lower) & (y <= boot.interface_upper)
        assert inside.mean() >= 0.95


def test_bands_narrow_as_impacts_are_added(few, many):
    for dof in few.lower:
        # 4× the impacts: ≈ half the width; demand a clear narrowing
        assert many.width(dof) < 0.8 * few.width(dof), dof


def test_peak_intervals_and_score_shares(many):
    comps = many.full.comparisons
    tolerance = {c.dof: c.time_tolerance for c in comps}
    assert len(many.peaks) == sum(c.score.n_reference_peaks for c in comps) > 0
    for p in many.peaks:
        assert p.lower <= p.upper and p.time_lower <= p.time_upper
        assert 0.0 <= p.matched <= 1.0
        # the interval is of the same peak: its predicted times reach the reference
        # peak's time within the score's time tolerance
        tol = tolerance[p.dof]
        assert p.time_lower - tol <= p.time <= p.time_upper + tol
    for dist in many.scores.values():
        assert sum(dist.values()) == pytest.approx(1.0)


def test_resample_draws_depend_on_seed_and_index_only(job, full):
    a = pb.bootstrap(job, 5, seed=9, result=full)
    b = pb.bootstrap(job, 5, seed=9, result=full)
    c = pb.bootstrap(job, 5, seed=10, result=full)
    dof = job.load.dof
    assert np.array_equal(a.samples[dof], b.samples[dof])
    assert not np.array_equal(a.samples[dof], c.samples[dof])
    # the first resamples of a longer run are the same resamples
    d = pb.bootstrap(job, 8, seed=9, result=full)
    assert np.array_equal(d.samples[dof][:5], a.samples[dof])


def test_process_pool_gives_the_same_bands(job, full):
    serial = pb.bootstrap(job, 6, seed=2, result=full)
    pool = pb.bootstrap(job, 6, seed=2, result=full, jobs=2)
    assert pool.info.executor == "processes"
    for dof in serial.samples:
        assert np.array_equal(serial.samples[dof], pool.samples[dof])


def test_all_impacts_once_reproduce_the_full_data_coupling(job, full):
    inp = pb._inputs(full)
    out = draw_of(inp, list(full.irfs.values()))
    assert out.stable
    for k, dof in enumerate(inp.labels):
        assert np.array_equal(out.responses[k], full.coupled.response(dof))
    assert np.array_equal(out.interface_forces, full.coupled.interface_forces)
    for c in full.comparisons:  # the scores of the draw are the job's
        assert out.symbols[c.coupling][c.dof] == c.score.symbol
        assert out.matched[c.coupling][c.dof] == tuple(c.score.matched)
    # a prediction beyond the divergence bound counts as diverged
    tight = dataclasses.replace(inp, bound=np.full_like(inp.bound, 1e-12))
    assert not draw_of(tight, list(full.irfs.values())).stable


def test_every_resample_diverged_gives_empty_bands(job, full, monkeypatch):
    # a bound no response meets: every resample counts as diverged (as every one of the
    # paper recipe's acceleration job on the full laboratory does); the bands are NaN
    # and the counts say why, where the summary once failed to reshape no draws at all
    monkeypatch.setattr(
        pb,
        "divergence_bound",
        lambda res, labels: np.zeros(99)[: len(labels) + res.interface_forces.shape[0]],
    )
    b = pb.bootstrap(job, 3, seed=1, result=full)
    assert b.n_diverged == 3 and b.n_stable == 0 and b.diverged_fraction == 1.0
    assert np.isnan(b.lower[job.load.dof]).all() and b.interface_lower.shape[0] == len(
        job.interface
    )
    assert all(np.isnan(p.lower) for p in b.peaks)


def test_resample_indices():
    rng = np.random.default_rng(0)
    picks = pb.resample_indices(rng, [3, 5])
    assert [p.size for p in picks] == [3, 5]
    assert all(p.min() >= 0 and p.max() < n for p, n in zip(picks, [3, 5], strict=True))


def test_store_resumes_a_bootstrap(job, full, tmp_path):
    first = pb.bootstrap(job, 4, seed=1, result=full, store=tmp_path)
    again = pb.bootstrap(job, 6, seed=1, result=full, store=tmp_path)
    assert first.info.n_cached == 0 and again.info.n_cached == 4
    dof = job.load.dof
    assert np.array_equal(again.samples[dof][:4], first.samples[dof])


@pytest.mark.slow
def test_cli_run_with_bootstrap_writes_band_and_table(job, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(job.source), "--out", str(out), "--bootstrap", "6"]) == 0
    text = capsys.readouterr().out
    assert "bootstrap: 6 resamples" in text and "S1:1 reference peak 1" in text
    assert (out / "bootstrap.json").is_file() and (out / "figures" / "coupled_band.png").is_file()
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "## Bootstrap" in report and "bootstrap intervals" in report
    assert "![coupled_band.png](figures/coupled_band.png)" in report
    assert "Files of this section: `bootstrap.json`, `figures/coupled_band.png`" in report
    assert not (out / ".bootstrap-cases").exists()  # every resample done: nothing to resume
    # the band table counts the reference peaks inside their intervals (bootstrap.json)
    boot = json.loads((out / "bootstrap.json").read_text(encoding="utf-8"))
    for dof in boot["bands"]:
        peaks = [q for q in boot["peaks"] if q["dof"] == dof]
        inside = sum(q["lower"] <= q["reference"] <= q["upper"] for q in peaks)
        expected = f"{inside} of {len(peaks)}" if peaks else "–"
        table = report.split("**Band per coupled DOF**")[1].split("**")[0]
        (row,) = [r for r in table.splitlines() if r.startswith(f"| {dof} | ")]
        assert row.split(" | ")[2] == expected, row
    # the data's verdict in the terminal, as results.json gives it
    meta = json.loads((out / "results.json").read_text(encoding="utf-8"))["meta"]
    assert f"can the data be trusted: {meta['gates']['verdict']}" in text
    # run again: the section is replaced, not repeated (no figures: they were checked)
    again = ["run", str(job.source), "--out", str(out), "--bootstrap", "6", "-q", "--no-figures"]
    assert main(again) == 0
    assert (out / "report.md").read_text(encoding="utf-8").count("## Bootstrap") == 1


def test_cli_bad_bootstrap_arguments(job, tmp_path, capsys):
    out = str(tmp_path / "o")
    assert (
        main(
            [
                "run",
                str(job.source),
                "--out",
                out,
                "--no-figures",
                "--bootstrap",
                "4",
                "--jobs",
                "0",
            ]
        )
        == 1
    )
    assert "jobs" in capsys.readouterr().err


def test_job_without_reference_gets_bands_but_no_peaks(job):
    text = job.source.read_text(encoding="utf-8")
    start, end = text.index("[load]"), text.index("[coupling]")
    load = '[load]\ndof = "S1:1"\nsource = "file"\nfile = "S0_velocity_1.npz"\n\n'
    path = job.source.with_name("job_without_reference.toml")
    path.write_text(text[:start] + load + text[end:], encoding="utf-8")
    boot = pb.bootstrap(load_job(path), 6, seed=0)
    assert boot.full.job.reference is None and boot.peaks == () and not boot.scores
    assert boot.coverage() >= 0.95 and boot.width() > 0
    assert len(boot.plot().get_axes()) == len(boot.lower) + 1


def test_figure_has_band_panels(many):
    fig = many.plot()
    axes = fig.get_axes()
    assert len(axes) == 1 + sum(c.coupling == 0 for c in many.full.comparisons)
    assert axes[0].collections  # the band


@pytest.mark.parametrize(
    ("kw", "message"),
    [({"n_resamples": 0}, "n_resamples"), ({"level": 1.0}, "level=1.0 must be in")],
)
def test_bad_arguments(job, kw, message):
    with pytest.raises(ValueError, match=message):
        pb.bootstrap(job, **{"n_resamples": 3, **kw})
