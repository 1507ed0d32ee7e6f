"""Outputs that cannot go stale or half-written: the manifest of an output folder, the
previous run's files replaced as one unit, and Ctrl-C sent to a real ``pyibs run``.

The truth is the folder itself: after a successful re-run it holds exactly the new run's
files plus the user's own; after a failed or interrupted one, byte for byte (and mtime
for mtime) what it held before.
"""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time

import pytest

import pyibs.job as pj
from pyibs import io as pio
from pyibs.lab import LabConfig, paper_experiment
from pyibs.lab.export import export_experiment

#: Runs ``pyibs`` (the console script's function) in a fresh interpreter.
PYIBS = [sys.executable, "-c", "import sys; from pyibs.cli import main; sys.exit(main())"]


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    """The laboratory's velocity series (short records, 3 impacts) as binary UFF files."""
    exp = paper_experiment(
        "aluminium", "steel", seed=2, config=LabConfig(duration=0.08, n_impacts=3)
    )
    folder = tmp_path_factory.mktemp("lab")
    export_experiment(
        exp, folder, format="uff", binary=True, quantities=("velocity",), record_length=0.02
    )
    return folder


def _job(exported, tmp_path, name, *, formats=("npz",), figures=False, duration=None):
    """The export's job with its outputs in ``tmp_path / "out"`` (the job file is written
    beside the data, its files are relative to it)."""
    text = (exported / "job.toml").read_text(encoding="utf-8")
    start = text.index("[output]")
    end = text.find("\n[", start + 1)
    output = (
        f'[output]\nfolder = "{(tmp_path / "out").as_posix()}"\n'
        f"formats = {json.dumps(list(formats))}\nfigures = {str(figures).lower()}\n"
    )
    text = text[:start] + output + ("" if end < 0 else text[end:])
    if duration is not None:
        text = text.replace("[coupling]\n", f"[coupling]\nduration = {duration}\n", 1)
        text = text.replace("duration = 0.002\n", "")
    path = exported / f"{tmp_path.name}-{name}"  # beside the data: paths are relative
    path.write_text(text, encoding="utf-8")
    return path


def _snapshot(folder):
    """Every file under ``folder``: relative name → (bytes, mtime in ns)."""
    return {
        p.relative_to(folder).as_posix(): (p.read_bytes(), os.stat(p).st_mtime_ns)
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def _manifest(folder):
    return json.loads((folder / "manifest.json").read_text(encoding="utf-8"))["files"]


def test_rerun_removes_stale_outputs_and_keeps_the_users_files(exported, tmp_path):
    """The issue's case: a re-run with a shorter duration, npz only and no figures leaves
    no coupled.csv and no figure of the previous run; the user's files stay."""
    out = tmp_path / "out"
    first = pj.run_job(
        pj.load_job(_job(exported, tmp_path, "a.toml", formats=("npz", "csv"), figures=True))
    )
    assert {"coupled.csv", "figures/irfs.png"} <= set(first.written)
    listed = _manifest(out)
    assert set(listed) == set(first.written)
    for rel, entry in listed.items():  # the manifest describes the files as written
        data = (out / rel).read_bytes()
        assert entry == {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}
    # what was read, per file, in results.json (and the report's table)
    read = json.loads((out / "results.json").read_text(encoding="utf-8"))["meta"]["files_read"]
    raw = {str(p): t for sub in first.job.substructures for p, t in pj.read_records(sub.records)}
    raw |= {str(p): t for p, t in pj.read_records(first.job.reference.records)}
    assert [r["file"] for r in read] == list(raw)
    for r in read:
        t = raw[r["file"]]
        assert (r["impacts_read"], r["channels"], r["samples"], r["fs_Hz"]) == (
            t.n_impacts, 1 + t.n_outputs, t.n_samples, t.fs
        )  # fmt: skip
        assert r["impacts_used"] + len(r["impacts_excluded"]) == t.n_impacts
        assert all(x["reason"].startswith("double impact") for x in r["impacts_excluded"])
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "**Files read**" in report and "S1_velocity_1.uff" in report
    (out / "notes.txt").write_text("my notes", encoding="utf-8")
    (out / "figures" / "mine.png").write_bytes(b"not pyibs's")
    mine = {"notes.txt": b"my notes", "figures/mine.png": b"not pyibs's"}

    second = pj.run_job(pj.load_job(_job(exported, tmp_path, "b.toml", duration=0.001)))
    on_disk = {p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()}
    assert on_disk == set(second.written) | set(mine) | {"manifest.json"}
    assert set(_manifest(out)) == set(second.written)
    assert all((out / rel).read_bytes() == data for rel, data in mine.items())
    assert pio.read(out / "coupled.npz").n_steps == second.coupled.n_steps
    assert second.coupled.n_steps < first.coupled.n_steps

    # a folder written before manifests existed: its results.json lists the files
    (out / "manifest.json").unlink()
    (out / "coupled.csv").write_text("stale", encoding="utf-8")
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    results["files"].append("coupled.csv")
    (out / "results.json").write_text(json.dumps(results), encoding="utf-8")
    pj.run_job(pj.load_job(_job(exported, tmp_path, "b.toml", duration=0.001)))
    assert not (out / "coupled.csv").exists() and (out / "notes.txt").exists()


def test_failed_commit_puts_the_previous_result_back(exported, tmp_path):
    """A move that fails half-way through the commit (a folder of the user's where the
    new run writes a file) undoes the moves already made."""
    out = tmp_path / "out"
    pj.run_job(pj.load_job(_job(exported, tmp_path, "a.toml")))
    (out / "coupled.csv").mkdir()  # the user's folder, in the way of the CSV output
    (out / "coupled.csv" / "keep.txt").write_text("mine", encoding="utf-8")
    before = _snapshot(out)
    job = pj.load_job(_job(exported, tmp_path, "b.toml", formats=("npz", "csv")))
    with pytest.raises(OSError):
        pj.run_job(job)
    assert _snapshot(out) == before
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]


def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("point", ["uff-read", "commit"])
def test_ctrl_c_leaves_the_previous_result_byte_identical(exported, tmp_path, point):
    """SIGINT to a real ``pyibs run``: while a UFF file is read, and while the outputs
    are being moved into place (the test hook pauses after the first move). The run
    says "interrupted", exits 130, blames no file and leaves the folder as it was."""
    out = tmp_path / "out"
    pj.run_job(pj.load_job(_job(exported, tmp_path, "a.toml")))
    (out / "notes.txt").write_text("my notes", encoding="utf-8")
    before = _snapshot(out)
    marker = tmp_path / "arrived"
    job = _job(exported, tmp_path, "b.toml", formats=("csv", "npz"), duration=0.001)
    env = {**os.environ, "PYIBS_TEST_PAUSE": f"{point}:{marker}", "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(
        [*PYIBS, "run", str(job), "--quiet"],
        env=env,
        # as a terminal's Ctrl-C finds it: a run started in the background of a shell
        # inherits SIGINT ignored, and Python then installs no KeyboardInterrupt handler
        preexec_fn=_sigint_default,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + 60
        while not marker.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert marker.exists(), proc.communicate(timeout=30)
        proc.send_signal(signal.SIGINT)
        _, stderr = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:  # pragma: no cover - only when the test itself fails
            proc.kill()
            proc.communicate()
    assert proc.returncode == 130, stderr
    assert stderr.strip() == "pyibs: interrupted", stderr
    assert _snapshot(out) == before
    assert not [p.name for p in out.iterdir() if p.name.startswith(".")]
