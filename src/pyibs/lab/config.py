"""Parameters of the virtual laboratory, each with its source or justification.

:class:`LabConfig` holds the settings shared by all measurements (acquisition, sensors,
hammer, materials, foam); :class:`RodScenario` is one measured rod (name, length,
material, tip) under a config and derives everything the simulation needs from it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .. import _validation as v
from ..models.materials import EN_AW_7075, POM_SUSTARIN_C, Material, Rod
from . import hammer as hm
from .rod import RodModes, rod_modes

__all__ = ["CONTACT_TIME_RANGES", "LabConfig", "RodScenario"]

MaterialName = Literal["aluminium", "pom"]
TipName = Literal["steel", "vinyl"]
MATERIALS: dict[str, Material] = {"aluminium": EN_AW_7075, "pom": POM_SUSTARIN_C}
TIPS = ("steel", "vinyl")

#: Contact times (s) the laboratory's hammer must produce for each (tip, material):
#: the ranges of issue 4 ("roughly steel on aluminium 0.15–0.2 ms, ..."), consistent
#: with the pulses shown in the paper's excitation figure.
#: IBS window per material in s: the paper's 2 ms (aluminium) and 8 ms (POM), METHOD.md §5.
WINDOWS = {"aluminium": 2e-3, "pom": 8e-3}

CONTACT_TIME_RANGES = {
    ("steel", "aluminium"): (0.15e-3, 0.20e-3),
    ("vinyl", "aluminium"): (0.65e-3, 1.00e-3),
    ("steel", "pom"): (0.45e-3, 0.70e-3),
    ("vinyl", "pom"): (0.75e-3, 1.20e-3),
}


@dataclass(frozen=True)
class LabConfig:
    """Settings of the virtual hammer-test laboratory (SI units throughout).

    Acquisition
        fs = 102 400 Hz, duration = 1.2 s, the paper's LMS SCADAS settings (§5); a
        shorter ``duration`` gives cheap records for tests. pretrigger = 20 ms (2048
        samples) of record before the force crosses ``trigger_level`` = 10 N (well
        above the force noise, far below any impact). n_impacts = 20 per series (the
        paper). antialias_ratio = 1/2.56: pass band up to fs/2.56 (40 kHz), the
        alias-free bandwidth of delta-sigma acquisition systems; the filter closes at
        fs/2 (see :mod:`pyibs.lab.acquisition`).
    Rods
        diameter = 40 mm: the paper does not state it; the axis limits of its IBS result
        figures (set just above the measured magnitudes; e.g. aluminium, steel tip:
        driving-point velocity ≈ 0.075 m/s with forces ≈ 650 N, so ``ρcA ≈ 2F/v``;
        POM, vinyl: ≈ 0.22 m/s with ≈ 330 N) point to ≈ 40 mm for both materials.
        Rayleigh–Love dispersion (≈ 9 % at 50 kHz for 40 mm) is not modelled, as the
        paper's ``f1 = c/(2ℓ)`` does not. f_max_ratio = 1.5: modes up to 1.5 fs (153.6 kHz)
        are kept, the rest enter as a static residual flexibility.
    Damping
        loss_factor_aluminium = 1e-3: aluminium alloys dissipate η ≲ 1e-4 on their own
        (resonant-dwell tests in vacuum, e.g. Granick & Stern, NASA TN D-2893, 1965);
        foam contact, air and sensor cables dominate in a free-free test, to ≈ 1e-3.
        loss_factor_pom = 0.03 at 1 kHz: acetal homopolymers show tan δ ≈ 0.02–0.04
        at room temperature from Hz to kHz (their β relaxation lies far below, their α
        transition far above room temperature), hence loss_exponent_* = 0
        (frequency-independent η; a power law ``η (f/1 kHz)^exponent`` is available).
        foam_loss_factor = 0.2: open-cell foams have η ≈ 0.1–0.3; it sets the
        rigid-body mode's ζ = 0.1.
    Foam
        foam_frequency_aluminium = 8.5 Hz, foam_frequency_pom = 10 Hz: the middles of the
        paper's rigid-body ranges (7–10 Hz, 8–12 Hz), as a uniform Winkler bed.
    Hammer (PCB 086B03-like)
        hammer_mass = 0.16 kg (the datasheet head mass of PCB's 086C03/086B03 family);
        tip_radius = 30 mm, the crown radius of the tip face (assumed); steel tip
        E = 210 GPa, ν = 0.29; vinyl tip E = 0.8 GPa, ν = 0.4, an effective modulus of
        the vinyl cap chosen so that Hertz gives the middle of 0.65–1.0 ms on aluminium
        (rigid PVC has 2–3 GPa; plasticised vinyl is softer). Impact velocities: steel
        0.25 m/s, vinyl 0.4 m/s (a careful tap; with Hertz they give ≈ 780 N and ≈ 265 N peaks on
        aluminium, the force scale of the paper's figures; harder hits with the soft tip
        are natural). With these numbers Hertz *predicts* the POM durations (≈ 0.55 ms
        steel, ≈ 0.9 ms vinyl), inside the issue's ranges without further tuning.
        velocity_scatter = 0.15 (log-normal σ of the hand's velocity: peaks vary by
        ≈ 18 %, durations by ≈ 3 %), duration_scatter = 0.03 (contact geometry: angle,
        tip wear; the impulse is kept). double_impact_rate_steel = 0.15, _vinyl = 0.05:
        "the steel tip has a higher tendency for double impacts" (paper), rates of the
        order seen in manual hammer testing. rebound_ratio = (0.1, 0.35): velocity of
        the second contact relative to the first; double_impact_gap = (0.3, 2.0) ms
        between the end of the first and the start of the second contact.
    Sensors
        force_noise = 0.02 N rms (ICP hammer, broadband resolution of order 0.01 N, plus
        the acquisition); force_range = 2224 N (086B03 range, ±500 lbf).
        laser_velocity_noise = 5e-5 m/s rms over the 40 kHz band (≈ 0.25 µm/s/√Hz, a
        long-range vibrometer such as the Polytec RSV-150 on a machined face);
        laser_velocity_range = 1 m/s; laser_displacement_range = 5 mm (the controller's
        displacement output, integrated from velocity). accelerometer_noise =
        0.1 m/s² rms (≈ 0.01 g over 40 kHz, a 10 mV/g miniature ICP triaxial such as
        the PCB 356A03; its mass of ≈ 1 g is neglected against the rods' ≥ 1 kg);
        accelerometer_range = 4905 m/s² (±500 g).
    Impact scatter
        angle_scatter = 3° (σ of the hand's impact angle; the axial force is
        ``F cos θ`` while the hammer measures ``F``), location_scatter = 0.005 (σ of a
        per-impact, per-sensor gain for the off-centre impact and sensor positions).
    Sensor dynamics (off by default: the paper does not characterise them)
        accelerometer_resonance: mounted resonance in Hz, a causal second-order filter
        on the accelerations only (e.g. 40e3: a ±5 % band to 8–10 kHz, as the 356A03's,
        implies a resonance near 40 kHz), accelerometer_damping = 0.03 (piezoelectric
        accelerometers have Q ≈ 15–50). laser_bandwidth: corner in Hz of a
        second-order Butterworth output filter of the vibrometer's velocity decoder.
        Both act on the responses, not on the force, so they change the measured IRFs
        (sensor noise is added after them).
    Numerics
        precision = "single": spectra and FFTs in float32 (round-off ≈ 1e-7 of a
        record's peak, below all sensor noise, twice as fast); "double" for noise-free
        checks. Records are always returned as float64.
    """

    fs: float = 102400.0
    duration: float = 1.2
    pretrigger: float = 0.02
    n_impacts: int = 20
    trigger_level: float = 10.0
    antialias_ratio: float = 1 / 2.56
    diameter: float = 0.04
    f_max_ratio: float = 1.5
    residual_flexibility: bool = True
    loss_factor_aluminium: float = 1e-3
    loss_factor_pom: float = 0.03
    loss_exponent_aluminium: float = 0.0
    loss_exponent_pom: float = 0.0
    loss_reference: float = 1000.0
    foam_frequency_aluminium: float = 8.5
    foam_frequency_pom: float = 10.0
    foam_loss_factor: float = 0.2
    poisson_aluminium: float = 0.33
    poisson_pom: float = 0.35
    hammer_mass: float = 0.16
    tip_radius: float = 0.03
    steel_modulus: float = 210e9
    steel_poisson: float = 0.29
    vinyl_modulus: float = 0.8e9
    vinyl_poisson: float = 0.40
    impact_velocity_steel: float = 0.25
    impact_velocity_vinyl: float = 0.40
    velocity_scatter: float = 0.15
    duration_scatter: float = 0.03
    pulse_exponent: float = 1.5
    double_impact_rate_steel: float = 0.15
    double_impact_rate_vinyl: float = 0.05
    rebound_ratio: tuple[float, float] = (0.1, 0.35)
    double_impact_gap: tuple[float, float] = (0.3e-3, 2.0e-3)
    force_noise: float = 0.02
    force_range: float = 2224.0
    laser_velocity_noise: float = 5e-5
    laser_velocity_range: float = 1.0
    laser_displacement_range: float = 5e-3
    accelerometer_noise: float = 0.1
    accelerometer_range: float = 4905.0
    angle_scatter: float = float(np.deg2rad(3.0))
    location_scatter: float = 0.005
    accelerometer_resonance: float | None = None
    accelerometer_damping: float = 0.03
    laser_bandwidth: float | None = None
    precision: Literal["single", "double"] = "single"

    def __post_init__(self):
        for name in (
            "fs",
            "duration",
            "pretrigger",
            "trigger_level",
            "antialias_ratio",
            "diameter",
            "f_max_ratio",
            "loss_reference",
            "foam_frequency_aluminium",
            "foam_frequency_pom",
            "hammer_mass",
            "tip_radius",
            "steel_modulus",
            "vinyl_modulus",
            "impact_velocity_steel",
            "impact_velocity_vinyl",
            "pulse_exponent",
            "force_range",
            "laser_velocity_range",
            "laser_displacement_range",
            "accelerometer_range",
        ):
            v.positive(name, getattr(self, name))
        for name in (
            "loss_factor_aluminium",
            "loss_factor_pom",
            "foam_loss_factor",
            "velocity_scatter",
            "duration_scatter",
            "force_noise",
            "laser_velocity_noise",
            "accelerometer_noise",
            "angle_scatter",
            "location_scatter",
        ):
            val = getattr(self, name)
            if not np.isfinite(val) or val < 0:
                raise ValueError(f"{name}={val!r} must be a finite number >= 0")
        v.positive_int("n_impacts", self.n_impacts)
        v.choice("precision", self.precision, ("single", "double"))
        for name in ("accelerometer_resonance", "laser_bandwidth"):
            if getattr(self, name) is not None:
                v.positive(name, getattr(self, name))
        v.positive("accelerometer_damping", self.accelerometer_damping)
        for name in ("double_impact_rate_steel", "double_impact_rate_vinyl"):
            val = getattr(self, name)
            if not 0 <= val <= 1:
                raise ValueError(f"{name}={val!r} must lie in [0, 1]")
        if not self.antialias_ratio < 0.5:
            raise ValueError(f"antialias_ratio={self.antialias_ratio!r} must be below 0.5")
        if not self.pretrigger + 0.01 <= self.duration:
            raise ValueError(
                f"duration={self.duration!r} must exceed the pretrigger={self.pretrigger!r} "
                "by at least 10 ms (the impact must fit in the record)"
            )
        for name in ("rebound_ratio", "double_impact_gap"):
            lo, hi = getattr(self, name)
            if not 0 < lo <= hi:
                raise ValueError(f"{name}={getattr(self, name)!r} must be 0 < low <= high")

    # -- sizes ------------------------------------------------------------------------
    @property
    def n_samples(self) -> int:
        """Samples per record, ``round(duration · fs)``."""
        return round(self.duration * self.fs)

    @property
    def antialias_passband(self) -> float:
        """Edge of the anti-alias filter's flat pass band in Hz, ``antialias_ratio · fs``."""
        return self.antialias_ratio * self.fs

    @property
    def n_pretrigger(self) -> int:
        """Record samples before the trigger sample."""
        return round(self.pretrigger * self.fs)

    # -- per material and tip ------------------------------------------------------------
    def loss_factor(self, material: MaterialName) -> float:
        return {"aluminium": self.loss_factor_aluminium, "pom": self.loss_factor_pom}[material]

    def loss_exponent(self, material: MaterialName) -> float:
        return {"aluminium": self.loss_exponent_aluminium, "pom": self.loss_exponent_pom}[material]

    def foam_frequency(self, material: MaterialName) -> float:
        return {"aluminium": self.foam_frequency_aluminium, "pom": self.foam_frequency_pom}[
            material
        ]

    def poisson(self, material: MaterialName) -> float:
        return {"aluminium": self.poisson_aluminium, "pom": self.poisson_pom}[material]

    def tip_modulus(self, tip: TipName) -> tuple[float, float]:
        """``(E, ν)`` of the tip."""
        return {
            "steel": (self.steel_modulus, self.steel_poisson),
            "vinyl": (self.vinyl_modulus, self.vinyl_poisson),
        }[tip]

    def impact_velocity(self, tip: TipName) -> float:
        return {"steel": self.impact_velocity_steel, "vinyl": self.impact_velocity_vinyl}[tip]

    def sensor_dynamics(self, quantity: str) -> tuple[float, float] | None:
        """``(frequency in Hz, damping ratio)`` of the sensor filter of a recorded
        quantity ("velocity": laser decoder, "acceleration": accelerometer), or None."""
        if quantity == "acceleration" and self.accelerometer_resonance is not None:
            return self.accelerometer_resonance, self.accelerometer_damping
        if quantity == "velocity" and self.laser_bandwidth is not None:
            return self.laser_bandwidth, float(np.sqrt(0.5))
        return None

    def double_impact_rate(self, tip: TipName) -> float:
        return {
            "steel": self.double_impact_rate_steel,
            "vinyl": self.double_impact_rate_vinyl,
        }[tip]


@dataclass(frozen=True)
class RodScenario:
    """One rod measured in the laboratory: what is hit, with what, under which config.

    Parameters
    ----------
    name : str
        Substructure name; its ends are the DOFs ``f"{name}:1"`` (hammer) and
        ``f"{name}:2"``.
    length : float
        Rod length in m.
    material : {"aluminium", "pom"}
    tip : {"steel", "vinyl"}
    config : LabConfig
    """

    name: str
    length: float
    material: MaterialName
    tip: TipName
    config: LabConfig = field(default_factory=LabConfig)

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name or ":" in self.name:
            raise ValueError(f"name={self.name!r} must be a non-empty string without ':'")
        v.positive("length", self.length)
        v.choice("material", self.material, tuple(MATERIALS))
        v.choice("tip", self.tip, TIPS)
        if not isinstance(self.config, LabConfig):
            raise ValueError(f"config must be a LabConfig, got {type(self.config).__name__}")

    @property
    def rod(self) -> Rod:
        """The rod: the paper's material, ``length``, a circle of ``config.diameter``."""
        area = np.pi * self.config.diameter**2 / 4
        return Rod(MATERIALS[self.material], float(self.length), area)

    @property
    def labels(self) -> tuple[str, str]:
        return (f"{self.name}:1", f"{self.name}:2")

    def modes(self) -> RodModes:
        """The rod's modal truth (see :mod:`pyibs.lab.rod`)."""
        cfg = self.config
        return rod_modes(
            self.rod,
            loss_factor=cfg.loss_factor(self.material),
            loss_exponent=cfg.loss_exponent(self.material),
            loss_reference=cfg.loss_reference,
            foam_frequency=cfg.foam_frequency(self.material),
            foam_loss_factor=cfg.foam_loss_factor,
            f_max=cfg.f_max_ratio * cfg.fs,
            residual=cfg.residual_flexibility,
        )

    # -- hammer ---------------------------------------------------------------------------
    @property
    def effective_modulus(self) -> float:
        """Hertz ``E*`` in Pa of tip and rod."""
        e_t, nu_t = self.config.tip_modulus(self.tip)
        mat = MATERIALS[self.material]
        return hm.effective_modulus(e_t, nu_t, mat.E, self.config.poisson(self.material))

    @property
    def contact_mass(self) -> float:
        """Reduced mass in kg of hammer and (rigid) rod."""
        m_h, m_r = self.config.hammer_mass, self.rod.mass
        return m_h * m_r / (m_h + m_r)

    def nominal_pulse(self, velocity: float | None = None) -> tuple[float, float]:
        """Hertz ``(peak force in N, contact time in s)`` at an impact velocity in m/s.

        ``velocity`` defaults to the tip's nominal impact velocity.
        """
        vel = self.config.impact_velocity(self.tip) if velocity is None else velocity
        args = (self.contact_mass, self.config.tip_radius, self.effective_modulus, vel)
        return float(hm.peak_force(*args)), float(hm.contact_time(*args))

    def draw_impacts(self, rng: np.random.Generator, n: int) -> hm.Impacts:
        """Draw ``n`` impacts: velocity and geometry scatter, double impacts, trigger.

        The first contact crosses ``trigger_level`` between record samples
        ``n_pretrigger − 1`` and ``n_pretrigger`` (uniform sub-sample phase), as a
        level trigger places it; its start therefore varies with the rise time.
        """
        cfg = self.config
        n = v.positive_int("n", n)
        m, r, e_star = self.contact_mass, cfg.tip_radius, self.effective_modulus
        vel = cfg.impact_velocity(self.tip) * np.exp(cfg.velocity_scatter * rng.standard_normal(n))
        geometry = np.exp(cfg.duration_scatter * rng.standard_normal(n))
        t1 = hm.contact_time(m, r, e_star, vel) * geometry
        p1 = hm.peak_force(m, r, e_star, vel) / geometry  # the impulse is kept
        double = rng.random(n) < cfg.double_impact_rate(self.tip)
        ratio = rng.uniform(*cfg.rebound_ratio, size=n)
        gap = rng.uniform(*cfg.double_impact_gap, size=n)
        t2 = hm.contact_time(m, r, e_star, ratio * vel) * geometry
        p2 = np.where(double, hm.peak_force(m, r, e_star, ratio * vel) / geometry, 0.0)
        nu = cfg.pulse_exponent
        level = np.minimum(cfg.trigger_level / p1, 1.0)
        rise = t1 / np.pi * np.arcsin(level ** (1.0 / nu))
        crossing = (cfg.n_pretrigger - rng.random(n)) / cfg.fs
        s1 = crossing - rise
        s2 = s1 + t1 + gap
        return hm.Impacts(
            peak=np.stack([p1, p2], axis=1),
            duration=np.stack([t1, np.where(double, t2, t1)], axis=1),
            start=np.stack([s1, s2], axis=1),
            velocity=vel,
            exponent=nu,
        )
