"""Measurements: hammer series on a rod, recorded by laser vibrometer and accelerometers.

Route from force to samples (exact, no discrete convolution)
------------------------------------------------------------
For a record of ``N`` samples the laboratory works on the rfft grid of length
``N_fft = next_fast_len(N)``. On that grid the record of one channel is

    y[k] = IRFFT( fs · gain · (iω)^p H(ω) · G(ω) F(ω) + noise )[k],

with ``F`` the *continuous* Fourier transform of the hammer pulses (closed form,
:func:`pyibs.lab.hammer.pulse_spectrum`), ``H`` the modal receptance of the rod
(:mod:`pyibs.lab.rod`), ``p`` = 1 (velocity) or 2 (acceleration) and ``G`` the zero-phase
anti-alias filter, which has no gain at or above fs/2 (:mod:`pyibs.lab.acquisition`).
By the sampling and Poisson summation theorems these are exactly the samples of the
filtered continuous response, periodised with period ``N_fft/fs``. The periodisation is
then undone analytically: the wrapped part of every mode that has not decayed by one
period (the foam's rigid-body mode, the lowest aluminium modes) is a known free decay,
``Re(ρ_n s_n^p L_n e^{s_n t} e^{s_n T}/(1 − e^{s_n T}))`` with ``L_n`` the pulse's Laplace
transform at the pole ``s_n``, and is subtracted; faster modes wrap below 1e-10 of their
amplitude. The anti-alias filter's gain at a slow mode (in the pass band, exactly 1) is
applied to its decay. Nothing is sampled finer than ``fs``, so the cost is a few FFTs per
channel and impact, and the responses of all impacts share one receptance evaluation.

Two shortcuts keep a full experiment within seconds, each exact to far below the
noise: ``G F`` is evaluated in closed form on a short (80 ms) window around each impact
and carried to the record's grid by one FFT (the filter's tails beyond the window are
below 1e-10 of the peak); modes above 1.2 × fs/2, smooth across the band, are summed on
every 32nd bin and spline-interpolated (error < 1e-9). Spectra and FFTs are single
precision by default (round-off ≈ 1e-7 of a record's peak, below every sensor's noise;
``LabConfig(precision="double")`` for noise-free studies).

Coordinates: force and responses are positive along the rod axis from end 1 to end 2
at both ends (the hammer pushes end 1 towards end 2), the global axis in which the
interface compatibility of IBS is written.

Sensors
-------
The force is the hammer's (filtered, with noise, saturating at its range). The laser
vibrometer measures the velocity at one end per series; its displacement output is the
controller's integral of that velocity (trapezoidal rule on the recorded samples), so
the velocity noise integrates into a random-walk drift. Accelerometers at both ends
record in one series. Every response carries a per-impact gain ``cos θ (1 + ε)`` for
the impact angle (the axial force is ``F cos θ`` while the hammer measures ``F``) and
the off-centre positions of hammer and sensor.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np
from scipy import fft as sfft
from scipy import special

from .. import _validation as v
from .._threads import one_thread
from ..models.materials import Rod
from ..signals import ImpactTest
from . import hammer as hm
from .acquisition import antialias_response, band_noise_spectrum, clip, second_order
from .config import LabConfig, MaterialName, RodScenario, TipName
from .rod import RodModes, rod_receptance

__all__ = ["PAPER_RODS", "PaperExperiment", "measure_rod", "paper_experiment", "simulate_series"]

#: The paper's rods (METHOD.md §5): substructures S1, S2 and the reference S0, in m.
PAPER_RODS = {"S1": 0.3, "S2": 0.6, "S0": 0.9}

#: A mode whose decay over one FFT period exceeds this (σ_n T) wraps below e^-23 ≈ 1e-10
#: of its amplitude and needs no analytic correction.
_WRAP_DECAY = 23.0

_PRECISION = {"single": (np.float32, np.complex64), "double": (np.float64, np.complex128)}

_SERIES = {
    # series name: (quantity recorded, response ends)
    "laser:1": ("velocity", (1,)),
    "laser:2": ("velocity", (2,)),
    "accelerometers": ("acceleration", (1, 2)),
}


@dataclass(frozen=True, eq=False)
class _Grid:
    fs: float
    real: type  # working precision of spectra and FFTs (LabConfig.precision)
    cplx: type
    n: int
    n_fft: int
    omega: np.ndarray
    gain: np.ndarray
    time: np.ndarray


def _grid(cfg: LabConfig) -> _Grid:
    n = cfg.n_samples
    n_fft = sfft.next_fast_len(n, real=True)
    n_fft += n_fft % 2
    freq = np.arange(n_fft // 2 + 1) * cfg.fs / n_fft
    gain = antialias_response(freq, cfg.fs, cfg.antialias_passband)
    real, cplx = _PRECISION[cfg.precision]
    return _Grid(cfg.fs, real, cplx, n, n_fft, 2 * np.pi * freq, gain, np.arange(n) / cfg.fs)


def _series_rng(seed: int, scenario: RodScenario, series: str) -> np.random.Generator:
    """An independent stream per (seed, rod, material, tip, series), stable across runs."""
    key = tuple(
        zlib.crc32(s.encode()) for s in (scenario.name, scenario.material, scenario.tip, series)
    )
    key += (round(scenario.length * 1e6),)
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=key))


def _laplace_pulses(s: np.ndarray, imp: hm.Impacts) -> np.ndarray:
    """``L[i, n] = ∫ f_i(t) e^{-s_n t} dt`` for complex ``s_n`` (pulse transform at ω = −is)."""
    w = -1j * np.asarray(s, complex)  # (n_modes,)
    nu = imp.exponent
    const = np.pi * special.gamma(nu + 1) * 2.0**-nu
    p, d, t0 = (a[:, :, None] for a in (imp.peak, imp.duration, imp.start))
    beta = w * d / np.pi
    inv = np.exp(-special.loggamma(1 + (nu + beta) / 2) - special.loggamma(1 + (nu - beta) / 2))
    out = (p * d / np.pi * const) * inv * np.exp(-1j * w * (t0 + d / 2))
    return out.sum(axis=1)


@dataclass(frozen=True, eq=False)
class _Truth:
    """What all series of one rod share: modes, receptances, slow-mode decay basis."""

    modes: RodModes
    receptance: np.ndarray  # (2, n_bins): ends 1 and 2, force at end 1
    slow: np.ndarray  # indices of the modes whose periodisation is corrected
    poles: np.ndarray  # s_n of the slow modes
    basis_cos: np.ndarray  # (n_slow, n) e^{-σt} cos(ω_d t), single precision
    basis_sin: np.ndarray  # (n_slow, n) e^{-σt} sin(ω_d t)


def _truth(scenario: RodScenario, grid: _Grid) -> _Truth:
    modes = scenario.modes()
    rec = rod_receptance(modes, grid.omega, ends=(1, 2), smooth_above=0.0)
    sigma = modes.zeta * modes.omega
    slow = np.flatnonzero(sigma * grid.n_fft / grid.fs < _WRAP_DECAY)
    wd = modes.omega[slow] * np.sqrt(1 - modes.zeta[slow] ** 2)
    env = np.exp(-np.outer(sigma[slow], grid.time))
    arg = np.outer(wd, grid.time)
    basis_cos = (env * np.cos(arg)).astype(grid.real)
    basis_sin = (env * np.sin(arg)).astype(grid.real)
    return _Truth(modes, rec, slow, -sigma[slow] + 1j * wd, basis_cos, basis_sin)


def _wrap_correction(
    truth: _Truth, grid: _Grid, imp: hm.Impacts, ends, power: int, gain: np.ndarray, sensor
) -> np.ndarray | None:
    """The periodisation of slowly decaying modes, shape (n_impacts, n_ends, n) or None."""
    if truth.slow.size == 0:
        return None
    modes, slow, s = truth.modes, truth.slow, truth.poles
    period = grid.n_fft / grid.fs
    phi = np.stack([modes.shape_at_end(e)[slow] for e in ends])  # (n_ends, n_slow)
    rho = -1j * phi / (modes.mass[slow] * s.imag)  # displacement residues
    filt = np.interp(s.imag, grid.omega, grid.gain)  # the filter's gain at the modes
    wrap = np.exp(s * period) / (1 - np.exp(s * period))
    if sensor is not None:  # the sensor's filter at the mode, like the anti-alias filter's
        filt = filt * second_order(s.imag, *sensor)
    amp = rho * (s**power * wrap * filt)  # (n_ends, n_slow)
    lap = _laplace_pulses(s, imp)  # (n_imp, n_slow)
    coef = (gain[:, :, None] * amp[None] * lap[:, None, :]).reshape(-1, slow.size)
    # Re(c e^{st}) = Re(c) e^{-σt} cos(ω t) − Im(c) e^{-σt} sin(ω t), as 2-D matmuls.
    out = coef.real.astype(grid.real) @ truth.basis_cos
    out -= coef.imag.astype(grid.real) @ truth.basis_sin
    return out.reshape(gain.shape[0], len(ends), grid.n)


#: Samples of the window in which a pulse and its anti-alias filter tails are computed
#: (80 ms at 102.4 kHz: the raised-cosine filter's tails fall below 1e-10 of the peak
#: within the ≈ 38 ms margins).
_PULSE_WINDOW = 8192


def _force_spectra(imp: hm.Impacts, grid: _Grid, passband: float) -> np.ndarray:
    """``fs · G(ω) F(ω)`` of each impact on the record's rfft grid, single precision.

    The filtered pulse ``g * f`` is computed exactly (closed-form spectrum × filter) on a
    short periodic window around the impact, then transformed onto the long grid: the
    same values as evaluating ``F`` on every bin of the long grid, at a fraction of the
    cost, up to the filter tails outside the window (< 1e-10 of the peak).
    """
    n_w = _PULSE_WINDOW
    if grid.n_fft <= 2 * n_w:
        return (imp.spectrum(grid.omega) * (grid.gain * grid.fs)).astype(grid.cplx)
    freq_w = np.arange(n_w // 2 + 1) * grid.fs / n_w
    gain_w = antialias_response(freq_w, grid.fs, passband)
    first = imp.start[:, 0]
    last = np.where(imp.double, imp.start[:, 1] + imp.duration[:, 1], first + imp.duration[:, 0])
    k_w = np.round((first + last) / 2 * grid.fs).astype(int) - n_w // 2  # window starts
    shift = (k_w / grid.fs)[:, None]
    local = hm.Impacts(imp.peak, imp.duration, imp.start - shift, imp.velocity, imp.exponent)
    x_w = sfft.irfft(local.spectrum(2 * np.pi * freq_w) * (gain_w * grid.fs), n=n_w, axis=-1)
    x = np.zeros((imp.n, grid.n_fft), dtype=grid.real)
    cols = (k_w[:, None] + np.arange(n_w)) % grid.n_fft
    x[np.arange(imp.n)[:, None], cols] = x_w
    return sfft.rfft(x, axis=-1)


def simulate_series(
    scenario: RodScenario,
    series: str,
    rng: np.random.Generator,
    *,
    _shared: _Truth | None = None,
) -> tuple[hm.Impacts, np.ndarray, np.ndarray]:
    """Simulate one series of ``config.n_impacts`` impacts at end 1 of a rod.

    Parameters
    ----------
    scenario : RodScenario
    series : {"laser:1", "laser:2", "accelerometers"}
        Sensor set-up: laser vibrometer at end 1 or end 2, or accelerometers at both.
    rng : numpy.random.Generator
        Source of all randomness of the series.

    Returns
    -------
    impacts : Impacts
        The drawn pulses (the truth behind the force records).
    forces : ndarray, shape (n_impacts, n_samples)
        Recorded forces in N.
    responses : ndarray, shape (n_impacts, n_ends, n_samples)
        Recorded velocities (m/s, laser) or accelerations (m/s², accelerometers).
    """
    if series not in _SERIES:
        raise ValueError(f"series={series!r} must be one of {tuple(_SERIES)}")
    quantity, ends = _SERIES[series]
    cfg = scenario.config
    grid = _grid(cfg)
    truth = _truth(scenario, grid) if _shared is None else _shared
    n_imp = cfg.n_impacts
    imp = scenario.draw_impacts(rng, n_imp)
    angle = cfg.angle_scatter * rng.standard_normal(n_imp)
    loc = 1 + cfg.location_scatter * rng.standard_normal((n_imp, len(ends)))
    gain = np.cos(angle)[:, None] * loc

    spec_f = _force_spectra(imp, grid, cfg.antialias_passband)  # fs · G F, (n_imp, n_bins)
    noise_f = band_noise_spectrum(
        rng, (n_imp,), grid.gain, grid.n_fft, cfg.force_noise, dtype=grid.real
    )
    forces = _irfft(spec_f + noise_f, grid)

    power = {"velocity": 1, "acceleration": 2}[quantity]
    rms = cfg.laser_velocity_noise if quantity == "velocity" else cfg.accelerometer_noise
    limit = cfg.laser_velocity_range if quantity == "velocity" else cfg.accelerometer_range
    h = truth.receptance[[e - 1 for e in ends]] * (1j * grid.omega) ** power
    sensor = cfg.sensor_dynamics(quantity)
    if sensor is not None:
        h = h * second_order(grid.omega, *sensor)
    spec_y = gain.astype(grid.real)[:, :, None] * h.astype(grid.cplx)[None]
    spec_y *= spec_f[:, None, :]
    spec_y += band_noise_spectrum(
        rng, (n_imp, len(ends)), grid.gain, grid.n_fft, rms, dtype=grid.real
    )
    responses = _irfft(spec_y, grid)
    wrapped = _wrap_correction(truth, grid, imp, ends, power, gain, sensor)
    if wrapped is not None:
        responses -= wrapped
    return imp, clip(forces, cfg.force_range), clip(responses, limit)


def _irfft(spec: np.ndarray, grid: _Grid) -> np.ndarray:
    """Records from rfft spectra, cropped to the record length.

    Spectra and transform run in the grid's precision (single: relative round-off
    ≈ 1e-7 of a record's peak, two orders below the quietest sensor noise); the result
    is double.
    """
    out = sfft.irfft(spec, n=grid.n_fft, axis=-1)
    return out[..., : grid.n].astype(float)


def _integrate(v: np.ndarray, fs: float) -> np.ndarray:
    """Trapezoidal running integral along the last axis, starting at 0."""
    out = np.zeros_like(v)
    np.cumsum((v[..., 1:] + v[..., :-1]) * (0.5 / fs), axis=-1, out=out[..., 1:])
    return out


def measure_rod(
    name: str,
    length: float,
    material: MaterialName,
    tip: TipName,
    *,
    seed: int = 0,
    config: LabConfig | None = None,
) -> dict[str, list[ImpactTest]]:
    """Hammer tests of one free-free rod, hammer at end 1, as the paper measured them.

    Three series of ``config.n_impacts`` impacts each: laser vibrometer at end 1, laser
    vibrometer at end 2, accelerometers at both ends. Records are raw: pre-trigger
    included, neither aligned nor windowed.

    Parameters
    ----------
    name : str
        Substructure name; the DOFs are ``f"{name}:1"`` (hammer end) and ``f"{name}:2"``.
    length : float
        Rod length in m.
    material : {"aluminium", "pom"}
    tip : {"steel", "vinyl"}
    seed : int
        Seed; each series draws from its own stream derived from the seed and the
        names of rod, material, tip and series, so it is reproducible on its own.
    config : LabConfig, optional
        Laboratory settings (defaults: :class:`LabConfig`).

    Returns
    -------
    dict
        ``{"displacement": [end 1, end 2], "velocity": [end 1, end 2],
        "acceleration": [both ends]}``: lists of :class:`~pyibs.signals.ImpactTest`
        with input ``f"{name}:1"``. Displacement and velocity of one laser series come
        from the same impacts.
    """
    cfg = LabConfig() if config is None else config
    seed = v.positive_int("seed", seed, minimum=0)
    scen = RodScenario(name, length, material, tip, cfg)
    with one_thread():
        truth = _truth(scen, _grid(cfg))
        runs = {
            series: simulate_series(scen, series, _series_rng(seed, scen, series), _shared=truth)
            for series in _SERIES
        }
    out: dict[str, list[ImpactTest]] = {"displacement": [], "velocity": [], "acceleration": []}
    for series, (_, ends) in _SERIES.items():
        _, forces, resp = runs[series]
        outputs = tuple(scen.labels[e - 1] for e in ends)
        common = dict(forces=forces, fs=cfg.fs, outputs=outputs, input=scen.labels[0])
        if series == "accelerometers":
            out["acceleration"].append(
                ImpactTest(responses=resp, quantity="acceleration", **common)
            )
            continue
        disp = clip(_integrate(resp, cfg.fs), cfg.laser_displacement_range)
        out["velocity"].append(ImpactTest(responses=resp, quantity="velocity", **common))
        out["displacement"].append(ImpactTest(responses=disp, quantity="displacement", **common))
    return out


@dataclass(frozen=True, eq=False)
class PaperExperiment:
    """The paper's measurements for one material and hammer tip.

    Attributes
    ----------
    material : {"aluminium", "pom"}
    tip : {"steel", "vinyl"}
    rods : dict[str, Rod]
        ``"S1"`` (0.3 m), ``"S2"`` (0.6 m) and the reference ``"S0"`` (0.9 m).
    series : dict[str, dict[str, list[ImpactTest]]]
        Rod name → quantity → tests, as returned by :func:`measure_rod`.
    config : LabConfig
    seed : int
    """

    material: MaterialName
    tip: TipName
    rods: dict[str, Rod]
    series: dict[str, dict[str, list[ImpactTest]]]
    config: LabConfig
    seed: int


def paper_experiment(
    material: MaterialName,
    tip: TipName,
    *,
    seed: int = 0,
    config: LabConfig | None = None,
) -> PaperExperiment:
    """Simulate the paper's experiment (METHOD.md §5) for one material and tip.

    The three rods S1, S2 and S0 of :data:`PAPER_RODS` are measured with
    :func:`measure_rod` (hammer at end 1, laser at each end, accelerometers at both).
    """
    cfg = LabConfig() if config is None else config
    seed = v.positive_int("seed", seed, minimum=0)
    rods, series = {}, {}
    for name, length in PAPER_RODS.items():
        scen = RodScenario(name, length, material, tip, cfg)
        rods[name] = scen.rod
        series[name] = measure_rod(name, length, material, tip, seed=seed, config=cfg)
    return PaperExperiment(material, tip, rods, series, cfg, int(seed))
