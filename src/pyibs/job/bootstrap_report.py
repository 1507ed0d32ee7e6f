"""Outputs of a bootstrap: the band figure, the peak table, ``bootstrap.json``.

:func:`write_bootstrap` adds them to a job's output folder (``pyibs run --bootstrap``):
``figures/coupled_band.png``, ``bootstrap.json`` and a "Bootstrap" section appended to
``report.md`` (each file replaced atomically).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import plotting
from .._files import add_outputs, write_json, write_text
from .._markdown import Table, to_markdown
from ..metrics import WITHIN
from ..signals import SI_UNITS

__all__ = ["figure", "peak_table", "records", "report_section", "write_bootstrap"]

_MS = 1e3
FIGURE = "coupled_band.png"
SECTION = "## Bootstrap"


def _band(ax, time, lower, upper, label) -> None:
    ax.fill_between(time * _MS, lower, upper, color="tab:blue", alpha=0.3, lw=0, label=label)


def figure(boot, *, dofs=None):
    """The coupled response with its band, against the reference, and the interface force.

    One panel per compared DOF (all coupled DOFs when the job has no reference; or the
    given ``dofs``), then one for the interface forces. Returns the Figure.
    """
    full = boot.full
    q = full.job.quantity
    comps = {c.dof: c for c in full.comparisons if c.coupling == 0}
    if dofs is None:
        dofs = list(comps) or list(boot.lower)
    fig, axes = plotting.grid(len(dofs) + 1, 1, width=7.0, height=2.6)
    pct = f"{boot.level:.0%} band, {boot.n_stable} resamples"
    t = boot.time
    for ax, dof in zip(axes[:-1, 0], dofs, strict=True):
        c = comps.get(dof)
        ref = None if c is None else c.reference
        plotting.responses(
            t,
            ref,
            {"IBS, all impacts": (t, full.coupled.response(dof))},
            ax=ax,
            ylabel=f"{q} in {SI_UNITS[q]}",
            reference_label="reference",
            title=f"{dof}: bootstrap of the impacts ({pct}; "
            f"{boot.diverged_fraction:.0%} diverged)",
            peak_times=() if c is None else c.score.reference_peak_times,
        )
        _band(ax, t, boot.lower[dof], boot.upper[dof], pct)
        ax.legend(fontsize=7)
    ax = axes[-1, 0]
    res = full.coupled
    for r, (a, b) in enumerate(res.interface):
        ax.plot(t * _MS, res.interface_forces[r], lw=1.0, label=f"λ {a} – {b or 'ground'}")
        _band(ax, t, boot.interface_lower[r], boot.interface_upper[r], pct if r == 0 else None)
    ax.set_xlabel("time in ms")
    ax.set_ylabel("λ in N")
    ax.set_title("interface forces", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return fig


def _reference_inside(boot, dof: str) -> str:
    """``"k of n"``: the scored reference peaks at ``dof`` inside their interval."""
    peaks = [p for p in boot.peaks if p.dof == dof and np.isfinite([p.lower, p.upper]).all()]
    inside = sum(p.lower <= p.reference <= p.upper for p in peaks)
    return f"{inside} of {len(peaks)}" if peaks else "–"


def _g(x) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{x:.4g}"


def peak_table(boot) -> Table:
    """Per scored peak: reference, full-data estimate, interval, share predicted ±10 %."""
    lo, hi = 50 * (1 - boot.level), 50 * (1 + boot.level)
    rows = tuple(
        (
            p.dof,
            str(p.number + 1),
            "max" if p.kind > 0 else "min",
            f"{p.time * _MS:.4g}",
            _g(p.reference),
            _g(p.estimate),
            f"[{_g(p.lower)}, {_g(p.upper)}]",
            f"[{p.time_lower * _MS:.4g}, {p.time_upper * _MS:.4g}]",
            f"{p.matched:.0%}",
            "✓" if p.estimate_matched else "–",
        )
        for p in boot.peaks
    )
    return Table(
        f"Scored peaks with {boot.level:.0%} bootstrap intervals ({lo:g}–{hi:g} percentiles)",
        (
            "DOF",
            "peak",
            "kind",
            "reference time ms",
            "reference",
            "estimate",
            "interval",
            "resampled peak times ms",
            f"resamples {WITHIN}",
            f"estimate {WITHIN}",
        ),
        rows,
    )


def report_section(boot, figure_name: str | None = FIGURE) -> str:
    """The markdown section: settings, band widths, score distribution, peak table."""
    full = boot.full
    unit = SI_UNITS[full.job.quantity]
    parts = [
        SECTION,
        "",
        f"{boot.n_resamples} resamples of the impacts (with replacement, per substructure "
        f"and series; seed {boot.seed}); {boot.n_stable} stable, {boot.n_diverged} diverged "
        f"({boot.diverged_fraction:.1%}), {boot.n_failed} failed. Bands: {boot.level:.0%} "
        f"percentile bands of the stable resamples; {boot.info.executor} executor, "
        f"{boot.info.workers} worker(s), {boot.info.wall_time:.3g} s.",
        "",
    ]
    rows = tuple(
        (dof, f"{boot.width(dof):.4g}", _reference_inside(boot, dof), f"{boot.coverage(dof):.1%}")
        for dof in boot.lower
    )
    columns = ("DOF", f"mean width ({unit})", "reference inside at its peaks",
               "estimate inside the band")  # fmt: skip
    notes = ("The reference column counts the scored reference peaks whose value lies in "
             "their bootstrap interval (the peak table below); the estimate's share is a "
             "check of the band's construction (it is built around the estimate), not of "
             "the prediction.",)  # fmt: skip
    parts.append(to_markdown(Table("Band per coupled DOF", columns, rows, notes)))
    if boot.scores:
        rows = tuple(
            (dof, ", ".join(f"{s} {f:.0%}" for s, f in dist.items()) or "–")
            for dof, dist in boot.scores.items()
        )
        parts.append(to_markdown(Table("Scores of the resamples", ("DOF", "scores"), rows)))
    if boot.peaks:
        parts.append(to_markdown(peak_table(boot)))
    if boot.errors:
        parts += ["Failed resamples (first): `" + boot.errors[0] + "`", ""]
    if figure_name:
        parts += [f"![{figure_name}](figures/{figure_name})", ""]
    files = ["bootstrap.json"] + ([f"figures/{figure_name}"] if figure_name else [])
    parts += ["Files of this section: " + ", ".join(f"`{f}`" for f in files), ""]
    return "\n".join(parts)


def records(boot) -> dict:
    """The JSON content of ``bootstrap.json`` (bands as lists, peaks, scores)."""
    return {
        "n_resamples": boot.n_resamples,
        "seed": boot.seed,
        "level": boot.level,
        "n_stable": boot.n_stable,
        "n_diverged": boot.n_diverged,
        "n_failed": boot.n_failed,
        "diverged_fraction": boot.diverged_fraction,
        "errors": list(boot.errors),
        "info": boot.info.as_dict(),
        "time_s": boot.time.tolist(),
        "bands": {
            dof: {
                "lower": boot.lower[dof].tolist(),
                "upper": boot.upper[dof].tolist(),
                "median": boot.median[dof].tolist(),
                "mean_width": boot.width(dof),
                "coverage": boot.coverage(dof),
            }
            for dof in boot.lower
        },
        "interface": {
            "lower": boot.interface_lower.tolist(),
            "upper": boot.interface_upper.tolist(),
        },
        "scores": {k: dict(d) for k, d in boot.scores.items()},
        "peaks": [dict(p.__dict__) for p in boot.peaks],
    }


def write_bootstrap(boot, folder=None, *, figures: bool = True) -> dict[str, Path]:
    """Add the bootstrap to a job's output folder (default ``job.output.folder``).

    Writes ``bootstrap.json``, ``figures/coupled_band.png`` (with ``figures``) and
    appends the section to ``report.md`` when it exists (an earlier bootstrap section
    is replaced); the files join the folder's manifest. Returns ``{relative name: path}``.
    """
    out = Path(boot.full.job.output.folder if folder is None else folder)
    out.mkdir(parents=True, exist_ok=True)
    written = {"bootstrap.json": write_json(out / "bootstrap.json", records(boot))}
    name = None
    if figures:
        name = FIGURE
        written[f"figures/{name}"] = plotting.save(figure(boot), out / "figures" / name)
    report = out / "report.md"
    if report.is_file():
        text = report.read_text(encoding="utf-8").split("\n" + SECTION + "\n")[0].rstrip()
        written["report.md"] = write_text(report, text + "\n\n" + report_section(boot, name))
    add_outputs(out, list(written), by="pyibs run --bootstrap")  # stale once a run drops it
    return written
