"""The ablation benchmark's table (``benchmarks/bench_ablation.py``) and its committed copy."""

import dataclasses
import importlib.util
import json
import re
import sys
from importlib import resources
from pathlib import Path

import pytest

from pyibs.lab import EFFECTS, LabConfig
from pyibs.study.ablation import ABLATION_FILE, committed_ablation
from pyibs.study.tables import PAPER_FULL

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_ablation.py"


@pytest.fixture(scope="module")
def ba():
    spec = importlib.util.spec_from_file_location("bench_ablation", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_ablation"] = module  # dataclasses look their module up
    try:
        spec.loader.exec_module(module)
        yield module
    finally:
        sys.modules.pop("bench_ablation", None)


def _meta(text: str) -> dict:
    found = re.match(r"<!-- pyibs-ablation (\{.*\}) -->\n", text)
    assert found, text[:200]
    return json.loads(found.group(1))


def test_ablation_table_on_a_tiny_laboratory(ba):
    # short records, 3 impacts, one group; foam pieces already off in the base, so
    # switching them off changes nothing by construction, while bending is real dynamics
    base = LabConfig(duration=0.04, n_impacts=3, foam_piece_spread=0.0)
    study = dataclasses.replace(
        ba.PAPER_GRID, materials=("aluminium",), tips=("steel",), irf_duration=0.01
    )
    lines = []
    ab = ba.run_ablation(("foam_pieces", "bending"), (0,), base=base, study=study,
                         progress=lines.append)  # fmt: skip
    assert len(lines) == 3 and lines[-1].startswith("[  3/3]")
    assert ab.configurations == (ba.ALL_ON, "foam_pieces", "bending")
    names = {f"aluminium steel {d} {q}" for d in ("time", "freq. (paper idx)")
             for q in ("displacement", "velocity", "acceleration")}  # fmt: skip
    assert set(ab.paper) == names
    assert (
        ab.paper["aluminium steel time velocity"] == PAPER_FULL[("aluminium", "steel", "time")][1]
    )
    for key, cells in ab.cells.items():
        assert set(cells) == names, key
        assert ab.agree(*key) == sum(cells[c] == ab.paper[c] for c in names)
    assert ab.cells[("foam_pieces", 0)] == ab.cells[(ba.ALL_ON, 0)]
    assert ab.moved("foam_pieces", 0) == {} and ba.reading(ab, "foam_pieces") == "no cell moves"
    moved = ab.moved("bending", 0)
    ref, off = ab.cells[(ba.ALL_ON, 0)], ab.cells[("bending", 0)]
    assert moved == {c: (ref[c], off[c]) for c in names if ref[c] != off[c]}

    table = ba.ablation_table(ab)
    assert [r[0] for r in table.rows] == ["all on", "foam_pieces off", "bending off"]
    assert table.rows[1][1:4] == (f"{ab.agree('foam_pieces', 0)} / 6", "0", "–")
    assert table.rows[2][2] == str(len(moved))
    for cell, (old, new) in moved.items():
        assert f"{cell} {old} → {new}" in table.rows[2][3]
    text = ba.fragment(ab, "2026-01-01 00:00 UTC", "abc123", "a machine")
    meta = _meta(text)
    assert meta["commit"] == "abc123" and meta["all_on"] == {"0": ref}
    assert ba.to_markdown(table) in text
    assert "These move no cell: foam_pieces." in text


def test_readings_tell_effects_from_noise(ba):
    paper = {"a": "✓", "b": "O", "c": "∞"}
    on = {0: {"a": "✓", "b": "∞", "c": "∞"}, 1: {"a": "O", "b": "O", "c": "∞"}}
    cells = {}
    for s in (0, 1):
        cells[("all on", s)] = on[s]
        cells[("robust", s)] = {**on[s], "c": "×"}  # moves c on both seeds
        cells[("lucky", s)] = {**on[s], "a": "✓"} if s == 1 else on[s]  # seed 1 only
        cells[("idle", s)] = on[s]
        cells[("twin", s)] = cells[("robust", s)]
    ab = ba.Ablation(("all on", "robust", "lucky", "idle", "twin"), (0, 1), (("m", "t"),),
                     paper, cells, 1.0, 1)  # fmt: skip
    assert [ab.agree("all on", s) for s in (0, 1)] == [2, 2]
    assert ab.agree("lucky", 1) == 3
    assert ba.reading(ab, "robust") == "moves cells on every seed; on every seed: c"
    assert ba.reading(ab, "lucky").startswith("seed 1 only: noise")
    assert ba.reading(ab, "idle") == "no cell moves"
    text = ba.summary(ab)
    assert "robust (agreement -1 / -1; on every seed c)" in text
    assert "one seed only, which is noise: lucky (seed 1: a)" in text
    assert "These move no cell: idle." in text
    assert (
        "The seed alone, every effect on, changes 2 of 3 cells (2 between seeds 0 and 1)" in text
    )
    assert ba.twin_effects(ab) == [("robust", "twin", [(1, 1), (1, 1)])]
    assert "robust and twin (1 of 1 / 1 of 1)" in text
    section = ba.replace_section("# R\n\n## Demo (x)\n\nold\n", "## Laboratory ablation (new)\n")
    assert section.index("ablation (new)") < section.index("## Demo")


def test_committed_ablation_covers_every_effect_and_seed():
    meta, body = committed_ablation()  # the package data, as the demo's report reads it
    assert meta["seeds"] == [0, 1, 2] and re.fullmatch(r"[0-9a-f]{7,40}", meta["commit"])
    assert resources.files("pyibs.study").joinpath(ABLATION_FILE).is_file()
    for cells in meta["all_on"].values():
        assert len(cells) == 24
    for effect in EFFECTS:
        assert f"| {effect} off |" in body, effect
