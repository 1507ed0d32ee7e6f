"""The truth of the laboratory: longitudinal modes of a free-free rod on a foam bed.

Model
-----
Elementary (Bernoulli) rod theory: axial displacement ``u(x, t)`` of a uniform rod of
length ℓ, wave speed ``c = √(E/ρ)``, free at both ends. Its modes are
``φ_n(x) = cos(nπx/ℓ)`` with ``ω_n⁰ = nπc/ℓ`` (n = 0 the rigid-body translation) and,
for the normalisation ``φ_n(0) = 1``, modal masses ``m_0 = ρAℓ`` and ``m_n = ρAℓ/2``.
Lateral inertia (Rayleigh–Love dispersion) is neglected, as the paper's ``f1 = c/(2ℓ)``
does.

The foam is a uniform elastic (Winkler) bed of stiffness ``k'`` per unit length; it
leaves the mode shapes unchanged and shifts every eigenvalue,
``ω_n² = (ω_n⁰)² + ω_f²`` with ``ω_f² = k'/(ρA)`` the rigid-body frequency on the foam
(the paper's 7–10 Hz for aluminium, 8–12 Hz for POM).

Damping: the material has a loss factor ``η(f)`` (complex modulus ``E(1 + iη)``), the
foam a loss factor ``η_f`` (complex bed stiffness). Each mode gets the *viscous* modal
damping ratio that dissipates the same energy per cycle at its resonance,
``ζ_n = (η(f_n) (ω_n⁰)² + η_f ω_f²) / (2 ω_n²)``, which keeps the model causal (a
constant hysteretic loss factor is not). The rigid-body mode gets ``ζ_0 = η_f/2``.

Truncation: modes are kept up to ``f_max`` (the laboratory uses 1.5 fs, well above the
acquisition band); the quasi-static flexibility of all modes above it is added as a
constant residual term (exact sums ``Σ_{n>N} 1/n²`` and ``Σ_{n>N} (-1)^n/n²``), so the
in-band receptance is that of the untruncated rod to within the foam shift of modes
above 150 kHz (relative 1e-12).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import interpolate, special

from .. import _validation as v
from ..models.materials import Rod

__all__ = ["RodModes", "rod_modes", "rod_receptance"]


@dataclass(frozen=True, eq=False)
class RodModes:
    """Modal model of a free-free rod on a foam bed (see the module docstring).

    Attributes
    ----------
    rod : Rod
        Geometry and material.
    omega : ndarray, shape (n_modes,)
        Undamped natural circular frequencies ``ω_n`` in rad/s (index 0: rigid body).
    zeta : ndarray, shape (n_modes,)
        Viscous modal damping ratios.
    mass : ndarray, shape (n_modes,)
        Modal masses in kg for shapes normalised to ``φ_n(0) = 1``.
    residual : tuple of float
        Quasi-static flexibility in m/N of the truncated modes at the driving point
        (end 1 to end 1) and across the rod (end 1 to end 2).
    """

    rod: Rod
    omega: np.ndarray
    zeta: np.ndarray
    mass: np.ndarray
    residual: tuple[float, float]

    @property
    def n_modes(self) -> int:
        return self.omega.size

    @property
    def frequencies(self) -> np.ndarray:
        """Undamped natural frequencies in Hz."""
        return self.omega / (2 * np.pi)

    def shape_at_end(self, end: int) -> np.ndarray:
        """``φ_n`` at end 1 (x = 0, all ones) or end 2 (x = ℓ, ``(-1)^n``)."""
        if end not in (1, 2):
            raise ValueError(f"end={end!r} must be 1 or 2")
        n = np.arange(self.n_modes)
        return np.ones(n.size) if end == 1 else (-1.0) ** n


def rod_modes(
    rod: Rod,
    *,
    loss_factor: float,
    loss_exponent: float = 0.0,
    loss_reference: float = 1000.0,
    foam_frequency: float,
    foam_loss_factor: float,
    f_max: float,
    residual: bool = True,
) -> RodModes:
    """Modes of ``rod`` free-free on a foam bed, up to ``f_max``.

    Parameters
    ----------
    rod : Rod
        Material, length and cross-section.
    loss_factor : float
        Material loss factor ``η`` at ``loss_reference``.
    loss_exponent : float
        Power-law frequency dependence, ``η(f) = η (f / loss_reference)^loss_exponent``.
    loss_reference : float
        Reference frequency in Hz of ``loss_factor``.
    foam_frequency : float
        Rigid-body frequency on the foam in Hz.
    foam_loss_factor : float
        Loss factor of the foam bed.
    f_max : float
        Highest elastic mode kept, in Hz (of the unshifted frequency ``n c / (2ℓ)``).
    residual : bool
        Add the quasi-static flexibility of the truncated modes.
    """
    eta = float(loss_factor)
    if not np.isfinite(eta) or eta < 0:
        raise ValueError(f"loss_factor={loss_factor!r} must be >= 0")
    eta_f = float(foam_loss_factor)
    if not np.isfinite(eta_f) or eta_f < 0:
        raise ValueError(f"foam_loss_factor={foam_loss_factor!r} must be >= 0")
    w_f = 2 * np.pi * v.positive("foam_frequency", foam_frequency)
    f_max = v.positive("f_max", f_max)
    f_ref = v.positive("loss_reference", loss_reference)
    c, ell = rod.material.c, rod.length
    n_max = int(np.floor(2 * ell * f_max / c))
    n = np.arange(n_max + 1)
    w0 = n * np.pi * c / ell
    eta_n = np.zeros(n.size)
    eta_n[1:] = eta * (w0[1:] / (2 * np.pi * f_ref)) ** float(loss_exponent)
    omega = np.sqrt(w0**2 + w_f**2)
    zeta = (eta_n * w0**2 + eta_f * w_f**2) / (2 * omega**2)
    m_total = rod.mass
    mass = np.full(n.size, m_total / 2)
    mass[0] = m_total
    res = (0.0, 0.0)
    if residual:
        # Σ_{n>N} 2/(ρAℓ (nπc/ℓ)²) φ_n(0) φ_n(x): 1/n² at x = 0, (-1)^n/n² at x = ℓ.
        scale = 2 * ell / (rod.material.rho * rod.area * np.pi**2 * c**2)
        k = np.arange(1, n_max + 1)
        drive = float(special.polygamma(1, n_max + 1))
        cross = float(-(np.pi**2) / 12 - np.sum((-1.0) ** k / k**2))
        res = (scale * drive, scale * cross)
    ro = v.readonly
    return RodModes(rod, ro(omega), ro(zeta), ro(mass), res)


def rod_receptance(
    modes: RodModes, omega: np.ndarray, ends=(1, 2), *, smooth_above: float | None = None
) -> np.ndarray:
    """Displacement FRFs (receptances) in m/N for a force at end 1.

    ``H(ω) = Σ_n φ_n(x) φ_n(0) / (m_n (ω_n² − ω² + 2iζ_n ω_n ω)) + residual``, the
    Fourier transform (``e^{-iωt}`` convention) of the causal modal impulse response.

    Parameters
    ----------
    modes : RodModes
        Modal model.
    omega : ndarray, shape (n_freq,)
        Circular frequencies in rad/s (real, increasing).
    ends : sequence of {1, 2}
        Response ends.
    smooth_above : float, optional
        Modes whose natural frequency (rad/s) exceeds both this and 1.2 × the highest
        ``omega`` are summed on every 32nd frequency and interpolated by a cubic
        spline: far from their resonances their sum is smooth (the interpolation error
        is ≈ (Δω / distance to the nearest pole)⁴, below 1e-9 of it on a record's
        grid). None evaluates every mode on every frequency.

    Returns
    -------
    ndarray, shape (len(ends), n_freq), complex
    """
    w = np.asarray(omega, dtype=float)
    phi = np.stack([modes.shape_at_end(e) for e in ends]) / modes.mass  # (n_end, n_mode)
    res = np.array([modes.residual[0] if e == 1 else modes.residual[1] for e in ends])
    far = np.zeros(modes.n_modes, dtype=bool)
    if smooth_above is not None and w.size > 256:
        far = modes.omega > max(float(smooth_above), 1.2 * w[-1])
    out = _modal_sum(phi[:, ~far], modes.omega[~far], modes.zeta[~far], w)
    if far.any():
        idx = np.unique(np.r_[np.arange(0, w.size, 32), w.size - 1])
        coarse = _modal_sum(phi[:, far], modes.omega[far], modes.zeta[far], w[idx])
        out += interpolate.CubicSpline(w[idx], coarse, axis=1)(w)
    return out + res[:, None]


def _modal_sum(phi, omega_n, zeta, w) -> np.ndarray:
    """``Σ_n phi[:, n] / (ω_n² − ω² + 2iζ_n ω_n ω)``, shape (n_end, n_freq)."""
    out = np.empty((phi.shape[0], w.size), dtype=complex)
    # Blocks keep the (n_mode, block) temporaries small; the sum over modes is a real
    # matmul on 1/(a + ib) = (a − ib)/(a² + b²).
    block = 4096  # frequencies per block: bounds the temporaries, not the result
    wn2, two_zw = (omega_n**2)[:, None], (2 * zeta * omega_n)[:, None]
    for start in range(0, w.size, block):
        wb = w[start : start + block]
        a = wn2 - wb**2
        b = two_zw * wb
        den = a * a + b * b
        out[:, start : start + block].real = phi @ (a / den)
        out[:, start : start + block].imag = -(phi @ (b / den))
    return out
