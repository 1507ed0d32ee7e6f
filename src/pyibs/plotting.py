"""Figures of the study (matplotlib, a leaf module).

Every function draws on the axes it is given (``ax=None`` makes a new
:class:`matplotlib.figure.Figure` with one axes) and returns them; nothing calls
``pyplot``, nothing changes global style, so no display is ever needed and importing
this module has no side effect. :func:`save` writes a figure atomically.

Times are plotted in ms; values in SI units as given (the axis label names the unit).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from . import _validation as v
from ._files import atomic_write

__all__ = [
    "DIVERGED",
    "IRF_AXIS",
    "LEGEND_SIZE",
    "REFERENCE_YLIM",
    "back_convolution",
    "cost_vs_factor",
    "gap_drift",
    "grid",
    "irf_spectra",
    "irf_start",
    "legends",
    "prediction",
    "responses",
    "save",
]

#: Y range of response panels as a multiple of the reference's range: like the paper,
#: diverging predictions are clipped so that their start stays readable.
REFERENCE_YLIM = 1.5
#: A prediction diverges in a panel where it first exceeds this multiple of the
#: reference's largest magnitude: it is drawn up to there, with a marker and the time.
DIVERGED = 10.0
#: Legend font size in points: legible at the saved size (90 dpi).
LEGEND_SIZE = 8
#: Y-axis label of an IRF of each quantity: the response per newton-second.
IRF_AXIS = {
    "displacement": "h in m per N·s",
    "velocity": "h in m/s per N·s",
    "acceleration": "h in m/s² per N·s",
}
_MS = 1e3
#: What :func:`grid` passes on to ``Figure.subplots`` (it sets the shape and ``squeeze``).
_SUBPLOTS_KEYWORDS = v.keyword_names(Figure.subplots, skip=("self", "nrows", "ncols", "squeeze"))


def axes_or_new(ax: Axes | None) -> Axes:
    """``ax``, or the axes of a new figure (6 × 3.5 in) when it is None."""
    if ax is not None:
        return ax
    return Figure(figsize=(6.0, 3.5), layout="constrained").add_subplot()


def grid(n_rows: int, n_cols: int, *, width: float = 4.0, height: float = 2.4, **kw):
    """A new figure with an ``n_rows × n_cols`` array of axes (always 2-D).

    ``kw`` go to :meth:`matplotlib.figure.Figure.subplots` (``sharex``, ``sharey``,
    ``width_ratios`` …); one it does not take, or ``squeeze``, is a TypeError.

    Returns
    -------
    fig : Figure
    axes : ndarray of Axes, shape (n_rows, n_cols)
    """
    v.keywords("grid", kw, _SUBPLOTS_KEYWORDS)
    fig = Figure(figsize=(width * n_cols, height * n_rows), layout="constrained")
    axes = fig.subplots(n_rows, n_cols, squeeze=False, **kw)
    return fig, axes


def responses(
    time: np.ndarray,
    reference: np.ndarray | None,
    predictions: Mapping[str, tuple[np.ndarray, np.ndarray]],
    *,
    ax: Axes | None = None,
    ylabel: str = "",
    title: str = "",
    reference_label: str = "measured",
    peak_times: Sequence[float] = (),
) -> Axes:
    """Measured response against predictions, clipped to the reference's range.

    Parameters
    ----------
    time : ndarray, shape (n,)
        Time of the reference samples in s.
    reference : ndarray, shape (n,) or None
        Measured response (black); None draws the predictions only.
    predictions : dict[str, (time, values)]
        Label → sample times in s and values.
    peak_times : sequence of float
        Reference peak times in s, marked with dots.

    A prediction that exceeds :data:`DIVERGED` × the reference's largest magnitude (or
    is not finite) is drawn up to there and ends in a cross; its legend entry gives the
    time ("diverges at 0.72 ms").
    """
    ax = axes_or_new(ax)
    if reference is not None:
        ax.plot(time * _MS, reference, color="black", lw=1.6, label=reference_label)
    limit = None
    if reference is not None and np.abs(reference).max() > 0:
        limit = DIVERGED * float(np.abs(reference).max())
    cuts = []
    for label, (t, y) in predictions.items():
        t, y = np.asarray(t, float) * _MS, np.asarray(y, float)
        bad = ~np.isfinite(y) if limit is None else ~(np.abs(y) <= limit)
        k = int(np.argmax(bad)) if bad.any() else y.size
        if k < y.size:
            label = f"{label} (diverges at {t[k]:.3g} ms)"
        (line,) = ax.plot(t[:k], y[:k], lw=1.0, label=label)
        if k < y.size:
            cuts.append((t[k], y[k - 1] if k else 0.0, line.get_color()))
    if reference is not None and np.abs(reference).max() > 0:
        lo, hi = float(np.min(reference)), float(np.max(reference))
        pad = 0.5 * (REFERENCE_YLIM - 1.0) * max(hi - lo, 1e-300)
        ax.set_ylim(lo - pad, hi + pad)
        if len(peak_times):
            idx = np.clip(np.searchsorted(time, peak_times), 0, time.size - 1)
            ax.plot(time[idx] * _MS, reference[idx], "o", ms=3, color="black")
    lo, hi = ax.get_ylim()
    for t_cut, y_cut, color in cuts:  # where a diverging trace ends, inside the panel
        ax.plot(t_cut, min(max(y_cut, lo), hi), "x", ms=8, mew=2.0, color=color)
    _label(ax, "time in ms", ylabel, title)
    return ax


def prediction(pred, dofs: Sequence[str] | None = None, *, width: float = 6.0) -> Figure:
    """One panel per DOF of a :class:`pyibs.Prediction` (:meth:`pyibs.Prediction.plot`):
    the reference where one was scored, the prediction (:func:`responses`: clipped, a
    divergence marked) and its band where it has one at that DOF; time in ms, the
    response in the SI unit of its quantity.

    ``dofs``: default the scored DOFs, else the load DOF. Returns the figure.
    """
    from .signals import SI_UNITS

    res = pred.coupled
    refs = dict(pred.references or {})
    dofs = list(refs or list(pred.force)[:1]) if dofs is None else list(dofs)
    for dof in dofs:
        if dof not in res.responses:
            raise ValueError(f"dofs: {dof!r} is not a coupled DOF: {res.labels}")
    fig, axes = grid(len(dofs), 1, width=width, height=2.6)
    unit = SI_UNITS[res.quantity].replace("^2", "²")
    scores = pred.validation or {}
    for ax, dof in zip(axes[:, 0], dofs, strict=True):
        coupled = pred.scored_coupling(dof)  # the coupling its reference was scored on
        t = np.asarray(coupled.time, float)
        score = scores.get(dof)
        title = dof if score is None else f"{dof}: {score.symbol}"
        responses(
            t, None if dof not in refs else np.asarray(refs[dof], float),
            {"IBS prediction": (t, np.asarray(coupled.response(dof), float))}, ax=ax,
            ylabel=f"{res.quantity} in {unit}", title=title, reference_label="reference",
            peak_times=() if score is None else score.reference_peak_times,
        )  # fmt: skip
        b = pred.band
        if b is not None and b.dof == dof and coupled is res:
            ax.fill_between(
                np.asarray(b.time) * _MS, b.lower, b.upper, color="tab:blue", alpha=0.2,
                lw=0, label=f"{b.method} {100 * b.level:.0f} % band",
            )  # fmt: skip
    legends(fig, axes[:, 0])
    return fig


def irf_spectra(
    freqs: np.ndarray,
    spectra: Mapping[str, np.ndarray],
    cutoffs: Mapping[int, float],
    *,
    ax: Axes | None = None,
    ylabel: str = "|H| (dB re max)",
    title: str = "",
    marks: Mapping[str, float] | None = None,
) -> Axes:
    """Magnitude spectra of IRFs with the filter corner of each downsampling factor.

    Parameters
    ----------
    freqs : ndarray, shape (m,)
        Frequencies in Hz.
    spectra : dict[str, ndarray]
        Label → complex or magnitude spectrum, shape (m,); shown in dB re its maximum.
    cutoffs : dict[int, float]
        Downsampling factor → corner frequency in Hz (dashed vertical lines).
    marks : dict[str, float], optional
        Label → frequency in Hz (dotted lines, e.g. first eigenfrequencies).
    """
    ax = axes_or_new(ax)
    for label, spec in spectra.items():
        mag = np.abs(spec)
        db = 20 * np.log10(np.maximum(mag / max(mag.max(), 1e-300), 1e-12))
        ax.plot(freqs / 1e3, db, lw=0.9, label=label)
    x_max = max(float(np.max(freqs)) / 1e3, 1e-300)
    levels: list[float] = []  # x (axes fraction) of the last label at each height
    for q, fc in sorted(cutoffs.items(), key=lambda kv: kv[1]):
        ax.axvline(fc / 1e3, ls="--", lw=0.7, color="grey")
        x = fc / 1e3 / x_max
        # a label closer than a label's width to the last one at its height goes lower
        level = next((k for k, last in enumerate(levels) if x - last > 0.035), len(levels))
        levels[level : level + 1] = [x]
        ax.text(
            fc / 1e3,
            1.0 - 0.13 * level,
            f"×{q}",
            rotation=90,
            va="top",
            ha="right",
            fontsize=7,
            transform=ax.get_xaxis_transform(),
        )
    for label, f in (marks or {}).items():
        ax.axvline(f / 1e3, ls=":", lw=0.9, color="black")
        ax.text(
            f / 1e3,
            0.02,
            label,
            rotation=90,
            va="bottom",
            ha="left",
            fontsize=7,
            transform=ax.get_xaxis_transform(),
        )
    ax.set_ylim(-100, 5)
    _label(ax, "frequency in kHz", ylabel, title)
    return ax


def irf_start(
    irfs: Mapping[str, tuple[np.ndarray, np.ndarray]],
    *,
    ax: Axes | None = None,
    ylabel: str = IRF_AXIS["velocity"],
    title: str = "",
) -> Axes:
    """The first samples of several IRFs as stems (the paper's ``H[0]`` diagnosis).

    Parameters
    ----------
    irfs : dict[str, (time, h)]
        Label → the time in s at which each sample acts (``ImpulseResponse.time``) and
        the samples.
    """
    ax = axes_or_new(ax)
    n = max(len(irfs), 1)
    for k, (label, (t, h)) in enumerate(irfs.items()):
        t = np.asarray(t, float)
        step = t[1] - t[0] if t.size > 1 else 1.0
        x = (t + (k - (n - 1) / 2) * 0.12 * step) * _MS
        markers, stems, _base = ax.stem(x, h, label=label, basefmt=" ")
        color = f"C{k}"
        markers.set_color(color)
        stems.set_color(color)
    ax.axhline(0.0, color="black", lw=0.6)
    _label(ax, "time in ms", ylabel, title)
    return ax


def back_convolution(
    time: np.ndarray,
    measured: np.ndarray,
    predicted: Mapping[str, np.ndarray],
    *,
    ax: Axes | None = None,
    ylabel: str = "",
    title: str = "",
) -> Axes:
    """A measured response against IRFs convolved with its force (back-convolution)."""
    ax = axes_or_new(ax)
    ax.plot(time * _MS, measured, color="black", lw=1.6, label="measured")
    for label, y in predicted.items():
        ax.plot(time * _MS, y, lw=1.0, label=label)
    _label(ax, "time in ms", ylabel, title)
    return ax


def cost_vs_factor(
    factors: Sequence[int],
    costs: Mapping[str, Sequence[float]],
    *,
    ax: Axes | None = None,
    title: str = "",
) -> Axes:
    """Computation time against the downsampling factor, normalised to factor 1.

    Parameters
    ----------
    factors : sequence of int
        Downsampling factors (1 = original bandwidth), ascending.
    costs : dict[str, sequence of float]
        Label → time in s per factor.
    """
    ax = axes_or_new(ax)
    for label, c in costs.items():
        c = np.asarray(c, float)
        ax.plot(factors, c / c[0], "o-", label=label)
    ax.set_xlabel("downsampling factor")
    ax.set_ylabel("time / time at factor 1")
    ax.set_yscale("log")
    if title:
        ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, which="both")
    return ax


def gap_drift(
    traces: Mapping[str, tuple[np.ndarray, np.ndarray]],
    *,
    ax: Axes | None = None,
    title: str = "",
) -> Axes:
    """Interface displacement gap over time, relative to the driving-point displacement.

    Parameters
    ----------
    traces : dict[str, (time, gap)]
        Label → time in s and ``(u_a − u_b) / max |u_drive|`` (dimensionless).
    """
    ax = axes_or_new(ax)
    for label, (t, g) in traces.items():
        ax.plot(np.asarray(t) * _MS, g, lw=1.0, label=label)
    ax.axhline(0.0, color="black", lw=0.6)
    _label(ax, "time in ms", "gap / max |u driving point|", title)
    return ax


def legends(fig: Figure, axes, *, ncol: int = 3) -> None:
    """One figure legend below the panels (the entries of the first axes, without their
    divergence times), and in each panel a legend of its diverging traces only."""
    handles, labels = np.ravel(axes)[0].get_legend_handles_labels()
    base = [lab.split(" (diverges at")[0] for lab in labels]
    fig.legend(handles, base, loc="outside lower center", ncol=ncol, fontsize=LEGEND_SIZE)
    for ax in np.ravel(axes):
        handles, labels = ax.get_legend_handles_labels()
        pairs = [(h, lab) for h, lab in zip(handles, labels, strict=True) if "diverges" in lab]
        if pairs:
            ax.legend(*zip(*pairs, strict=True), fontsize=LEGEND_SIZE - 1, loc="upper right")


def save(fig: Figure, path: str | os.PathLike, *, dpi: int = 90) -> Path:
    """Write ``fig`` as PNG to ``path`` atomically (temporary file, then ``os.replace``)."""
    return atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"), parents=True)


def _label(ax, xlabel: str, ylabel: str, title: str | None) -> None:
    """Axis labels, an optional small title and a light grid: the look of every panel."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
