"""Virtual hammer-test laboratory: the paper's experiment and a family of others.

The paper's measured data are not reachable, so pyibs generates realistic impact
measurements of its experiment (METHOD.md §5) and of related ones from stated physics
and assumptions (``docs/laboratory.md``):

- :mod:`~pyibs.lab.continuum`: the truth, material-level rod dynamics: exact
  continuous receptances of a rod on its foam, axial and in bending (complex-modulus
  laws, no modal truncation);
- :mod:`~pyibs.lab.hammer`: Hertz contact pulses per tip and material, their exact
  spectra, impact-to-impact scatter and double impacts;
- :mod:`~pyibs.lab.acquisition`: the analyser (delta-sigma FIR or analog elliptic
  anti-alias filter), sensor transfer functions, noise, ranges, 24-bit quantisation;
- :mod:`~pyibs.lab.config`: every parameter with its source, and the effects of the
  measurement chain (:data:`EFFECTS`), each switchable;
- :mod:`~pyibs.lab.experiment`: the route from the continuous force to the samples
  (exact, never pyibs's own discrete convolution) and the measurement series;
- :mod:`~pyibs.lab.frame_tests`: hammer tests of 3-D FE parts (triaxial sensors and
  hits on rigid mounts, the same chain), the instrumented frame-and-beam benchmark;
- :mod:`~pyibs.lab.scenarios`: scenarios, the committed ``development`` and
  ``holdout`` sets, and :func:`simulate`.

Public API
    LabConfig            settings with documented defaults; ``.without(effect)``
    EFFECTS              effect name → (description, settings that switch it off)
    RodScenario          one rod × material × tip (× foam pieces) under a config
    measure_rod          the series of one rod → {quantity: [ImpactTest, ...]}
    paper_experiment     S1, S2, S0 for one material × tip → Experiment
    chain_experiment     the parts of a chain of rods and its reference → Experiment
    Experiment           material, tip, rods, series (PaperExperiment: the same class)
    Scenario             one virtual experiment (frozen); simulate(scenario)
    scenario_set         the committed sets "paper", "development", "holdout"
    receptance           exact (n, 2, 2) end receptances of a Rod on its foam
    bending_receptance   exact (n, 4, 4) bending end receptances (Euler–Bernoulli)
    timoshenko_receptance  the same with shear and rotary inertia (Timoshenko)
    ReceptanceConfig     material law (constant Q, Kelvin–Voigt, hysteretic) and foam
    complex_modulus      E*(ω) of one law
    foam_per_length      the foam's stiffness and damping per metre of rod
    sampled_irf          samples of the band-limited exact IRFs (delay 0)
    instrument           a 3-D FE part with triaxials and hit points → Instrumented
    measure_frame        its hammer tests, one ImpactTest per hit point and direction
    frame_and_beam_setup the instrumented benchmark assembly (VPs, load, response)
"""

from .config import CONTACT_TIME_RANGES, EFFECTS, LabConfig, RodScenario
from .continuum import (
    ReceptanceConfig,
    bending_receptance,
    complex_modulus,
    foam_per_length,
    receptance,
    sampled_irf,
    shear_coefficient,
    timoshenko_receptance,
)
from .experiment import (
    PAPER_RODS,
    Experiment,
    PaperExperiment,
    chain_experiment,
    measure_rod,
    paper_experiment,
)
from .frame_tests import frame_and_beam_setup, instrument, measure_frame
from .scenarios import Scenario, generate, paper_scenario, scenario_set, set_hash, simulate

__all__ = [
    "CONTACT_TIME_RANGES",
    "EFFECTS",
    "PAPER_RODS",
    "Experiment",
    "LabConfig",
    "PaperExperiment",
    "ReceptanceConfig",
    "RodScenario",
    "Scenario",
    "bending_receptance",
    "chain_experiment",
    "complex_modulus",
    "foam_per_length",
    "frame_and_beam_setup",
    "generate",
    "instrument",
    "measure_frame",
    "measure_rod",
    "paper_experiment",
    "paper_scenario",
    "receptance",
    "sampled_irf",
    "scenario_set",
    "set_hash",
    "shear_coefficient",
    "simulate",
    "timoshenko_receptance",
]
