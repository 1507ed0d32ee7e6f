"""The study's result tables (the paper's symbols), built from the study's records.

Each builder takes the list of case records (:class:`~pyibs.study.records.StudyRecord`,
:meth:`pyibs.study.StudyResult.records`)
and returns a :class:`Table`; :func:`to_markdown` renders one. The paper's own tables are
kept here as data for the comparison (``tab:exp_results`` and ``tab:exp_results_MKII``
of the paper).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

from .. import _validation as v
from .._markdown import Table, to_markdown
from ..metrics import INITIAL, WITHIN, WITHIN_WIDE
from .records import VARIANT_FIELDS, StudyRecord

__all__ = [
    "DOMAIN_NAMES",
    "HINDSIGHT",
    "HINDSIGHT_CAVEAT",
    "PAPER_FULL",
    "PAPER_REDUCED",
    "QUANTITY_ROWS",
    "Table",
    "averaging_table",
    "best_reduced",
    "delay_table",
    "full_bandwidth_table",
    "paper_comparison",
    "paper_reduced_comparison",
    "reduced_bandwidth_table",
    "to_markdown",
    "unfiltered_table",
]

QUANTITY_ROWS = (
    ("displacement", "Displacement"),
    ("velocity", "Velocity"),
    ("acceleration", "Acceleration"),
)
DOMAIN_NAMES = {"time": "time", "frequency": "freq.", "frequency-paper": "freq. (paper idx)"}
HINDSIGHT = "†"
#: The caveat of every factor chosen against the reference, written once.
HINDSIGHT_CAVEAT = (
    "CHOSEN WITH HINDSIGHT by comparing with the reference measurement (as in the "
    "paper): not a prediction a user without the reference could make"
)

#: The paper's full-bandwidth table (``tab:exp_results``), (material, tip, domain) →
#: (d, v, a). The paper's frequency-domain IRFs use its literal index reading.
PAPER_FULL = {
    ("pom", "vinyl", "frequency-paper"): ("∞", "∞", "✓¹"),
    ("pom", "vinyl", "time"): ("∞", "O", "✓✓¹"),
    ("pom", "steel", "frequency-paper"): ("∞", "∞", "×¹"),
    ("pom", "steel", "time"): ("∞", "∞", "×¹"),
    ("aluminium", "vinyl", "frequency-paper"): ("O", "O", "∞"),
    ("aluminium", "vinyl", "time"): ("✓", "✓✓", "✓✓✓✓"),
    ("aluminium", "steel", "frequency-paper"): ("∞", "✓", "∞"),
    ("aluminium", "steel", "time"): ("✓✓✓", "✓", "✓✓✓✓"),
}
#: The paper's full-versus-reduced table (``tab:exp_results_MKII``), (material, tip) →
#: original (d, v, a), reduced (d, v, a).
PAPER_REDUCED = {
    ("pom", "vinyl"): (("∞", "O", "✓✓¹"), ("✓✓✓✓+", "✓✓", "✓✓✓✓+")),
    ("pom", "steel"): (("∞", "∞", "×"), ("✓✓✓✓+", "✓✓", "✓✓✓✓")),
    ("aluminium", "vinyl"): (("O", "✓✓", "✓✓✓✓"), ("✓✓✓", "✓✓", "✓✓✓✓")),
    ("aluminium", "steel"): (("✓✓✓", "✓", "✓✓✓✓"), ("✓✓✓✓", "✓", "✓✓✓")),
}


# --------------------------------------------------------------------------- records
#: The fields of a study record (:class:`StudyRecord`, its variant fields included):
#: the keywords :func:`pick` and :func:`first` take.
RECORD_FIELDS = (*StudyRecord.core_fields(), *VARIANT_FIELDS)


def pick(records: Iterable[StudyRecord], **kw) -> list[StudyRecord]:
    """The records whose fields equal every given ``field=value``; a keyword that is not
    one of :data:`RECORD_FIELDS` is a TypeError."""
    v.keywords("pick", kw, RECORD_FIELDS)
    return [r for r in records if all(getattr(r, k) == x for k, x in kw.items())]


def first(records, **kw) -> StudyRecord | None:
    """The first record :func:`pick` finds, or None."""
    v.keywords("first", kw, RECORD_FIELDS)
    found = pick(records, **kw)
    return found[0] if found else None


def _cell(rec: StudyRecord | None) -> str:
    return "–" if rec is None else rec.symbol


def merit(rec: StudyRecord) -> tuple:
    """Order of merit: stable > coupling issue; more peaks; more ±15 % peaks; lower error."""
    stable = rec.outcome not in ("unstable", "coupling")
    err = rec.error_rms if rec.error_rms is not None else np.inf
    return (stable, rec.peaks, rec.peaks_15, not rec.initial_peak_wrong, -err)


def material_tips(records):
    """The (material, tip) groups present in ``records``, in their order."""
    mats = list(dict.fromkeys(r.material for r in records))
    tips = list(dict.fromkeys(r.tip for r in records))
    return [(m, t) for m in mats for t in tips if pick(records, material=m, tip=t)]


_LEGEND = (
    "∞ unstable before the first reference peak · × coupling issue · O no correct peak · "
    f"✓ per consecutive driving-point peak within {WITHIN} (✓✓✓✓+ five or more) · "
    f"¹ initial peak off by more than {INITIAL}"
)


def full_bandwidth_table(records: Sequence[StudyRecord], delay: int = 1) -> Table:
    """The paper's first table: full bandwidth, every IRF domain, per material × tip."""
    orig = pick(records, bandwidth="original", n_avg_all=True, delay=delay)
    domains = list(dict.fromkeys(r.domain for r in orig))
    cols = [(m, t, d) for m, t in material_tips(orig) for d in domains]
    header = ("", *[f"{m} {t} {DOMAIN_NAMES[d]}" for m, t, d in cols])
    rows = []
    for q, name in QUANTITY_ROWS:
        if not pick(orig, quantity=q):
            continue
        rows.append(
            (
                name,
                *[_cell(first(orig, material=m, tip=t, domain=d, quantity=q)) for m, t, d in cols],
            )
        )
    conv = "the paper's (delay 1)" if delay == 1 else "instantaneous (delay 0)"
    return Table(
        f"Full measurement bandwidth, {conv} convention",
        header,
        tuple(rows),
        (_LEGEND,),
    )


def best_reduced(
    records: Sequence[StudyRecord], material: str, tip: str, quantity: str, delay: int
):
    """The best reduced-bandwidth record (chosen with the reference: hindsight)."""
    cand = [
        r
        for r in records
        if r.bandwidth != "original"
        and (r.material, r.tip, r.quantity, r.delay) == (material, tip, quantity, delay)
    ]
    return max(cand, key=merit) if cand else None


def _short(rec: StudyRecord) -> str:
    return {"downsample": "ds", "lowpass": "lp"}[rec.bandwidth] + f"×{rec.factor}"


def reduced_bandwidth_table(records: Sequence[StudyRecord], delay: int = 1) -> Table:
    """The paper's second table: original vs best reduced bandwidth (time-domain IRFs)."""
    sel = pick(records, domain="time", n_avg_all=True, delay=delay)
    groups = material_tips(sel)
    header = ("", *[f"{m} {t} {kind}" for m, t in groups for kind in ("original", "reduced")])
    rows = []
    for q, name in QUANTITY_ROWS:
        if not pick(sel, quantity=q):
            continue
        cells = []
        for m, t in groups:
            cells.append(_cell(first(sel, material=m, tip=t, quantity=q, bandwidth="original")))
            best = best_reduced(sel, m, t, q, delay)
            cells.append("–" if best is None else f"{best.symbol} ({_short(best)}){HINDSIGHT}")
        rows.append((name, *cells))
    conv = "the paper's (delay 1)" if delay == 1 else "instantaneous (delay 0)"
    return Table(
        f"Original versus best reduced bandwidth, {conv} convention",
        header,
        tuple(rows),
        (
            _LEGEND,
            f"{HINDSIGHT} the best of all downsampling (ds) and low-pass-only (lp) factors, "
            f"{HINDSIGHT_CAVEAT}.",
        ),
    )


def averaging_table(records: Sequence[StudyRecord]) -> Table:
    """The averaging study: symbol and driving-point RMS error per n_avg, tip, delay."""
    sel = [r for r in records if r.averaging]
    tips = list(dict.fromkeys(r.tip for r in sel))
    delays = sorted({r.delay for r in sel}, reverse=True)
    mats = list(dict.fromkeys(r.material for r in sel))
    cols = [(m, t, d) for m in mats for t in tips for d in delays]
    header = ("n_avg", *[f"{m} {t} delay {d}" for m, t, d in cols])
    rows = []
    for n in sorted({r.n_avg_requested for r in sel}):
        cells = []
        for m, t, d in cols:
            rec = first(sel, material=m, tip=t, delay=d, n_avg_requested=n)
            cells.append("–" if rec is None else f"{rec.symbol} ({_fmt(rec.error_rms)})")
        rows.append((str(n), *cells))
    return Table(
        "Averaging study (time-domain IRFs, original bandwidth)",
        header,
        tuple(rows),
        ("cell: symbol (relative RMS error of the driving point over the window)",),
    )


def delay_table(records: Sequence[StudyRecord]) -> Table:
    """Correct-peak totals per quantity for both conventions."""
    header = (
        "quantity",
        "cases",
        "peaks delay 1",
        "peaks delay 0",
        f"{WITHIN_WIDE} delay 1",
        f"{WITHIN_WIDE} delay 0",
        "unstable d1 / d0",
        "full-bw time: peaks d1 / d0",
    )
    rows = []
    for q, name in QUANTITY_ROWS:
        sel = pick(records, quantity=q)
        if not sel:
            continue
        d1, d0 = pick(sel, delay=1), pick(sel, delay=0)
        f1 = pick(d1, domain="time", bandwidth="original", n_avg_all=True)
        f0 = pick(d0, domain="time", bandwidth="original", n_avg_all=True)

        def tot(rs, key="peaks"):
            return sum(getattr(r, key) for r in rs)

        def unst(rs):
            return sum(r.outcome == "unstable" for r in rs)

        rows.append(
            (
                name,
                f"{len(d1)} / {len(d0)}",
                str(tot(d1)),
                str(tot(d0)),
                str(tot(d1, "peaks_15")),
                str(tot(d0, "peaks_15")),
                f"{unst(d1)} / {unst(d0)}",
                f"{tot(f1)} / {tot(f0)}",
            )
        )
    return Table(
        "Delay 1 (the paper's convention) against delay 0 (instantaneous, implicit coupling)",
        header,
        tuple(rows),
        (
            f"Totals of consecutive driving-point peaks within {WITHIN} (and {WITHIN_WIDE}) "
            "over every case of the quantity; 'cases' counts delay 1 / delay 0 (the paper's "
            "literal frequency index exists for delay 1 only).",
        ),
    )


def unfiltered_table(records: Sequence[StudyRecord], delay: int = 1) -> Table:
    """Errors of the best reduced-bandwidth cases against the filtered and raw reference."""
    sel = pick(records, domain="time", n_avg_all=True, delay=delay)
    rows = []
    for m, t in material_tips(sel):
        for q, name in QUANTITY_ROWS:
            best = best_reduced(sel, m, t, q, delay)
            orig = first(sel, material=m, tip=t, quantity=q, bandwidth="original")
            if best is None or orig is None:
                continue
            rows.append(
                (
                    f"{m} {t}",
                    name,
                    f"{best.symbol} ({_short(best)})",
                    _fmt(orig.error_rms),
                    _fmt(best.error_rms),
                    _fmt(best.error_rms_unfiltered),
                )
            )
    return Table(
        f"Driving-point RMS error of the best reduced bandwidth, delay {delay}",
        (
            "case",
            "quantity",
            "best reduced",
            "original vs reference",
            "reduced vs filtered reference",
            "reduced vs unfiltered reference",
        ),
        tuple(rows),
        (
            "The reduced-bandwidth prediction is scored against the reference filtered "
            "alike; against the unfiltered reference it also misses the content the filter "
            "removed. Predictions count as zero after a divergence.",
        ),
    )


def paper_comparison(records: Sequence[StudyRecord]) -> tuple[Table, list[str]]:
    """Our full-bandwidth delay-1 symbols next to the paper's, and the disagreements."""
    rows, diffs = [], []
    for (m, t, d), paper in PAPER_FULL.items():
        for (q, name), sym in zip(QUANTITY_ROWS, paper, strict=True):
            rec = first(
                records,
                material=m,
                tip=t,
                domain=d,
                quantity=q,
                delay=1,
                bandwidth="original",
                n_avg_all=True,
            )
            if rec is None:
                continue
            ours = rec.symbol
            rows.append((f"{m} {t} {DOMAIN_NAMES[d]}", name, sym, ours))
            if ours != sym:
                diffs.append(f"{m} {t} {DOMAIN_NAMES[d]} {q}: paper {sym}, pyibs lab {ours}")
    table = Table(
        "The paper's full-bandwidth symbols against this laboratory (delay 1)",
        ("case", "quantity", "paper", "pyibs lab"),
        tuple(rows),
    )
    return table, diffs


def paper_reduced_comparison(records: Sequence[StudyRecord]) -> tuple[int, list[str]]:
    """Cells of the paper's reduced-bandwidth column against ours (delay 1, best factor)."""
    sel = pick(records, domain="time", n_avg_all=True, delay=1)
    n, diffs = 0, []
    for (m, t), (_, reduced) in PAPER_REDUCED.items():
        for (q, _name), sym in zip(QUANTITY_ROWS, reduced, strict=True):
            best = best_reduced(sel, m, t, q, 1)
            if best is None:
                continue
            n += 1
            if best.symbol != sym:
                diffs.append(f"{m} {t} {q}: paper {sym}, pyibs lab {best.symbol} ({_short(best)})")
    return n, diffs


def _fmt(x) -> str:
    return "–" if x is None else f"{x:.3g}"
