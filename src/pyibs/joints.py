"""Weakened interface compatibility: linear joints (spring, dashpot) between paired DOFs.

A rigid pair enforces ``y_a − y_b = 0``. A joint instead transmits ``λ = −k (d_a − d_b)``
(spring), ``λ = −c (v_a − v_b)`` (dashpot), their sum (parallel, Kelvin–Voigt) or the force
common to both (series, Maxwell), with ``+λ`` acting on ``a``. Written as a compliance,
the compatibility of the pair becomes

    g[n] + (Z ∗ λ)[n] = 0,      Z = the joint's compliance in the coupled quantity,

so the discrete Volterra system in λ keeps its form with the kernel ``Y[j] + Z[j]``: the
joint adds to the leading coefficient and turns the first-kind equation into a
second-kind one (a rigid pair is ``Z = 0``).

Discretisation. Compliance and quantity conversion use the trapezoidal relation between
displacement, velocity and acceleration, ``s = (2/dt)(1 − z⁻¹)/(1 + z⁻¹)``, which is exactly
what Newmark's average-acceleration scheme satisfies (``d[n] − d[n−1] = dt (v[n] + v[n−1])/2``
and likewise for v and a). With Newmark IRFs the coupled result therefore equals the
Newmark integration of the assembled model with the same element, to round-off. The
element acts at the instant of the gap it closes: in delay 1, ``λ[m]`` and the gap at step
``m + 1`` are both Newmark step ``m + 1``, so ``Z`` is the same instantaneous (delay-0)
kernel in either convention.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from . import _validation as v

#: Published by :mod:`pyibs`, the one public home of this module's names.
__all__: list[str] = []

_POWER = {"displacement": 0, "velocity": 1, "acceleration": 2}


@dataclass(frozen=True)
class Joint:
    """A linear interface element of one pair.

    Parameters
    ----------
    stiffness : float, optional
        Spring stiffness k in N/m.
    damping : float, optional
        Dashpot coefficient c in N·s/m.
    arrangement : {"parallel", "series"}
        How spring and dashpot combine when both are given (Kelvin–Voigt or Maxwell).
    """

    stiffness: float | None = None
    damping: float | None = None
    arrangement: Literal["parallel", "series"] = "parallel"

    def __post_init__(self):
        if self.stiffness is None and self.damping is None:
            raise ValueError("Joint needs a stiffness, a damping or both")
        if self.stiffness is not None:
            v.positive("stiffness", self.stiffness)
        if self.damping is not None:
            v.positive("damping", self.damping)
        v.choice("arrangement", self.arrangement, ("parallel", "series"))

    def transfer(self, quantity: str, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Numerator and denominator in ``z⁻¹`` of the compliance ``gap = −C(z) λ``."""
        v.choice("quantity", quantity, v.QUANTITIES)
        ns = np.array([2.0 / dt, -2.0 / dt])  # s = ns / ds
        ds = np.array([1.0, 1.0])
        k, c = self.stiffness, self.damping
        if c is None:  # spring: 1/k
            num, den = np.array([1.0]), np.array([k])
        elif k is None:  # dashpot: 1/(c s)
            num, den = ds, c * ns
        elif self.arrangement == "parallel":  # 1/(k + c s)
            num, den = ds, k * ds + c * ns
        else:  # series: 1/k + 1/(c s)
            num, den = c * ns + k * ds, k * c * ns
        for _ in range(_POWER[quantity]):
            num, den = np.convolve(num, ns), np.convolve(den, ds)
        return num, den

    def kernel(self, quantity: str, dt: float, n: int) -> np.ndarray:
        """Compliance kernel ``Z[0 .. n-1]`` in IRF units, so that the joint's gap
        contribution is ``dt Σ_{i≤m} Z[m-i] λ[i]``."""
        from scipy import signal  # lazily: scipy.signal takes 0.9 s to import

        num, den = self.transfer(quantity, dt)
        impulse = np.zeros(n)
        impulse[0] = 1.0
        return signal.lfilter(num, den, impulse) / dt
