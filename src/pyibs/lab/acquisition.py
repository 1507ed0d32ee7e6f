"""The acquisition chain: anti-alias filter, band-limited sensor noise, range limits.

The front end is modelled on a delta-sigma data acquisition (the paper's LMS SCADAS
Mobile): a linear-phase decimation filter whose group delay is compensated, i.e. a
zero-phase low-pass, flat up to the alias-free bandwidth ``fs / 2.56`` (40 kHz at
102.4 kHz, the usual rating of such systems) and closed at the Nyquist frequency. The
transition is a raised cosine. Because the filter has no gain at or above ``fs/2``,
sampling the filtered continuous signal aliases nothing, and the samples are given
exactly by the filtered spectrum on the DFT grid of the record.
"""

from __future__ import annotations

import numpy as np

__all__ = ["antialias_response", "band_noise_spectrum", "clip", "second_order"]


def antialias_response(freq, fs: float, passband: float) -> np.ndarray:
    """Amplitude response of the anti-alias filter (zero phase), shape of ``freq``.

    Parameters
    ----------
    freq : array_like
        Frequencies in Hz, ``>= 0``.
    fs : float
        Sampling frequency in Hz; the stop band starts at ``fs / 2``.
    passband : float
        Edge of the flat pass band in Hz (``< fs / 2``).
    """
    f = np.abs(np.asarray(freq, dtype=float))
    f_stop = fs / 2
    x = np.clip((f - passband) / (f_stop - passband), 0.0, 1.0)
    return 0.5 * (1.0 + np.cos(np.pi * x))


def second_order(omega, frequency: float, damping: float) -> np.ndarray:
    """Causal second-order low-pass ``ω_r² / (ω_r² − ω² + 2iζω_rω)`` (unit static gain).

    The transfer of a sensor's seismic element (an accelerometer's mounted resonance)
    or of a decoder's analogue output filter (ζ = 1/√2: Butterworth), in the
    ``e^{-iωt}`` convention; ``omega`` in rad/s (may be complex), ``frequency`` in Hz.
    """
    w = np.asarray(omega)
    wr = 2 * np.pi * frequency
    return wr**2 / (wr**2 - w**2 + 2j * damping * wr * w)


def band_noise_spectrum(
    rng: np.random.Generator,
    shape: tuple[int, ...],
    gain: np.ndarray,
    n_fft: int,
    rms,
    *,
    dtype: type = np.float32,
) -> np.ndarray:
    """rfft-domain spectra of white Gaussian noise passed through the filter ``gain``.

    The inverse real FFT (length ``n_fft``) of the result is stationary Gaussian noise
    whose standard deviation is ``rms`` (per leading index, broadcast against
    ``shape``): white noise of standard deviation ``s`` has rfft coefficients of
    variance ``n_fft s²``, and the filter scales the variance by the two-sided mean of
    ``gain²``.

    Parameters
    ----------
    rng : numpy.random.Generator
    shape : tuple of int
        Leading shape (e.g. ``(n_impacts, n_channels)``).
    gain : ndarray, shape (n_fft // 2 + 1,)
        Real filter amplitude on the rfft grid.
    n_fft : int
        Even FFT length.
    rms : float or ndarray broadcastable to ``shape``
        Target standard deviation of the filtered noise.
    dtype : {numpy.float32, numpy.float64}
        Precision of the draws; the result is the matching complex type.
    """
    n_bins = gain.size
    g2 = gain.astype(float) ** 2
    mean_g2 = (g2[0] + 2 * g2[1:-1].sum() + g2[-1]) / n_fft
    rms = np.asarray(rms, dtype=float)[..., None]
    scale = (rms / np.sqrt(mean_g2) * np.sqrt(n_fft / 2)).astype(dtype)
    z = rng.standard_normal((*shape, n_bins, 2), dtype=dtype)
    spec = z.view(np.result_type(dtype, np.complex64))[..., 0]
    spec *= gain.astype(dtype) * scale
    # DC and Nyquist bins of a real signal are real with the full variance.
    for k in (0, -1):
        spec[..., k] = spec[..., k].real * dtype(np.sqrt(2.0))
    return spec


def clip(x: np.ndarray, limit: float) -> np.ndarray:
    """Saturate at ``±limit`` (a sensor or channel over range), in place; returns ``x``."""
    if x.max() > limit or x.min() < -limit:
        np.clip(x, -limit, limit, out=x)
    return x
