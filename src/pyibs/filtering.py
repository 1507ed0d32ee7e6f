"""Bandwidth limiting of impact records: zero-phase low-pass filtering and downsampling.

The filter is exactly the one of ``scipy.signal.decimate(x, q, ftype="iir",
zero_phase=True)``: an 8th-order Chebyshev type I low-pass with 0.05 dB passband ripple
and its corner at ``0.8 / q`` of the old Nyquist frequency (80 % of the new Nyquist
frequency), as second-order sections, run forward and backward (``sosfiltfilt``). The
paper applies it in one stage, also for factors above 13 (``METHOD.md`` §4).

Bandwidth limiting acts on the raw records *with* their pre-trigger, before trigger
alignment and the force window (a filtered force is nowhere exactly zero).
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import signal

from . import _validation as v
from .signals import ImpactTest

__all__ = [
    "BandwidthWarning",
    "cutoff_frequency",
    "decimation_filter",
    "downsample",
    "downsample_array",
    "lowpass",
    "lowpass_array",
]

#: Chebyshev type I order and passband ripple in dB of ``scipy.signal.decimate``.
FILTER_ORDER, RIPPLE_DB = 8, 0.05
#: Corner frequency as a fraction of the new Nyquist frequency.
CORNER_SHARE = 0.8


class BandwidthWarning(UserWarning):
    """The reduced bandwidth cuts off a frequency the caller wants to keep."""


def _factor(factor) -> int:
    integral = isinstance(factor, (int, np.integer)) or (
        isinstance(factor, (float, np.floating)) and float(factor).is_integer()
    )
    if isinstance(factor, bool) or not integral:
        raise ValueError(f"factor={factor!r} must be an integer >= 1")
    if factor < 1:
        raise ValueError(f"factor={factor!r} must be an integer >= 1")
    return int(factor)


def cutoff_frequency(fs: float, factor: int) -> float:
    """Corner frequency in Hz of the filter for ``factor``: ``0.8 · fs / (2 factor)``.

    Parameters
    ----------
    fs : float
        Sampling frequency in Hz of the records before downsampling.
    factor : int
        Downsampling factor (≥ 1); for ``factor=1`` this is 80 % of the Nyquist
        frequency, although no filter is then applied.
    """
    return CORNER_SHARE * v.positive("fs", fs) / (2 * _factor(factor))


def decimation_filter(factor: int) -> np.ndarray:
    """Second-order sections of the anti-aliasing filter for ``factor`` (≥ 2).

    Returns
    -------
    ndarray, shape (4, 6)
        ``scipy.signal.cheby1(8, 0.05, 0.8 / factor, output="sos")``.
    """
    q = _factor(factor)
    if q < 2:
        raise ValueError(f"factor={factor!r} needs no filter; use a factor >= 2")
    return signal.cheby1(FILTER_ORDER, RIPPLE_DB, CORNER_SHARE / q, output="sos")


def lowpass_array(x, factor: int, axis: int = -1) -> np.ndarray:
    """Zero-phase anti-aliasing low-pass of ``x`` along ``axis``, no samples removed.

    Parameters
    ----------
    x : array_like
        Samples; any shape, time along ``axis``.
    factor : int
        Downsampling factor the filter is designed for (corner ``0.8 / factor`` of the
        Nyquist frequency); ``factor=1`` returns a copy of ``x`` unfiltered.
    axis : int
        Time axis.

    Returns
    -------
    ndarray
        Filtered samples, same shape as ``x``.
    """
    q = _factor(factor)
    x = v.finite_array("x", x)
    if q == 1:
        return x.copy()
    return signal.sosfiltfilt(decimation_filter(q), x, axis=axis)


def downsample_array(x, factor: int, axis: int = -1) -> np.ndarray:
    """``scipy.signal.decimate(x, factor, ftype="iir", zero_phase=True, axis=axis)``.

    One stage: :func:`lowpass_array`, then every ``factor``-th sample from the first.
    An output sample ``m`` is at the input sample ``m · factor``.

    Returns
    -------
    ndarray
        ``ceil(n / factor)`` samples along ``axis``.
    """
    q = _factor(factor)
    y = lowpass_array(x, q, axis=axis)
    sl = [slice(None)] * y.ndim
    sl[axis] = slice(None, None, q)
    return y[tuple(sl)]


def _check_bandwidth(fs: float, q: int, keep_above: float | None) -> None:
    if keep_above is None:
        return
    keep = v.positive("keep_above", keep_above)
    nyquist = fs / (2 * q)
    if nyquist < keep:
        warnings.warn(
            f"factor={q} puts the new Nyquist frequency at {nyquist:.6g} Hz, below "
            f"keep_above={keep:.6g} Hz (the filter corner is at {CORNER_SHARE * nyquist:.6g} Hz)",
            BandwidthWarning,
            stacklevel=3,
        )


def lowpass(test: ImpactTest, factor: int, *, keep_above: float | None = None) -> ImpactTest:
    """Low-pass forces and responses with the filter of :func:`downsample`, keeping ``fs``.

    Parameters
    ----------
    test : ImpactTest
        Raw records (with pre-trigger, before the force window).
    factor : int
        Factor whose anti-aliasing filter is applied (corner ``0.8 fs / (2 factor)`` Hz);
        1 returns ``test`` unchanged.
    keep_above : float, optional
        Frequency in Hz that should survive; a :class:`BandwidthWarning` is issued when
        ``fs / (2 factor)`` falls below it (e.g. the first eigenfrequency).

    Returns
    -------
    ImpactTest
        Same sampling frequency and length.
    """
    q = _factor(factor)
    _check_bandwidth(test.fs, q, keep_above)
    if q == 1:
        return test
    return test.replace(
        forces=lowpass_array(test.forces, q), responses=lowpass_array(test.responses, q)
    )


def downsample(test: ImpactTest, factor: int, *, keep_above: float | None = None) -> ImpactTest:
    """Anti-aliased, zero-phase downsampling of forces and responses by ``factor``.

    Exactly ``scipy.signal.decimate(x, factor, ftype="iir", zero_phase=True)`` on every
    record, in one stage.

    Parameters
    ----------
    test : ImpactTest
        Raw records (with pre-trigger, before the force window).
    factor : int
        Integer factor ≥ 1; 1 returns ``test`` unchanged.
    keep_above : float, optional
        Frequency in Hz that should survive; a :class:`BandwidthWarning` is issued when
        the new Nyquist frequency ``fs / (2 factor)`` falls below it.

    Returns
    -------
    ImpactTest
        Sampling frequency ``fs / factor``, ``ceil(n_samples / factor)`` samples.
    """
    q = _factor(factor)
    _check_bandwidth(test.fs, q, keep_above)
    if q == 1:
        return test
    return test.replace(
        forces=downsample_array(test.forces, q),
        responses=downsample_array(test.responses, q),
        fs=test.fs / q,
    )
