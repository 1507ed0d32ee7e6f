"""Material presets of the paper and the wave quantities of its rods.

Values from ``METHOD.md`` §5 (the paper's material table): EN AW 7075 with E = 71 GPa,
ρ = 2800 kg/m³; POM Sustarin C with E = 2.76 GPa, ρ = 1400 kg/m³. The longitudinal wave
speed is ``c = √(E/ρ)``; a free-free rod of length ℓ returns its wave to the driving point
after ``t_return = 2ℓ/c``, whose reciprocal is the first elastic eigenfrequency.

Beyond the paper: steel, brass and PMMA (:data:`MATERIAL_TABLE`) and every material's
loss factor (:data:`LOSS_FACTORS`), each value with its source where it is defined.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _validation as v

#: Published by :mod:`pyibs.models`, the one public home of this module's names.
__all__: list[str] = []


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

# More rod materials, for laboratory scenarios beyond the paper's two. Each value is a
# typical handbook or data-sheet-class value (not a measurement of a particular bar):
#: Structural steel: E = 210 GPa and ρ = 7850 kg/m³, the design values of the steel
#: codes (EN 1993-1-1 takes E = 210 000 N/mm²); the laboratory's steel hammer tip has
#: the same modulus.
STEEL = Material("Steel", E=210e9, rho=7850.0)
#: Brass CuZn37 (CW508L): E = 110 GPa, ρ = 8440 kg/m³, data-sheet class values of the
#: copper-alloy suppliers' tables (ρ 8.44 g/cm³, E 110 GPa).
BRASS_CUZN37 = Material("Brass CuZn37", E=110e9, rho=8440.0)
#: PMMA (cast acrylic): E = 3.3 GPa (tensile modulus at 1 mm/min of the data sheets,
#: 3.1–3.3 GPa), ρ = 1190 kg/m³. Its dynamic modulus at kHz is higher (≈ 5 GPa); the
#: data-sheet value is kept, as for POM.
PMMA = Material("PMMA", E=3.3e9, rho=1190.0)

#: Every rod material of pyibs by short name (:data:`MATERIALS` holds the paper's two).
MATERIAL_TABLE = {
    "aluminium": EN_AW_7075,
    "pom": POM_SUSTARIN_C,
    "steel": STEEL,
    "brass": BRASS_CUZN37,
    "pmma": PMMA,
}

#: Material loss factor η (loss tangent of the complex modulus ``E (1 + iη)``, axial
#: vibration, room temperature, Hz to tens of kHz), the material's own: supports, air
#: and sensors are not included (the laboratory models its foam and sensors as such).
LOSS_FACTORS = {
    # aluminium alloys dissipate η ≲ 1e-4 on their own (resonant-dwell tests in
    # vacuum, e.g. Granick & Stern, NASA TN D-2893, 1965; handbook tables list 1e-4)
    EN_AW_7075: 1e-4,
    # acetal homopolymer, tan δ ≈ 0.02–0.04 from Hz to kHz at room temperature (its β
    # relaxation lies far below, its α transition far above); the laboratory's value
    POM_SUSTARIN_C: 0.03,
    # steel: typical handbook value 1e-4 (tables give 1e-4 … 6e-4 for plain steels)
    STEEL: 1e-4,
    # brass: typical handbook value of order 1e-3 for copper alloys
    BRASS_CUZN37: 1e-3,
    # PMMA: typical handbook value, tan δ ≈ 0.02–0.05 at room temperature and acoustic
    # frequencies (its β relaxation is broad around room temperature); 0.03 taken
    PMMA: 0.03,
}


def loss_factor(material: Material) -> float:
    """The loss factor η of ``material`` from :data:`LOSS_FACTORS`."""
    if material not in LOSS_FACTORS:
        known = [m.name for m in LOSS_FACTORS]
        raise ValueError(
            f"material {material.name!r} has no loss factor in LOSS_FACTORS (known: "
            f"{known}); pass one explicitly"
        )
    return LOSS_FACTORS[material]


@dataclass(frozen=True)
class Rod:
    """A slender rod: material, length ``length`` in m, cross-section ``area`` in m².

    The default area, a 20 mm diameter, is an assumption of pyibs (the paper does not
    state the diameter); axial wave quantities do not depend on it.

    Examples
    --------
    The paper's rod S1: the wave returns to the driving point after 2ℓ/c.

    >>> from pyibs.models import EN_AW_7075, Rod
    >>> s1 = Rod(EN_AW_7075, 0.3)
    >>> round(EN_AW_7075.c), round(s1.t_return * 1e6, 1), round(s1.f1), round(s1.mass, 4)
    (5036, 119.2, 8393, 0.2639)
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
