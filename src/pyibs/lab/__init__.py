"""Virtual hammer-test laboratory: the paper's experiment, simulated from physics.

The paper's measured data are not reachable, so pyibs generates realistic impact
measurements of its experiment (METHOD.md §5) from stated physics and assumptions:

- :mod:`~pyibs.lab.rod`: the truth, longitudinal modes of the continuous free-free
  rod on a foam bed with material and foam damping;
- :mod:`~pyibs.lab.hammer`: Hertz contact pulses per tip and material, their exact
  spectra, impact-to-impact scatter and double impacts;
- :mod:`~pyibs.lab.acquisition`: anti-alias filter, band-limited noise, range limits;
- :mod:`~pyibs.lab.continuum`: material-level dynamics, the exact continuous
  receptance of a rod on its foam (complex-modulus laws, no modal truncation);
- :mod:`~pyibs.lab.experiment`: the route from the continuous force to the samples
  (exact, never pyibs's own discrete convolution) and the measurement series.

Public API
    LabConfig            settings with documented defaults
    RodScenario          one rod × material × tip under a config
    measure_rod          the three series of one rod → {quantity: [ImpactTest, ...]}
    paper_experiment     S1, S2, S0 for one material × tip → PaperExperiment
    PaperExperiment      material, tip, rods, series
    receptance           exact (n, 2, 2) end receptances of a Rod on its foam
    ReceptanceConfig     material law (constant Q, Kelvin–Voigt, hysteretic) and foam
    complex_modulus      E*(ω) of one law
    foam_per_length      the foam's stiffness and damping per metre of rod
    sampled_irf          samples of the band-limited exact IRFs (delay 0)
"""

from .config import CONTACT_TIME_RANGES, LabConfig, RodScenario
from .continuum import (
    ReceptanceConfig,
    complex_modulus,
    foam_per_length,
    receptance,
    sampled_irf,
)
from .experiment import PAPER_RODS, PaperExperiment, measure_rod, paper_experiment

__all__ = [
    "CONTACT_TIME_RANGES",
    "PAPER_RODS",
    "LabConfig",
    "PaperExperiment",
    "ReceptanceConfig",
    "RodScenario",
    "complex_modulus",
    "foam_per_length",
    "measure_rod",
    "paper_experiment",
    "receptance",
    "sampled_irf",
]
