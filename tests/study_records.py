"""Constructed study records for the table tests: a :class:`StudyRecord` with every core
field at a neutral value, the given fields replaced."""

import dataclasses

from pyibs.study.records import StudyRecord

#: A full-bandwidth time-domain velocity case of aluminium, steel tip, delay 1, that
#: predicted nothing and raised nothing.
NEUTRAL = dict(
    material="aluminium", tip="steel", quantity="velocity", domain="time",
    bandwidth="original", factor=1, n_avg=20, n_avg_requested=None, n_avg_all=True,
    averaging=False, delay=1, variant="paper", extended=False, interface="rigid",
    regularization="none", bandwidth_rule="none", alignment="trigger", form="paper",
    outcome="peaks", symbol="O", peaks=0, peaks_15=0, n_reference_peaks=6,
    initial_peak_wrong=False, initial_peak_error=None, diverged_at_s=None,
    coupling_rule=None, force_ratio=None, error_rms=None, error_max=None,
    far_error_rms=None, error_rms_unfiltered=None, error_max_unfiltered=None,
    irf_time_s=0.0, ibs_time_s=0.0, check_time_s=0.0, run_time_s=0.0, fs=102400.0,
    n_steps=1000, shifted=False, stable=True, reference_impact=0, h0_drive=0.0,
    predicted_stable=None, verdict_stable=None, predicted_diverges_at_s=None,
    stability_growth=None, stability_margin=None,
)  # fmt: skip


def record(**fields) -> StudyRecord:
    """A :class:`StudyRecord` of :data:`NEUTRAL` with ``fields`` replaced."""
    return StudyRecord(**{**NEUTRAL, **fields})


def replaced(rec: StudyRecord, **fields) -> StudyRecord:
    return dataclasses.replace(rec, **fields)
