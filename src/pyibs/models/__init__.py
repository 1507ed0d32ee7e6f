"""Numerical substructures: materials, finite-element bars, 3-D frames with rigid links
(:mod:`pyibs.models.frame`), their Newmark IRFs, free responses and the non-linear
Newmark reference (:mod:`pyibs.models.hybrid`)."""

from .beam import (
    POISSON_RATIOS,
    Section,
    beam_element,
    bending_matrices,
    local_axes,
    poisson_ratio,
)
from .fe import FEModel, bar, foam_stiffness, primal_assembly
from .frame import (
    DIRECTIONS,
    FrameAssembly,
    Member,
    dof_label,
    frame,
    frame_and_beam,
    frame_nodes,
    node_labels,
)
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
    "DIRECTIONS",
    "EN_AW_7075",
    "LOSS_FACTORS",
    "MATERIALS",
    "MATERIAL_TABLE",
    "PMMA",
    "POISSON_RATIOS",
    "POM_SUSTARIN_C",
    "STEEL",
    "FEModel",
    "FrameAssembly",
    "Material",
    "Member",
    "NonlinearRun",
    "Rod",
    "Section",
    "bar",
    "beam_element",
    "bending_matrices",
    "check_compatible",
    "dof_label",
    "foam_stiffness",
    "frame",
    "frame_and_beam",
    "frame_nodes",
    "local_axes",
    "loss_factor",
    "newmark_free_response",
    "newmark_irf",
    "newmark_nonlinear",
    "newmark_response",
    "node_labels",
    "numerical_part",
    "poisson_ratio",
    "primal_assembly",
]
