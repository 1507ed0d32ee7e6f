"""The extended-variant tables and the stability confusion matrix on constructed records."""

import pytest

from pyibs.study.variant_tables import acceptance, oracle, stability_confusion, variants_table
from pyibs.study.variants import GROWTH_LIMIT
from study_records import record, replaced


def outcome(verdict_stable, growth, diverged):
    """A record as the study writes it: the guard's verdict, the growth, the outcome."""
    known = verdict_stable is not None
    return record(
        verdict_stable=verdict_stable,
        predicted_stable=bool(verdict_stable and growth <= GROWTH_LIMIT) if known else None,
        stability_growth=growth,
        diverged_at_s=1e-3 if diverged else None,
    )


def test_confusion_matrix_counts_constructed_outcomes():
    recs = (
        [outcome(False, 2e4, True)] * 3  # the guard trips, it diverged: TP either rule
        + [outcome(True, 10 * GROWTH_LIMIT, True)] * 2  # slow growth: TP by growth only
        + [outcome(True, 1.5, True)]  # missed by both: FN
        + [outcome(True, 2 * GROWTH_LIMIT, False)]  # growth without divergence: FP (growth)
        + [outcome(False, 3e4, False)]  # FP either rule
        + [outcome(True, 1.0, False)] * 4  # TN
        + [outcome(None, None, True)]  # no verdict: not counted
    )
    g = stability_confusion(recs, "growth")
    assert (g.tp, g.fn, g.fp, g.tn, g.n, g.no_verdict) == (5, 1, 2, 4, 12, 1)
    assert g.tpr == pytest.approx(5 / 6) and g.tnr == pytest.approx(4 / 6)
    v = stability_confusion(recs, "verdict")
    assert (v.tp, v.fn, v.fp, v.tn) == (3, 3, 1, 5)
    assert v.tpr == pytest.approx(0.5) and v.tnr == pytest.approx(5 / 6)


def test_confusion_rates_are_none_without_cases_of_a_class():
    c = stability_confusion([outcome(True, 1.0, False)])
    assert c.tpr is None and c.tnr == 1.0
    with pytest.raises(ValueError, match="rule='guess'"):
        stability_confusion([], "guess")


def rec(variant, factor, peaks, *, bandwidth=None, outcome="peaks", quantity="velocity",
        delay=1, error=0.1):  # fmt: skip
    extended = variant != "paper"
    if bandwidth is None:
        bandwidth = "auto" if extended else ("original" if factor == 1 else "downsample")
    return record(
        quantity=quantity, delay=delay, bandwidth=bandwidth, factor=factor,
        variant=variant, extended=extended, outcome=outcome, peaks=peaks, peaks_15=peaks,
        error_rms=error, symbol="✓" * peaks or "O", predicted_stable=True,
        verdict_stable=True,
    )  # fmt: skip


def grid():
    return [
        rec("paper", 1, 1),
        rec("paper", 2, 3),
        rec("paper", 3, 0, outcome="unstable"),
        rec("paper", 4, 9, bandwidth="lowpass"),  # not the paper's method: ignored
        rec("auto", 3, 0, outcome="unstable"),
        rec("auto+joint", 3, 2),
        rec("auto+gcv", 3, 1),
        rec("paper", 1, 4, quantity="acceleration"),
        rec("auto", 1, 4, quantity="acceleration"),
        rec("auto+joint", 1, 1, quantity="acceleration"),
        rec("auto+gcv", 1, 4, quantity="acceleration"),
    ]


def test_oracle_is_the_best_paper_factor_with_hindsight():
    best = oracle(grid(), "aluminium", "steel", "velocity", 1)
    assert (best.factor, best.peaks) == (2, 3)
    assert oracle(grid(), "aluminium", "steel", "velocity", 0) is None


def test_variants_table_cells_and_totals():
    tab = variants_table(grid(), 1)
    rows = {r[1]: r for r in tab.rows}
    assert rows["Velocity"][2:] == ("✓✓✓ (ds×2)", "O (ds×3)", "✓✓ (ds×3)", "✓ (ds×3)",
                                    *["–"] * 4)  # fmt: skip
    assert rows["Acceleration"][2] == "✓✓✓✓ (orig.)"
    assert tab.rows[-1] == ("total", "correct peaks", "7", "4", "3", "5", "0", "0", "0", "0")
    assert "Displacement" not in rows


def test_acceptance_lines_state_the_figures():
    lines = acceptance(grid())
    assert "automatic bandwidth 4 correct peaks against the oracle factor's 7 (57.1%" in lines[1]
    assert "NOT met" in lines[1]
    # no single variant reaches 2 peaks in both cells; the best of each cell does
    assert "by one variant in one convention: none (target: at least one; NOT met)" in lines[2]
    assert "best extended variant of each cell: 2 of 2." in lines[3]
    weak = [r for r in grid() if not (r.variant == "auto+joint" and r.quantity == "velocity")]
    assert "short of it: aluminium steel velocity (best 1: auto+gcv" in acceptance(weak)[3]
    strong = [*grid(), rec("auto-stability", 1, 2),
              rec("auto-stability", 1, 3, quantity="acceleration")]  # fmt: skip
    line = next(ln for ln in acceptance(strong) if "one convention" in ln)
    assert "auto-stability (delay 1; fewest 2) (target: at least one; met)" in line


def test_acceptance_states_both_rules_and_the_caveat():
    recs = [
        *grid(),
        rec("auto-stability", 2, 3),
        rec("auto-stability", 1, 4, quantity="acceleration"),
        rec("auto-stability+joint", 2, 1),
    ]
    tab = variants_table(recs, 1)
    assert tab.header[-4:-2] == ("auto, stability-first", "stability-first + weakened interface")
    assert tab.rows[-1][-4:-2] == ("7", "1") and tab.rows[-1][2] == "7"
    assert any("formulated AFTER" in n for n in tab.notes)
    lines = acceptance(recs)
    assert "automatic bandwidth 4 correct peaks against the oracle factor's 7 (57.1%" in lines[1]
    assert "stability-first rule 7 correct peaks against the oracle factor's 7 (100.0%" in lines[2]
    assert "met)" in lines[2] and "formulated after the first rule failed" in lines[2]
    assert lines[3].startswith("- caveat:") and "after seeing this study" in lines[3]
    assert not any("caveat" in ln for ln in acceptance(grid()))


def test_acceptance_says_which_criterion_set_the_automatic_factor():
    recs = [  # velocity: the force rule asked for 4 (the largest)
        replaced(r, auto_min_factor_force=r.factor + 1, auto_min_factor_noise=1)
        if r.variant == "auto"
        else r
        for r in grid()
    ]
    why = [ln for ln in acceptance(recs) if ln.startswith("- why")]
    assert len(why) == 1
    assert "largest candidate factor in 1 of 2 choices" in why[0]
    assert "moved 2 away" in why[0]  # velocity 3 ≠ 4, acceleration 1 ≠ 2
    assert "below the automatic factor in 1" in why[0]  # velocity: hindsight 2 < 3


def test_acceptance_totals_the_whole_grid_over_both_conventions():
    both = grid() + [replaced(r, delay=0) for r in grid()]
    lines = acceptance(both)
    whole = [ln for ln in lines if "the whole grid" in ln]
    assert len(whole) == 1
    assert "automatic bandwidth 8 correct peaks against the oracle factor's 14 (57.1%" in whole[0]
