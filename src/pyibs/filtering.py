"""Bandwidth limiting of impact records: zero-phase low-pass filtering and downsampling.

Three designs share the corner ``0.8 / q`` of the old Nyquist frequency (80 % of the new
Nyquist frequency) and a zero-phase application (``design=`` on every function):

- ``"cheby1"`` (default, the paper's): exactly ``scipy.signal.decimate(x, q,
  ftype="iir", zero_phase=True)``, an 8th-order Chebyshev type I low-pass with 0.05 dB
  passband ripple up to the corner, as second-order sections run forward and backward
  (``sosfiltfilt``); the paper applies it in one stage, also for factors above 13
  (``METHOD.md`` §4). Zero-phase gain: 0.1 dB ripple in the passband, ≥ 45 dB down
  from the new Nyquist frequency ``1 / q`` on (66 dB for q = 2, 46 dB for q = 15).
- ``"butter"``: 8th-order Butterworth with its −3 dB point at the corner, forward and
  backward: maximally flat, no ripple, a gentler edge (−6 dB at the corner, ≥ 31 dB down
  from the new Nyquist frequency on) and the least ringing of the three.
- ``"fir"``: linear-phase FIR by the Kaiser window method (``scipy.signal.firwin``),
  passband edge at the corner, stopband edge at the new Nyquist frequency, 60 dB
  ripple/attenuation (``kaiserord``: ``≈ 36 q`` taps, odd), applied **once** and centred
  (symmetric taps, so the phase is exactly zero) with odd-reflection padding of the
  edges. Passband ripple ≤ 0.02 dB, ≥ 59 dB down from the new Nyquist frequency on:
  the least aliasing of the three, at the cost of pre- and post-ringing.

Bandwidth limiting acts on the raw records *with* their pre-trigger, before trigger
alignment and the force window (a filtered force is nowhere exactly zero).
"""

from __future__ import annotations

import numpy as np

from ._filters import (
    BUTTER_ORDER,
    CORNER_SHARE,
    DESIGNS,
    FILTER_ORDER,
    FIR_ATTENUATION_DB,
    RIPPLE_DB,
    Design,
    decimation_filter,
    downsample_array,
    downsample_test,
    filter_design,
    lowpass_array,
    lowpass_test,
    zero_phase_response,
)
from .signals import ImpactTest

__all__ = [
    "BUTTER_ORDER",
    "CORNER_SHARE",
    "DESIGNS",
    "FILTER_ORDER",
    "FIR_ATTENUATION_DB",
    "RIPPLE_DB",
    "Design",
    "decimation_filter",
    "downsample_array",
    "filter_design",
    "lowpass_array",
    "zero_phase_response",
]


def _integer(factor) -> int:
    """``factor`` as given: an integer ≥ 1, as :func:`scipy.signal.decimate` takes it. A
    factor to be chosen is chosen explicitly (:func:`pyibs.bandwidth.choose_factor`), or
    by a recipe (``"auto"`` exists there only: :mod:`pyibs.recipes`)."""
    if isinstance(factor, bool) or not isinstance(factor, (int, np.integer)) or factor < 1:
        raise ValueError(
            f"factor={factor!r} must be an integer >= 1; to choose one, call "
            "pyibs.bandwidth.choose_factor(test) (or let a recipe decide: pyibs.predict)"
        )
    return int(factor)


def lowpass(
    test: ImpactTest,
    factor: int,
    *,
    keep_above: float | None = None,
    design: Design = "cheby1",
) -> ImpactTest:
    """Low-pass forces and responses with the filter of :func:`downsample`, keeping ``fs``.

    Parameters
    ----------
    test : ImpactTest
        Raw records (with pre-trigger, before the force window).
    factor : int
        Factor whose anti-aliasing filter is applied (corner ``0.8 fs / (2 factor)`` Hz);
        1 returns ``test`` unchanged. To choose one: :func:`pyibs.bandwidth.choose_factor`
        (one factor for the tests of several substructures:
        :func:`pyibs.bandwidth.limit_bandwidth`).
    keep_above : float, optional
        Frequency in Hz that should survive; a :class:`BandwidthWarning` is issued when
        ``fs / (2 factor)`` falls below it (e.g. the first eigenfrequency).
    design : {"cheby1", "butter", "fir"}
        Low-pass design (module docstring); "cheby1" is the paper's.

    Returns
    -------
    ImpactTest
        Same sampling frequency and length.

    Examples
    --------
    A record holding 1 kHz and 30 kHz: the filter of factor 4 (corner 10.24 kHz at
    102.4 kHz) keeps the first and removes the second.

    >>> import numpy as np
    >>> import pyibs
    >>> t = np.arange(4096) / 102_400
    >>> slow, fast = np.sin(2 * np.pi * 1e3 * t), np.sin(2 * np.pi * 30e3 * t)
    >>> test = pyibs.ImpactTest(
    ...     np.zeros((1, t.size)), (slow + fast)[None, None], 102_400, ("A:1",), "A:1", "velocity"
    ... )
    >>> low = pyibs.lowpass(test, 4)
    >>> low.fs, low.n_samples
    (102400.0, 4096)
    >>> inside = slice(500, -500)  # away from the records' ends
    >>> residual = low.responses[0, 0, inside] - slow[inside]
    >>> bool(np.abs(residual).max() < 0.02)  # 0.1 dB ripple, ≥ 45 dB down at 30 kHz
    True
    """
    return lowpass_test(test, _integer(factor), keep_above=keep_above, design=design)


def downsample(
    test: ImpactTest,
    factor: int,
    *,
    keep_above: float | None = None,
    design: Design = "cheby1",
) -> ImpactTest:
    """Anti-aliased, zero-phase downsampling of forces and responses by ``factor``.

    With the default design exactly ``scipy.signal.decimate(x, factor, ftype="iir",
    zero_phase=True)`` on every record, in one stage.

    Parameters
    ----------
    test : ImpactTest
        Raw records (with pre-trigger, before the force window).
    factor : int
        Integer factor ≥ 1 (as :func:`scipy.signal.decimate` takes it); 1 returns
        ``test`` unchanged. To choose one: :func:`pyibs.bandwidth.choose_factor`.
    keep_above : float, optional
        Frequency in Hz that should survive; a :class:`BandwidthWarning` is issued when
        the new Nyquist frequency ``fs / (2 factor)`` falls below it.
    design : {"cheby1", "butter", "fir"}
        Low-pass design (module docstring); "cheby1" is the paper's.

    Returns
    -------
    ImpactTest
        Sampling frequency ``fs / factor``, ``ceil(n_samples / factor)`` samples.

    Examples
    --------
    Two impacts of 1001 samples at 102.4 kHz brought to 25.6 kHz:

    >>> import numpy as np
    >>> import pyibs
    >>> forces = np.zeros((2, 1001))
    >>> forces[:, 100:140] = 100.0 * np.hanning(40)  # N
    >>> responses = np.cumsum(forces, axis=-1)[:, None] * 1e-6  # a made-up velocity
    >>> test = pyibs.ImpactTest(forces, responses, 102_400, ("A:1",), "A:1", "velocity")
    >>> slow = pyibs.downsample(test, 4)
    >>> slow
    ImpactTest(2 impacts × 251 samples, fs=25600 Hz, velocity, input='A:1', outputs=['A:1'])
    >>> slow.forces.shape, slow.responses.shape
    ((2, 251), (2, 1, 251))
    """
    return downsample_test(test, _integer(factor), keep_above=keep_above, design=design)
