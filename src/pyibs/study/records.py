"""The typed record of one study case: the rows of ``results.json`` (``"cases"``).

:class:`StudyRecord` names every field the study writes for every case; the fields only
some variants write (the stability verdict, the automatic factor's reasons, the joint)
travel in :attr:`StudyRecord.variant_fields`. ``docs/results.schema.json`` describes the
same fields (``tests/test_one_pipeline.py`` checks that the two agree).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from .._repr import compact_repr

__all__ = ["STABILITY_FIELDS", "VARIANT_FIELDS", "StudyRecord"]

#: The verdict's fields, written after the variant fields (as the runner computes them).
STABILITY_FIELDS = (
    "predicted_stable",
    "verdict_stable",
    "predicted_diverges_at_s",
    "stability_growth",
    "stability_margin",
)
#: The fields only some variants write, and what they hold.
VARIANT_FIELDS = {
    "auto_reason": "the automatic factor's reason (pyibs.bandwidth.choose_factor)",
    "auto_min_factor_force": "its force-spectrum bound",
    "auto_min_factor_noise": "its noise-floor bound",
    "auto_max_factor_eigen": "its first-eigenfrequency bound",
    "auto_rule": "its rule (force or stability)",
    "auto_factors_checked": "the factors whose stability it checked",
    "joint_stiffness": "the joint's stiffness, N/m",
    "joint_corner_hz": "the joint's corner, Hz",
    "joint_steps": "times the stiffness was divided",
    "joint_predicted_stable": "whether the coupling with the joint is predicted stable",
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
    variant_fields: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self):
        unknown = set(self.variant_fields) - set(VARIANT_FIELDS)
        if unknown:
            raise ValueError(f"variant_fields has unknown keys {sorted(unknown)}")
        object.__setattr__(self, "variant_fields", MappingProxyType(dict(self.variant_fields)))

    @classmethod
    def core_fields(cls) -> tuple[str, ...]:
        """The fields every record has."""
        return tuple(f.name for f in dataclasses.fields(cls) if f.name != "variant_fields")

    def as_dict(self) -> dict:
        """The record as ``results.json`` writes it (variant fields after the core ones)."""
        out = {n: getattr(self, n) for n in self.core_fields() if n not in STABILITY_FIELDS}
        out.update(self.variant_fields)
        out.update({n: getattr(self, n) for n in STABILITY_FIELDS})
        return out
