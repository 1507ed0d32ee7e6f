"""pyibs — experimental Impulse-Based Substructuring in the time domain.

API map (each stage a module; data flow one way, see DESIGN.md)

Containers (pyibs.signals)
    ImpulseResponse     IRF matrix with DOF labels, dt, quantity and index ``delay``
    Coupled             coupled responses, interface forces, gaps, stability verdict

Convolution (pyibs.convolution)
    convolve            response of an IRF matrix to forces, in the IRF's convention

Coupling (pyibs.assembly)
    couple              IBS: dual assembly with Lagrange multipliers, step by step
    assemble_irf        IRF matrix of the assembled structure by IBS
    boolean_matrices    interface pairs → signed Boolean matrices
    InstabilityWarning  the coupling is expected to diverge, or did

Numerical substructures (pyibs.models)
    Material, Rod, EN_AW_7075, POM_SUSTARIN_C   the paper's materials and rod quantities
    bar, FEModel, primal_assembly, foam_stiffness   finite-element rods
    newmark_irf, newmark_response               Newmark IRFs and reference responses

Conventions: SI units; time is the last axis; ``delay=1`` is the paper's Cauchy product
``y[k] = Σ_{i<k} h[k-1-i] f[i] dt``, ``delay=0`` the instantaneous form; interface pairs
``(a, b)`` mean ``y_a − y_b = 0`` with ``+λ`` on a, ``(a, None)`` grounds a.
"""

from ._version import __version__
from .assembly import InstabilityWarning, assemble_irf, boolean_matrices, couple
from .convolution import convolve
from .signals import Coupled, ImpulseResponse

__all__ = [
    "Coupled",
    "ImpulseResponse",
    "InstabilityWarning",
    "__version__",
    "assemble_irf",
    "boolean_matrices",
    "convolve",
    "couple",
]
