"""Tables of the study's extended variants and of the stability diagnostic.

Built from the case records of :meth:`pyibs.study.StudyResult.records`, like
:mod:`pyibs.study.tables`:

- :func:`variants_table`: per material × tip × quantity, the paper's method with the
  factor chosen with hindsight (the best of ``(1, *factors)`` against the reference)
  next to the automatic factor, the automatic factor with the data-derived joint, and
  with GCV-regularised IRFs, and the factor by the second, stability-first rule, alone
  and with the joint (:mod:`pyibs.study.variants`; that rule was formulated after the
  first had been seen on the study, a caveat every table and acceptance list states);
- :func:`stability_confusion` / :func:`stability_table`: the verdict of
  :func:`pyibs.check_stability`, taken before coupling, against what the coupling did;
- :func:`acceptance`: the figures the issue asks for, each with its target.

A case is **observed diverged** when the score found a divergence within the window
(``diverged_at_s`` not None: the prediction beyond ``DIVERGENCE_FACTOR`` × the reference
maximum, λ beyond that many times the applied force, or the coupling's guard). Two
prediction rules are counted, both fixed before the study ran:

- ``"growth"``: the verdict of ``check_stability(..., growth_limit=GROWTH_LIMIT)`` is
  "diverges" — the guard trips, or ``growth`` (``max |X| / |X[0]|`` of the reciprocal
  series over the window) exceeds :data:`pyibs.study.variants.GROWTH_LIMIT`, the score's
  own divergence factor (the study's :func:`~pyibs.study.variants.predicted_stable`);
- ``"verdict"``: the divergence guard alone (``StabilityVerdict.guard_stable``, the
  verdict of ``check_stability`` without a growth limit: growth 10⁴ against the first
  half of the history).
  The growth limit was added after the guard alone was seen to let a ×1000 rise over a
  2 ms window pass; its value is the scorer's constant, not fitted to the outcomes.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from .. import metrics
from ..bandwidth import FORCE_DROP_DB as FORCE_DROP
from .records import StudyRecord
from .tables import HINDSIGHT, HINDSIGHT_CAVEAT, QUANTITY_ROWS, Table, material_tips, merit, pick
from .variants import GROWTH_LIMIT

__all__ = [
    "CAVEAT",
    "RULES",
    "VARIANT_COLUMNS",
    "acceptance",
    "oracle",
    "stability_confusion",
    "stability_table",
    "variants_table",
]

#: Columns of :func:`variants_table`: record ``variant`` → header.
VARIANT_COLUMNS = (
    ("paper", f"paper's method (oracle factor){HINDSIGHT}"),
    ("auto", "auto bandwidth"),
    ("auto+joint", "auto + weakened interface"),
    ("auto+gcv", "auto + regularised IRFs"),
    ("auto-stability", "auto, stability-first"),
    ("auto-stability+joint", "stability-first + weakened interface"),
    ("auto-stability+onset", "stability-first, onset-aligned"),
    ("auto-stability+onset+integrated", "stability-first, onset, accelerations integrated"),
)
#: The automatic-bandwidth rules the acceptance compares with the oracle: variant → name.
RULES = (("auto", "automatic bandwidth"), ("auto-stability", "stability-first rule"))
#: The caveat of the stability-first rule, as the report states it.
CAVEAT = (
    "the stability-first rule (smallest factor within the noise-floor and first-"
    "eigenfrequency bounds whose coupling check_stability predicts stable) was formulated "
    "AFTER the first rule had missed the target on this laboratory: each choice reads only "
    "the parts' data, never the reference, but the choice of the rule was made after "
    "seeing this study, so its figures are not an independent test of it; its fallback "
    "when no factor is predicted stable (the least unstable, not the largest) was set "
    "after runs on laboratory seeds 1 and 2, and seeds 3 and 4 were run only after that."
)
#: The caveat of the onset and integrated variants, as the report states it.
CAVEAT_ONSET = (
    "the onset-aligned and integrated-acceleration variants were formulated AFTER this "
    "study had shown the acceleration cells failing, from a diagnosis on a noise-free "
    "laboratory (examples/acceleration_limit.py: accelerations fail there too, the "
    "laboratory's exact receptances do assemble) and the physics of the driving point "
    "(pyibs.quantities); that they act on accelerations only was decided after onset-"
    "aligned delay-0 displacements had diverged. They read the parts' data only, never the "
    "reference, but their figures are not an independent test of them."
)
EXTENDED = tuple(v for v, _ in VARIANT_COLUMNS[1:])
Rule = Literal["verdict", "growth"]


def oracle(records: Sequence[StudyRecord], material: str, tip: str, quantity: str, delay: int):
    """The paper's method with hindsight: the best time-domain factor of ``(1, *factors)``.

    Among the paper-grid records (original bandwidth and downsampling, all impacts, rigid
    interface, least-squares IRFs) the one ranked best against the reference; None when
    there is none.
    """
    cand = [
        r
        for r in pick(
            records,
            material=material,
            tip=tip,
            quantity=quantity,
            delay=delay,
            domain="time",
            n_avg_all=True,
        )
        if not r.extended and r.bandwidth in ("original", "downsample")
    ]
    return max(cand, key=merit) if cand else None


def _variant(records, m, t, q, d, variant):
    if variant == "paper":
        return oracle(records, m, t, q, d)
    found = pick(records, material=m, tip=t, quantity=q, delay=d, variant=variant)
    return found[0] if found else None


def _factor_text(rec: StudyRecord) -> str:
    return "orig." if rec.factor == 1 else f"ds×{rec.factor}"


def _cell(rec: StudyRecord | None) -> str:
    return "–" if rec is None else f"{rec.symbol} ({_factor_text(rec)})"


def variant_rows(records, delay):
    for m, t in material_tips(records):
        for q, name in QUANTITY_ROWS:
            recs = [_variant(records, m, t, q, delay, v) for v, _ in VARIANT_COLUMNS]
            if any(r is not None for r in recs[1:]):
                yield f"{m} {t}", name, recs


def variants_table(records: Sequence[StudyRecord], delay: int = 1) -> Table:
    """Paper's method (oracle factor) vs auto vs auto + joint vs auto + GCV vs
    stability-first (alone, + joint), one delay."""
    rows, totals = [], [0] * len(VARIANT_COLUMNS)
    for group, name, recs in variant_rows(records, delay):
        rows.append((group, name, *[_cell(r) for r in recs]))
        totals = [a + (0 if r is None else r.peaks) for a, r in zip(totals, recs, strict=True)]
    rows.append(("total", "correct peaks", *[str(x) for x in totals]))
    conv = "the paper's (delay 1)" if delay == 1 else "instantaneous (delay 0)"
    return Table(
        f"Beyond the paper: oracle factor vs automatic bandwidth (force rule, stability-first "
        f"rule), joint, regularised IRFs, {conv} convention",
        ("case", "quantity", *[h for _, h in VARIANT_COLUMNS]),
        tuple(rows),
        (
            "cell: symbol (factor: orig. = no filter, ds×q = downsampled by q); time-domain "
            "IRFs, all clean impacts.",
            f"{HINDSIGHT} the best factor of (1, *the paper's factors), {HINDSIGHT_CAVEAT}; "
            "the other columns never use it: the factor from the parts' records "
            "(pyibs.bandwidth.choose_factor with the stability diagnostic), the joint from "
            "the rods' impedance and the filter corner, the Tikhonov weight by GCV.",
            "stability-first columns: " + CAVEAT,
            "onset columns: " + CAVEAT_ONSET,
        ),
    )


def _predicted_diverging(rec: StudyRecord, rule: Rule) -> bool:
    return not (rec.predicted_stable if rule == "growth" else rec.verdict_stable)


@dataclass(frozen=True)
class Confusion:
    """The stability diagnostic against the observed divergence: ``tp`` (predicted and
    observed diverging), ``fn``, ``fp``, ``tn``, and ``no_verdict`` (records without a
    verdict, counted nowhere else)."""

    tp: int = 0
    fn: int = 0
    fp: int = 0
    tn: int = 0
    no_verdict: int = 0

    @property
    def n(self) -> int:
        return self.tp + self.fn + self.fp + self.tn

    @property
    def tpr(self) -> float | None:
        """``tp / (tp + fn)``; None when no case diverged."""
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else None

    @property
    def tnr(self) -> float | None:
        """``tn / (tn + fp)``; None when every case diverged."""
        return self.tn / (self.tn + self.fp) if self.tn + self.fp else None


def stability_confusion(records: Sequence[StudyRecord], rule: Rule = "growth") -> Confusion:
    """Confusion matrix of the stability diagnostic against the observed divergence.

    Parameters
    ----------
    records : sequence of StudyRecord
        Case records with ``predicted_stable`` (verdict and growth), ``verdict_stable``
        (the guard alone) and ``diverged_at_s``; records without a verdict
        (``predicted_stable`` None) are counted in ``no_verdict`` only.
    rule : {"growth", "verdict"}
        Prediction rule (module docstring).
    """
    if rule not in ("growth", "verdict"):
        raise ValueError(f"rule={rule!r} must be one of ('growth', 'verdict')")
    counts = Counter()
    for rec in records:
        if rec.predicted_stable is None:
            counts["no_verdict"] += 1
            continue
        observed = rec.diverged_at_s is not None
        predicted = _predicted_diverging(rec, rule)
        counts[("tp" if predicted else "fn") if observed else ("fp" if predicted else "tn")] += 1
    return Confusion(**counts)


def _rate(x) -> str:
    return "–" if x is None else f"{x:.2f}"


def stability_table(records: Sequence[StudyRecord]) -> Table:
    """The confusion matrix per rule, over every case and over the paper's grid alone."""
    rows = []
    subsets = (
        ("all cases", records),
        ("paper grid", [r for r in records if not r.extended]),
        ("extended variants", [r for r in records if r.extended]),
    )
    for rule, label in (
        ("growth", f"check_stability(growth_limit={GROWTH_LIMIT:g})"),
        ("verdict", "check_stability() (divergence guard alone)"),
    ):
        for name, sel in subsets:
            if not sel:
                continue
            c = stability_confusion(sel, rule)
            rows.append(
                (
                    label,
                    name,
                    str(c.n),
                    str(c.tp),
                    str(c.fn),
                    str(c.fp),
                    str(c.tn),
                    _rate(c.tpr),
                    _rate(c.tnr),
                )
            )
    return Table(
        "Stability diagnostic (check_stability, before coupling) against the observed outcome",
        ("rule", "cases", "n", "TP", "FN", "FP", "TN", "TPR", "TNR"),
        tuple(rows),
        (
            "positive = diverged within the window (the score's divergence: prediction > "
            f"{metrics.DIVERGENCE_FACTOR:g}× the reference maximum, λ > "
            f"{metrics.DIVERGENCE_FACTOR:g}× the applied force, or the coupling's guard); "
            "TPR = TP/(TP+FN), TNR = TN/(TN+FP). Targets: both ≥ 0.8.",
        ),
    )


def acceptance(records: Sequence[StudyRecord]) -> list[str]:
    """The issue's acceptance figures on these records, one Markdown bullet each."""
    lines = []
    c = stability_confusion(records, "growth")
    cv = stability_confusion(records, "verdict")
    met = all(x is not None and x >= 0.8 for x in (c.tpr, c.tnr))
    lines.append(
        f"- stability diagnostic over {c.n} cases: TPR {_rate(c.tpr)}, TNR "
        f"{_rate(c.tnr)} (verdict of check_stability(growth_limit={GROWTH_LIMIT:g})); "
        f"the divergence guard alone: TPR {_rate(cv.tpr)}, TNR {_rate(cv.tnr)}. "
        "Target both ≥ 0.8: "
        f"{'met' if met else 'NOT met'}."
    )
    delays = sorted({r.delay for r in records if r.extended}, reverse=True)
    columns = [v for v, _ in VARIANT_COLUMNS]
    present = {r.variant for r in records}
    rules = [(columns.index(v), v, name) for v, name in RULES if v in present]
    grid = {j: [0, 0] for j, _, _ in rules}  # over both conventions: rule, oracle
    for d in delays:
        totals = dict.fromkeys(range(len(columns)), 0)
        for _, _, recs in variant_rows(records, d):
            for j, r in enumerate(recs):
                totals[j] += 0 if r is None else r.peaks
        tot_o = totals[0]
        for j, v, name in rules:
            grid[j][0] += totals[j]
            grid[j][1] += tot_o
            lines.append(_ratio_line(f"delay {d}: {name}", totals[j], tot_o, v))
    if len(delays) > 1:
        for j, v, name in rules:
            lines.append(_ratio_line(f"the whole grid (both conventions): {name}", *grid[j], v))
    if "auto-stability" in present:
        lines.append("- caveat: " + CAVEAT)
    if "auto-stability+onset" in present:
        lines.append("- caveat: " + CAVEAT_ONSET)
    lines += _why_auto(records)
    lines += _two_peaks(records, delays)
    return lines


def _ratio_line(what: str, peaks: int, oracle_peaks: int, variant: str) -> str:
    ratio = peaks / oracle_peaks if oracle_peaks else float("nan")
    after = " (formulated after the first rule failed: see the caveat)"
    return (
        f"- {what} {peaks} correct peaks against the oracle factor's {oracle_peaks} "
        f"({ratio:.1%}; target ≥ 90 %: {'met' if ratio >= 0.9 else 'NOT met'})"
        f"{after if variant != 'auto' else ''}."
    )


def _two_peaks(records: Sequence[StudyRecord], delays) -> list[str]:
    """The "≥ 2 correct peaks in every material × tip × quantity" item, read two ways:
    one variant in one convention for every cell (the issue's), and the best of all."""
    cells = [
        (m, t, q)
        for m, t in material_tips(records)
        for q, _ in QUANTITY_ROWS
        if pick(records, material=m, tip=t, quantity=q)
    ]
    if not cells:
        return []
    whole = []
    for v in EXTENDED:
        for d in delays:
            peaks = []
            for m, t, q in cells:
                r = [
                    r
                    for r in pick(records, material=m, tip=t, quantity=q)
                    if r.variant == v and r.delay == d
                ]
                peaks.append(r[0].peaks if r else 0)
            if min(peaks) >= 2:
                whole.append(f"{v} (delay {d}; fewest {min(peaks)})")
    short = []
    for m, t, q in cells:
        ext = [r for r in pick(records, material=m, tip=t, quantity=q) if r.variant in EXTENDED]
        best = max(ext, key=lambda r: r.peaks) if ext else None
        if best is None or best.peaks < 2:
            got = "none" if best is None else f"{best.peaks}: {best.variant}"
            short.append(f"{m} {t} {q} (best {got})")
    n = len(cells)
    return [
        f"- ≥ 2 correct driving-point peaks in all {n} material × tip × quantity by one "
        f"variant in one convention: {', '.join(whole) if whole else 'none'} (target: at "
        f"least one; {'met' if whole else 'NOT met'}).",
        f"- ≥ 2 correct driving-point peaks by the best extended variant of each cell: "
        f"{n - len(short)} of {n}" + (f"; short of it: {', '.join(short)}." if short else "."),
    ]


def _why_auto(records: Sequence[StudyRecord]) -> list[str]:
    """Which criterion set the automatic factors, against the hindsight choices."""
    auto = [r for r in records if r.variant == "auto" and r.auto_min_factor_force is not None]
    if not auto:
        return []
    top: dict[str, int] = {}  # the largest candidate per material
    for g in records:
        top[g.material] = max(top.get(g.material, 1), g.factor)
    forced = sum(r.auto_min_factor_force >= top[r.material] for r in auto)
    at_top = sum(r.factor == top[r.material] for r in auto)
    moved = sum(r.factor != max(r.auto_min_factor_force, r.auto_min_factor_noise) for r in auto)
    hind = [oracle(records, r.material, r.tip, r.quantity, r.delay) for r in auto]
    small = sum(h is not None and h.factor <= 3 for h in hind)
    below = sum(h is not None and h.factor < r.factor for h, r in zip(hind, auto, strict=True))
    return [
        f"- why: the force-spectrum criterion of `choose_factor` (the {FORCE_DROP:g} dB drop) "
        f"asked for the largest candidate factor in {forced} of {len(auto)} choices, and "
        f"{at_top} choices are the largest candidate; the stability criterion moved "
        f"{moved} away from the rule's factor. The hindsight choice is at most 3 in {small} "
        f"of {len(hind)} and below the automatic factor in {below}: the filter that the "
        "force spectrum calls for removes content the couplings still predicted correctly."
    ]
