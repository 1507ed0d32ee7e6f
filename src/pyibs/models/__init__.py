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
from .materials import EN_AW_7075, MATERIALS, POM_SUSTARIN_C, Material, Rod
from .newmark import newmark_irf, newmark_response

__all__ = [
    "EN_AW_7075",
    "MATERIALS",
    "POM_SUSTARIN_C",
    "FEModel",
    "Material",
    "NonlinearRun",
    "Rod",
    "bar",
    "check_compatible",
    "foam_stiffness",
    "newmark_free_response",
    "newmark_irf",
    "newmark_nonlinear",
    "newmark_response",
    "numerical_part",
    "primal_assembly",
]
