"""Job files: parsing (every error message), running, and atomic outputs."""

from __future__ import annotations

import os
import warnings

import numpy as np
import pytest

import pyibs.job as pj
from pyibs import InstabilityWarning
from pyibs import io as pio
from pyibs.job.records import BandwidthRecord
from pyibs.job.steps import where
from pyibs.lab import LabConfig, paper_experiment
from pyibs.lab.export import export_experiment

GOOD = """
[job]
quantity = "velocity"
[[substructure]]
name = "S1"
files = ["a.npz"]
[[interface]]
a = "S1:2"
[load]
dof = "S1:1"
source = "file"
file = "f.csv"
"""


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """The laboratory's velocity series (short records, 3 impacts) as native files."""
    exp = paper_experiment(
        "aluminium", "steel", seed=2, config=LabConfig(duration=0.08, n_impacts=3)
    )
    folder = tmp_path_factory.mktemp("lab")
    export_experiment(exp, folder, format="native", quantities=("velocity",), record_length=0.02)
    return folder


def _write(tmp_path, text, name="job.toml"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_example_parses_and_documents_every_key(tmp_path):
    job = pj.load_job(_write(tmp_path, pj.EXAMPLE), check_files=False)
    assert [s.name for s in job.substructures] == ["S1", "S2"]
    assert job.interface[0].entry() == ("S1:2", "S2:1")
    assert job.reference.compare == {"S1:1": "S0:1", "S2:2": "S0:2"}
    assert job.output.folder == (tmp_path / "results").resolve()
    for cls in (pj.Preprocess, pj.Bandwidth, pj.IRFSettings, pj.CouplingSettings):
        for name in cls.__dataclass_fields__:
            assert f"{name} =" in pj.EXAMPLE, name


def test_minimal_job_defaults(tmp_path):
    job = pj.load_job(_write(tmp_path, GOOD), check_files=False)
    assert job.name == "job" and job.delay == 1 and job.irf.n_samples == "auto"
    assert job.load.source == "file" and job.load.file == (tmp_path / "f.csv").resolve()
    assert job.interface[0].b is None and job.reference is None


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (("[job]", "[job]\nspeed = 1"), "unknown key 'job.speed'"),
        (('quantity = "velocity"', 'quantity = "strain"'), "job.quantity = 'strain' must be one"),
        (('quantity = "velocity"', ""), "job.quantity is required"),
        (("[job]", '[bandwidth]\nfactor = "auto"\n[job]'), "bandwidth.factor = 'auto' needs mode"),
        (("[job]", '[bandwidth]\nfactor = "fast"\n[job]'), 'must be an integer >= 1 or "auto"'),
        (("[job]", "[bandwidth]\nfactor = 2\n[job]"), "bandwidth.factor = 2 needs mode"),
        (("[job]", "[irf]\nn_samples = -3\n[job]"), "irf.n_samples = -3 must be"),
        (("[job]", '[irf]\nmethod = "frequency"\nform = "truncated"\n[job]'), "irf.form"),
        (
            ("[job]", "[preprocess]\ntrigger_level = 2.0\n[job]"),
            "preprocess.trigger_level = 2.0 must be in (0, 1]",
        ),
        (('files = ["a.npz"]', 'files = ["a.xyz"]'), "substructure[0].files holds 'a.xyz'"),
        (('files = ["a.npz"]', "files = []"), "substructure[0].files must name at least one"),
        (('name = "S1"', 'name = "S1"\ncolour = "red"'), "unknown key 'substructure[0].colour'"),
        (
            ('a = "S1:2"', 'a = "S1:2"\njoint = { stiffness = -1.0 }'),
            "interface[0].joint.stiffness = -1.0 must be > 0",
        ),
        (
            ('a = "S1:2"', 'a = "S1:2"\njoint = { arrangement = "parallel" }'),
            "Joint needs a stiffness",
        ),
        (('[[interface]]\na = "S1:2"', ""), "interface is required"),
        (('file = "f.csv"', ""), 'load.file is required with source = "file"'),
        (
            ('source = "file"', 'source = "reference"'),
            'load.file is given but source = "reference"',
        ),
        (('dof = "S1:1"', "dof = 3"), "load.dof = 3 must be a string"),
        (("[load]", '[output]\nformats = ["xlsx"]\n[load]'), "output.formats holds 'xlsx'"),
        (
            ("[load]", "[coupling]\nn_steps = 5\nduration = 0.1\n[load]"),
            "coupling.duration and coupling.n_steps",
        ),
        (("[load]", '[reference]\nfiles = ["r.npz"]\n[load]'), "reference.compare is required"),
        (("[load]", "[oops]\n[load]"), "unknown key 'oops'"),
        (
            ("[load]", "[preprocess]\nrecord_lenght = 0.05\n[load]"),
            "unknown key 'preprocess.record_lenght' (did you mean 'preprocess.record_length'?)",
        ),
    ],
)
def test_bad_job_names_the_key(tmp_path, change, message):
    old, new = change
    assert old in GOOD
    with pytest.raises(ValueError) as info:
        pj.load_job(_write(tmp_path, GOOD.replace(old, new, 1)), check_files=False)
    assert message in str(info.value)
    assert "job.toml" in str(info.value)


def test_missing_file_names_key_and_path(tmp_path):
    with pytest.raises(
        FileNotFoundError, match=r"substructure\[0\].files\[0\] = 'a.npz': no file .*a.npz"
    ):
        pj.load_job(_write(tmp_path, GOOD))
    with pytest.raises(FileNotFoundError, match="job file"):
        pj.load_job(tmp_path / "none.toml")
    with pytest.raises(ValueError, match="not a valid TOML"):
        pj.load_job(_write(tmp_path, "[job\n"))


def _lab_job(folder, extra=""):
    text = (folder / "job.toml").read_text(encoding="utf-8")
    return text.replace('formats = ["npz"]', 'formats = ["npz", "csv"]') + extra


def test_run_job_writes_everything(exported, tmp_path, roundoff):
    job = pj.load_job(_write(exported, _lab_job(exported), "job_a.toml"))
    job = pj.Job(**{**job.__dict__, "output": pj.Output(tmp_path / "out")})
    calls = []
    res = pj.run_job(job, progress=lambda d, t, label: calls.append((d, t)))
    assert calls[-1][0] == calls[-1][1] == len(calls)
    assert {"coupled.npz", "irf_S1.npz", "results.json", "report.md", "job.toml"} <= set(
        res.written
    )
    assert "figures/coupled_vs_reference.png" in res.written
    back = pio.read(tmp_path / "out" / "coupled.npz")
    np.testing.assert_array_equal(back.response("S1:1"), res.coupled.response("S1:1"))
    assert not [p for p in (tmp_path / "out").iterdir() if p.name.startswith(".pyibs-stage")]
    # physics: momentum enters at S1:1 only, so the interface force is the reaction of
    # S2 and the two sides of the interface move together (compatibility in velocity)
    parts = list(res.irfs.values())
    roundoff.compatible(parts, {job.load.dof: res.force}, res.coupled, "S1:2", "S2:1")
    assert [x.dof for x in res.comparisons] == ["S1:1", "S2:2"]
    score = res.comparisons[0].score
    assert score.n_reference_peaks >= 5 and not score.initial_peak_wrong
    # the export's recipe, the paper's, decides nothing, and its section says so
    assert res.recipe.name == "paper" and not res.recipe.decisions
    report = (tmp_path / "out" / "report.md").read_text(encoding="utf-8")
    section = report.split("## Recipe")[1].split("## ")[0]
    assert "It decides nothing from the records" in section


def test_auto_bandwidth_is_chosen_from_the_substructures(exported, tmp_path):
    """factor = "auto": one factor from the raw substructure records by the recommended
    recipe's rule (issue 17), never the reference; every part, the load and the reference
    are processed with it."""
    from pyibs.recipes import plan

    text = (exported / "job.toml").read_text(encoding="utf-8")
    start = text.index("[bandwidth]")
    end = text.index("\n[", start + 1)
    text = text[:start] + '[bandwidth]\nmode = "downsample"\nfactor = "auto"\n' + text[end:]
    job = pj.load_job(_write(exported, text, "job_auto.toml"))
    res = pj.run_job(job, write=False)
    raw = {s.name: [t for _, t in pj.read_records(s.records)] for s in job.substructures}
    sym = {s.name: s.symmetry for s in job.substructures}
    pairs = [p.entry() for p in job.interface]
    chosen = plan(raw, pairs, symmetry=sym, duration=job.coupling.duration)
    expected = chosen.settings.factor
    reason = next(str(d) for d in chosen.decisions if d.setting == "factor")
    assert res.bandwidth == BandwidthRecord("downsample", expected, True, reason)
    assert res.job.bandwidth.factor == expected
    assert all(h.fs == pytest.approx(raw["S1"][0].fs / expected) for h in res.irfs.values())


def test_failed_run_keeps_previous_outputs(exported, tmp_path, monkeypatch):
    job = pj.load_job(exported / "job.toml")
    job = pj.Job(**{**job.__dict__, "output": pj.Output(tmp_path / "out")})
    first = pj.run_job(job)
    before = {n: p.read_bytes() for n, p in first.written.items()}
    mtimes = {n: os.stat(p).st_mtime_ns for n, p in first.written.items()}

    import pyibs.job.report as jr

    calls = []

    def broken(fig, path, **kw):
        calls.append(path)
        if len(calls) == 2:  # mid-run: one figure written, the next fails
            raise OSError("disk full (injected)")
        return jr.plotting.__dict__["_real_save"](fig, path, **kw)

    monkeypatch.setitem(jr.plotting.__dict__, "_real_save", jr.plotting.save)
    monkeypatch.setattr(jr.plotting, "save", broken)
    with pytest.raises(OSError, match="injected"):
        pj.run_job(job)
    assert len(calls) == 2
    for name, p in first.written.items():
        assert p.read_bytes() == before[name] and os.stat(p).st_mtime_ns == mtimes[name]
    assert not [p for p in (tmp_path / "out").iterdir() if p.name.startswith(".")]


def test_force_file_joint_and_no_reference(exported, tmp_path):
    """A time + force CSV as the load, a stiff joint, no reference: the joint's coupling
    approaches the rigid one as its stiffness grows (truth by construction)."""
    ref = pio.read(exported / "S0_velocity_1.npz")
    force, fs = pj.read_force(exported / "S0_velocity_1.npz", impact=1)
    np.testing.assert_array_equal(force, ref.forces[1])
    t = np.arange(force.size) / fs
    csv = tmp_path / "hammer.csv"
    np.savetxt(csv, np.c_[t, force / 1e3], delimiter=",", header="time [s],hammer [kN]",
               comments="", fmt="%.17g")  # fmt: skip
    base = (exported / "job.toml").read_text(encoding="utf-8")
    base = (
        base[: base.index("[load]")]
        + f"""
[load]
dof = "S1:1"
file = "{csv.as_posix()}"
impact = 0
[coupling]
n_steps = 150
[output]
folder = "{(tmp_path / "o").as_posix()}"
figures = false
"""
    )
    out = {}
    for label, joint in (("rigid", ""), ("joint", "joint = { stiffness = 1e12 }\n")):
        text = base.replace('b = "S2:1"\n', 'b = "S2:1"\n' + joint)
        job = pj.load_job(_write(exported, text, f"job_{label}.toml"))
        assert job.reference is None and job.load.source == "file"
        out[label] = pj.run_job(job, write=False).coupled
    rigid, soft = out["rigid"].response("S1:1"), out["joint"].response("S1:1")
    assert out["rigid"].n_steps == 150
    assert np.abs(soft - rigid).max() < 1e-2 * np.abs(rigid).max()
    assert np.abs(soft - rigid).max() > 0


def test_reader_options_and_label_errors(exported, tmp_path):
    rec = pj.Records((exported / "S1_velocity_1.npz",), dofs={"S1:1": "A:1"})
    ((_, t),) = pj.read_records(rec)
    assert t.input == "A:1" and t.outputs == ("A:1",)
    bad = pj.Records((exported / "S1_velocity_1.npz",), read={"impact_key": "sequence"})
    with pytest.raises(ValueError, match="read option 'impact_key' is not known to read_native"):
        pj.read_records(bad)
    wrong = pj.Records((exported / "S1_velocity_1.npz",), force="S1:2")
    with pytest.raises(ValueError, match="the force is at 'S1:1', force = 'S1:2'"):
        pj.read_records(wrong)
    none = pj.Records((exported / "S1_velocity_1.npz",), responses=("S9:1",))
    with pytest.raises(ValueError, match="none of responses"):
        pj.read_records(none)
    test, _ = pj.preprocess_test(t)
    with pytest.raises(ValueError, match="coupling needs a square matrix"):
        pj.identify([test.replace(outputs=("A:2",))])


def test_where_names_the_step_of_a_value_error():
    """``with where(context)``: a ValueError (a subclass too) comes back as a ValueError
    with the context in front, chained to the original; other errors and results pass."""

    class Odd(ValueError):
        pass

    with pytest.raises(ValueError) as info, where("substructure 'S1'"):
        raise Odd("no clean impact")
    assert type(info.value) is ValueError
    assert str(info.value) == "substructure 'S1': no clean impact"
    cause = info.value.__cause__
    assert isinstance(cause, Odd) and str(cause) == "no clean impact"
    with pytest.raises(KeyError, match="S9"), where("coupling"):
        raise KeyError("S9")
    with where("coupling"):
        value = 2 * 21
    assert value == 42


def test_integrated_accelerations_in_a_job(tmp_path):
    """``[irf] integrate = true``: the parts' acceleration records are identified and
    coupled as their exact integral and the prediction is differentiated back — the
    same numbers as the Python pipeline of those steps (whether it predicts better than
    the accelerations coupled as they are is the recipe's question, judged on held-out
    scenarios, not here)."""
    from pyibs import couple
    from pyibs.quantities import TAIL, differentiated

    exp = paper_experiment(
        "aluminium", "steel", seed=2, config=LabConfig(duration=0.08, n_impacts=3)
    )
    export_experiment(exp, tmp_path, format="native", quantities=("acceleration",),
                      record_length=0.02)  # fmt: skip
    text = (tmp_path / "job.toml").read_text(encoding="utf-8")
    text = text.replace("[preprocess]\n", "[preprocess]\npretrigger = 20\n")
    text = text.replace("delay = 1", "delay = 0") if "delay = 1" in text else text
    text_i = text.replace("[irf]\n", "[irf]\nintegrate = true\n")
    job = pj.load_job(_write(tmp_path, text_i, "integrated.toml"))
    # the differentiation's tail, beyond the window, diverges (growth 3, issue 28): the
    # window's coupling is stable and says so, with no warning counting the tail's steps
    # ("diverged at step 216 of 269" beside "205 steps, stable", issue 29)
    res = pj.run_job(job, write=False)
    assert res.facts.integrated and res.coupled.quantity == "acceleration"
    assert all(h.quantity == "velocity" for h in res.irfs.values())
    # the same steps by hand
    parts = []
    for sub in job.substructures:
        series = [pj.preprocess_test(t, job.preprocess, job.bandwidth, integrate=True)[0]
                  for _, t in pj.read_records(sub.records)]  # fmt: skip
        parts.append(pj.identify(series, irf=job.irf, delay=job.delay, symmetry=sub.symmetry))
    n = res.coupled.n_steps
    n_c = min(n + TAIL, min(p.n_samples for p in parts) - 1)
    with warnings.catch_warnings():  # the differentiation's tail diverges (growth 3, issue 28)
        warnings.simplefilter("ignore", InstabilityWarning)
        raw = couple(parts, [p.entry() for p in job.interface], {job.load.dof: res.force}, n_c)
    by_hand = differentiated(raw, n)
    np.testing.assert_array_equal(by_hand.response("S1:1"), res.coupled.response("S1:1"))
    assert res.coupled.stable and res.comparisons[0].score.n_reference_peaks >= 5
    # the bootstrap resamples the integrated records and differentiates the same way
    from pyibs.job.bootstrap import bootstrap

    boot = bootstrap(job, 4, seed=1, result=res)
    # resamples whose coupling (its differentiation tail included) grows threefold count
    # as diverged (the coupling's guard, issue 28): the others are kept
    kept = boot.samples["S1:1"].shape[0]
    assert kept + boot.n_diverged == 4 and kept >= 2 and boot.samples["S1:1"].shape[1] == n
    assert np.all(np.isfinite(boot.samples["S1:1"]))
    # resampled impacts scatter (off-axis impacts, noise), but the first peak of the
    # differentiated prediction stays where the full data put it
    first = slice(0, n // 4)
    mid = np.median(boot.samples["S1:1"][:, first], axis=0)
    full = res.coupled.response("S1:1")[first]
    assert abs(np.abs(mid).max() / np.abs(full).max() - 1) < 0.2
    bad = text_i.replace('quantity = "acceleration"', 'quantity = "velocity"')
    with pytest.raises(ValueError, match=r"irf\.integrate = true needs"):
        pj.load_job(_write(tmp_path, bad, "bad.toml"))


def test_run_records_give_the_results_json_entries():
    """The typed records of a run (pyibs.job.records) are the ``meta`` entries of
    results.json: a recipe without a plan keeps the short entry, one with a plan the full
    one, in results.json's key order; a decision a stated key
    overruled says so, in the entry and in its report line."""
    from pyibs.job.records import DecisionRecord, FileRecord, RecipeRecord, Timings
    from pyibs.recipes import Decision

    short = RecipeRecord("paper", True, "")
    assert list(short.as_dict()) == ["name", "decisions", "calibrated", "differs"]
    kept = DecisionRecord(Decision("delay", np.int64(0), "a direct term"), "job.delay = 1")
    full = RecipeRecord("recommended", False, "x", (kept,), ("bandwidth.factor",))
    entry = full.as_dict()
    assert list(entry)[:4] == ["name", "calibrated", "differs", "decisions"]
    assert entry["decisions"] == [
        {"setting": "delay", "value": 0, "reason": "a direct term", "applied": False,
         "kept": "job.delay = 1"}
    ]  # fmt: skip
    assert type(entry["decisions"][0]["value"]) is int and not kept.applied
    assert str(kept) == "delay 0: a direct term (not applied: the job states job.delay = 1)"
    f = FileRecord("S1", "a.npz", "S1:1", ("S1:1", "S1:2"), "velocity", 3, 100, 1e3, 3)
    assert f.channels == 3 and "impact_used" not in f.as_dict()
    assert list(Timings(1.0, 2.0, 3.0).as_dict()) == ["identify", "couple", "band"]


def test_report_opens_with_the_gates_and_hits_are_selected(exported, tmp_path):
    """The report's first section says whether the data can be trusted (issue 29);
    ``[preprocess] hits = "outliers"`` drops the hits pyibs.hits rejects, each with its
    reason in results.json, and an unknown choice names the key."""
    text = _lab_job(exported).replace("[preprocess]", '[preprocess]\nhits = "outliers"')
    job = pj.load_job(_write(exported, text, "job_hits.toml"))
    assert job.preprocess.hits == "outliers"
    job = pj.Job(**{**job.__dict__, "output": pj.Output(tmp_path / "out", figures=False)})
    res = pj.run_job(job)
    report = (tmp_path / "out" / "report.md").read_text(encoding="utf-8")
    assert report.split("\n## ")[1].startswith("Can this data be trusted?")
    assert [g.name for g in res.gates][:3] == ["hit quality", "FRF coherence", "reciprocity"]
    channel = ("driving-point sign", "arrival order", "offset and drift", "resonances")
    assert {g.name: g.status for g in res.gates if g.name in channel} == dict.fromkeys(
        channel, "pass"
    )  # the laboratory's clean series, every effect on
    excluded = [e for f in res.files_read if f.role != "load" for e in f.impacts_excluded]
    assert all(e.reason.startswith("hit selection (preprocess.hits): ") for e in excluded)
    bad = _lab_job(exported).replace("[preprocess]", '[preprocess]\nhits = "best"')
    with pytest.raises(ValueError, match=r"preprocess.hits = 'best' must be one of"):
        pj.load_job(_write(exported, bad, "job_bad.toml"))
