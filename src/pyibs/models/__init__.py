"""Numerical substructures: materials, finite-element bars, their Newmark IRFs, free
responses and the non-linear Newmark reference (:mod:`pyibs.models.hybrid`)."""

from .fe import FEModel, bar, foam_stiffness, primal_assembly
from .hybrid import (
    NonlinearRun,
    check_compatible,
    newmark_free_response,
    newmark_nonlinear,
    numerical_part,
)
from .materials import (
    BRASS_CUZN37,
    EN_AW_7075,
    LOSS_FACTORS,
    MATERIAL_TABLE,
    MATERIALS,
    PMMA,
    POM_SUSTARIN_C,
    STEEL,
    Material,
    Rod,
    loss_factor,
)
from .newmark import newmark_irf, newmark_response

__all__ = [
    "BRASS_CUZN37",
    "EN_AW_7075",
    "LOSS_FACTORS",
    "MATERIALS",
    "MATERIAL_TABLE",
    "PMMA",
    "POM_SUSTARIN_C",
    "STEEL",
    "FEModel",
    "Material",
    "NonlinearRun",
    "Rod",
    "bar",
    "check_compatible",
    "foam_stiffness",
    "loss_factor",
    "newmark_free_response",
    "newmark_irf",
    "newmark_nonlinear",
    "newmark_response",
    "numerical_part",
    "primal_assembly",
]
