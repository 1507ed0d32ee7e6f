"""The processing every application shares, from raw records of a part to its IRF input.

One rule each, in one place: the trigger (:func:`pyibs.preprocess.trigger_samples`,
:data:`~pyibs.preprocess.TRIGGER_LEVEL`), the force window
(:data:`~pyibs.preprocess.WINDOW_THRESHOLD`) and the crop before filtering
(:func:`crop_records`, :data:`CROP_MARGIN`). The study (:mod:`pyibs.study`), the jobs
(:mod:`pyibs.job`), their bootstrap and the command line process records through these.
"""

from __future__ import annotations

import numpy as np

from .preprocess import TRIGGER_LEVEL, WINDOW_THRESHOLD, trigger_samples
from .signals import ImpactTest

__all__ = [
    "CROP_MARGIN",
    "IRF_DURATION",
    "ONSET_MARGIN",
    "TRIGGER_LEVEL",
    "WINDOW_THRESHOLD",
    "crop_records",
    "crop_window",
    "trigger_samples",
]

#: Record length used by time-domain IRFs in s (the paper's 50 ms, METHOD.md §3).
IRF_DURATION = 0.05
#: Record kept before the first trigger and beyond the last trigger + record length when
#: records are cut before filtering, in s: the zero-phase filter's edge transients (a few
#: ms at the lowest corner, 2.7 kHz) stay out of the samples used.
CROP_MARGIN = 0.01
#: Record kept before the trigger by the "onset" alignment, in s: the trigger (5 % of the
#: force peak) cuts into the rising edge of the impulse, where the driving-point
#: acceleration (∝ df/dt) is already a large part of its peak (≈ 46 % for a Hertz pulse);
#: 0.2 ms covers the rise of the softest tip's pulse to the trigger (≈ 0.04 ms) and the
#: pre-ringing of the zero-phase filters, so every record starts at rest.
ONSET_MARGIN = 2e-4


def crop_window(
    forces: np.ndarray,
    fs: float,
    record_length: float,
    margin: float = CROP_MARGIN,
    level: float = TRIGGER_LEVEL,
) -> tuple[int, int]:
    """Samples ``[a, b)`` to keep before filtering: ``[first trigger − margin, last
    trigger + record_length + margin]`` (in s), clipped to the record."""
    trig = trigger_samples(forces, level)
    n = forces.shape[-1]
    a = max(0, int(trig.min()) - round(margin * fs))
    b = min(n, int(trig.max()) + round((record_length + margin) * fs))
    return a, b


def crop_records(
    test: ImpactTest,
    record_length: float,
    margin: float = CROP_MARGIN,
    level: float = TRIGGER_LEVEL,
) -> ImpactTest:
    """``test`` cut to :func:`crop_window` (cheaper filtering; the zero-phase filter's
    edge transients stay outside the samples used)."""
    a, b = crop_window(test.forces, test.fs, record_length, margin, level)
    return test.replace(forces=test.forces[:, a:b], responses=test.responses[:, :, a:b])
