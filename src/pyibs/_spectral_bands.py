"""Kernels of the bandwidth analysis (``bandwidth``): cumulative spectra of records,
their means over bands, the first failing band."""

from __future__ import annotations

import numpy as np
from scipy import fft as sfft


def psd_integral(x: np.ndarray, fs: float, n_fft: int, scale: float):
    """Band edges and cumulative integral of the impact-averaged ``|X|² · scale``.

    ``x`` has impacts first and time last; returns ``c`` of shape (channels, n_bins + 1).
    """
    spec = (np.abs(sfft.rfft(x, n_fft, axis=-1)) ** 2).mean(axis=0) * scale
    p = spec.reshape(-1, spec.shape[-1])
    df = fs / n_fft
    c = np.concatenate([np.zeros((p.shape[0], 1)), np.cumsum(p * df, axis=-1)], axis=-1)
    edges = (np.arange(p.shape[-1] + 1) - 0.5) * df
    edges[0] = 0.0
    return edges, c


def band_mean(edges, c, band_edges):
    ci = np.stack([np.interp(band_edges, edges, row) for row in c])
    return np.diff(ci, axis=-1) / np.diff(band_edges)


def first_drop(ok: np.ndarray, band: np.ndarray, fs: float) -> float:
    """Lower edge of the first failing band after the first passing one."""
    if not ok.any():
        return float(band[0])
    first = int(np.argmax(ok))
    drop = np.flatnonzero(~ok[first:])
    return float(band[first + drop[0]]) if drop.size else fs / 2
