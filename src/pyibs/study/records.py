"""The typed records of a study: one per case (the rows of ``results.json``'s ``"cases"``)
and one per coupling of the recommended recipe run beside it (``meta.recipes``).

:class:`StudyRecord` names every field the study writes for every case, and the fields
only some variants write (the automatic factor's reasons, the joint) as optional ones
that are None where the variant did not write them. Tables, figures and the report read
these attributes; only the JSON writer calls :meth:`StudyRecord.as_dict`.
``docs/results.schema.json`` describes the same fields (``tests/test_one_pipeline.py``
checks that the two agree).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .._repr import compact_repr

__all__ = [
    "STABILITY_FIELDS",
    "VARIANT_FIELDS",
    "BackConvolutionTrace",
    "GroupDiagnostics",
    "IrfSpectrum",
    "RecipeRow",
    "StudyRecord",
]

#: The verdict's fields, written after the variant fields (as the runner computes them).
STABILITY_FIELDS = (
    "predicted_stable",
    "verdict_stable",
    "predicted_diverges_at_s",
    "stability_growth",
    "stability_margin",
)
#: The fields only some variants write, and what they hold, in the order
#: ``results.json`` writes them (the joint's, then the automatic factor's).
VARIANT_FIELDS = {
    "joint_stiffness": "the joint's stiffness, N/m",
    "joint_corner_hz": "the joint's corner, Hz",
    "joint_steps": "times the stiffness was divided",
    "joint_predicted_stable": "whether the coupling with the joint is predicted stable",
    "auto_reason": "the automatic factor's reason (pyibs.bandwidth.choose_factor)",
    "auto_min_factor_force": "its force-spectrum bound",
    "auto_min_factor_noise": "its noise-floor bound",
    "auto_max_factor_eigen": "its first-eigenfrequency bound",
    "auto_rule": "its rule (force or stability)",
    "auto_factors_checked": "the factors whose stability it checked",
}


@dataclass(frozen=True)
class StudyRecord:
    """One case of the study: its settings, score, errors, timings and coupling facts.

    Floats that are not finite are None (JSON null). ``factor`` of an automatic case is
    the chosen one.
    """

    __repr__ = compact_repr  # a line, not the data (pyibs._repr)

    # the case
    material: str
    tip: str
    quantity: str
    domain: str
    bandwidth: str
    factor: int
    n_avg: int
    n_avg_requested: int | None
    n_avg_all: bool
    averaging: bool
    delay: int
    variant: str
    extended: bool
    interface: str
    regularization: str
    bandwidth_rule: str
    alignment: str
    form: str
    # the score (pyibs.metrics.score)
    outcome: str
    symbol: str
    peaks: int
    peaks_15: int
    n_reference_peaks: int
    initial_peak_wrong: bool
    initial_peak_error: float | None
    diverged_at_s: float | None
    coupling_rule: str | None
    force_ratio: float | None
    # the errors
    error_rms: float | None
    error_max: float | None
    far_error_rms: float | None
    error_rms_unfiltered: float | None
    error_max_unfiltered: float | None
    # the timings, s
    irf_time_s: float
    ibs_time_s: float
    check_time_s: float
    run_time_s: float
    # the coupling
    fs: float
    n_steps: int
    shifted: bool
    stable: bool
    reference_impact: int
    h0_drive: float
    # the stability verdict from the IRFs alone (None where none could be made)
    predicted_stable: bool | None
    verdict_stable: bool | None
    predicted_diverges_at_s: float | None
    stability_growth: float | None
    stability_margin: float | None
    # the variant fields (VARIANT_FIELDS): None where the case's variant wrote none
    joint_stiffness: float | None = None
    joint_corner_hz: float | None = None
    joint_steps: int | None = None
    joint_predicted_stable: bool | None = None
    auto_reason: str | None = None
    auto_min_factor_force: int | None = None
    auto_min_factor_noise: int | None = None
    auto_max_factor_eigen: int | None = None
    auto_rule: str | None = None
    auto_factors_checked: tuple[int, ...] | None = None

    @classmethod
    def core_fields(cls) -> tuple[str, ...]:
        """The fields every record has."""
        return tuple(f.name for f in dataclasses.fields(cls) if f.name not in VARIANT_FIELDS)

    @property
    def paper_case(self) -> bool:
        """Whether this is one of the paper's cases: time-domain IRFs, full bandwidth,
        delay 1, all impacts averaged, on the paper's grid (not an extended case)."""
        plain = (self.domain, self.bandwidth, self.delay) == ("time", "original", 1)
        return plain and not self.averaging and not self.extended

    def as_dict(self) -> dict:
        """The record as ``results.json`` writes it: the core fields, the variant fields
        the case wrote, then the stability verdict's fields."""
        out = {n: getattr(self, n) for n in self.core_fields() if n not in STABILITY_FIELDS}
        for name in VARIANT_FIELDS:
            value = getattr(self, name)
            if value is not None:
                out[name] = list(value) if isinstance(value, tuple) else value
        out.update({n: getattr(self, n) for n in STABILITY_FIELDS})
        return out


@dataclass(frozen=True)
class RecipeRow:
    """One coupling of the recommended recipe beside the study (``meta.recipes``): the
    group and quantity, its driving-point score, whether the coupling ran to its end
    (``stable``), diverged, or was announced to diverge by the plan, the recipe's
    decisions (:class:`pyibs.recipes.Decision`), the seconds it took, and the
    paper-style count."""

    material: str
    tip: str
    quantity: str
    recipe: str
    peaks: int
    n_reference_peaks: int
    symbol: str
    outcome: str
    error_rms: float | None
    stable: bool
    diverged: bool
    announced: bool
    decisions: tuple
    seconds: float
    #: the paper-style count (:func:`pyibs.paper_validation`): predicted of the
    #: reference's wave-return peaks, the rule the paper case is counted by too
    paper_peaks: int | None = None
    paper_n_reference_peaks: int | None = None

    @property
    def cell(self) -> tuple[str, str, str]:
        """(material, tip, quantity)."""
        return (self.material, self.tip, self.quantity)

    def as_dict(self) -> dict:
        """The row as ``results.json`` writes it (``decisions`` as ``Decision.as_dict``)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["decisions"] = [d.as_dict() for d in self.decisions]
        return out


@dataclass(frozen=True, eq=False)
class IrfSpectrum:
    """Magnitude of the S1 driving-point IRF (time domain) over ``freqs`` (Hz), with each
    downsampling factor's filter corner (``cutoffs``: factor → Hz)."""

    freqs: np.ndarray
    spectrum: np.ndarray
    cutoffs: Mapping[int, float]


@dataclass(frozen=True, eq=False)
class BackConvolutionTrace:
    """The S1 driving point's first impact: the measured response over ``time`` (s)
    and each IRF domain's back-convolution (``predicted``) with its error."""

    time: np.ndarray
    measured: np.ndarray
    predicted: Mapping[str, np.ndarray]
    errors: Mapping[str, float]


@dataclass(frozen=True, eq=False)
class GroupDiagnostics:
    """What the figures need of one (material, tip) group, computed where its IRFs and
    records live: the rods' first eigenfrequencies (``f1``, Hz, by rod), the first IRF
    samples per quantity and variant (``irf_start``), the IRF spectra and the
    back-convolutions per quantity, the displacement gap per (quantity, delay) of a
    velocity or acceleration coupling (``drift``: time, gap), and the recommended
    recipe's couplings beside the study (``recipes``, empty when it was not run)."""

    f1: Mapping[str, float]
    irf_start: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]]
    spectra: Mapping[str, IrfSpectrum]
    backconv: Mapping[str, BackConvolutionTrace]
    drift: Mapping[tuple[str, int], tuple[np.ndarray, np.ndarray]]
    recipes: tuple[RecipeRow, ...] = ()
