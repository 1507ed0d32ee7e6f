"""Tables, figures, ``results.json`` and ``report.md`` of a study.

Tables are plain :class:`~pyibs.study.tables.Table` objects (built in
:mod:`pyibs.study.tables` and :mod:`pyibs.study.variant_tables`, imported from there)
rendered to Markdown and, by the CLI, to the terminal; figures come from
:mod:`pyibs.study.figures`. Every file is written atomically (temporary file in the
target folder, then ``os.replace``), so an interrupted run never leaves a half-written
result behind.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .. import metrics
from .._files import RESULTS_VERSION, atomic_write, write_json, write_text
from ..signals import QUANTITIES
from .ablation import ablation_section
from .recipes import headline, recipe_rows, recipes_section, settings_note
from .records import RecipeRow, StudyRecord
from .tables import (
    QUANTITY_ROWS,
    Table,
    averaging_table,
    best_reduced,
    delay_table,
    first,
    full_bandwidth_table,
    merit,
    paper_comparison,
    paper_reduced_comparison,
    pick,
    reduced_bandwidth_table,
    to_markdown,
    unfiltered_table,
)
from .variant_tables import (
    CAVEAT,
    acceptance,
    stability_table,
    variants_table,
)

__all__ = [
    "peaks_in_words",
    "report_markdown",
    "scoring_rules",
    "tables",
    "write_json",
    "write_report",
    "write_text",
]


def scoring_rules() -> str:
    """The scoring constants of :mod:`pyibs.metrics`, as a Markdown list."""
    m = metrics
    return "\n".join(
        [
            f"- reference peaks: local extrema of the driving-point reference in the window "
            f"with prominence ≥ {m.PEAK_PROMINENCE:.0%} of its range and |value| ≥ "
            f"{m.PEAK_LEVEL:.0%} of its maximum (displacements: located after removing the "
            "rigid-body motion of the 900 mm rod's mass under the applied force, since a free "
            "rod's displacement is a staircase on top of it; values compared as measured — "
            "this frame replaced the reference's least-squares line after that line had left "
            "one extremum under the vinyl tip's 0.8 ms pulse on aluminium)",
            f"- a peak is predicted when the most extreme IBS extremum of the same kind within "
            f"the time tolerance max({m.TIME_TOLERANCE_FRACTION:.0%} of the 900 mm rod's "
            f"return time 2ℓ/c, {m.TIME_TOLERANCE_SAMPLES} samples) is within "
            f"±{m.AMPLITUDE_TOLERANCE:.0%} of the reference value (also counted at "
            f"±{m.AMPLITUDE_TOLERANCE_WIDE:.0%}); peaks are counted consecutively from the first",
            f"- ∞ unstable: the prediction exceeds {m.DIVERGENCE_FACTOR:g}× the reference "
            f"maximum (or λ {m.DIVERGENCE_FACTOR:g}× the applied force, or the divergence guard "
            "stops the coupling) before the first reference peak; a later divergence ends the "
            "count",
            f"- × coupling issue: max |λ| below {m.COUPLING_FORCE_RATIO:.0%} of the applied "
            f"force, or the prediction closer to the unassembled S1's response (relative RMS "
            f"error < {m.UNCOUPLED_MATCH:g}) than to the reference",
            f"- ¹ initial peak wrong: the first reference peak not matched within "
            f"±{m.INITIAL_PEAK_TOLERANCE:.0%}",
        ]
    )


# --------------------------------------------------------------------------- report
def tables(records: Sequence[StudyRecord]) -> dict[str, Table]:
    """Every table of the report by name (empty tables are left out)."""
    out = {}
    extended = [r for r in records if r.extended]
    records = [r for r in records if not r.extended]  # the paper's grid
    delays = sorted({r.delay for r in records}, reverse=True)
    for d in delays:
        out[f"full_delay{d}"] = full_bandwidth_table(records, d)
    for d in delays:
        if any(r.bandwidth != "original" for r in records):
            out[f"reduced_delay{d}"] = reduced_bandwidth_table(records, d)
    if any(r.averaging for r in records):
        out["averaging"] = averaging_table(records)
    if len(delays) > 1:
        out["delays"] = delay_table(records)
    if extended:
        every = records + extended
        for d in sorted({r.delay for r in extended}, reverse=True):
            out[f"variants_delay{d}"] = variants_table(every, d)
    if any(r.predicted_stable is not None for r in records + extended):
        out["stability"] = stability_table(records + extended)
    return out


def _explanation(records: Sequence[StudyRecord]) -> str:
    """Why the conventions differ, with the laboratory's numbers."""
    lines = []
    for q in ("velocity", "acceleration", "displacement"):
        d1 = pick(
            records, quantity=q, delay=1, domain="time", bandwidth="original", n_avg_all=True
        )
        d0 = pick(
            records, quantity=q, delay=0, domain="time", bandwidth="original", n_avg_all=True
        )
        if not d1 or not d0:
            continue
        h1 = np.mean([r.h0_drive for r in d1])
        h0 = np.mean([r.h0_drive for r in d0])
        e1 = np.mean([r.error_rms for r in d1 if r.error_rms is not None] or [np.nan])
        e0 = np.mean([r.error_rms for r in d0 if r.error_rms is not None] or [np.nan])
        p1, p0 = sum(r.peaks for r in d1), sum(r.peaks for r in d0)
        lines.append(
            f"- {q} (full bandwidth, time domain): driving-point H[0], mean over material × tip, "
            f"{h1:.3g} (delay 1) vs {h0:.3g} (delay 0); mean relative RMS error of the "
            f"coupled driving point {e1:.3g} vs {e0:.3g}; correct peaks {p1} vs {p0}."
        )
    ahead = {1: [], 0: []}
    for q in QUANTITIES:
        t1 = sum(
            r.peaks for r in pick(records, quantity=q, delay=1) if r.domain != "frequency-paper"
        )
        t0 = sum(r.peaks for r in pick(records, quantity=q, delay=0))
        if t1 != t0:
            ahead[1 if t1 > t0 else 0].append(f"{q} ({t1} vs {t0})")
    lines.append(
        "- over every case with both conventions (the paper-literal frequency index left "
        f"out), delay 0 is ahead in correct peaks for {', '.join(ahead[0]) or 'no quantity'}"
        f"; delay 1 for {', '.join(ahead[1]) or 'no quantity'}. A displacement has no "
        "direct term (it follows the force only through integration), so there the "
        "instantaneous form has nothing to add: its h[0] is only the response within the "
        "first sample (compare the H[0] means above), and the multipliers rest on it alone."
    )
    return "\n".join(lines)


def _findings(records: Sequence[StudyRecord]) -> str:
    """The paper's main qualitative findings, each checked on this run (yes / no + numbers)."""
    lines = []
    for d in sorted({r.delay for r in records}, reverse=True):
        full = pick(records, bandwidth="original", n_avg_all=True, delay=d)
        unst = [r for r in full if r.outcome == "unstable"]
        pom_dv = [r for r in full if r.material == "pom" and r.quantity != "acceleration"]
        pom_unst = [r for r in pom_dv if r.outcome == "unstable"]
        lines.append(
            f"- delay {d}, full bandwidth: {len(unst)} of {len(full)} couplings unstable "
            f"(paper: many, POM displacement and velocity above all); POM d/v unstable in "
            f"{len(pom_unst)} of {len(pom_dv)}."
        )
        wins = ties = losses = 0
        for t in pick(full, domain="time"):
            for dom in ("frequency", "frequency-paper"):
                f = first(full, material=t.material, tip=t.tip, quantity=t.quantity, domain=dom)
                if f is None:
                    continue
                a, b = merit(t)[:4], merit(f)[:4]
                wins, ties, losses = wins + (a > b), ties + (a == b), losses + (a < b)
        lines.append(
            f"- delay {d}: time-domain IRFs better than frequency-domain ones in {wins}, equal "
            f"in {ties}, worse in {losses} comparisons (paper: time better in most cases)."
        )
        if d == 1:
            better = same = worse = 0
            for f in pick(full, domain="frequency"):
                p = first(
                    full,
                    material=f.material,
                    tip=f.tip,
                    quantity=f.quantity,
                    domain="frequency-paper",
                )
                if p is not None:
                    a, b = merit(p)[:4], merit(f)[:4]
                    better, same, worse = better + (a > b), same + (a == b), worse + (a < b)
            if better + same + worse:
                lines.append(
                    f"- delay 1: the paper's literal index reading of IFFT(H1) beats the correct "
                    f"one in {better}, ties in {same}, loses in {worse} cases: read literally, "
                    "H[0] is the direct term (a delay-0 sample), which the correct delay-1 "
                    "conversion drops; see `irf_start.png`."
                )
        reduced = pick(records, domain="time", n_avg_all=True, delay=d)
        goal = []
        for m in dict.fromkeys(r.material for r in reduced):
            for q, _ in QUANTITY_ROWS:
                tips = {r.tip for r in reduced if r.material == m}
                best = [best_reduced(reduced, m, t, q, d) for t in tips]
                peaks = max((b.peaks for b in best if b is not None), default=None)
                if peaks is not None:
                    goal.append((m, q, peaks))
        if goal:
            ok = [g for g in goal if g[2] >= 2]
            missing = ", ".join(f"{m} {q} ({p})" for m, q, p in goal if p < 2) or "none"
            lines.append(
                f"- delay {d}, best reduced bandwidth (hindsight): {len(ok)} of {len(goal)} "
                f"material × quantity reach ≥ 2 peaks for at least one tip (paper: all); "
                f"short of it: {missing}."
            )
    return "\n".join(lines)


#: Display names of the materials in prose.
_MATERIAL_NAMES = {"aluminium": "aluminium", "pom": "POM"}


def _ms(seconds: float) -> str:
    return f"{seconds * 1e3:g} ms"


def _intro(result, recs: Sequence[StudyRecord]) -> str:
    """The report's first paragraph, its lengths taken from the study's configuration."""
    meta, cfg = result.meta, result.config
    windows = " / ".join(
        f"{_ms(cfg.windows[m])} ({_MATERIAL_NAMES.get(m, m)})" for m in cfg.materials
    )
    wall = meta.get("wall_time_s", meta.get("study_time_s", float("nan")))
    return (
        f"{len(recs)} couplings of the paper's grid ({len(result.records())} cases in all, "
        f"the extended variants included), laboratory seed {meta.get('seed', '–')}, "
        f"wall time {wall:.1f} s "
        f"with {meta.get('workers', 1)} worker(s). Every case: bandwidth limit (if any) on "
        "the raw records, trigger alignment, force window, IRFs of S1 and S2 (time domain: "
        f"{_ms(cfg.irf_duration)} records; frequency domain: the full record, correct index "
        "and the paper's literal one), symmetric 2×2 completion, IBS at S1:2–S2:1 for "
        f"{windows} with the force of the reference impact (the first clean impact of the "
        "S0 series, processed alike); scored at the driving point S1:1 against S0:1. "
        "All records: `results.json`. Columns 'freq.' use the correct index conversion "
        "of IFFT(H1), 'freq. (paper idx)' the paper's literal one (its H[0] is the sample "
        "one step later; delay 1 only)."
    )


def _full_section(recs: Sequence[StudyRecord], tabs: dict[str, Table]) -> list[str]:
    cmp_table, diffs = paper_comparison(recs)
    parts = ["## Full bandwidth", ""]
    for key in ("full_delay1", "full_delay0"):
        if key in tabs:
            parts += [to_markdown(tabs[key]), ""]
    parts += ["### Against the paper", "", to_markdown(cmp_table), ""]
    if diffs:
        parts += [
            f"This laboratory disagrees with the paper in {len(diffs)} of "
            f"{len(cmp_table.rows)} full-bandwidth cells (delay 1). The laboratory is built "
            "from physics and stated assumptions and was not tuned to the paper; the "
            "disagreements are reported, not removed:",
            "",
            *[f"- {d}" for d in diffs],
            "",
            "The laboratory's rods are linear and exact (docs/laboratory.md); its "
            "measurement chain models the sensors' masses and resonances, the hammer's "
            "force sensor, off-axis impacts exciting bending, off-centre sensors, the "
            "vibrometer's decoders, the analyser's filter, noise, 24-bit converters and "
            "each rod's own foam pieces. Whatever made the paper's couplings fail where "
            "this laboratory's succeed, or the reverse, is not among these assumptions. "
            "The tables show what these assumptions produce, nothing was adjusted "
            "to approach the paper.",
            "",
        ]
    parts += ablation_section(recs)
    return [*parts, "### The paper's qualitative findings, checked", "", _findings(recs), ""]


def _reduced_section(recs: Sequence[StudyRecord], tabs: dict[str, Table]) -> list[str]:
    if "reduced_delay1" not in tabs:
        return []
    parts = ["## Reduced bandwidth", "", to_markdown(tabs["reduced_delay1"]), ""]
    if "reduced_delay0" in tabs:
        parts += [to_markdown(tabs["reduced_delay0"]), ""]
    n_red, red_diffs = paper_reduced_comparison(recs)
    if n_red:
        parts += [
            f"Against the paper's reduced-bandwidth column (delay 1): {n_red - len(red_diffs)}"
            f" of {n_red} cells agree; differing:",
            "",
            *[f"- {d}" for d in red_diffs],
            "",
        ]
    for d in (1, 0):
        if f"reduced_delay{d}" in tabs:
            parts += [to_markdown(unfiltered_table(recs, d)), ""]
    return parts


def _delay_section(recs: Sequence[StudyRecord], tabs: dict[str, Table]) -> list[str]:
    if "delays" not in tabs:
        return []
    return [
        "## Delay 1 (the paper) against delay 0 (instantaneous)",
        "",
        to_markdown(tabs["delays"]),
        "",
        "Why they differ. The paper's convolution `y[k] = Σ_{i<k} h[k-1-i] f[i] dt` lets "
        "a force act on the response only one sample later, so it cannot represent the "
        "part of a response that follows the force without delay. At a rod's driving "
        "point that part dominates before the first reflection: the velocity is "
        "`f/(ρAc)` and the acceleration `(df/dt)/(ρAc)`, in phase with the force. A "
        "delay-1 IRF has to fake it with a large `H[0]` standing for the next sample, "
        "and IBS's multipliers, computed from `H[0]` alone, inherit the error; the "
        "instantaneous form keeps the direct term in `h[0]` and closes the interface "
        "gap at the same step (an implicit scheme). The numbers of this run:",
        "",
        _explanation(recs),
        "",
    ]


#: How the report names the IRF estimators (the records' ``domain``).
_DOMAIN_WORDS = {
    "time": "with time-domain IRFs",
    "frequency": "with frequency-domain IRFs",
    "frequency-paper": "with frequency-domain IRFs in the paper's literal index",
}


def percent(x: float) -> str:
    """A ratio as a percentage: two significant digits below 10 % ("0.45 %", "3.1 %"),
    whole percents above ("16 %", "561 %")."""
    v = 100 * x
    return f"{v:.0f} %" if abs(v) >= 10 else f"{v:.2g} %"


def peaks_in_words(peaks: int, n_peaks: int) -> str:
    """ "all 6 reference peaks", "the first 3 of 6 reference peaks", "none of 6 …"."""
    if n_peaks and peaks >= n_peaks:
        return f"all {n_peaks} reference peaks"
    if peaks == 0:
        return f"none of the {n_peaks} reference peaks"
    if peaks == 1:
        return f"only the first of {n_peaks} reference peaks"
    return f"the first {peaks} of {n_peaks} reference peaks"


def _scored(r: StudyRecord | RecipeRow) -> str:
    """A coupling's score in words: peaks, RMS error, stable or not."""
    rms = r.error_rms
    err = "no RMS error"
    if rms is not None and np.isfinite(rms):
        err = f"RMS error {percent(rms)} of the measured RMS"
    state = "stable" if r.stable else "diverged"
    return (
        f"{peaks_in_words(r.peaks, r.n_reference_peaks)} predicted within "
        f"{metrics.WITHIN} ({err}; {state})"
    )


def _summary(result, recs: Sequence[StudyRecord], figures: Sequence[str] = ()) -> list[str]:
    """The engineer's summary: what was predicted, how well (with the headline figure
    where it was drawn), stable or not, the settings."""
    cfg = result.config
    paper = [
        r
        for r in recs
        if r.domain == "time" and r.bandwidth == "original" and r.delay == 1
        if not r.averaging
    ]
    lines = [
        "## Summary",
        "",
        "**What was predicted.** The shock response of two rods coupled end to end (S1, "
        "0.3 m, and S2, 0.6 m, joined at S1:2 = S2:1), computed from hammer tests of each "
        "rod alone, under the force of a hammer impact on the assembled rod (S0, 0.9 m), "
        "and compared with the response measured on S0 at the driving point. The "
        "measurements come from pyibs's virtual laboratory.",
        "",
        *headline(result, recs, paper, _scored, _MATERIAL_NAMES),
    ]
    if "headline.png" in figures:
        lines += ["", "![headline.png](figures/headline.png)"]
    unstable = [r for r in recs if not r.stable]
    by_domain: dict[str, int] = {}
    for r in unstable:
        by_domain[r.domain] = by_domain.get(r.domain, 0) + 1
    domains = ", ".join(f"{n} {_DOMAIN_WORDS.get(d, d)}" for d, n in by_domain.items())
    lines += [
        "",
        f"**Stability.** {len(recs) - len(unstable)} of {len(recs)} couplings of the study "
        f"stayed stable; of the {len(unstable)} that diverged: {domains or 'none'}.",
        "",
        "**Settings and why** (each is the paper's unless said):",
        "",
        *settings_note(result),
        f"- IRFs by time-domain least squares from {_ms(cfg.irf_duration)} of record after "
        "each trigger, averaged over the impacts: the paper's estimator (the frequency "
        "domain is its comparison);",
        "- full measurement bandwidth; reduced bandwidths are compared further down, "
        "with a factor chosen by hindsight (said once here: those factors were picked by "
        "comparing with the reference, which a user without it could not do);",
        "- the load is the force of the first clean impact of the S0 series; the reference "
        "response is used only to score the prediction;",
        "- scores count consecutive reference peaks matched within "
        f"{metrics.WITHIN} in amplitude (symbols: ✓ per peak, ✓✓✓✓+ five or more, O none, "
        "∞ unstable, × coupling issue, ¹ first peak off; rules below).",
        "",
    ]
    return lines


def report_markdown(result, tabs: dict[str, Table], figures: Sequence[str]) -> str:
    """The text of ``report.md``, generated from the study's records and configuration."""
    every = result.records()
    recs = [r for r in every if not r.extended]  # the paper's grid
    parts = [
        "# pyibs demo: the paper's study on the virtual laboratory",
        "",
        *_summary(result, recs, figures),
        "## The study",
        "",
        _intro(result, recs),
        "",
        "## Scoring rules (`pyibs.metrics`)",
        "",
        scoring_rules(),
        "",
    ]
    parts += _full_section(recs, tabs) + _reduced_section(recs, tabs)
    if "averaging" in tabs:
        parts += ["## Averaging", "", to_markdown(tabs["averaging"]), ""]
    parts += _delay_section(recs, tabs) + _beyond(every, tabs)
    parts += recipes_section(result, recs)
    if figures:
        parts += ["## Figures", ""]
        parts += [f"![{f}](figures/{f})" for f in figures]
        parts.append("")
    return "\n".join(parts)


def _beyond(every: Sequence[StudyRecord], tabs: dict[str, Table]) -> list[str]:
    """The section on the extended variants and the stability diagnostic."""
    keys = [k for k in ("variants_delay1", "variants_delay0", "stability") if k in tabs]
    if not keys:
        return []
    from ..bandwidth import EIGEN_MARGIN, FORCE_DROP_DB
    from . import variants as sv

    parts = [
        "## Beyond the paper: automatic bandwidth, weakened interface, regularised IRFs",
        "",
        "Rules fixed before the study ran (all but the stability-first rule below), none "
        "of them reading the reference rod S0: the "
        "factor from the parts' records (`pyibs.bandwidth.choose_factor`: force spectrum, "
        "noise floor, first eigenfrequency, then `check_stability` of the IRFs at each "
        "candidate), among the same candidates as the hindsight column; the joint a spring "
        "whose wave-transmission corner `ω_j = k (Z₁+Z₂)/(Z₁Z₂)` (`Z = ρAc` of the rods) "
        f"lies at {sv.JOINT_RATIO:g}× the low-pass corner of the chosen factor on the "
        "trapezoidal rule's frequency axis `2 fs tan(πf/fs)` (|T| = 0.89 at the corner), "
        f"made {sv.JOINT_STEP:g}× softer (at most {sv.JOINT_MAX_STEPS} times, its corner ≥ "
        f"{EIGEN_MARGIN:g}× the data's first eigenfrequency) while the coupling is "
        "predicted to diverge; the regularised IRFs Tikhonov with the weight from GCV. "
        "'Predicted to diverge': `check_stability`'s verdict, or its growth of the "
        f"reciprocal series above {sv.GROWTH_LIMIT:g} (the score's divergence factor; the "
        "verdict's guard alone lets a ×1000 rise within a 2 ms window pass). Every case "
        "of the study, the paper's grid included, records the verdict taken before it "
        "couples.",
        "",
        "A second bandwidth rule, **stability-first** (`choose_factor(..., "
        "rule=\"stability\")`, columns 'auto, stability-first' and 'stability-first + "
        "weakened interface'): the smallest candidate factor (1 = no filtering) within the "
        "noise-floor and first-eigenfrequency bounds whose coupling is predicted stable "
        "(the reading above), tried upwards and stopping at the first stable one; the "
        f"force-spectrum bound is not used (the first rule's {FORCE_DROP_DB:g} dB bound set "
        "the largest candidate in every case while the hindsight factors were mostly ≤ 3). "
        f"**Methodological caveat:** {CAVEAT}",
        "",
    ]
    for k in keys:
        parts += [to_markdown(tabs[k]), ""]
    parts += ["### Acceptance figures", "", *acceptance(every), ""]
    return parts


def write_report(
    result, out_dir, *, figures: bool = True, workers: int = 1, progress=None
) -> dict[str, Path]:
    """Write ``results.json``, ``report.md`` and ``figures/*.png`` under ``out_dir``.

    Parameters
    ----------
    result : pyibs.study.StudyResult
    out_dir : path
        Created if missing; existing files of the same names are replaced atomically.
    figures : bool
        Render the PNG figures.
    workers : int
        Processes rendering the figures (matplotlib is single-threaded; > 1 renders
        the figure groups side by side).
    progress : callable, optional
        ``progress(done, total, description)`` after each figure group (``MAKERS`` of
        :mod:`pyibs.study.figures`) is rendered.

    Returns
    -------
    dict[str, Path]
        What was written, by name.
    """
    out = Path(out_dir)
    recs = result.records()
    tabs = tables(recs)
    written: dict[str, Path] = {}
    if figures:
        for name, png in _render_figures(result, workers, progress).items():
            written[name] = _atomic_bytes(out / "figures" / name, png)
    names = [n for n in written if n.endswith(".png")]
    meta = {"schema_version": RESULTS_VERSION, **result.meta}
    if recipe_rows(result):  # the recommended recipe's couplings and decisions
        meta["recipes"] = [row.as_dict() for row in recipe_rows(result)]
    cases = [r.as_dict() for r in recs]
    written["results.json"] = write_json(out / "results.json", {"meta": meta, "cases": cases})
    written["report.md"] = write_text(out / "report.md", report_markdown(result, tabs, names))
    return written


def _atomic_bytes(path: Path, data: bytes) -> Path:
    return atomic_write(path, lambda tmp: tmp.write_bytes(data), parents=True)


_WORKER_RESULT: list = []


def _init_worker(result) -> None:
    _WORKER_RESULT[:] = [result]


def _render(maker: str, result=None) -> dict[str, bytes]:
    import io

    from . import figures as report_figures

    result = _WORKER_RESULT[0] if result is None else result
    out = {}
    for name, fig in getattr(report_figures, maker)(result).items():
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=FIGURE_DPI)
        out[name] = buf.getvalue()
    return out


#: Resolution of the PNG figures.
FIGURE_DPI = 90


def _render_figures(result, workers: int, progress=None) -> dict[str, bytes]:
    from .figures import MAKERS

    def tick(k: int, maker: str) -> None:
        if progress is not None:
            progress(k, len(MAKERS), f"figures: {maker}")

    if workers <= 1:
        parts = []
        for k, maker in enumerate(MAKERS):
            parts.append(_render(maker, result))
            tick(k + 1, maker)
        return {name: png for part in parts for name, png in part.items()}
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from ..execution import worker_context

    ctx = worker_context()
    with ProcessPoolExecutor(
        workers, mp_context=ctx, initializer=_init_worker, initargs=(result,)
    ) as pool:
        futures = {pool.submit(_render, maker): maker for maker in MAKERS}
        for k, done in enumerate(as_completed(futures)):
            tick(k + 1, futures[done])
    return {name: png for fut in futures for name, png in fut.result().items()}
