"""Outputs of a coupling job: result files, ``results.json``, ``report.md``, figures.

The figures are composed from :mod:`pyibs.plotting` panels and the files written with
:mod:`pyibs.io` and :mod:`pyibs.study.report`'s JSON and text writers, the functions the
demo's report uses. :func:`write_outputs` stages every file in a temporary folder
inside the output folder and moves them into place only when all are complete.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from .. import io as pio
from .. import plotting
from .._files import (
    RESULTS_VERSION,
    commit_outputs,
    discard_stage,
    stage_folder,
    write_json,
    write_text,
)
from .._filters import cutoff_frequency
from .._markdown import Table, to_markdown
from .._version import __version__
from ..metrics import AMPLITUDE_TOLERANCE, PEAK_LEVEL, WITHIN
from ..pipeline import Vocabulary
from ..signals import SI_UNITS
from .gates import gate_lines, gates_record
from .peaks import MINOR_PEAK, count_note, minor_peaks
from .uncertainty_table import band_lines, band_record, shade

__all__ = ["figures", "records", "report_markdown", "write_outputs"]

_EXT = {"npz": ".npz", "csv": ".csv", "mat": ".mat"}


def _pair(a: str, b: str | None) -> str:
    return f"{a} – {b or 'ground'}"


def figures(result) -> dict:
    """``{file name: Figure}``: coupled vs reference, interface forces, IRFs,
    back-convolution and IRF spectra (FRFs) with the filter corner."""
    out = {}
    if result.comparisons:
        out["coupled_vs_reference.png"] = _comparison_figure(result)
    out["interface_force.png"] = _interface_figure(result.coupled)
    n_show = 2 * result.coupled.n_steps  # the start of the IRFs: what the coupling window uses
    out["irfs.png"] = _irf_figure(result, n_show)
    out["back_convolution.png"] = _back_convolution_figure(result, n_show)
    return out


def _comparison_figure(result):
    """Each compared DOF's coupled response against its reference."""
    q = result.job.quantity
    unit = SI_UNITS[q]
    comps = result.comparisons
    fig, axes = plotting.grid(len(comps), 1, width=7.0, height=2.6)
    for ax, c in zip(axes[:, 0], comps, strict=True):
        plotting.responses(
            c.time,
            c.reference,
            {f"IBS {c.score.symbol}": (c.time, c.prediction)},
            ax=ax,
            ylabel=f"{q} in {unit}",
            reference_label="reference",
            title=f"{c.dof} (coupled) vs {c.reference_dof} (reference, impact "
            f"{c.reference_impact})",
            peak_times=c.score.reference_peak_times,
        )
        if c.coupling == 0:
            shade(ax, result, c.dof)
        ax.legend(fontsize=plotting.LEGEND_SIZE)
    return fig


def _interface_figure(res):
    """The interface forces λ of every pair."""
    fig, axes = plotting.grid(1, 1, width=7.0, height=2.6)
    lam = {
        _pair(a, b): (res.time, res.interface_forces[r]) for r, (a, b) in enumerate(res.interface)
    }
    ax = plotting.responses(
        res.time, None, lam, ax=axes[0, 0], ylabel="λ in N", title="interface forces"
    )
    ax.legend(fontsize=plotting.LEGEND_SIZE)
    return fig


def _irf_figure(result, n_show: int):
    """Each substructure's IRFs (their first ``n_show`` samples) over its IRF spectra."""
    job, irfs = result.job, result.irfs
    fig, axes = plotting.grid(2, len(irfs), width=4.6, height=2.6)
    for col, (name, h) in enumerate(irfs.items()):
        m = min(h.n_samples, n_show)
        i = h.inputs[0]
        lines = {f"{o} ← {i}": (h.time[:m], h.entry(o, i)[:m]) for o in h.outputs}
        ax = plotting.responses(
            h.time,
            None,
            lines,
            ax=axes[0, col],
            ylabel=plotting.IRF_AXIS[job.quantity],
            title=f"IRFs of {name}",
        )
        ax.legend(fontsize=plotting.LEGEND_SIZE - 1)
        _spectra(job, name, h, axes[1, col])
    return fig


def _back_convolution_figure(result, n_show: int):
    """Each substructure's measured driving-point response against IRF ∗ force."""
    q = result.job.quantity
    fig, axes = plotting.grid(1, len(result.irfs), width=4.6, height=2.6)
    for col, (name, bcs) in enumerate(result.back_convolutions.items()):
        bc = bcs[0]
        drive = result.tests[name][0].input
        k = bc.outputs.index(drive) if drive in bc.outputs else 0
        m = min(bc.n_steps, n_show)
        plotting.back_convolution(
            bc.time[:m],
            bc.measured[0, k, :m],
            {"IRF ∗ force": bc.predicted[0, k, :m]},
            ax=axes[0, col],
            ylabel=f"{q} in {SI_UNITS[q]}",
            title=f"{name} {bc.outputs[k]}: back-convolution, error "
            f"{bc.summary[bc.outputs[k]]:.2%}",
        )
        axes[0, col].legend(fontsize=plotting.LEGEND_SIZE)
    return fig


def _spectra(job, name, h, ax) -> None:
    n_fft = 1 << int(np.ceil(np.log2(max(h.n_samples, 2))))
    freqs = np.fft.rfftfreq(n_fft, h.dt)
    i = h.inputs[0]
    spec = {f"{o} ← {i}": np.fft.rfft(h.entry(o, i), n_fft) for o in h.outputs}
    bw = job.bandwidth
    cutoffs = {}
    if bw.mode != "original":
        fs_raw = h.fs * bw.factor if bw.mode == "downsample" else h.fs
        cutoffs = {bw.factor: cutoff_frequency(fs_raw, bw.factor)}
    plotting.irf_spectra(freqs, spec, cutoffs, ax=ax, title=f"FRFs of {name} (IRF spectra)")
    ax.legend(fontsize=plotting.LEGEND_SIZE - 1)


def _f(x) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{x:.3g}"


def records(result) -> dict:
    """The JSON content of ``results.json``."""
    res = result.coupled
    comps = []
    for c in result.comparisons:
        comps.append(
            {
                "dof": c.dof,
                "reference_dof": c.reference_dof,
                "reference_impact": c.reference_impact,
                "coupling": c.coupling,
                **c.score.as_dict(),
            }
        )
    coupling = {
        "interface": [list(p) for p in res.interface],
        "load_dof": result.job.load.dof,
        "load_source": result.job.load.source,
        "n_couplings": len(result.couplings),
        "max_interface_force_N": [float(np.abs(x).max()) for x in res.interface_forces],
        "max_load_N": float(np.abs(result.force).max()),
    }
    out = {"meta": _meta(result), "coupling": coupling, "comparisons": comps}
    return {**out, "uncertainty": band_record(result)}


def _meta(result) -> dict:
    """The ``meta`` of ``results.json``: versions, the job, the run's records."""
    job = result.job
    return {
        "schema_version": RESULTS_VERSION,
        "pyibs_version": __version__,
        "pyibs_job": job.name,
        "job_file": None if job.source is None else str(job.source),
        **result.facts.as_dict(),
        "bandwidth": result.bandwidth.as_dict(),
        "recipe": result.recipe.as_dict(),
        "substructures": {name: rec.as_dict() for name, rec in result.parts.items()},
        "files_read": [r.as_dict() for r in result.files_read],
        "timings_s": result.timings.as_dict(),
        "passivity": None if result.certificate is None else result.certificate.as_dict(),
        "gates": gates_record(result.gates),
    }


#: Column headers of the report's tables.
_PART_COLUMNS = (
    "name",
    "files",
    "impacts used",
    "IRF samples",
    "DOFs",
    "back-convolution error (worst series)",
)
_VALIDATION_COLUMNS = (
    "coupled DOF",
    "reference DOF",
    "impact",
    "score",
    f"peaks {WITHIN}",
    f"major peaks {WITHIN}",
    "error (rms)",
    "error (max)",
)


def _parts_table(result) -> Table:
    rows = []
    for name, p in result.parts.items():
        kept = sum(len(k) for k in p.impacts_kept)
        bc = max(v for s in p.back_convolution for v in s.values())
        rows.append(
            (
                name,
                str(len(p.files)),
                f"{kept} of {sum(p.n_impacts_raw)}",
                str(p.n_samples),
                ", ".join(p.dofs),
                f"{bc:.2%}",
            )
        )
    return Table("Substructures", _PART_COLUMNS, tuple(rows))


def _files_read(result) -> list[str]:
    """The table of what was read from each file (``meta.files_read``), then the impacts
    left out, each with its reason."""
    entries = result.files_read
    rows = tuple(
        (
            Path(r.file).name,
            r.role,
            f"{r.impacts_used} of {r.impacts_read}",
            f"{r.input} → {', '.join(r.outputs) or '–'}",
            str(r.samples),
            f"{r.fs:.6g}",
        )
        for r in entries
    )
    columns = ("file", "for", "impacts used", "force → responses", "samples", "fs in Hz")
    lines = [to_markdown(Table("Files read", columns, rows))] if rows else []
    for r in entries:
        lines += [f"- `{Path(r.file).name}` impact {x.impact}: {x.reason}"
                  for x in r.impacts_excluded]  # fmt: skip
    return [*lines, ""] if any(r.impacts_excluded for r in entries) else lines


def _validation(result) -> list[str]:
    rows = tuple(
        (
            c.dof,
            c.reference_dof,
            str(c.reference_impact),
            c.score.symbol,
            f"{c.score.peaks} of {c.score.n_reference_peaks}",
            _major(c),
            _f(c.score.error_rms),
            _f(c.score.error_max),
        )
        for c in result.comparisons
    )
    table = Table("Validation against the reference", _VALIDATION_COLUMNS, rows)
    return [
        to_markdown(table),
        "Scores as in the study (`pyibs.metrics.score`): ∞ unstable, × coupling issue, "
        f"O no peak, ✓ per consecutive reference peak predicted within {WITHIN} in amplitude "
        f"and {_f(result.facts.time_tolerance)} s in time (✓✓✓✓+: five or more); "
        "¹ initial peak wrong. "
        f"Major peaks: those reaching {100 * MINOR_PEAK:.0f} % of the largest |reference| (the "
        "level of the paper's own peak count), predicted anywhere in the window; the score "
        f"counts minor peaks too, down to {100 * PEAK_LEVEL:.0f} %, where {WITHIN} of the peak is "
        f"±{100 * AMPLITUDE_TOLERANCE * PEAK_LEVEL:.1f}–"
        f"{100 * AMPLITUDE_TOLERANCE * MINOR_PEAK:.0f} % of "
        "the response's scale, and one of them can end its count. "
        "Errors are relative to the reference's rms and maximum.",
        "",
    ]


def _major(c) -> str:
    """The validation table's major peaks: predicted of major (minor ones in words)."""
    minor, ok = minor_peaks(c), np.asarray(c.score.matched, bool)
    text = f"{int((ok & ~minor).sum())} of {int((~minor).sum())}"
    return text + (f" ({int(minor.sum())} minor left out)" if minor.any() else "")


def decisions(result) -> list[tuple[str, str, str]]:
    """The processing settings of a job as ``(setting, value, reason)``, in the order the
    pipeline applies them (a recipe's decisions are listed the same way)."""
    job, bw = result.job, result.bandwidth
    rows = []
    kept = sum(sum(len(k) for k in p.impacts_kept) for p in result.parts.values())
    raw = sum(sum(p.n_impacts_raw) for p in result.parts.values())
    why = (
        "double impacts excluded"
        if job.preprocess.double_impacts == "exclude"
        else "every impact kept (double impacts too)"
    )
    rows.append(("impacts", f"{kept} of {raw} used", f"{why} (preprocess.double_impacts)"))
    if bw.mode == "original":
        rows.append(
            (Vocabulary.bandwidth, "full (original)", "the job's setting (bandwidth.mode)")
        )
    else:
        reason = bw.reason if bw.chosen else "the job's setting (bandwidth.factor)"
        rows.append((Vocabulary.bandwidth, f"{bw.mode} by {bw.factor}", str(reason)))
    sub = next(iter(result.parts.values()))
    rec = job.preprocess.record_length
    length = (
        "the job's irf length"
        if job.irf.n_samples != "auto" or job.irf.duration
        else ('the longest IRF the records determine (irf.n_samples = "auto")')
    )
    rows.append(
        (
            "IRFs",
            f"{job.irf.method} domain, {sub.n_samples} samples "
            f"({sub.n_samples / sub.fs * 1e3:.4g} ms)",
            f"{length}; records of {'the whole file' if rec is None else f'{rec:g} s'} "
            "after each trigger",
        )
    )
    if job.irf.method == "time":
        rows.append(
            (
                "IRF tail",
                job.irf.tail,
                "the paper's full form (its last samples absorb the response beyond the IRF's end)"
                if job.irf.tail == "fit"
                else "the rows holding the response beyond the IRF's end are left out",
            )
        )
    rows.append(
        (
            "index convention",
            f"delay {job.delay}",
            "the paper's Cauchy product" if job.delay == 1 else "instantaneous (implicit)",
        )
    )
    return rows


def _in_words(c) -> str:
    s = c.score
    from ..study.report import peaks_in_words, percent

    rms = (
        ""
        if not np.isfinite(s.error_rms)
        else f", RMS error {percent(s.error_rms)} of the measured"
    )
    return (
        f"- {c.dof} against the measured {c.reference_dof}: "
        f"{peaks_in_words(s.peaks, s.n_reference_peaks)} predicted within {WITHIN} in "
        f"amplitude and {c.time_tolerance * 1e3:.3g} ms in time{rms}"
        + (f" ({note})" if (note := count_note(c)) else "")
    )


def _summary(result) -> list[str]:
    """The engineer's summary at the top of the report."""
    job, facts, res = result.job, result.facts, result.coupled
    names = " + ".join(result.irfs)
    pairs = ", ".join(_pair(a, b) for a, b in res.interface)
    src = "the reference impact's force" if job.load.source == "reference" else "the load file"
    lines = [
        "## Summary",
        "",
        f"**What was predicted.** The {job.quantity} of the assembly {names} (interface "
        f"{pairs}) under {src} at {job.load.dof}, {facts.duration * 1e3:.4g} ms "
        f"({facts.n_steps} steps of {facts.dt * 1e6:.4g} µs), from the parts' own "
        "impact tests.",
        "",
    ]
    if result.comparisons:
        lines += ["**How well it matches the reference.**", ""]
        lines += [_in_words(c) for c in result.comparisons] + [""]
    if res.stable:
        lines.append(f"**Stability.** The coupling stayed stable over all {res.n_steps} steps.")
    else:
        t = res.n_valid * res.dt * 1e3
        lines.append(
            f"**Stability.** The coupling diverged at step {res.n_valid} ({t:.4g} ms); the "
            "prediction after it is not valid (zeros)."
        )
    cert = result.certificate
    if cert is not None:  # sufficient for stability, not necessary: not "diverges"
        lines[-1] += f" Passivity of the parts' interface kernels: {cert.verdict} ({cert.reason})."
    lines += ["", "**Settings and why.**", ""]
    rec = result.recipe
    if rec.decisions:
        lines.append(f"- recipe: {rec.name} — its decisions below (## Recipe)")
    else:
        lines.append(f"- recipe: {rec.name} — the job's tables as written")
    lines += [f"- {name}: {value} — {reason}" for name, value, reason in decisions(result)]
    return [*lines, ""]


def _recipe(rec) -> list[str]:
    """The recipe (a :class:`~pyibs.job.records.RecipeRecord`) and each of its decisions
    with the reason (issue 17)."""
    lines = ["## Recipe", "", f"Recipe **{rec.name}**."]
    if not rec.decisions:  # the paper recipe: nothing decided from the records
        lines[-1] += (" It decides nothing from the records: the settings are the job's "
                      "tables as written (Summary, \"Settings and why\").")  # fmt: skip
    if rec.stated_in_file:
        lines[-1] += f" Stated in the job file (kept): {', '.join(rec.stated_in_file)}."
    lines.append("")
    lines += [f"- {d}" for d in rec.decisions]
    if not all(d.applied for d in rec.decisions):
        lines += [
            "",
            "The stability verdict above is for the recipe's settings; the coupling ran "
            "with the settings the job states.",
        ]
    if rec.predicted_stable is False:
        lines += ["", "**No candidate is predicted stable: the prediction may diverge.**"]
    return [*lines, ""]


def report_markdown(result, files, figure_names) -> str:
    """``report.md``: whether the data can be trusted, summary, settings, substructures,
    coupling, validation, files, figures."""
    job, facts, res = result.job, result.facts, result.coupled
    factor = "" if job.bandwidth.factor == 1 else f" ×{job.bandwidth.factor}"
    parts = [
        f"# pyibs job: {job.name}",
        "",
        *gate_lines(result.gates),
        *_summary(result),
        "## Details",
        "",
        f"Job file `{job.source}`; pyibs {__version__}. Coupled quantity "
        f"**{job.quantity}**, index convention delay {job.delay}, fs = {facts.fs:.6g} Hz "
        f"({job.bandwidth.mode}{factor}), IRFs {job.irf.method} domain.",
        "",
        to_markdown(_parts_table(result)),
        *_files_read(result),
        *_recipe(result.recipe),
    ]
    pairs = ", ".join(_pair(a, b) for a, b in res.interface)
    parts += [
        "## Coupling",
        "",
        f"Interface {pairs}; load at {job.load.dof} ({job.load.source}); "
        f"{facts.n_steps} steps of {facts.dt:.6g} s ({facts.duration:.4g} s); "
        f"method {res.method}; shifted: {res.shifted}; stable: {res.stable} "
        f"({res.n_valid} valid steps).",
        "",
    ]
    if result.comparisons:
        parts += _validation(result)
    parts += band_lines(result)
    parts += ["## Files", ""] + [f"- `{f}`" for f in files] + [""]
    if figure_names:
        parts += ["## Figures", ""] + [f"![{f}](figures/{f})" for f in figure_names] + [""]
    return "\n".join(parts)


def write_outputs(result) -> dict[str, Path]:
    """Write every output of a job; files appear only when all of them are complete.

    The set replaces the previous run's as one unit (:func:`pyibs._files.commit_outputs`):
    files of the previous manifest that this run does not write are removed, the user's
    own files are left alone, and a failure or Ctrl-C leaves the previous result as it
    was. Returns ``{relative name: final path}``.
    """
    job = result.job
    out = Path(job.output.folder)
    if out.exists() and not out.is_dir():
        raise ValueError(f"output.folder {str(out)!r} exists and is not a folder")
    stage = stage_folder(out)
    try:
        names: list[str] = []

        def put(rel: str, writer) -> None:
            writer(stage / rel)
            names.append(rel)

        for fmt in job.output.formats:
            for k, c in enumerate(result.couplings):
                stem = "coupled" if k == 0 else f"coupled_{k + 1}"
                put(stem + _EXT[fmt], lambda p, c=c: pio.write(c, p))
        if job.output.irfs:
            for name, h in result.irfs.items():
                put(f"irf_{name}.npz", lambda p, h=h: pio.write(h, p))
        figure_names = []
        if job.output.figures:
            (stage / "figures").mkdir()
            for name, fig in figures(result).items():
                put(f"figures/{name}", lambda p, fig=fig: plotting.save(fig, p))
                figure_names.append(name)
        if job.source is not None:
            put("job.toml", lambda p: shutil.copyfile(job.source, p))
        final = [*names, "results.json", "report.md"]
        put("results.json", lambda p: write_json(p, {**records(result), "files": final}))
        put("report.md", lambda p: write_text(p, report_markdown(result, final, figure_names)))
        # the commit: the previous run's files out, these in, as one unit (pyibs._files)
        return commit_outputs(stage, out, names, by=f"pyibs run {job.name}")
    finally:
        discard_stage(stage)
