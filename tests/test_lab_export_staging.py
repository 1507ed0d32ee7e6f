"""``pyibs lab export`` writes through a staging folder: a failed export leaves no folder
behind, and a user's existing folder exactly as it was.

The failures are real ones injected at one point: pyuff made unimportable (as in an
install without it), or the format writer raising after it has written some files.
Everything else (the laboratory, the files, the folders) is real.
"""

from __future__ import annotations

import sys

import pytest

import pyibs.io
from pyibs.cli import main

LAB = ["--acquisition-time", "0.04", "--impacts", "2", "--quantity", "velocity", "-q"]


def _tree(folder):
    """Every path under ``folder`` with its bytes (None for folders)."""
    return {
        str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None)
        for p in sorted(folder.rglob("*"))
    }


@pytest.fixture
def failing_writer(monkeypatch):
    """``pyibs.io.write`` writes its first three files for real, then raises OSError."""
    real = pyibs.io.write
    calls = []

    def write(obj, path, **options):
        calls.append(path)
        if len(calls) > 3:
            raise OSError(28, "No space left on device (injected)")
        return real(obj, path, **options)

    monkeypatch.setattr(pyibs.io, "write", write)
    return calls


def test_without_pyuff_no_folder_is_left(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "pyuff", None)  # `import pyuff` raises ImportError
    out = tmp_path / "data"
    assert main(["lab", "export", "--out", str(out), "--format", "uff", *LAB]) == 1
    assert "pyuff" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_failure_in_a_new_nested_folder_leaves_nothing(tmp_path, failing_writer, capsys):
    out = tmp_path / "new" / "deeper" / "data"
    assert main(["lab", "export", "--out", str(out), "--format", "native", *LAB]) == 1
    assert "No space left" in capsys.readouterr().err
    assert len(failing_writer) == 4  # three files were written before the failure
    assert list(tmp_path.iterdir()) == []


def test_failure_in_an_existing_folder_changes_nothing(tmp_path, failing_writer):
    out = tmp_path / "measurements"
    out.mkdir()
    (out / "notes.txt").write_text("my notes", encoding="utf-8")
    (out / "S1_velocity_1.npz").write_bytes(b"an earlier file of that name")
    (out / "sub").mkdir()
    before = _tree(tmp_path)
    assert main(["lab", "export", "--out", str(out), "--format", "native", *LAB]) == 1
    assert _tree(tmp_path) == before


def test_success_in_an_existing_folder_keeps_other_files(tmp_path):
    out = tmp_path / "measurements"
    out.mkdir()
    (out / "notes.txt").write_text("my notes", encoding="utf-8")
    (out / "S1_velocity_1.npz").write_bytes(b"an earlier file of that name")
    assert main(["lab", "export", "--out", str(out), "--format", "native", *LAB]) == 0
    names = sorted(p.name for p in out.iterdir())
    series = [f"S{r}_velocity_{k}.npz" for r in (0, 1, 2) for k in (1, 2)]
    assert names == sorted([*series, "job.toml", "notes.txt"])  # no staging folder left
    assert (out / "notes.txt").read_text(encoding="utf-8") == "my notes"
    assert pyibs.io.read(out / "S1_velocity_1.npz").n_impacts == 2  # replaced


def test_success_in_a_new_nested_folder(tmp_path):
    out = tmp_path / "a" / "b"
    assert main(["lab", "export", "--out", str(out), "--format", "native", *LAB]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["a"]
    assert [p.name for p in (tmp_path / "a").iterdir()] == ["b"]
    assert len(list(out.iterdir())) == 7


def test_out_that_is_a_file_is_refused(tmp_path, capsys):
    out = tmp_path / "data"
    out.write_text("a file", encoding="utf-8")
    assert main(["lab", "export", "--out", str(out), "--format", "native", *LAB]) == 1
    assert "not a folder" in capsys.readouterr().err
    assert out.read_text(encoding="utf-8") == "a file"
    assert [p.name for p in tmp_path.iterdir()] == ["data"]
