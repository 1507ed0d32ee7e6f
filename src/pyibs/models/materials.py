"""Material presets of the paper and the wave quantities of its rods.

Values from ``METHOD.md`` §5 (the paper's material table): EN AW 7075 with E = 71 GPa,
ρ = 2800 kg/m³; POM Sustarin C with E = 2.76 GPa, ρ = 1400 kg/m³. The longitudinal wave
speed is ``c = √(E/ρ)``; a free-free rod of length ℓ returns its wave to the driving point
after ``t_return = 2ℓ/c``, whose reciprocal is the first elastic eigenfrequency.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _validation as v

__all__ = ["EN_AW_7075", "MATERIALS", "POM_SUSTARIN_C", "Material", "Rod"]


@dataclass(frozen=True)
class Material:
    """An isotropic material: Young's modulus ``E`` in Pa, density ``rho`` in kg/m³."""

    name: str
    E: float
    rho: float

    def __post_init__(self):
        v.positive("E", self.E)
        v.positive("rho", self.rho)

    @property
    def c(self) -> float:
        """Longitudinal (bar) wave speed ``√(E/ρ)`` in m/s."""
        return float(np.sqrt(self.E / self.rho))


EN_AW_7075 = Material("EN AW 7075", E=71e9, rho=2800.0)
POM_SUSTARIN_C = Material("POM Sustarin C", E=2.76e9, rho=1400.0)
MATERIALS = {"aluminium": EN_AW_7075, "pom": POM_SUSTARIN_C}


@dataclass(frozen=True)
class Rod:
    """A slender rod: material, length ``length`` in m, cross-section ``area`` in m².

    The default area, a 20 mm diameter, is an assumption of pyibs (the paper does not
    state the diameter); axial wave quantities do not depend on it.
    """

    material: Material
    length: float
    area: float = np.pi * 0.01**2

    def __post_init__(self):
        v.positive("length", self.length)
        v.positive("area", self.area)

    @property
    def t_travel(self) -> float:
        """Time in s for the wave to cross the rod once, ``ℓ/c``."""
        return self.length / self.material.c

    @property
    def t_return(self) -> float:
        """Time in s for the wave to return to the driving point, ``2ℓ/c``."""
        return 2.0 * self.length / self.material.c

    @property
    def f1(self) -> float:
        """First elastic eigenfrequency of the free-free rod in Hz, ``c/(2ℓ)``."""
        return 1.0 / self.t_return

    @property
    def mass(self) -> float:
        return self.material.rho * self.area * self.length
