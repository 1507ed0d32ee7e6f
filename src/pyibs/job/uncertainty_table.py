"""A job's prediction band: the ``[uncertainty]`` table and what ``pyibs run`` reports.

By default a job reports the calibrated (``"conformal"``) band of :mod:`pyibs.uncertainty`
at the load's driving point: it needs the prediction alone and costs milliseconds.
``method = "bootstrap"`` runs the impact bootstrap (:func:`pyibs.job.bootstrap`, as
``pyibs run --bootstrap N`` does) with ``resamples`` and ``level``; ``"none"`` reports no
band.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from ..signals import SI_UNITS
from ..uncertainty import (
    CALIBRATED_RECIPES,
    LEVEL,
    Band,
    PeakBand,
    calibrated_band,
    finite_levels,
    load_calibration,
)
from .peaks import band_numbers, comparison_tolerance
from .records import RecipeRecord

__all__ = [
    "UNCERTAINTY_METHODS",
    "band_lines",
    "band_record",
    "job_band",
    "left_out",
    "numbered_peaks",
    "parse_uncertainty",
    "shade",
]

#: The methods a job can ask for ("choices" needs the library's pyibs.predict path).
UNCERTAINTY_METHODS = ("conformal", "bootstrap", "none")


@dataclass(frozen=True)
class UncertaintySettings:
    """The ``[uncertainty]`` table: the band ``pyibs run`` reports.

    ``method``: ``"conformal"`` (calibrated, the default), ``"bootstrap"`` (impact
    resamples) or ``"none"``; ``level``: nominal coverage; ``resamples``: bootstrap only.
    """

    method: Literal["conformal", "bootstrap", "none"] = "conformal"
    level: float = LEVEL
    resamples: int = 200


_KEYS = ("method", "level", "resamples")


def parse_uncertainty(data, source: str) -> UncertaintySettings:
    """Validate the ``[uncertainty]`` table (the defaults when the job has none)."""
    if data is None:
        return UncertaintySettings()

    def fail(key: str, message: str):
        raise ValueError(f"{source}: uncertainty.{key} {message}")

    if not isinstance(data, dict):
        raise ValueError(f"{source}: uncertainty must be a table, got {data!r}")
    for key in data:
        if key not in _KEYS:
            raise ValueError(
                f"{source}: unknown key 'uncertainty.{key}'; uncertainty takes {', '.join(_KEYS)}"
            )
    d = UncertaintySettings()
    method = data.get("method", d.method)
    if method not in UNCERTAINTY_METHODS:
        fail("method", f"= {method!r} must be one of {UNCERTAINTY_METHODS}")
    level = data.get("level", d.level)
    if isinstance(level, bool) or not isinstance(level, (int, float)) or not 0 < level < 1:
        fail("level", f"= {level!r} must be a number in (0, 1)")
    resamples = data.get("resamples", d.resamples)
    if isinstance(resamples, bool) or not isinstance(resamples, int) or resamples < 2:
        fail("resamples", f"= {resamples!r} must be an integer >= 2")
    if "resamples" in data and method != "bootstrap":
        fail("resamples", f'is for method = "bootstrap" only (method = {method!r})')
    if method == "conformal":
        # the default recipe's levels; another recipe or quantity without a finite band
        # at a level gets no band, with a note (band_record)
        levels = sorted(finite_levels(load_calibration(recipe=CALIBRATED_RECIPES[0])))
        if not any(abs(level - a) < 1e-9 for a in levels):
            fail(
                "level",
                f"= {level!r}: the conformal band is calibrated, with a finite band at every "
                f"peak, at {levels} only",
            )
    return UncertaintySettings(method, float(level), int(resamples))


def job_band(job, coupled, recipe: RecipeRecord | None = None) -> Band | None:
    """The calibrated band at the load DOF of a job's main coupling, or None: another
    method, a coupling that diverged (no band for a prediction that is not valid), or a
    job that does not process as the recipe's calibrated predictions were made
    (``recipe``: the job's recipe record, its ``calibrated`` flag)."""
    settings = job.uncertainty
    if settings.method != "conformal" or not coupled.stable:
        return None
    if recipe is None or not recipe.calibrated:
        return None
    cal = load_calibration(recipe=recipe.name)
    if settings.level not in finite_levels(cal, coupled.quantity):
        return None  # too few stable calibration predictions: said by band_record
    band = calibrated_band(
        coupled, job.load.dof, recipe=recipe.name, level=settings.level, calibration=cal
    )
    return band


def _comparison(result, band: Band):
    return next((c for c in result.comparisons if c.dof == band.dof and c.coupling == 0), None)


def _no_band_reason(result, settings) -> str:
    if settings.method == "none":
        return (
            'method = "none" ([uncertainty]); `pyibs run --bootstrap N` adds the impact '
            "bootstrap's bands"
        )
    if settings.method == "bootstrap":
        return (
            'method = "bootstrap": `pyibs run` adds the impact bootstrap\'s section and '
            "bootstrap.json"
        )
    if not result.coupled.stable:
        return "the coupling diverged: no band for a prediction that is not valid"
    name, differs = result.recipe.name, result.recipe.differs
    if result.recipe.calibrated:  # calibrated, but too few stable calibration predictions
        return (
            f"the {name} recipe's calibration holds too few stable {result.coupled.quantity} "
            f"predictions for a finite {settings.level:.0%} band at every peak"
        )
    if result.job.vpt is not None:
        return (
            "a job at virtual points couples transformed IRFs, which no calibration "
            'describes; [uncertainty] method = "bootstrap" gives the impact scatter'
        )
    advice = (
        "state the recipe's value"
        if name == "paper"
        else "remove that key from the job file to let the recipe decide"
    )
    return (
        "the calibrated band describes the errors of predictions processed exactly as "
        f"the {name} recipe processes them, and this job differs: {differs or 'its settings'}. "
        f'To get the band, {advice}; [uncertainty] method = "bootstrap" gives the impact '
        "scatter only"
    )


def band_record(result) -> dict | None:
    """The ``uncertainty`` entry of ``results.json``: per-peak intervals (and, with a
    reference at that DOF, its value at each peak, whether it lies inside, and the
    number of the reference peak the peak falls on, as the report names it, or None)."""
    band = result.band
    settings = result.job.uncertainty
    if band is None:
        reason = _no_band_reason(result, settings)
        return {"method": settings.method, "level": settings.level, "peaks": [], "note": reason}
    out = band.as_dict()
    check = _against_reference(result, band)
    if check is not None:
        ref_vals, inside, samples = check
        numbers = band_numbers(band, _comparison(result, band))
        for p, r, ok, n in zip(out["peaks"], ref_vals, inside, numbers, strict=True):
            p["reference"], p["reference_inside"] = float(r), bool(ok)
            p["reference_peak"] = int(n) if n else None
        out["reference_samples_inside"] = samples
    return out


def _against_reference(result, band: Band):
    """The reference's value at each peak of ``band``, whether it lies inside, and the
    share of the reference's samples inside the time band; None without a reference at
    the band's DOF."""
    c = _comparison(result, band)
    if c is None:
        return None
    inside, samples = band.coverage(c.reference, c.time_tolerance)
    return _reference_values(band, c), inside, samples


def _reference_values(band: Band, c) -> np.ndarray:
    from ..uncertainty import peak_values

    idx = [p.index for p in band.peaks]
    return peak_values(c.reference, idx, [p.kind for p in band.peaks], comparison_tolerance(c))


def numbered_peaks(result) -> list[tuple[str, PeakBand]]:
    """The band's peaks as the outputs list them, each with its name: with a reference
    at the band's DOF, ``"reference peak N"`` for those that fall on the score's
    reference peak N (:func:`pyibs.job.peaks.band_numbers`), the others left out; without
    one, ``"predicted peak N"`` for every peak."""
    band = result.band
    if band is None:
        return []
    c = _comparison(result, band)
    if c is None:
        return [(f"predicted peak {p.number}", p) for p in band.peaks]
    numbers = band_numbers(band, c)
    return [(f"reference peak {n}", p) for n, p in zip(numbers, band.peaks, strict=True) if n]


def left_out(result) -> str:
    """The band's peaks :func:`numbered_peaks` leaves out, in words ("" when none)."""
    kept = [p for _, p in numbered_peaks(result)]
    out = [p for p in (result.band.peaks if result.band else ()) if p not in kept]
    if not out:
        return ""
    at = ", ".join(
        f"{'maximum' if p.kind > 0 else 'minimum'} {p.value:.4g} at {p.time * 1e3:.4g} ms"
        for p in out
    )
    n = len(out)
    return (
        f"{n} of the band's peaks left out: {'an extremum' if n == 1 else 'extrema'} of the "
        f"prediction that {'is' if n == 1 else 'are'} no reference peak by the score's rule "
        f"({at}); results.json lists {'its interval' if n == 1 else 'their intervals'}"
    )


def band_lines(result) -> list[str]:
    """The report's section on the band."""
    lines = ["## Prediction band", ""]
    band = result.band
    if band is None:
        note = _no_band_reason(result, result.job.uncertainty)
        return [*lines, f"No band reported: {note}.", ""]
    if not band.peaks:
        return [*lines, "No band reported: the prediction has no peak.", ""]
    unit = SI_UNITS[result.coupled.quantity]
    check = _against_reference(result, band)
    which = (
        "per peak of the prediction (its first extrema by the score's peak rule)"
        if check is None
        else "at the prediction's first extrema by the score's peak rule, each numbered as "
        "the reference peak it falls on (the validation's and the bootstrap's numbering)"
    )
    lines += [
        f"{band.level:.0%} band ({band.method}) at the driving point {band.dof}, {which}, "
        f"in {unit}:",
        "",
        f"| peak | time (ms) | predicted ({unit}) | interval ({unit}) | reference ({unit}) |",
        "|---|---|---|---|---|",
    ]
    refs = (
        {} if check is None else dict(zip(band.peaks, zip(*check[:2], strict=True), strict=True))
    )
    for name, p in numbered_peaks(result):
        kind = "maximum" if p.kind > 0 else "minimum"
        ref = refs.get(p)
        ref_text = "–" if ref is None else f"{ref[0]:.4g} ({'inside' if ref[1] else 'outside'})"
        lines.append(
            f"| {name.split()[-1]} ({kind}) | {p.time * 1e3:.4g} | {p.value:.4g} "
            f"| [{p.lower:.4g}, {p.upper:.4g}] | {ref_text} |"
        )
    if note := left_out(result):
        lines += ["", note[0].upper() + note[1:] + "."]
    lines += ["", f"What it means and assumes: {band.meaning}", ""]
    if check is not None:
        lines += [
            f"Reference samples inside the time band: {check[2]:.0%} "
            f"(the time band claims {band.level:.0%} of a window's samples on average over "
            "scenarios, not in every one).",
            "",
        ]
    cost = result.timings.band
    lines += [f"The band cost {cost * 1e3:.3g} ms (`meta.timings_s.band`).", ""]
    return lines


def shade(ax, result, dof: str) -> None:
    """The band, shaded with a legend entry, on the axes of the comparison at ``dof``
    (drawn by :func:`pyibs.plotting.responses`, whose time axis is in ms)."""
    band = result.band
    if band is None or band.dof != dof:
        return
    ms = 1e3
    ax.fill_between(
        band.time * ms,
        band.lower,
        band.upper,
        color="tab:orange",
        alpha=0.25,
        linewidth=0,
        label=f"{band.level:.0%} band ({band.method})",
    )
    peaks = [p for _, p in numbered_peaks(result)]  # the peaks the table and lines list
    if peaks:
        t = [p.time * ms for p in peaks]
        mid = [p.value for p in peaks]
        err = [[p.value - p.lower for p in peaks], [p.upper - p.value for p in peaks]]
        ax.errorbar(t, mid, yerr=err, fmt="none", ecolor="tab:orange", capsize=3, lw=1.2)
