"""pyibs — experimental Impulse-Based Substructuring in the time domain.

API map (one module per pipeline stage; data flow one way, see docs/conventions.md)

Containers (pyibs.signals)
    ImpactTest          force and response records of a series of hammer impacts
    ImpulseResponse     IRF matrix with DOF labels, dt, quantity and index ``delay``
    Coupled             coupled responses, interface forces, gaps, stability verdict

Preprocessing (pyibs.preprocess, pyibs.quantities)
    align_to_trigger, force_window, exclude_impacts
    detect_double_impact, detect_clipping, DoubleImpactWarning, ClippingWarning
    pyibs.quantities    exact band-limited integral / derivative: couple accelerations
                        as velocities (their direct term is causal there)

Bandwidth (pyibs.filtering, pyibs.bandwidth)
    downsample, lowpass, cutoff_frequency, BandwidthWarning   scipy-decimate filters
    choose_factor, limit_bandwidth, BandwidthChoice           the factor from the data

Identification (pyibs.estimation)
    estimate_irf        time-domain banded least squares or frequency-domain H1
    estimate_frf        H1 / H2 / Hv frequency response functions
    choose_regularization   Tikhonov weight by GCV or L-curve

Convolution (pyibs.convolution)
    convolve            response of an IRF matrix to forces, in the IRF's convention
    back_convolution, BackConvolution   identified IRF against the measured responses

Coupling (pyibs.assembly, pyibs.joints, pyibs.stability)
    couple              IBS: dual assembly with Lagrange multipliers ("stepping" / "fast")
    assemble_irf        IRF matrix of the assembled structure by IBS
    boolean_matrices    interface pairs → signed Boolean matrices
    Joint               spring / dashpot in a pair: weakened compatibility
    InterfaceLaw, CubicSpring, Contact, RegularisedFriction   non-linear pair laws
    ConvergenceError    a non-linear interface step did not converge
    check_stability, StabilityVerdict   will the coupling diverge? (before coupling)
    certify_passivity, PassivityCertificate, PartPassivity   is each part's interface
                        kernel passive in the recursion's form? (sufficient for stability)
    InstabilityWarning  the coupling is expected to diverge, or did

Recipes (pyibs.recipes)
    predict             measured parts in, prediction and the recipe's decisions out
    Prediction          the result; pyibs.recipes.Recipe, RECIPES: "recommended" (default)
                        rules from the parts' records, "paper" the study's settings

Prediction bands (pyibs.uncertainty; imported on demand)
    band, calibrated_band   how sure a prediction is: calibrated ("conformal", default),
                        "choices" (the recipe's admissible settings), "bootstrap" (impacts)

Virtual points and frequency-based coupling (pyibs.vpt, pyibs.fbs; imported on demand)
    pyibs.vpt           virtual point transformation of IRF matrices (both conventions):
                        Positions, VirtualPoint, transformation, transform, consistency,
                        vp_labels, vp_pairs (six pairs per point for couple)
    pyibs.fbs           LM-FBS on FRF matrices (couple_frf, discrete_frf) and
                        cross_check: IBS against the inverse FFT of the FBS coupling

Library modules and subpackages imported on demand
    pyibs.pipeline      one Settings object; identify_part: raw records of a part → IRF
    pyibs.models        materials, FE bars, 3-D frames, Newmark IRFs and references;
                        numerical_part for hybrid coupling, non-linear Newmark reference
    pyibs.lab           the virtual hammer-test laboratory of the paper's experiment
    pyibs.io            read / write: native .npz, UFF 58/58b, CSV, MAT, SEP-005
    pyibs.metrics       scoring of a prediction against a reference
    pyibs.execution     sweeps: serial, process pool or Dask, resumable store
    pyibs.plotting      matplotlib figures (leaf module)

Applications, one folder each (the library never imports them)
    pyibs.study         the paper's study: cases, runner, variants, report, contact case
    pyibs.job           TOML job files: files → IRFs → coupling → report; bootstrap bands
    pyibs.cli           the ``pyibs`` command

Conventions: SI units; time is the last axis; ``delay=1`` is the paper's Cauchy product
``y[k] = Σ_{i<k} h[k-1-i] f[i] dt``, ``delay=0`` the instantaneous form; interface pairs
``(a, b)`` mean ``y_a − y_b = 0`` with ``+λ`` on a, ``(a, None)`` grounds a.
"""

from ._filters import BandwidthWarning, cutoff_frequency
from ._interface import boolean_matrices
from ._version import __version__
from .assembly import InstabilityWarning, assemble_irf, couple
from .bandwidth import BandwidthChoice, choose_factor, limit_bandwidth
from .convolution import BackConvolution, back_convolution, convolve
from .estimation import choose_regularization, estimate_frf, estimate_irf
from .filtering import downsample, lowpass
from .joints import Joint
from .laws import Contact, ConvergenceError, CubicSpring, InterfaceLaw, RegularisedFriction
from .passivity import PartPassivity, PassivityCertificate, certify_passivity
from .prediction import Prediction, predict
from .preprocess import (
    ClippingWarning,
    DoubleImpactWarning,
    align_to_trigger,
    detect_clipping,
    detect_double_impact,
    exclude_impacts,
    force_window,
)
from .signals import Coupled, ImpactTest, ImpulseResponse
from .stability import StabilityVerdict, check_stability

__all__ = [
    "BackConvolution",
    "BandwidthChoice",
    "BandwidthWarning",
    "ClippingWarning",
    "Contact",
    "ConvergenceError",
    "Coupled",
    "CubicSpring",
    "DoubleImpactWarning",
    "ImpactTest",
    "ImpulseResponse",
    "InstabilityWarning",
    "InterfaceLaw",
    "Joint",
    "PartPassivity",
    "PassivityCertificate",
    "Prediction",
    "RegularisedFriction",
    "StabilityVerdict",
    "__version__",
    "align_to_trigger",
    "assemble_irf",
    "back_convolution",
    "boolean_matrices",
    "certify_passivity",
    "check_stability",
    "choose_factor",
    "choose_regularization",
    "convolve",
    "couple",
    "cutoff_frequency",
    "detect_clipping",
    "detect_double_impact",
    "downsample",
    "estimate_frf",
    "estimate_irf",
    "exclude_impacts",
    "force_window",
    "limit_bandwidth",
    "lowpass",
    "predict",
]
