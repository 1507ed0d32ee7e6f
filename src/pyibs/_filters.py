"""The filter kernels under :mod:`pyibs.filtering` (designs, corner, array and
integer-factor wrappers), shared with :mod:`pyibs.bandwidth`: the factor rule
(``factor="auto"``) sits on the public side only, so neither module imports the other.
The designs are described in :mod:`pyibs.filtering`."""

from __future__ import annotations

import warnings
from typing import Literal

import numpy as np

from . import _validation as v
from .signals import ImpactTest

__all__ = [
    "BandwidthWarning",
    "cutoff_frequency",
    "decimation_filter",
    "downsample_array",
    "downsample_test",
    "filter_design",
    "lowpass_array",
    "lowpass_test",
    "zero_phase_response",
]

Design = Literal["cheby1", "butter", "fir"]
DESIGNS: tuple[str, ...] = ("cheby1", "butter", "fir")

#: Chebyshev type I order and passband ripple in dB of ``scipy.signal.decimate``.
FILTER_ORDER, RIPPLE_DB = 8, 0.05
#: Corner frequency as a fraction of the new Nyquist frequency.
CORNER_SHARE = 0.8
#: Butterworth order (the Chebyshev's, for a like-for-like comparison).
BUTTER_ORDER = 8
#: Kaiser FIR: ripple and stopband attenuation in dB; the stopband starts at the new
#: Nyquist frequency, so the transition band is ``(1 − CORNER_SHARE) / q``.
FIR_ATTENUATION_DB = 60.0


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
    """Second-order sections of the paper's anti-aliasing filter for ``factor`` (≥ 2).

    Returns
    -------
    ndarray, shape (4, 6)
        ``scipy.signal.cheby1(8, 0.05, 0.8 / factor, output="sos")``.
    """
    return filter_design(factor, "cheby1")


def _design(design) -> str:
    return v.choice("design", design, DESIGNS)


def filter_design(factor: int, design: Design = "cheby1") -> np.ndarray:
    """Coefficients of the low-pass of ``design`` for ``factor`` (≥ 2).

    Parameters
    ----------
    factor : int
        Downsampling factor q; the corner is ``0.8 / q`` of the Nyquist frequency.
    design : {"cheby1", "butter", "fir"}
        See the module docstring.

    Returns
    -------
    ndarray
        Second-order sections, shape (4, 6), for the IIR designs; the odd-length,
        symmetric FIR taps (unit DC gain) for ``"fir"``.
    """
    from scipy import signal  # lazily: scipy.signal takes 0.9 s to import

    q = _factor(factor)
    design = _design(design)
    if q < 2:
        raise ValueError(f"factor={factor!r} needs no filter; use a factor >= 2")
    corner = CORNER_SHARE / q
    if design == "cheby1":
        return signal.cheby1(FILTER_ORDER, RIPPLE_DB, corner, output="sos")
    if design == "butter":
        return signal.butter(BUTTER_ORDER, corner, output="sos")
    n_taps, beta = signal.kaiserord(FIR_ATTENUATION_DB, (1 - CORNER_SHARE) / q)
    n_taps += 1 - n_taps % 2  # odd: a centred symmetric filter has an integer delay
    return signal.firwin(n_taps, (1 + CORNER_SHARE) / (2 * q), window=("kaiser", beta))


def zero_phase_response(factor: int, freqs, *, design: Design = "cheby1") -> np.ndarray:
    """Real gain of the zero-phase application of ``design`` at ``freqs``.

    Parameters
    ----------
    factor : int
        Factor q ≥ 2.
    freqs : array_like
        Frequencies as fractions of the Nyquist frequency (0 … 1).
    design : {"cheby1", "butter", "fir"}

    Returns
    -------
    ndarray
        ``|H|²`` for the forward-backward IIR designs, the (real, possibly negative)
        amplitude response of the centred FIR; same shape as ``freqs``.
    """
    from scipy import signal  # lazily: scipy.signal takes 0.9 s to import

    coef = filter_design(factor, design)
    w = np.pi * np.asarray(freqs, dtype=float)
    if design == "fir":
        half = (coef.size - 1) // 2
        _, h = signal.freqz(coef, worN=w)
        return (h * np.exp(1j * w * half)).real  # centred: remove the linear phase
    _, h = signal.sosfreqz(coef, worN=w)
    return np.abs(h) ** 2


def _fir_zero_phase(x: np.ndarray, taps: np.ndarray, axis: int) -> np.ndarray:
    from scipy import signal  # lazily: scipy.signal takes 0.9 s to import

    half = (taps.size - 1) // 2
    x = np.moveaxis(x, axis, -1)
    pad = [(0, 0)] * (x.ndim - 1) + [(half, half)]
    xp = np.pad(x, pad, mode="reflect", reflect_type="odd")
    y = signal.oaconvolve(xp, taps.reshape((1,) * (x.ndim - 1) + (-1,)), mode="valid", axes=-1)
    return np.moveaxis(y, -1, axis)


def lowpass_array(x, factor: int, axis: int = -1, *, design: Design = "cheby1") -> np.ndarray:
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
    design : {"cheby1", "butter", "fir"}
        Filter design (module docstring); "cheby1" is ``scipy.signal.decimate``'s.

    Returns
    -------
    ndarray
        Filtered samples, same shape as ``x``.
    """
    from scipy import signal  # lazily: scipy.signal takes 0.9 s to import

    q = _factor(factor)
    design = _design(design)
    x = v.finite_array("x", x)
    if q == 1:
        return x.copy()
    coef = filter_design(q, design)
    if design == "fir":
        return _fir_zero_phase(x, coef, axis)
    return signal.sosfiltfilt(coef, x, axis=axis)


def downsample_array(x, factor: int, axis: int = -1, *, design: Design = "cheby1") -> np.ndarray:
    """:func:`lowpass_array`, then every ``factor``-th sample from the first.

    With ``design="cheby1"`` this is ``scipy.signal.decimate(x, factor, ftype="iir",
    zero_phase=True, axis=axis)``, in one stage. An output sample ``m`` is at the input
    sample ``m · factor``.

    Returns
    -------
    ndarray
        ``ceil(n / factor)`` samples along ``axis``.
    """
    q = _factor(factor)
    y = lowpass_array(x, q, axis=axis, design=design)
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
            stacklevel=4,  # past _filtered and lowpass_test / downsample_test: their caller
        )


def lowpass_test(
    test: ImpactTest,
    factor: int,
    *,
    keep_above: float | None = None,
    design: Design = "cheby1",
) -> ImpactTest:
    """The low-pass of :func:`pyibs.filtering.lowpass` by a given integer ``factor``."""
    return _filtered(test, factor, keep_above, design, lowpass_array, drops=False)


def downsample_test(
    test: ImpactTest,
    factor: int,
    *,
    keep_above: float | None = None,
    design: Design = "cheby1",
) -> ImpactTest:
    """The downsampling of :func:`pyibs.filtering.downsample` by a given integer ``factor``."""
    return _filtered(test, factor, keep_above, design, downsample_array, drops=True)


def _filtered(test, factor, keep_above, design, kernel, *, drops: bool) -> ImpactTest:
    """Forces and responses of ``test`` through ``kernel``, after the boundary checks;
    ``drops``: the kernel keeps every factor-th sample, so fs falls by the factor."""
    design = _design(design)
    q = _factor(factor)
    _check_bandwidth(test.fs, q, keep_above)
    if q == 1:
        return test
    return test.replace(
        forces=kernel(test.forces, q, design=design),
        responses=kernel(test.responses, q, design=design),
        fs=test.fs / q if drops else test.fs,
    )
