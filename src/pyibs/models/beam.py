"""Beam elements of the 3-D frames (:mod:`pyibs.models.frame`): sections and element matrices.

Two-node beam elements with six DOFs per node, local axis x from start to end; local z
is the member's ``up`` vector made orthogonal to x (default global +Z, or global +X for
a member along Z), local y = z × x. A :class:`Section` states its second moments about
these local axes. Per element, in local coordinates (``METHOD.md`` has no 3-D part; the
element is the textbook one):

- axial and torsion: linear shape functions, stiffness ``EA/L``, ``GJ/L``, consistent
  mass ``ρAL/6 [2 1; 1 2]`` and ``ρI_pL/6 [2 1; 1 2]`` (``I_p = I_y + I_z``);
- bending in each plane, ``theory="timoshenko"``: the interdependent interpolation
  (cubic deflection, quadratic rotation tied by ``Φ = 12 EI / (κ G A L²)``) that solves
  the static Timoshenko equations exactly, so nodal static deflections are exact;
  consistent mass ``∫ ρA N_wᵀN_w + ρI N_θᵀN_θ dx`` (translational and rotary inertia),
  stiffness ``∫ EI N_θ'ᵀN_θ' + κGA γᵀγ dx``, integrated by Gauss–Legendre quadrature that
  is exact for these polynomials;
- ``theory="euler-bernoulli"``: Φ = 0 (the κ → ∞ limit, cubic Hermite) and no rotary
  inertia of bending: the classical Euler–Bernoulli beam.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from .. import _validation as v
from .materials import BRASS_CUZN37, EN_AW_7075, PMMA, POM_SUSTARIN_C, STEEL, Material

#: Published by :mod:`pyibs.models`, the one public home of this module's names.
__all__: list[str] = []

Theory = Literal["timoshenko", "euler-bernoulli"]

#: Poisson ratio ν per material (G = E / (2 (1 + ν))); typical data-sheet class values,
#: not measurements of a particular part:
POISSON_RATIOS = {
    # aluminium 7075: ν = 0.33 (ASM / supplier data sheets of 7075-T6)
    EN_AW_7075: 0.33,
    # structural steel: ν = 0.3 (EN 1993-1-1, §3.2.6)
    STEEL: 0.30,
    # brass CuZn37: ν ≈ 0.35 (copper-alloy suppliers' tables, 0.34–0.37)
    BRASS_CUZN37: 0.35,
    # POM: ν ≈ 0.35 (acetal data sheets, 0.35–0.37)
    POM_SUSTARIN_C: 0.35,
    # PMMA: ν ≈ 0.37 (cast acrylic data sheets, 0.35–0.40)
    PMMA: 0.37,
}

_GAUSS = np.polynomial.legendre.leggauss(5)  # exact for polynomials up to degree 9


@dataclass(frozen=True)
class Section:
    """Cross-section of a beam, about the member's local axes (see the module docstring).

    Parameters
    ----------
    area : float
        A in m².
    iy, iz : float
        Second moments of area about local y and local z in m⁴: ``iz`` resists bending
        in the local x–y plane (deflection along y), ``iy`` in the x–z plane.
    torsion : float
        Saint-Venant torsion constant J in m⁴ (for a circle the polar moment).
    kappa : float
        Timoshenko shear coefficient κ, the same for both directions.
    """

    area: float
    iy: float
    iz: float
    torsion: float
    kappa: float = 5.0 / 6.0

    def __post_init__(self):
        for name in ("area", "iy", "iz", "torsion", "kappa"):
            v.positive(name, getattr(self, name))

    @property
    def polar(self) -> float:
        """Polar second moment ``I_y + I_z`` in m⁴ (the rotary inertia of torsion)."""
        return self.iy + self.iz

    @classmethod
    def rectangle(cls, width: float, height: float, *, kappa: float = 5.0 / 6.0) -> Section:
        """Solid rectangle, ``width`` along local y and ``height`` along local z (m).

        κ = 5/6, the classical value for a rectangle (Timoshenko; Cowper 1966 gives
        10(1 + ν)/(12 + 11ν) = 0.85 at ν = 0.3). J by the series approximation of
        Roark's *Formulas for Stress and Strain* (Table 10.7, solid rectangle, a ≥ b):
        ``J = a b³ [1/3 − 0.21 (b/a)(1 − b⁴/(12 a⁴))]``, within 0.5 % of the exact series.
        """
        b, h = v.positive("width", width), v.positive("height", height)
        a, t = max(b, h), min(b, h)
        j = a * t**3 * (1 / 3 - 0.21 * (t / a) * (1 - t**4 / (12 * a**4)))
        return cls(b * h, b * h**3 / 12, h * b**3 / 12, j, kappa)

    @classmethod
    def circle(cls, diameter: float, *, kappa: float = 0.9) -> Section:
        """Solid circle of ``diameter`` m: ``I = π d⁴/64``, ``J = π d⁴/32``.

        κ = 0.9 (Cowper 1966: 6(1 + ν)/(7 + 6ν) = 0.886 at ν = 0.3, 0.89 at ν = 0.33).
        """
        d = v.positive("diameter", diameter)
        i = np.pi * d**4 / 64
        return cls(np.pi * d**2 / 4, i, i, 2 * i, kappa)


# ------------------------------------------------------------------------ elements
def poisson_ratio(material: Material, poisson: float | None = None) -> float:
    """ν of ``material``: ``poisson`` when given (checked), else :data:`POISSON_RATIOS`."""
    if poisson is None:
        if material not in POISSON_RATIOS:
            known = [m.name for m in POISSON_RATIOS]
            raise ValueError(
                f"material {material.name!r} has no Poisson ratio in POISSON_RATIOS "
                f"(known: {known}); pass poisson="
            )
        return POISSON_RATIOS[material]
    nu = float(poisson)
    if not -1.0 < nu < 0.5:
        raise ValueError(f"poisson={poisson!r} must lie in (-1, 0.5)")
    return nu


def bending_matrices(
    length: float, ei: float, kga: float | None, rho_a: float, rho_i: float
) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and consistent mass (4 × 4) of plane bending, DOFs ``(w1, θ1, w2, θ2)``
    with ``θ = dw/dx`` for a rigid cross-section.

    ``kga`` is κGA in N (None: Euler–Bernoulli, Φ = 0); ``rho_i`` the rotary inertia
    ρI per unit length in kg·m. Interdependent interpolation (module docstring), with
    ξ = x/L, μ = 1/(1 + Φ); integrated by Gauss–Legendre quadrature.
    """
    L = length
    phi = 0.0 if kga is None else 12.0 * ei / (kga * L**2)
    mu = 1.0 / (1.0 + phi)
    xi = 0.5 * (_GAUSS[0] + 1.0)
    wq = 0.5 * _GAUSS[1] * L  # weights for ∫ dx over the element
    one = np.ones_like(xi)
    # deflection w(ξ) and rotation θ(ξ) for unit values of w1, θ1, w2, θ2
    n_w = mu * np.array(
        [
            2 * xi**3 - 3 * xi**2 - phi * xi + (1 + phi),
            L * (xi**3 - (2 + phi / 2) * xi**2 + (1 + phi / 2) * xi),
            -2 * xi**3 + 3 * xi**2 + phi * xi,
            L * (xi**3 - (1 - phi / 2) * xi**2 - (phi / 2) * xi),
        ]
    )
    n_t = mu * np.array(
        [
            6 / L * (xi**2 - xi),
            3 * xi**2 - (4 + phi) * xi + (1 + phi) * one,
            -6 / L * (xi**2 - xi),
            3 * xi**2 - (2 - phi) * xi,
        ]
    )
    d_t = mu * np.array(  # dθ/dx
        [
            6 / L**2 * (2 * xi - 1),
            (6 * xi - (4 + phi)) / L,
            -6 / L**2 * (2 * xi - 1),
            (6 * xi - (2 - phi)) / L,
        ]
    )
    k = ei * (d_t * wq) @ d_t.T
    if kga is not None:
        # the shear strain γ = w' − θ is constant along the element: −μΦ/L · (1, L/2, −1, L/2)
        gamma = -mu * phi / L * np.array([1.0, L / 2, -1.0, L / 2])
        k = k + kga * L * np.outer(gamma, gamma)
    m = rho_a * (n_w * wq) @ n_w.T + rho_i * (n_t * wq) @ n_t.T
    # symmetric to the last bit: the two triangles of a product round alike only so
    return 0.5 * (k + k.T), 0.5 * (m + m.T)


def beam_element(
    xi: np.ndarray, xj: np.ndarray, material: Material, section: Section, nu: float, theory: Theory
) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and consistent mass (12 × 12) of the element from ``xi`` to ``xj`` (m) in
    its local axes, node DOFs (ux, uy, uz, rx, ry, rz) of the start, then of the end."""
    L = float(np.linalg.norm(xj - xi))
    E, rho = material.E, material.rho
    G = E / (2.0 * (1.0 + nu))
    A = section.area
    k = np.zeros((12, 12))
    m = np.zeros((12, 12))
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    lin = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6.0
    for dofs, stiff, inertia in (
        ((0, 6), E * A / L * bar, rho * A * L * lin),
        ((3, 9), G * section.torsion / L * bar, rho * section.polar * L * lin),
    ):
        k[np.ix_(dofs, dofs)] += stiff
        m[np.ix_(dofs, dofs)] += inertia
    timoshenko = theory == "timoshenko"
    kga = section.kappa * G * A if timoshenko else None
    # x–y plane: w = uy, θ = rz (= dw/dx); x–z plane: w = uz, θ = ry = −dw/dx
    for dofs, inertia_moment, sign in (
        ((1, 5, 7, 11), section.iz, 1.0),
        ((2, 4, 8, 10), section.iy, -1.0),
    ):
        kb, mb = bending_matrices(
            L, E * inertia_moment, kga, rho * A, rho * inertia_moment * timoshenko
        )
        s = np.array([1.0, sign, 1.0, sign])
        k[np.ix_(dofs, dofs)] += s[:, None] * kb * s[None, :]
        m[np.ix_(dofs, dofs)] += s[:, None] * mb * s[None, :]
    return k, m


def local_axes(xi: np.ndarray, xj: np.ndarray, up=None) -> np.ndarray:
    """Rotation (3 × 3) whose rows are the element's local x, y, z axes in global
    coordinates (local z: ``up`` made orthogonal to x; default +Z, or +X along Z)."""
    ex = (xj - xi) / np.linalg.norm(xj - xi)
    if up is None:
        up = (1.0, 0.0, 0.0) if abs(ex[2]) > 1 - 1e-6 else (0.0, 0.0, 1.0)
    ref = v.finite_array("up", up, ndim=1)
    if ref.shape != (3,):
        raise ValueError(f"up={up!r} must hold 3 numbers")
    ez = ref - (ref @ ex) * ex
    size = np.linalg.norm(ez)
    if size <= 1e-6 * np.linalg.norm(ref):
        raise ValueError(f"up={up!r} is parallel to the member axis {ex.tolist()}")
    ez = ez / size
    return np.array([ex, np.cross(ez, ex), ez])
