"""Non-linear interface laws: the force of an element between the two DOFs of a pair.

A pair ``(a, b, law)`` of :func:`pyibs.couple` replaces the compatibility ``y_a − y_b = 0``
by the element law

    λ = law.force(d, v),      d = d_a − d_b,   v = v_a − v_b,

with ``+λ`` acting on ``a`` and ``−λ`` on ``b`` (``(a, None, law)`` ties a to the ground).
A spring that resists the gap therefore has ``λ = −k d``. The coupling solves the law
together with the linear parts at every step (:mod:`pyibs._nonlinear`); it needs the
force and its derivatives ``∂λ/∂d`` and ``∂λ/∂v``.

A user law subclasses :class:`InterfaceLaw` and implements :meth:`~InterfaceLaw.force`
and :meth:`~InterfaceLaw.jacobian` (both elementwise on floats or arrays). A law is
*passive* when ``∂λ/∂d ≤ 0`` and ``∂λ/∂v ≤ 0`` everywhere; then each step's equation has
exactly one root (see :mod:`pyibs._nonlinear`). Provided:

- :class:`CubicSpring` ``λ = −(k1 d + k3 d³)``: hardening for ``k3 > 0``, softening for
  ``k3 < 0`` (not passive beyond ``d² = k1 / (3 |k3|)``);
- :class:`Contact`: a unilateral penalty contact with clearance, optionally damped,
  which separates and re-touches;
- :class:`RegularisedFriction`: Coulomb friction ``μN tanh(v / v_reg)`` with an optional
  viscous term (with ``friction=0`` a linear dashpot).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from . import _validation as v

#: Published by :mod:`pyibs`, the one public home of this module's names.
__all__: list[str] = []


class ConvergenceError(ValueError):
    """The per-step solve of an interface law did not converge.

    Attributes
    ----------
    step : int
        Index m of the multiplier ``λ[m]`` whose equation failed.
    residual : float
        Largest ``|λ − law(gap(λ))|`` at the last iterate, in N.
    """

    def __init__(self, message: str, *, step: int, residual: float):
        super().__init__(message)
        self.step = step
        self.residual = residual


class InterfaceLaw(ABC):
    """Force of a non-linear element as a function of the pair's gap.

    Subclasses implement :meth:`force` and :meth:`jacobian`; both take the gap in
    displacement ``d`` (m) and velocity ``v`` (m/s) of the pair, floats or arrays of one
    shape, and work elementwise. :meth:`evaluate` returns all three at once (override it
    when sharing work is cheaper).
    """

    @abstractmethod
    def force(self, d, v):
        """Force ``λ`` on the pair's first DOF in N (``−λ`` on the second)."""

    @abstractmethod
    def jacobian(self, d, v):
        """``(∂λ/∂d, ∂λ/∂v)`` in N/m and N·s/m."""

    def evaluate(self, d, v):
        """``(λ, ∂λ/∂d, ∂λ/∂v)``."""
        dd, dv = self.jacobian(d, v)
        return self.force(d, v), dd, dv

    def potential(self, d):
        """Energy stored in the element at gap ``d`` in J (conservative laws only).

        ``λ = −∂U/∂d``; laws without a potential raise :class:`NotImplementedError`.
        """
        raise NotImplementedError(f"{type(self).__name__} has no potential energy")


@dataclass(frozen=True)
class CubicSpring(InterfaceLaw):
    """Duffing spring ``λ = −(k1 d + k3 d³)``, conservative.

    Parameters
    ----------
    k1 : float
        Linear stiffness in N/m, > 0.
    k3 : float
        Cubic stiffness in N/m³: > 0 hardening, < 0 softening, 0 linear (then the pair
        equals a :class:`pyibs.joints.Joint` spring to round-off).
    """

    k1: float
    k3: float = 0.0

    def __post_init__(self):
        v.positive("k1", self.k1)
        k3 = float(self.k3)
        if not np.isfinite(k3):
            raise ValueError(f"k3={self.k3!r} must be finite")

    def force(self, d, v):
        return -(self.k1 + self.k3 * d * d) * d

    def jacobian(self, d, v):
        return -(self.k1 + 3.0 * self.k3 * d * d), 0.0 * d

    def evaluate(self, d, v):
        d2 = d * d
        return -(self.k1 + self.k3 * d2) * d, -(self.k1 + 3.0 * self.k3 * d2), 0.0 * d

    def potential(self, d):
        d2 = d * d
        return 0.5 * self.k1 * d2 + 0.25 * self.k3 * d2 * d2


@dataclass(frozen=True)
class Contact(InterfaceLaw):
    """Unilateral penalty contact with clearance.

    The pair ``(a, b)`` touches when the gap closes, ``d = d_a − d_b ≥ gap`` (so ``a`` is
    the part behind ``b`` along the axis: moving ``a`` forward closes the clearance). In
    contact the element pushes the parts apart with ``λ = −k (d − gap) − c v`` on ``a``;
    it never pulls (``λ ≤ 0``), so with damping the force drops to zero before the
    penetration does, as in the Hunt–Crossley picture. Out of contact ``λ = 0``.

    Parameters
    ----------
    stiffness : float
        Penalty stiffness k in N/m.
    gap : float
        Clearance in m at zero displacement, ≥ 0 (0: touching, force from any approach).
    damping : float
        Contact damping c in N·s/m, ≥ 0.
    """

    stiffness: float
    gap: float = 0.0
    damping: float = 0.0

    def __post_init__(self):
        v.positive("stiffness", self.stiffness)
        for name in ("gap", "damping"):
            value = float(getattr(self, name))
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name}={getattr(self, name)!r} must be finite and >= 0")

    def _push(self, d, v):
        """Penetration and the (signed) repulsive force before clipping."""
        pen = d - self.gap
        return pen, -self.stiffness * pen - self.damping * v

    def force(self, d, v):
        pen, push = self._push(d, v)
        return np.where((pen > 0) & (push < 0), push, 0.0 * push)

    def jacobian(self, d, v):
        pen, push = self._push(d, v)
        on = (pen > 0) & (push < 0)
        return np.where(on, -self.stiffness, 0.0), np.where(on, -self.damping, 0.0)

    def evaluate(self, d, v):
        pen = d - self.gap
        if np.ndim(pen) == 0:  # the per-step path: plain floats, no array round trip
            push = -self.stiffness * pen - self.damping * v
            if pen > 0 and push < 0:
                return push, -self.stiffness, -self.damping
            return 0.0, 0.0, 0.0
        return self.force(d, v), *self.jacobian(d, v)

    def potential(self, d):
        if self.damping:
            raise NotImplementedError("a damped Contact has no potential energy")
        pen = np.maximum(np.asarray(d, dtype=float) - self.gap, 0.0)
        return 0.5 * self.stiffness * pen * pen


@dataclass(frozen=True)
class RegularisedFriction(InterfaceLaw):
    """Regularised Coulomb friction with a viscous term, ``λ = −μN tanh(v/v_reg) − c v``.

    The tanh replaces the sign of the sliding velocity by a smooth ramp of width
    ``v_reg`` (a stiff dashpot ``μN / v_reg`` near rest), so the per-step equation stays
    differentiable. With ``friction=0`` it is a linear dashpot (equal to
    :class:`pyibs.joints.Joint` with the same damping to round-off).

    Parameters
    ----------
    friction : float
        Sliding force μN in N, ≥ 0.
    v_reg : float
        Regularisation velocity in m/s, > 0.
    damping : float
        Viscous coefficient c in N·s/m, ≥ 0.
    """

    friction: float
    v_reg: float = 1e-3
    damping: float = 0.0

    def __post_init__(self):
        v.positive("v_reg", self.v_reg)
        for name in ("friction", "damping"):
            value = float(getattr(self, name))
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"{name}={getattr(self, name)!r} must be finite and >= 0")
        if self.friction == 0 and self.damping == 0:
            raise ValueError("RegularisedFriction needs friction > 0, damping > 0 or both")

    def force(self, d, v):
        return -self.friction * np.tanh(v / self.v_reg) - self.damping * v

    def jacobian(self, d, v):
        t = np.tanh(v / self.v_reg)
        return 0.0 * d, -self.friction / self.v_reg * (1.0 - t * t) - self.damping
