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
from dataclasses import dataclass

__all__ = ["STABILITY_FIELDS", "VARIANT_FIELDS", "RecipeRow", "StudyRecord"]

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
    decisions (:class:`pyibs.recipes.Decision`) and the seconds it took."""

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

    @property
    def cell(self) -> tuple[str, str, str]:
        """(material, tip, quantity)."""
        return (self.material, self.tip, self.quantity)

    def as_dict(self) -> dict:
        """The row as ``results.json`` writes it (``decisions`` as ``Decision.as_dict``)."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        out["decisions"] = [d.as_dict() for d in self.decisions]
        return out
