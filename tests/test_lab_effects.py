"""The laboratory's effects, each by its physical signature measured from simulated records.

Issue 16, item 5: every effect of the measurement chain (:data:`pyibs.lab.EFFECTS`) is
seen in the records it produces — an FRF or an H1 of the records, a peak, a phase, a
noise statistic — and compared with the physics that predicts it (an exact frequency
equation, a filter's design, a data-sheet resonance), never read back from the model's
parameters. And the route from force to samples itself: a record of the idealised
laboratory against the band-limited response computed independently.

Records here are short and noise-free where the signature is deterministic (the
``noise`` and ``quantisation`` effects off), so that a comparison is limited by the
route's accuracy (≤ 1e-6 of a record's peak, :func:`test_route_matches_the_imaginary_axis`)
and the stated resolution, not by averaging.
"""

from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest
from scipy import fft as sfft
from scipy import optimize, signal

from pyibs import ImpactTest, align_to_trigger, estimate_frf, force_window
from pyibs.lab import EFFECTS, LabConfig, RodScenario, chain_experiment, receptance
from pyibs.lab import experiment as ex
from pyibs.lab.acquisition import analyser_response, fir_taps
from pyibs.models import loss_factor

from tolerance import formula_bound, rel_err, roundoff_bound

#: The route's accuracy this file relies on, relative to a record's peak (issue 16's
#: figure; measured ≤ 5e-7, the module docstring of pyibs.lab.experiment).
ROUTE = 1e-6
#: The same for a force record: a compact pulse, nothing rings on (measured ≤ 7e-10
#: over aluminium, POM and steel at 25.6–204.8 kHz with both analysers).
FORCE_ROUTE = 1e-8
#: Noise-free records: the deterministic signatures are not blurred by averaging.
QUIET = ("noise", "quantisation")


def _series(scen: RodScenario, series: str, seed: int = 0):
    return ex.simulate_series(scen, series, np.random.default_rng(seed))


def _line(x: np.ndarray, fs: float, sigma: float, n_fft: int | None = None) -> np.ndarray:
    """The records' Laplace transform on ``Re s = σ`` (an exponential window, the impact
    tester's standard): ``Σ x[k] e^{−σ k/fs} e^{−iωk/fs} / fs``. A record that rings
    beyond its end T is cut where the window has fallen to ``e^{−σT}``."""
    t = np.arange(x.shape[-1]) / fs
    return sfft.rfft(x * np.exp(-sigma * t), n=n_fft, axis=-1) / fs


def _peak(x: np.ndarray, fs: float, guess: float, width: float) -> float:
    """Frequency in Hz of the largest ``Σ_i |DFT(x_i)(f)|²`` within ``guess ± width``.

    A zero-padded FFT finds the bin, a bounded scalar search on the DFT evaluated at any
    frequency refines it (the DFT of a record is a smooth function of f).
    """
    t = np.arange(x.shape[-1]) / fs

    def power(f):
        return float(np.sum(np.abs(x @ np.exp(-2j * np.pi * f * t)) ** 2))

    n_fft = 8 * x.shape[-1]
    freq = sfft.rfftfreq(n_fft, 1 / fs)
    band = np.flatnonzero(np.abs(freq - guess) < width)
    spec = np.sum(np.abs(sfft.rfft(x, n=n_fft, axis=-1)[..., band]) ** 2, axis=0)
    k = band[np.argmax(spec)]
    res = optimize.minimize_scalar(
        lambda f: -power(f), bounds=(freq[k - 1], freq[k + 1]), method="bounded"
    )
    return float(res.x)


# -- the route from force to samples -------------------------------------------------
def _band_limited_truth(scen: RodScenario, imp, power: int, period: float):
    """Force and end responses of ``imp`` computed on the imaginary axis over ``period`` s.

    An independent route: the exact receptance and the analyser's design on an rfft grid
    whose period is many decay times of the rod (the periodisation is then weighted by
    ``e^{−ζω·period}``), the spectrum cut at fs/2 as the laboratory states it does; no
    damped line, no pulse window. The DC bin takes ω = 1e-9 rad/s (the law's limit).
    """
    cfg = scen.config
    n_fft = sfft.next_fast_len(round(period * cfg.fs), real=True)
    n_fft += n_fft % 2
    omega = 2 * np.pi * sfft.rfftfreq(n_fft, 1 / cfg.fs)
    omega[0] = 1e-9
    x = imp.spectrum(omega) * analyser_response(1j * omega, cfg.fs, cfg.analyser) * cfg.fs
    h = receptance(scen.rod, omega, config=scen.receptance_config())[:, :, 0]
    y = x[:, None, :] * (h.T * (1j * omega) ** power)[None]
    n = cfg.n_samples
    return sfft.irfft(x, n=n_fft)[:, :n], sfft.irfft(y, n=n_fft)[..., :n]


@pytest.mark.parametrize(
    ("material", "fs", "analyser"),
    # the worst case measured (analog filter, 25.6 kHz: the most content at fs/2) and
    # the damped POM rod through the delta-sigma FIR
    [("aluminium", 25600.0, "analog"), ("pom", 51200.0, "delta_sigma")],
)
def test_route_matches_the_imaginary_axis(material, fs, analyser):
    """Records of the idealised laboratory equal the band-limited response to 1e-6."""
    cfg = LabConfig(duration=0.05, n_impacts=2, fs=fs, analyser=analyser).without(*EFFECTS)
    # the displacement decoder records displacement by the route (off: a trapezoid)
    cfg = dataclasses.replace(cfg, displacement_decoder=True, angle_scatter=0.0)
    scen = RodScenario("S1", 0.3, material, "steel", cfg)
    # 4 s: the rigid body (ζ = 0.1 at 8.5–10 Hz) decays by e^{-21}, the modes faster
    period = 4.0
    for series, quantities in (
        ("laser:2", {"velocity": 1, "displacement": 0}),
        ("accelerometers", {"acceleration": 2}),
    ):
        imp, forces, out = _series(scen, series, seed=1)
        ends = [e - 1 for e in ex._SERIES[series][1]]
        for quantity, power in quantities.items():
            x, y = _band_limited_truth(scen, imp, power, period)
            assert rel_err(forces, x) < FORCE_ROUTE
            err = rel_err(out[quantity], y[:, ends])
            assert err < ROUTE, f"{series} {quantity}: {err:.2e} of the peak"


# -- accelerometers --------------------------------------------------------------------
def _end_mass_frequency(scen: RodScenario, mass: float, guess: float) -> float:
    """First elastic frequency in Hz of a free-free rod with ``mass`` at both ends on the
    Winkler foam, from the exact frequency equation.

    ``E A u'' + (ρAω² − k_f) u = 0``; a point mass m at each end,
    ``E A u'(0) = −m ω² u(0)`` and ``E A u'(ℓ) = m ω² u(ℓ)``; with ``u = a cos kx +
    b sin kx``, ``k² = (ρAω² − k_f)/(EA)`` and ``μ = mω²/(EA)`` the determinant is

        (k² − μ²) sin kℓ + 2 μ k cos kℓ = 0.

    E is the constant-Q law's storage modulus at ω, ``E (ω/ω_ref)^{2γ}``, γ = arctan(η)/π
    (``docs/laboratory.md``); the foam's k_f from the laboratory's law.
    """
    rod = scen.rod
    mat, area, ell = rod.material, rod.area, rod.length
    k_f = scen.receptance_config().foam_stiffness
    two_gamma = 2 * np.arctan(loss_factor(mat)) / np.pi

    def det(f):
        w = 2 * np.pi * f
        ea = mat.E * (f / 1000.0) ** two_gamma * area
        k = np.sqrt((mat.rho * area * w**2 - k_f) / ea)
        mu = mass * w**2 / ea
        return (k**2 - mu**2) * np.sin(k * ell) + 2 * mu * k * np.cos(k * ell)

    return optimize.brentq(det, 0.9 * guess, 1.05 * guess, xtol=1e-9)


@pytest.mark.parametrize(("material", "duration"), [("aluminium", 0.2), ("pom", 0.1)])
def test_first_mode_shift_with_accelerometer_masses(material, duration):
    """S1's first mode, measured from accelerometer records with and without their
    1.5 g, lies where the end-mass frequency equation puts it."""
    cfg = LabConfig(duration=duration, n_impacts=1)
    cfg = cfg.without(*(e for e in EFFECTS if e != "accelerometer_mass"))
    measured, exact = {}, {}
    for mass in (cfg.accelerometer_mass, 0.0):
        scen = RodScenario(
            "S1", 0.3, material, "steel", dataclasses.replace(cfg, accelerometer_mass=mass)
        )
        _, forces, out = _series(scen, "accelerometers", seed=3)
        f1 = scen.rod.material.c / (2 * scen.rod.length)
        # the FRF's peak: response spectrum over the (compact) force's, found on a
        # zero-padded FFT and refined on the DFT at any frequency
        t = np.arange(cfg.n_samples) / cfg.fs
        y, f = out["acceleration"][0, 0], forces[0]

        def frf(freq, y=y, f=f, t=t):
            e = np.exp(-2j * np.pi * freq * t)
            return -abs((y @ e) / (f @ e))

        n_fft = 4 * cfg.n_samples
        grid = sfft.rfftfreq(n_fft, 1 / cfg.fs)
        band = np.flatnonzero(np.abs(grid / f1 - 1) < 0.03)
        ratio = np.abs(sfft.rfft(y, n_fft)[band] / sfft.rfft(f, n_fft)[band])
        k = band[np.argmax(ratio)]
        measured[mass] = optimize.minimize_scalar(
            frf, bounds=(grid[k - 1], grid[k + 1]), method="bounded", options={"xatol": 1e-4}
        ).x
        exact[mass] = _end_mass_frequency(scen, mass, f1)
    eta = loss_factor(scen.rod.material)
    # Tolerance: an acceleration peak of a mode with loss factor η lies at f√(1 + η²)
    # (aluminium: 4e-5 Hz, POM: 1.1 Hz); the truncated record's peak is biased by the
    # other modes' leakage, ≤ 1/(100 T) (0.05 Hz at 0.2 s; measured 0.002 Hz).
    for mass in measured:
        tol = exact[mass] * eta**2 / 2 + 0.01 / duration
        assert abs(measured[mass] - exact[mass]) < tol, (mass, measured[mass], exact[mass])
    # the shift, ≈ −2m/M f₁ (−24 Hz aluminium, −13 Hz POM): η² cancels in the difference
    shift = measured[cfg.accelerometer_mass] - measured[0.0]
    expected = exact[cfg.accelerometer_mass] - exact[0.0]
    assert shift < 0
    assert abs(shift - expected) < 0.02 / duration + eta**2 * abs(expected)


def test_mounted_accelerometer_resonance():
    """The accelerometers' records with and without their mounting resonance: the ratio
    is a resonance at 30 kHz with Q ≈ 30 (fs = 204.8 kHz puts it in band)."""
    cfg = LabConfig(duration=0.05, n_impacts=2, fs=204800.0).without(*QUIET)
    records = {}
    for f_r in (cfg.accelerometer_resonance, None):
        scen = RodScenario(
            "S1", 0.3, "aluminium", "steel", dataclasses.replace(cfg, accelerometer_resonance=f_r)
        )
        records[f_r] = _series(scen, "accelerometers", seed=5)[2]["acceleration"]
    sigma = 20 / cfg.duration  # the rod rings on: cut at e^{-20}
    ratio = _line(records[30e3], cfg.fs, sigma) / _line(records[None], cfg.fs, sigma)
    freq = sfft.rfftfreq(cfg.n_samples, 1 / cfg.fs)
    band = (freq > 20e3) & (freq < 40e3)
    # the phase crosses −90° where Re of the denominator of ω_r²/(s² + 2ζω_r s + ω_r²)
    # vanishes on Re s = σ: at ω_r √(1 + (σ² + 2ζω_rσ)/ω_r²), 4e-5 above ω_r
    for r in ratio.reshape(-1, ratio.shape[-1]):
        phase = np.unwrap(np.angle(r[band]))
        k = np.flatnonzero(np.diff(np.sign(phase + np.pi / 2)))[0]
        fb, pb = freq[band][k : k + 2], phase[k : k + 2]
        crossing = fb[0] + (-np.pi / 2 - pb[0]) * (fb[1] - fb[0]) / (pb[1] - pb[0])
        # linear interpolation over one 20 Hz bin of a phase whose slope changes by
        # ≤ 1 % across it: ≤ 0.2 Hz; 1e-4 of 30 kHz = 3 Hz holds both
        assert abs(crossing / 30e3 - 1) < 1e-4
        # the quality factor there: |ratio| = ω_r / (2(ζω_r + σ)) on this line; 0.017 is
        # the mounted Q ≈ 30 of piezoelectric accelerometers (15–50)
        q = np.abs(r[band][k])
        w_r = 2 * np.pi * 30e3
        assert abs(q / (w_r / (2 * (0.017 * w_r + sigma))) - 1) < 0.02


# -- impact geometry -------------------------------------------------------------------
#: Free-free Euler–Bernoulli roots βℓ (cos βℓ cosh βℓ = 1).
FREE_FREE_ROOTS = (4.730040745, 7.853204624, 10.99560784, 14.13716549, 17.27875966)


def test_bending_modes_on_the_foam():
    """Off-axis impacts: the records' bending part peaks at the free-free beam roots on
    the foam, ω² = β⁴ EI/(ρA) + k_f/(ρA)."""
    cfg = LabConfig(duration=0.1, n_impacts=2).without(*QUIET)
    velocity = {}
    for bending in (True, False):
        scen = RodScenario(
            "S1", 0.3, "aluminium", "steel", dataclasses.replace(cfg, bending=bending)
        )
        velocity[bending] = _series(scen, "laser:1", seed=7)[2]["velocity"][:, 0]
    part = velocity[True] - velocity[False]  # the same impacts: the bending part alone
    assert np.abs(part).max() > 1e-3 * np.abs(velocity[True]).max()
    rod = scen.rod
    mat = rod.material
    ei_over_rho_a = np.pi * cfg.diameter**4 / 64 / (mat.rho * rod.area)
    k_f = scen.receptance_config().foam_stiffness / (mat.rho * rod.area)
    two_gamma = 2 * np.arctan(loss_factor(mat)) / np.pi
    hann = part * np.hanning(part.shape[-1])  # sidelobes fall as 1/f³
    for root in FREE_FREE_ROOTS:
        beta4 = (root / rod.length) ** 4

        def residual(f, beta4=beta4):  # E at f by the constant-Q law, as above
            e = mat.E * (f / 1000.0) ** two_gamma
            return (2 * np.pi * f) ** 2 - beta4 * e * ei_over_rho_a - k_f

        exact = optimize.brentq(residual, 100.0, 1e5)
        peak = _peak(hann, cfg.fs, exact, 0.02 * exact)
        # the Hann-windowed peak of a decaying mode lies at its frequency up to the
        # neighbours' sidelobes (≥ 3 kHz = 300 resolutions away) and the damping's O(ζ²):
        # ≤ 0.02/T = 0.2 Hz (measured ≤ 0.06 Hz)
        assert abs(peak - exact) < 0.02 / cfg.duration, (root, peak, exact)


# -- analysers -------------------------------------------------------------------------
def _elliptic_design(fs: float):
    """The analog model's design, from its statement (``pyibs.lab.acquisition``): pass
    band to fs/2.56 with 0.1 dB ripple, 90 dB from fs/2."""
    wp, ws = 2 * np.pi * fs / 2.56, 2 * np.pi * fs / 2
    order, wn = signal.ellipord(wp, ws, 0.1, 90.0, analog=True)
    return signal.ellip(order, 0.1, 90.0, wn, analog=True)


def test_analog_filter_phase_is_its_design():
    """Force records over the exact contact-pulse spectra: the elliptic filter's phase."""
    cfg = LabConfig(duration=0.05, n_impacts=3, analyser="analog")
    cfg = cfg.without(*QUIET, "force_sensor")
    scen = RodScenario("S1", 0.3, "aluminium", "steel", cfg)
    imp, forces, _ = _series(scen, "laser:1", seed=4)
    freq = sfft.rfftfreq(cfg.n_samples, 1 / cfg.fs)
    omega = 2 * np.pi * freq
    # the causal filter's ring-down has decayed long before the record's end: σ = 0
    measured = _line(forces, cfg.fs, 0.0) / imp.spectrum(omega)
    b, a = _elliptic_design(cfg.fs)
    _, design = signal.freqs(b, a, worN=omega)
    spec = np.abs(imp.spectrum(omega))
    band = (freq <= cfg.antialias_passband) & (spec > 1e-3 * spec.max(axis=1, keepdims=True))
    # the route's error (≤ ROUTE of the peak, summed over the record) over the pulse's
    # spectrum bounds the phase error at each frequency
    bound = ROUTE * np.abs(forces).max(axis=1, keepdims=True) * cfg.duration / spec
    diff = np.abs(np.angle(measured / design))
    assert np.all(diff[band] <= bound[band])
    # non-linear phase: the group delay rises towards the band edge
    phase = np.unwrap(np.angle(design[freq <= cfg.antialias_passband]))
    delay = -np.diff(phase) / np.diff(omega[freq <= cfg.antialias_passband])
    assert delay[-1] > 3 * delay[0]


def _h1(test, pretrigger: int, threshold: float, n: int = 2500):
    """H1 of aligned, force-windowed records under an exponential window (pyibs's own
    preprocessing and estimator): the IRF's FRF on Re s = 15 fs / n."""
    t = force_window(align_to_trigger(test, pretrigger=pretrigger), threshold=threshold)
    w = np.exp(-15 * np.arange(n) / n)
    t = t.replace(forces=t.forces[:, :n] * w, responses=t.responses[..., :n] * w)
    return estimate_frf(t, n_fft=4096)


@pytest.fixture(scope="module")
def analyser_tests():
    """Velocity tests of POM S1's far end through each analyser, the same impacts."""
    base = LabConfig(duration=0.05, n_impacts=3).without(*QUIET)
    out = {}
    for model in ("delta_sigma", "analog"):
        cfg = dataclasses.replace(base, analyser=model)
        scen = RodScenario("S1", 0.3, "pom", "steel", cfg)
        imp, forces, resp = _series(scen, "laser:2", seed=2)
        out[model] = (imp, forces, resp["velocity"], cfg)
    return out


def _as_test(item):
    _, forces, velocity, cfg = item
    return ImpactTest(forces, velocity, cfg.fs, ("S1:2",), "S1:1", "velocity")


def test_analysers_give_the_same_irf_when_the_window_keeps_the_transient(analyser_tests):
    """Force and response through the same chain: the IRF is the analyser's-free one in
    band — as long as the force window keeps the filter's transient. Cut it (no
    pre-trigger samples: the FIR's pre-ringing; pyibs's 1 % window: the elliptic
    ring-down) and the two analysers' IRFs part."""
    ds, an = (_as_test(analyser_tests[m]) for m in ("delta_sigma", "analog"))
    fs = ds.fs
    # the FIR rings 29.5 samples before the contact at 102.4 kHz: 60 kept; a window
    # threshold of 1e-8 keeps the pre-ringing and the ring-down (both noise-free here)
    freq, h_ds = _h1(ds, 60, 1e-8)
    _, h_an = _h1(an, 60, 1e-8)
    _, cut_ds = _h1(ds, 0, 1e-8)  # the FIR's pre-ringing cut
    _, cut_an = _h1(an, 60, 0.01)  # the elliptic ring-down cut
    spec = np.abs(sfft.rfft(ds.forces, 4096, axis=-1)).sum(axis=0)
    band = (freq <= fs / 2.56) & (spec > 1e-2 * spec.max())
    # Tolerance: the records are exact to ROUTE of their peak; where the force spectrum
    # is within 40 dB of its peak that is ≤ ROUTE × (Σ of the window ≈ n/15) / (pulse
    # width ≈ 50 samples) × 100 ≈ 3e-4 of the FRF per record, 1e-3 for four (measured
    # 3.6e-4)
    agree = np.abs(h_ds / h_an - 1)[0, band]
    assert agree.max() < 1e-3
    for cut in (cut_ds, cut_an):
        assert np.abs(cut / h_an - 1)[0, band].max() > 10 * 1e-3


def test_analysers_differ_before_the_contact(analyser_tests):
    """The delta-sigma FIR's force record starts (FIR half-length) before the contact;
    the causal elliptic filter's record holds nothing before it."""
    for model, (imp, forces, _, cfg) in analyser_tests.items():
        taps, rate = fir_taps(cfg.fs)
        lead = (taps.size - 1) / 2 / rate  # the FIR's group delay, compensated
        for i in range(cfg.n_impacts):
            contact = int(np.floor(imp.start[i, 0] * cfg.fs))
            before = np.abs(forces[i, : contact + 1]).max() / np.abs(forces[i]).max()
            earlier = int(np.floor((imp.start[i, 0] - lead) * cfg.fs)) - 1
            if model == "delta_sigma":
                assert before > 1e3 * FORCE_ROUTE  # pre-ringing (measured 4e-5 to 7e-5)
            else:
                assert before < FORCE_ROUTE  # causal: only the route's error (6e-10)
            # and nothing at all earlier than the FIR's reach
            assert np.abs(forces[i, :earlier]).max() < FORCE_ROUTE * np.abs(forces[i]).max()


# -- hammer and vibrometer -----------------------------------------------------------------
def test_force_sensor_resonance():
    """Force records over the exact contact-pulse spectra: the tip mass on the sensor's
    crystal, a resonance at 22 kHz (steel tip)."""
    cfg = LabConfig(duration=0.05, n_impacts=3, fs=204800.0).without(*QUIET)
    scen = RodScenario("S1", 0.3, "aluminium", "steel", cfg)
    imp, forces, _ = _series(scen, "laser:1", seed=6)
    freq = sfft.rfftfreq(cfg.n_samples, 1 / cfg.fs)
    spec = imp.spectrum(2 * np.pi * freq)
    ratio = _line(forces, cfg.fs, 0.0) / spec  # the FIR is flat (1e-5) and zero-phase
    ok = np.abs(spec) > 1e-4 * np.abs(spec).max()
    band = (freq > 15e3) & (freq < 30e3)
    for r, keep in zip(ratio, ok, strict=True):
        m = band & keep
        phase = np.unwrap(np.angle(r[m]))
        k = np.flatnonzero(np.diff(np.sign(phase + np.pi / 2)))[0]
        fb, pb = freq[m][k : k + 2], phase[k : k + 2]
        crossing = fb[0] + (-np.pi / 2 - pb[0]) * (fb[1] - fb[0]) / (pb[1] - pb[0])
        # the data-sheet class of this hammer: ≥ 22 kHz with the steel tip; one 20 Hz bin
        assert abs(crossing - 22e3) < 20.0
        assert abs(np.abs(r[m][k]) * 2 * 0.05 - 1) < 0.05  # Q = 1/(2ζ) = 10


def test_laser_decoder_lowpass_phase():
    """Vibrometer records with and without the decoder's low-pass: the ratio's phase is
    the 2nd-order Butterworth's at 100 kHz (scipy's design)."""
    cfg = LabConfig(duration=0.05, n_impacts=2, fs=204800.0).without(*QUIET)
    velocity = {}
    for bw in (cfg.laser_bandwidth, None):
        scen = RodScenario(
            "S1", 0.3, "aluminium", "steel", dataclasses.replace(cfg, laser_bandwidth=bw)
        )
        velocity[bw] = _series(scen, "laser:1", seed=8)[2]["velocity"][:, 0]
    # from just before the impact (the FIR rings 29.5 samples ahead of it), so that
    # the window weighs the response, not the quiet pre-trigger
    start = cfg.n_pretrigger - 100
    velocity = {k: x[:, start:] for k, x in velocity.items()}
    n = cfg.n_samples - start
    sigma = 20 * cfg.fs / n
    a, b = (_line(velocity[k], cfg.fs, sigma) for k in (100e3, None))
    freq = sfft.rfftfreq(n, 1 / cfg.fs)
    num, den = signal.butter(2, 2 * np.pi * 100e3, analog=True)
    s = sigma + 2j * np.pi * freq
    design = np.polyval(num, s) / np.polyval(den, s)
    band = (freq > 100.0) & (freq <= cfg.antialias_passband)
    # the records' route error (ROUTE of the peak, summed under the window ≈ 1/σ) over
    # each spectrum, for both records
    g = 1 / sigma
    bound = (
        ROUTE
        * g
        * (np.abs(velocity[100e3]).max() / np.abs(a) + np.abs(velocity[None]).max() / np.abs(b))
    )
    good = band & (bound < 0.01)
    assert good.sum() > 0.5 * band.sum()
    assert np.all(np.abs(np.angle(a / b / design))[good] <= bound[good])
    # at 80 kHz the decoder alone shifts the phase by ≈ −70°, the sign of its delay
    assert np.angle(design[np.argmin(np.abs(freq - 80e3))]) < -1.0


def test_displacement_decoder_noise_is_white():
    """The vibrometer's displacement decoder: white resolution noise, no drift; the
    trapezoid of the sampled velocity (the former idealisation) drifts as a random walk."""
    cfg = LabConfig(duration=0.12, pretrigger=0.1, n_impacts=16)
    lag_short, lag_long = 16, 4096
    spread = {}
    for decoder in (True, False):
        c = dataclasses.replace(cfg, displacement_decoder=decoder)
        scen = RodScenario("S1", 0.3, "pom", "vinyl", c)
        d = _series(scen, "laser:1", seed=9)[2]["displacement"][:, 0, : c.n_pretrigger - 500]
        spread[decoder] = [
            np.mean((d[:, lag:] - d[:, :-lag]) ** 2) for lag in (lag_short, lag_long)
        ]
    # white: the structure function is flat at 2σ² (σ = 10 nm), whatever the lag
    short, long_ = spread[True]
    assert abs(short / (2 * cfg.laser_displacement_noise**2) - 1) < 0.1
    assert abs(long_ / short - 1) < 0.25
    # random walk: it grows in proportion to the lag, L σ_v² / (fs² mean|G|²) with σ_v
    # the velocity noise and |G| the analyser's noise shape
    short, long_ = spread[False]
    grid = ex._grid(cfg)
    g2 = grid.noise_gain**2
    mean_g2 = (g2[0] + 2 * g2[1:-1].sum() + g2[-1]) / grid.noise_fft
    expected = (
        lag_long * cfg.laser_velocity_noise**2 * (grid.noise_gain[0] ** 2 / mean_g2) / cfg.fs**2
    )
    # 16 records of 9 700 samples hold ≈ 16 × 9 700 / 4 096 independent lags of 4 096
    assert abs(long_ / expected - 1) < 0.5
    assert long_ / short > 50


def test_quantisation_records_are_multiples_of_the_lsb():
    """24-bit converters: every record is an integer number of its range's LSB."""
    cfg = LabConfig(duration=0.03, n_impacts=2)
    out = {}
    for bits in (24, None):
        scen = RodScenario(
            "S1", 0.3, "aluminium", "steel", dataclasses.replace(cfg, adc_bits=bits)
        )
        _, forces, laser = _series(scen, "laser:1", seed=10)
        _, _, acc = _series(scen, "accelerometers", seed=10)
        out[bits] = [
            (forces, cfg.force_range),
            (laser["velocity"], cfg.laser_velocity_range),
            (laser["displacement"], cfg.laser_displacement_range),
            (acc["acceleration"], cfg.accelerometer_range),
        ]
    for (x, limit), (raw, _) in zip(out[24], out[None], strict=True):
        steps = x / (2 * limit / 2.0**24)
        # one product and one quotient away from an integer: the formula's bound
        assert np.abs(steps - np.rint(steps)).max() <= formula_bound(2) * np.abs(steps).max()
        raw_steps = raw / (2 * limit / 2.0**24)
        assert np.abs(raw_steps - np.rint(raw_steps)).max() > 0.1  # without: not so
        assert np.abs(x - raw).max() <= limit / 2.0**24 * (1 + 1e-9)  # rounding, ≤ ½ LSB


# -- supports --------------------------------------------------------------------------
def _rigid_body_frequency(displacement: np.ndarray, fs: float, start: int) -> float:
    """Undamped rigid-body frequency in Hz from a displacement record's free decay:
    zero crossings give the damped period, successive extrema the decay (ζ)."""
    # a moving average over 1 ms removes the elastic vibration (≥ 1 kHz)
    k = round(1e-3 * fs)
    x = np.convolve(displacement[start:], np.ones(k) / k, mode="valid")
    sign = np.signbit(x)
    idx = np.flatnonzero(sign[1:] != sign[:-1])
    zeros = idx + x[idx] / (x[idx] - x[idx + 1])
    half = np.diff(zeros)  # half damped periods
    f_d = 1 / (2 * half.mean() / fs)
    peaks = [np.abs(x[int(a) : int(b)]).max() for a, b in itertools.pairwise(zeros)]
    delta = np.log(peaks[0] / peaks[1])  # the logarithmic decrement over half a period
    zeta = delta / np.hypot(np.pi, delta)
    return f_d / np.sqrt(1 - zeta**2)


@pytest.mark.parametrize("spread", [0.18, 0.0])
def test_foam_pieces_rigid_body_frequencies(spread):
    """S1, S2 and S0 lie on their own foam pieces: their rigid-body frequencies, measured
    from long records, differ by the drawn ratios within ±18 % of the foam law's 8.5 Hz;
    on one per-length foam they agree."""
    cfg = LabConfig(fs=25600.0, duration=0.45, n_impacts=1, foam_piece_spread=spread)
    exp = chain_experiment(
        "aluminium", "vinyl", (0.3, 0.6), seed=3, config=cfg, quantities=("displacement",)
    )
    measured = {}
    for name, series in exp.series.items():
        (rec,) = series["displacement"][0].responses[:, 0]
        measured[name] = _rigid_body_frequency(rec, cfg.fs, cfg.n_pretrigger + 64)
    law = 8.5  # the foam law's calibration point: the paper's 40 mm aluminium rods
    # Tolerance: the crossing times carry the elastic residue after the moving average
    # and the decrement's half-period estimate: 1 % (measured ≤ 0.3 %)
    for name, f in measured.items():
        assert abs(f / (law * exp.foam_ratios[name]) - 1) < 0.01, (name, f)
        assert abs(f / law - 1) <= spread + 0.01
    if spread:
        ratios = sorted(exp.foam_ratios.values())
        assert ratios[-1] - ratios[0] > 0.02  # the draw put the rods on different pieces
    else:
        assert max(measured.values()) / min(measured.values()) - 1 < 0.01


def _difference_bound(config: LabConfig, peak: float, records: int) -> float:
    """Round-off bound on a sum of ``records`` records of one route (the policy's
    ``c λ √n u κ``): the inverse FFT of ``n_fft`` bins, its error grown by the damped
    line's ``e^{σt}`` (at most ``e^{σ T_record}``), relative to the records' peak."""
    grid = ex._grid(config)
    growth = float(grid.up[-1])
    return roundoff_bound(growth, grid.n_fft, computations=records) * peak


def _bending_part(config: LabConfig, series: str, quantity: str) -> np.ndarray:
    """What bending adds to a series' records: the records minus the same draws with
    bending switched off (same seed: same impacts, geometry and sensor positions)."""
    scen = RodScenario("S1", 0.3, "aluminium", "steel", config)
    flat = dataclasses.replace(scen, config=dataclasses.replace(config, bending=False))
    _, _, with_b = _series(scen, series)
    _, _, without = _series(flat, series)
    return with_b[quantity] - without[quantity]


def test_off_centre_sensors_see_the_face_rotation_in_proportion_to_their_radius(roundoff):
    """A point at lateral position x on the end face moves by u − x·ψ: the bending part
    of a laser record (no cross-axis term) is linear in the sensor's radius and
    vanishes on the axis. Measured from the records of 12 mm and 6 mm radius."""
    base = LabConfig(duration=0.05, n_impacts=2).without(*QUIET)
    scen = RodScenario("S1", 0.3, "aluminium", "steel", base)
    peak = np.abs(_series(scen, "laser:1")[2]["velocity"]).max()
    parts = {
        r: _bending_part(dataclasses.replace(base, sensor_radius=r), "laser:1", "velocity")
        for r in (0.012, 0.006, 0.0)
    }
    scale = np.abs(parts[0.012]).max()
    assert scale > 1e-3 * peak  # bending is seen
    # the same draws and spectra: what differs is linear in the radius, to round-off
    # (full − 2 · half combines 6 records, the axis' part 2)
    linear = np.abs(parts[0.012] - 2 * parts[0.006]).max()
    roundoff.check(linear, _difference_bound(base, peak, 6), "linear in the radius")
    roundoff.check(np.abs(parts[0.0]).max(), _difference_bound(base, peak, 2), "none on the axis")


def test_cross_axis_sensitivity_reads_the_lateral_motion(roundoff):
    """An accelerometer on the axis (radius 0) reads bending only through its transverse
    sensitivity c·w: the bending part of its records is linear in the data sheet's bound
    on c and vanishes without it."""
    base = LabConfig(duration=0.05, n_impacts=2, sensor_radius=0.0).without(*QUIET)
    scen = RodScenario("S1", 0.3, "aluminium", "steel", base)
    peak = np.abs(_series(scen, "accelerometers")[2]["acceleration"]).max()
    parts = {
        c: _bending_part(dataclasses.replace(base, cross_axis=c), "accelerometers", "acceleration")
        for c in (0.05, 0.025, 0.0)
    }
    assert np.abs(parts[0.05]).max() > 1e-4 * peak  # the lateral motion is seen
    linear = np.abs(parts[0.05] - 2 * parts[0.025]).max()
    roundoff.check(linear, _difference_bound(base, peak, 6), "linear in the cross-axis bound")
    roundoff.check(np.abs(parts[0.0]).max(), _difference_bound(base, peak, 2), "none without it")
