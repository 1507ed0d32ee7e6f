"""The traps a new user fell into (issue 29), each reproduced and now closed."""

from __future__ import annotations

import pytest

import pyibs.job as pj
from pyibs.cli import main
from pyibs.job.config import JOB_KEYS
from pyibs.lab import LabConfig, paper_experiment
from pyibs.lab.export import export_experiment


@pytest.fixture(scope="module")
def csv_lab(tmp_path_factory):
    """The laboratory's velocity series (short records, 3 impacts) as CSV files, named as
    the template of ``pyibs config --example`` names them."""
    exp = paper_experiment(
        "aluminium", "steel", seed=2, config=LabConfig(duration=0.08, n_impacts=3)
    )
    folder = tmp_path_factory.mktemp("csv-lab")
    export_experiment(exp, folder, format="csv", quantities=("velocity",))
    return folder


# ------------------------------------------------ the template's recipe decides
def test_template_leaves_every_recipe_key_to_the_recipe():
    """Each key the recipe decides is commented out in its table, its comment naming the
    recipe's rule; no other key of the template is."""
    lines = pj.EXAMPLE.split("\n")
    for key in JOB_KEYS.values():
        table, name = key.split(".")
        at = lines.index(f"[{table}]")
        block = lines[at + 1 : next(i for i in range(at + 1, len(lines)) if not lines[i])]
        (line,) = [k for k, text in enumerate(block) if text.startswith(f"# {name} = ")]
        comment = " ".join(t.split("#")[-1] for t in block[line : line + 3])
        assert "recipe:" in comment, key
        assert not any(t.startswith(f"{name} = ") for t in block), key


def test_template_job_runs_with_every_rule_applied(csv_lab, capsys):
    """The template, run on files of its names: every decision of the recipe is applied
    (before, the template stated delay, pretrigger, record length and factor, and each
    rule printed "(not applied: the job states ...)")."""
    job_file = csv_lab / "job_example.toml"
    job_file.write_text(pj.EXAMPLE, encoding="utf-8")
    assert main(["run", str(job_file), "--no-figures", "--out", str(csv_lab / "res")]) == 0
    printed = capsys.readouterr()
    assert "recipe recommended: delay" in printed.out
    assert "not applied" not in printed.out + printed.err
    report = (csv_lab / "res" / "report.md").read_text(encoding="utf-8")
    assert "not applied" not in report and "remove that key" not in report
