"""The study's figures, composed from :mod:`pyibs.plotting` panels.

Each function takes a :class:`pyibs.study.StudyResult` and returns
``{file name: Figure}``; :func:`pyibs.study.report.write_report` saves them. Nothing here
computes a result: every number comes from the study's records, traces and diagnostics.
"""

from __future__ import annotations

import numpy as np

from .. import plotting
from ..metrics import WITHIN
from ..pipeline import bandwidth_mode
from ..signals import QUANTITIES, SI_UNITS
from .recipes import paper_case, paper_records, recipe_rows

__all__ = ["MAKERS", "all_figures"]

_CONV = {1: "delay 1 (paper)", 0: "delay 0 (instantaneous)"}


def _get(result, **kw):
    found = result.find(**kw)
    return found[0] if found else None


def _label(r) -> str:
    c = r.case
    return f"{c.domain} {_CONV[c.delay]} {r.score.symbol}"


def _name(r) -> str:
    """A case's estimator and convention (its score is in the report's tables)."""
    return f"{r.case.domain} {_CONV[r.case.delay]}"


def case_grids(result) -> dict:
    """Per material × tip: rows d/v/a, columns driving point, far end, interface force."""
    out = {}
    cfg = result.config
    for mat, tip in cfg.groups():
        qs = [q for q in QUANTITIES if q in cfg.quantities]
        fig, axes = plotting.grid(len(qs), 3, width=4.6, height=2.6)
        for row, q in zip(axes, qs, strict=True):
            sel = dict(material=mat, tip=tip, quantity=q, bandwidth="original", n_avg=None)
            runs = [
                _get(result, domain=dom, delay=d, **sel)
                for dom in ("time", "frequency")
                for d in cfg.delays
            ]
            runs = [r for r in runs if r is not None]
            if not runs:
                continue
            tr = runs[0].traces
            unit = SI_UNITS[q]
            plotting.responses(
                tr.time,
                tr.drive_ref,
                {_name(r): (r.traces.time, r.traces.drive_ibs) for r in runs},
                ax=row[0],
                ylabel=f"{q} in {unit}",
                title=f"driving point S1:1 vs S0:1 ({q})",
                peak_times=runs[0].score.reference_peak_times,
            )
            plotting.responses(
                tr.time,
                tr.far_ref,
                {_name(r): (r.traces.time, r.traces.far_ibs) for r in runs},
                ax=row[1],
                ylabel=f"{q} in {unit}",
                title="far end S2:2 vs S0:2",
            )
            plotting.responses(
                tr.time,
                None,
                {_name(r): (r.traces.time, r.traces.interface_force) for r in runs},
                ax=row[2],
                ylabel="λ in N",
                title="interface force",
            )
            lim = 2.0 * np.abs(tr.force).max()
            row[2].set_ylim(-lim, lim)
        plotting.legends(fig, axes)
        fig.suptitle(f"IBS, {mat}, {tip} tip, full bandwidth (y range clipped to the reference)")
        out[f"ibs_{mat}_{tip}.png"] = fig
    return out


def bandwidth_grids(result) -> dict:
    """Per material × tip: downsampling vs low-pass only, at each quantity's best factor."""
    out = {}
    cfg = result.config
    if not cfg.bandwidths:
        return out
    for mat, tip in cfg.groups():
        qs = [q for q in QUANTITIES if q in cfg.quantities]
        fig, axes = plotting.grid(len(qs), len(cfg.bandwidths), width=4.8, height=2.6)
        for row, q in zip(axes, qs, strict=True):
            cands = result.find(material=mat, tip=tip, quantity=q, domain="time", n_avg=None)
            cands = [r for r in cands if r.case.bandwidth != "original" and not r.case.extended]
            if not cands:
                continue
            best = max(cands, key=lambda r: (r.score.peaks, r.score.peaks_15, -r.score.error_rms))
            for ax, bw in zip(row, cfg.bandwidths, strict=True):
                runs = [
                    _get(
                        result,
                        material=mat,
                        tip=tip,
                        quantity=q,
                        domain="time",
                        bandwidth=bw,
                        factor=best.case.factor,
                        n_avg=None,
                        delay=d,
                    )
                    for d in cfg.delays
                ]
                runs = [r for r in runs if r is not None]
                if not runs:
                    continue
                tr = runs[0].traces
                plotting.responses(
                    tr.time,
                    tr.drive_ref,
                    {_label(r): (r.traces.time, r.traces.drive_ibs) for r in runs},
                    ax=ax,
                    ylabel=f"{q} in {SI_UNITS[q]}",
                    title=f"{bw} ×{best.case.factor} (measured filtered alike)",
                    peak_times=runs[0].score.reference_peak_times,
                )
                ax.legend(fontsize=plotting.LEGEND_SIZE - 1)
        fig.suptitle(f"Downsampling vs low-pass only, {mat}, {tip} tip, driving point")
        out[f"bandwidth_{mat}_{tip}.png"] = fig
    return out


def headline(result) -> dict:
    """The report's headline: per coupling, the reference's wave-return peaks predicted
    by the recommended recipe and by the paper's settings (one rule, each recipe's
    reference at its own bandwidth: the black marks)."""
    rows = recipe_rows(result)
    by_cell = paper_records(result.records())
    cases = [paper_case(result, by_cell[r.cell]) if r.cell in by_cell else None for r in rows]
    if not rows:
        return {}
    fig, axes = plotting.grid(1, 1, width=7.0, height=3.4)
    ax = axes[0, 0]
    x = np.arange(len(rows))
    rec = [r.paper_peaks or 0 for r in rows]
    pap = [0 if c is None else c.paper.peaks for c in cases]
    ref = [r.paper_n_reference_peaks or 0 for r in rows]
    ref_p = [0 if c is None else c.paper.n_reference_peaks for c in cases]
    ax.bar(x - 0.2, rec, 0.4, color="C0", label="recommended recipe")
    ax.bar(x + 0.2, pap, 0.4, color="0.6", label="the paper's settings")
    ax.plot(x - 0.2, ref, "k_", markersize=12, markeredgewidth=2, label="reference peaks")
    ax.plot(x + 0.2, ref_p, "k_", markersize=12, markeredgewidth=2)
    ax.set_xticks(x, [f"{r.material} {r.tip}\n{r.quantity}" for r in rows], fontsize=7)
    ax.set_ylabel("reference peaks predicted\n(±10 %, in a row)")
    ax.set_title(
        f"reference peaks predicted: recommended {sum(rec)} of {sum(ref)}, paper {sum(pap)} of "
        f"{sum(ref_p)}\n(one reference peak per wave return: pyibs.paper_validation)",
        fontsize=plotting.LEGEND_SIZE + 1,
    )
    ax.set_ylim(0, max([*ref, *ref_p, 1]) * 1.35)  # room for the legend above the bars
    ax.legend(fontsize=plotting.LEGEND_SIZE - 1, loc="upper center", ncol=3)
    return {"headline.png": fig}


def spectra(result) -> dict:
    """FFT of the S1 driving-point IRFs (time domain) with each factor's filter corner."""
    out = {}
    for (mat, tip), diag in result.diagnostics.items():
        if not diag.spectra:
            continue
        qs = list(diag.spectra)
        fig, axes = plotting.grid(1, len(qs), width=4.6, height=3.0)
        for ax, q in zip(axes[0], qs, strict=True):
            s = diag.spectra[q]
            marks = {f"f1 {rod}": diag.f1[rod] for rod in ("S0", "S1")}
            plotting.irf_spectra(
                s.freqs,
                {f"S1:1 {q}": s.spectrum},
                s.cutoffs,
                ax=ax,
                title=f"{q}",
                marks=marks,
            )
        fig.suptitle(f"Spectra of time-domain IRFs, {mat}, {tip} tip, with filter corners")
        out[f"irf_spectra_{mat}_{tip}.png"] = fig
    return out


def irf_starts(result) -> dict:
    """The first IRF samples of time- vs frequency-domain estimates (H[0] diagnosis)."""
    groups = list(result.diagnostics)
    if not groups:
        return {}
    qs = list(next(iter(result.diagnostics.values())).irf_start)
    fig, axes = plotting.grid(len(groups), len(qs), width=4.2, height=2.6)
    for row, g in zip(axes, groups, strict=True):
        for ax, q in zip(row, qs, strict=True):
            plotting.irf_start(
                result.diagnostics[g].irf_start[q],
                ax=ax,
                title=f"{g[0]} {g[1]} {q}, S1:1",
                ylabel=plotting.IRF_AXIS[q],
            )
        row[0].legend(fontsize=plotting.LEGEND_SIZE - 1)
    fig.suptitle("First samples of the driving-point IRFs (time of action on the x axis)")
    return {"irf_start.png": fig}


def back_convolutions(result) -> dict:
    """Back-convolution at the S1 driving point, first impact, time vs frequency IRF."""
    groups = [g for g, d in result.diagnostics.items() if d.backconv]
    if not groups:
        return {}
    qs = list(result.diagnostics[groups[0]].backconv)
    fig, axes = plotting.grid(len(groups), len(qs), width=4.2, height=2.6)
    for row, g in zip(axes, groups, strict=True):
        for ax, q in zip(row, qs, strict=True):
            b = result.diagnostics[g].backconv[q]
            pred = {f"{k} IRF (err {b.errors[k]:.1%})": y for k, y in b.predicted.items()}
            plotting.back_convolution(
                b.time,
                b.measured,
                pred,
                ax=ax,
                title=f"{g[0]} {g[1]} {q}",
                ylabel=f"{q} in {SI_UNITS[q]}",
            )
            ax.legend(fontsize=plotting.LEGEND_SIZE - 1)
    fig.suptitle("Back-convolution: IRF ∗ measured force against the measured response")
    return {"back_convolution.png": fig}


def costs(result) -> dict:
    """IRF estimation and IBS time against the downsampling factor."""
    cfg = result.config
    if "downsample" not in cfg.bandwidths:
        return {}
    fig, axes = plotting.grid(1, 1, width=5.5, height=3.5)
    curves = {}
    for mat, tip in cfg.groups():
        q = "acceleration" if "acceleration" in cfg.quantities else cfg.quantities[0]
        factors = [1, *cfg.factors.get(mat, ())]
        recs = [
            _get(
                result,
                material=mat,
                tip=tip,
                quantity=q,
                domain="time",
                n_avg=None,
                delay=1,
                bandwidth=bandwidth_mode(f),
                factor=f,
            )
            for f in factors
        ]
        if any(r is None for r in recs):
            continue
        curves[f"IRF {mat} {tip}"] = (factors, [r.timings["irf_time_s"] for r in recs])
        curves[f"IBS {mat} {tip}"] = (factors, [r.timings["ibs_time_s"] for r in recs])
    for label, (f, c) in curves.items():
        plotting.cost_vs_factor(f, {label: c}, ax=axes[0, 0])
    axes[0, 0].legend(fontsize=plotting.LEGEND_SIZE - 1)
    axes[0, 0].set_title("cost of 2 IRF matrices and of one IBS run (accelerations, delay 1)")
    return {"cost_vs_factor.png": fig}


def drifts(result) -> dict:
    """Interface displacement gap when coupling in velocity or acceleration."""
    groups = [g for g, d in result.diagnostics.items() if d.drift]
    if not groups:
        return {}
    n_cols = min(len(groups), 2)
    n_rows = -(-len(groups) // n_cols)
    fig, axes = plotting.grid(n_rows, n_cols, width=5.5, height=3.2)
    for ax, g in zip(axes.ravel(), groups, strict=False):
        traces = {f"{q} {_CONV[d]}": tr for (q, d), tr in result.diagnostics[g].drift.items()}
        plotting.gap_drift(traces, ax=ax, title=f"{g[0]} {g[1]}")
        ax.legend(fontsize=plotting.LEGEND_SIZE - 1)
    fig.suptitle("Displacement gap S1:2 − S2:1: λ of a v/a coupling through the d-IRFs")
    return {"displacement_drift.png": fig}


def stability(result) -> dict:
    """Growth of the reciprocal series (before coupling) against the observed outcome."""
    from .variants import GROWTH_LIMIT

    recs = [r for r in result.records() if r.stability_growth is not None]
    if not recs:
        return {}
    fig, axes = plotting.grid(1, 1, width=7.0, height=2.8)
    ax = axes[0, 0]
    rng = np.random.default_rng(0)  # vertical jitter of the strips only
    for row, (label, observed) in enumerate((("not diverged", False), ("diverged", True))):
        for ext, marker in ((False, "o"), (True, "^")):
            sel = [
                r
                for r in recs
                if (r.diverged_at_s is not None) == observed and bool(r.extended) == ext
            ]
            if not sel:
                continue
            g = np.array([r.stability_growth for r in sel])
            kind = "extended" if ext else "paper grid"
            y = row + 0.25 * rng.uniform(-1, 1, g.size)
            ax.scatter(g, y, s=10, marker=marker, alpha=0.6, label=f"{label}, {kind}")
    ax.axvline(GROWTH_LIMIT, color="k", lw=0.8, ls="--")
    ax.set_xscale("log")
    ax.set_yticks([0, 1], ["not diverged", "diverged"])
    ax.set_xlabel("growth max|X| / |X[0]| of the reciprocal series over the window")
    ax.set_title(f"check_stability before coupling (dashed: growth limit {GROWTH_LIMIT:g})")
    ax.legend(fontsize=plotting.LEGEND_SIZE - 1, loc="center right")
    return {"stability.png": fig}


def variants(result) -> dict:
    """Correct driving-point peaks: oracle factor vs the extended variants, per case."""
    from .variant_tables import VARIANT_COLUMNS, variant_rows

    recs = result.records()
    delays = sorted({r.delay for r in recs if r.extended}, reverse=True)
    if not delays:
        return {}
    fig, axes = plotting.grid(len(delays), 1, width=9.0, height=2.8)
    for ax, d in zip(axes[:, 0], delays, strict=True):
        rows = list(variant_rows(recs, d))
        x = np.arange(len(rows))
        width = 0.8 / len(VARIANT_COLUMNS)
        for j, (_, head) in enumerate(VARIANT_COLUMNS):
            peaks = [0 if rs[j] is None else rs[j].peaks for _, _, rs in rows]
            ax.bar(x + (j - (len(VARIANT_COLUMNS) - 1) / 2) * width, peaks, width, label=head)
        short = {"aluminium": "Al", "pom": "POM"}
        names = [
            f"{short.get(g.split()[0], g.split()[0])} {g.split()[-1]}\n{q[:3]}" for g, q, _ in rows
        ]
        ax.set_xticks(x, names, fontsize=7)
        ax.axhline(2, color="k", lw=0.6, ls=":")
        ax.set_ylabel("correct peaks")
        ax.set_title(f"{_CONV[d]}: consecutive driving-point peaks within {WITHIN}")
        ax.legend(fontsize=plotting.LEGEND_SIZE - 1, ncol=3)
    return {"variants.png": fig}


#: The figure makers, most expensive first (the report renders them side by side).
MAKERS = (
    "headline",
    "case_grids",
    "bandwidth_grids",
    "spectra",
    "back_convolutions",
    "irf_starts",
    "drifts",
    "costs",
    "stability",
    "variants",
)


def all_figures(result) -> dict:
    """Every figure of the report, ``{file name: Figure}``."""
    out = {}
    for name in MAKERS:
        out.update(globals()[name](result))
    return out
