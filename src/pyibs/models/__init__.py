"""Numerical substructures: materials, finite-element bars and their Newmark IRFs."""

from .fe import FEModel, bar, foam_stiffness, primal_assembly
from .materials import EN_AW_7075, MATERIALS, POM_SUSTARIN_C, Material, Rod
from .newmark import newmark_irf, newmark_response

__all__ = [
    "EN_AW_7075",
    "MATERIALS",
    "POM_SUSTARIN_C",
    "FEModel",
    "Material",
    "Rod",
    "bar",
    "foam_stiffness",
    "newmark_irf",
    "newmark_response",
    "primal_assembly",
]
