"""Kernels of the time-domain total least squares (``tls_deconvolve_arrays``)."""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla


def noise_columns(m: np.ndarray, q: int, form: str) -> np.ndarray:
    """Force samples (noisy ones) in column j of the stacked F: ``Σ_i`` over impacts."""
    if form == "full":
        return np.full(q, float(m.sum()))
    return np.minimum(m[:, None], q - np.arange(q)[None, :]).sum(axis=0).astype(float)


def tls_solve(ab, b, d, yy, n_kappa, tol=1e-13, max_iter=100):
    """Root μ ∈ [0, μ_max) of ``φ(μ) = yy − μ κ n − bᵀ(R − μD)⁻¹b`` and its solution."""
    u = ab.shape[0] - 1

    def solve(mu):
        shifted = ab.copy()
        shifted[u] -= mu * d
        chol = sla.cholesky_banded(shifted, lower=False, check_finite=False)
        return sla.cho_solve_banded((chol, False), b, check_finite=False)

    lo, hi = 0.0, float(np.min(ab[u] / d))  # R − μD is indefinite from min R_jj/d_j on
    mu, x = 0.0, solve(0.0)
    for _ in range(max_iter):
        phi = yy - mu * n_kappa - b @ x
        if abs(phi) <= tol * yy or hi - lo <= tol * hi:
            break
        if phi > 0:
            lo = mu
        else:
            hi = mu
        step = mu + phi / (n_kappa + x @ (d * x))  # Newton: φ' = −κn − xᵀDx
        mu = step if lo < step < hi else 0.5 * (lo + hi)
        while True:  # a failed factorisation proves μ ≥ λ_min(R, D) > root
            try:
                x = solve(mu)
                break
            except np.linalg.LinAlgError:
                hi = mu
                mu = 0.5 * (lo + hi)
    return x, mu
