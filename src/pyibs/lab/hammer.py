"""The impact hammer: Hertz contact pulses, their exact spectra, and impact scatter.

Contact model
-------------
A hammer of mass ``m_h`` hits the flat end of a rod of mass ``m_r`` with velocity ``v``
through a tip whose face is a sphere of radius ``R``. Hertz's theory (Johnson, *Contact
Mechanics*, 1985, §11.4; Goldsmith, *Impact*, 1960) with the effective modulus
``1/E* = (1−ν_t²)/E_t + (1−ν_r²)/E_r`` and the reduced mass
``m = m_h m_r / (m_h + m_r)`` gives the contact time and the peak force

    T = 2.87 (m² / (R E*² v))^(1/5),      F_max = (4/3) E* √R δ_max^(3/2),
    δ_max = (15 m v² / (16 E* √R))^(2/5).

The rod is treated as a rigid mass during contact (its wave radiation softens the
contact a little; neglected). The force history is close to ``F_max sin^ν(πt/T)`` with
``ν = 3/2`` (the indentation is nearly a half-sine and ``F ∝ δ^{3/2}``); its impulse,
``0.556 F_max T``, is within 2 % of the Hertz value ``2 m v``.

Spectrum
--------
The continuous Fourier transform of the pulse is known in closed form (Gradshteyn &
Ryzhik 3.892)::

    ∫_0^π sin^ν x e^{-iβx} dx = π e^{-iβπ/2} Γ(ν+1) / (2^ν Γ(1+(ν+β)/2) Γ(1+(ν−β)/2)),

so the laboratory never samples the pulse to get its spectrum: ``β = ωT/π``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import special

from .. import _validation as v

__all__ = [
    "Impacts",
    "contact_time",
    "effective_modulus",
    "peak_force",
    "pulse",
    "pulse_spectrum",
]

#: Coefficient of the Hertz contact time, T = 2.87 (m²/(R E*² v))^(1/5) (Johnson §11.4).
HERTZ_TIME_COEFFICIENT = 2.87


def effective_modulus(e1: float, nu1: float, e2: float, nu2: float) -> float:
    """Hertz effective modulus ``E*`` in Pa of two elastic bodies."""
    return 1.0 / ((1 - nu1**2) / e1 + (1 - nu2**2) / e2)


def contact_time(mass, radius: float, e_star: float, velocity):
    """Hertz contact time in s (see the module docstring); array-friendly in mass, velocity."""
    m, vel = np.asarray(mass, float), np.asarray(velocity, float)
    return HERTZ_TIME_COEFFICIENT * (m**2 / (radius * e_star**2 * vel)) ** 0.2


def peak_force(mass, radius: float, e_star: float, velocity):
    """Hertz peak contact force in N (see the module docstring)."""
    m, vel = np.asarray(mass, float), np.asarray(velocity, float)
    e_root_r = e_star * np.sqrt(radius)
    delta = (15.0 * m * vel**2 / (16.0 * e_root_r)) ** 0.4
    return 4.0 / 3.0 * e_root_r * delta**1.5


def pulse(t, peak, duration, start, exponent: float = 1.5) -> np.ndarray:
    """The contact pulse ``peak · sin^ν(π (t − start) / duration)`` on its support, 0 elsewhere.

    ``peak``, ``duration`` and ``start`` broadcast against each other (trailing axis:
    the pulses of one impact, summed); ``t`` in s is the last axis of the result.
    """
    t = np.asarray(t, float)
    p, d, s = (np.asarray(a, float)[..., None] for a in (peak, duration, start))
    x = np.clip((t - s) / d, 0.0, 1.0)
    out = p * np.sin(np.pi * x) ** exponent
    return out.sum(axis=-2) if out.ndim > 1 else out


def pulse_spectrum(omega, peak, duration, start, exponent: float = 1.5) -> np.ndarray:
    """Continuous Fourier transform ``∫ f(t) e^{-iωt} dt`` of contact pulses, in N·s.

    Parameters
    ----------
    omega : ndarray, shape (n_freq,)
        Circular frequencies in rad/s, ``>= 0``; a uniform grid starting at 0 (an rfft
        grid) is evaluated fastest.
    peak, duration, start : array_like, shape (..., n_pulses)
        Peak force in N, contact time in s and start time in s of each pulse; the
        pulses along the last axis are summed (a double impact is two pulses, a pulse
        of zero peak is skipped).
    exponent : float
        ``ν`` of the ``sin^ν`` shape.

    Returns
    -------
    ndarray, shape (..., n_freq), complex
    """
    w = np.asarray(omega, float)
    nu = float(exponent)
    p, d, s = (np.asarray(a, float) for a in np.broadcast_arrays(peak, duration, start))
    out = np.zeros((*p.shape[:-1], w.size), dtype=complex)
    const = np.pi * special.gamma(nu + 1) * 2.0**-nu
    for idx in zip(*np.nonzero(p), strict=True):
        beta = w * (d[idx] / np.pi)
        a = 1 + (nu + beta) / 2
        b = 1 + (nu - beta) / 2
        # 1/(Γ(a)Γ(b)) through logarithms: Γ(a) alone overflows for long pulses.
        amp = special.gammasgn(b) * np.exp(-special.gammaln(a) - special.gammaln(b))
        amp *= p[idx] * d[idx] / np.pi * const
        out[idx[:-1]] += amp * _phase(w, s[idx] + d[idx] / 2)
    return out


def _phase(w: np.ndarray, delay: float) -> np.ndarray:
    """``exp(-iω delay)``; on a uniform grid from 0 as an outer product of two short tables."""
    n = w.size
    step = w[1] - w[0] if n > 1 else 0.0
    # short grids: the direct exponential (the table trick only pays off for long ones)
    if n < 4096 or w[0] != 0 or not np.isclose(w[-1], step * (n - 1), rtol=1e-12, atol=0):
        return np.exp(-1j * w * delay)
    block = int(np.sqrt(n)) + 1
    fine = np.exp(-1j * step * delay * np.arange(block))
    coarse = np.exp(-1j * step * delay * block * np.arange(-(-n // block)))
    return np.multiply.outer(coarse, fine).ravel()[:n]


@dataclass(frozen=True, eq=False)
class Impacts:
    """The pulses of ``n`` impacts (a double impact holds a second, smaller pulse).

    Attributes
    ----------
    peak, duration, start : ndarray, shape (n, 2)
        Peak force in N, contact time in s and start time in s (relative to the first
        record sample) of the first and the second pulse; ``peak[:, 1] = 0`` where the
        impact was single.
    velocity : ndarray, shape (n,)
        Hammer velocity in m/s at the first contact.
    exponent : float
        ``ν`` of the ``sin^ν`` pulse shape.
    """

    peak: np.ndarray
    duration: np.ndarray
    start: np.ndarray
    velocity: np.ndarray
    exponent: float = 1.5

    def __post_init__(self):
        for name in ("peak", "duration", "start", "velocity"):
            object.__setattr__(self, name, v.readonly(getattr(self, name)))

    @property
    def n(self) -> int:
        return self.velocity.size

    @property
    def double(self) -> np.ndarray:
        """Boolean mask of the double impacts."""
        return self.peak[:, 1] > 0

    @property
    def impulse(self) -> np.ndarray:
        """Impulse ``∫ f dt`` in N·s of each impact (exact for the ``sin^ν`` shape)."""
        return (self.peak * self.duration).sum(axis=1) * _shape_mean(self.exponent)

    def force(self, t) -> np.ndarray:
        """The continuous force in N at times ``t`` in s, shape (n, len(t))."""
        return pulse(t, self.peak, self.duration, self.start, self.exponent)

    def spectrum(self, omega) -> np.ndarray:
        """Continuous spectra in N·s, shape (n, len(omega)) (see :func:`pulse_spectrum`)."""
        return pulse_spectrum(omega, self.peak, self.duration, self.start, self.exponent)


def _shape_mean(nu: float) -> float:
    """Mean of ``sin^ν`` over a half period, ``Γ((ν+1)/2) / (√π Γ(ν/2 + 1))``."""
    return float(special.gamma((nu + 1) / 2) / (np.sqrt(np.pi) * special.gamma(nu / 2 + 1)))
