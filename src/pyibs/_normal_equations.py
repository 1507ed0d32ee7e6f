"""Kernels of the time-domain least squares (``normal_equations``): the banded normal
matrix ``R = Σ F_iᵀF_i`` and the cross-correlation ``b``."""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy import fft as sfft

from .convolution import DIRECT_MAX_WORK


def banded_normal(f: np.ndarray, m: np.ndarray, q: int, form: str) -> np.ndarray:
    """Upper banded storage ``ab[u + j − k, k] = R[j, k]`` of ``R = Σ F_iᵀF_i``."""
    m_used = np.minimum(m, q) if form == "truncated" else m
    u = int(min(m_used.max(), q) - 1)
    ab = np.zeros((u + 1, q))
    if form == "full":
        acf = np.zeros(u + 1)
        for fi, mi in zip(f, m_used, strict=True):
            r = np.correlate(fi[:mi], fi[:mi], mode="full")[mi - 1 :]
            n = min(mi, u + 1)
            acf[:n] += r[:n]
        ab[:] = acf[::-1, None]
    else:
        # R[k−d, k] sums the products f[n] f[n+d] up to n = Q − 1 − k: all of them except
        # in the last max M_i − 1 columns, which take partial sums (never differences of
        # sums: the last entries are small and must keep their relative accuracy)
        n_end = int(m_used.max()) - 1
        total = np.zeros(u + 1)
        end = np.zeros((u + 1, n_end))
        for fi, mi in zip(f, m_used, strict=True):
            fi = fi[:mi]
            prod = np.zeros((u + 1, mi))
            for d in range(min(u, mi - 1) + 1):
                prod[d, : mi - d] = fi[: mi - d] * fi[d:]
            csum = np.cumsum(prod, axis=1)
            total += csum[:, -1]
            end += csum[::-1][:, np.minimum(np.arange(n_end)[::-1], mi - 1)]
        ab[:, : q - n_end] = total[::-1, None]
        ab[:, q - n_end :] = end
    for d in range(1, u + 1):  # entries above the matrix corner are not referenced
        ab[u - d, :d] = 0.0
    return ab


def cross_correlation(f, y, m, q, form, delay) -> np.ndarray:
    """``b[o, j] = Σ_i Σ_n f_i[n] ỹ_i[o, n + j]`` for ``j < q``."""
    n_out = y.shape[1]
    n_rows = q + int(m.max()) - 1 if form == "full" else q
    m_max = int(min(m.max(), n_rows))
    b = np.zeros((n_out, q))
    if q * m_max <= DIRECT_MAX_WORK:
        for fi, yi, mi in zip(f, y, m, strict=True):
            mi = min(int(mi), n_rows)
            rows = np.zeros((n_out, q + mi - 1))
            n = min(n_rows, q + mi - 1)
            rows[:, :n] = yi[:, delay : delay + n]
            b += sliding_window_view(rows, mi, axis=1) @ fi[:mi]
        return b
    n_fft = sfft.next_fast_len(q + m_max - 1, real=True)
    acc = np.zeros((n_out, n_fft // 2 + 1), dtype=complex)
    for fi, yi, mi in zip(f, y, m, strict=True):
        mi = min(int(mi), n_rows)
        n = min(n_rows, q + mi - 1)
        spec_f = sfft.rfft(fi[:mi], n_fft)
        acc += np.conj(spec_f) * sfft.rfft(yi[:, delay : delay + n], n_fft, axis=-1)
    return sfft.irfft(acc, n_fft, axis=-1)[:, :q]
