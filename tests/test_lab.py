"""Tests of the virtual laboratory: truth from physics, statistics from the seed.

The structure and statistics of its records, the rod's physics seen in them, the hammer,
noise, ranges and the configuration's checks. Each effect of the measurement chain has
its signature test in ``test_lab_effects.py``; the continuum truth (exact receptances,
their coupling) is ``test_receptance.py``'s.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import integrate

from pyibs import ImpactTest
from pyibs.lab import (
    CONTACT_TIME_RANGES,
    EFFECTS,
    LabConfig,
    RodScenario,
    measure_rod,
    paper_experiment,
)
from pyibs.lab import experiment as ex
from pyibs.lab import hammer as hm
from pyibs.lab.acquisition import analyser_response

from tolerance import rel_err, roundoff_bound

#: Short records keep the tests fast; 50 ms hold the pre-trigger and a few wave returns.
SHORT = LabConfig(duration=0.05, n_impacts=3)
COMBOS = [(tip, mat) for tip in ("steel", "vinyl") for mat in ("aluminium", "pom")]


def _series(scen: RodScenario, series: str, seed: int = 0):
    return ex.simulate_series(scen, series, ex._series_rng(seed, scen, series))


# -- structure and determinism ----------------------------------------------------------
def test_measure_rod_structure():
    out = measure_rod("S2", 0.6, "pom", "steel", seed=3, config=SHORT)
    assert set(out) == {"displacement", "velocity", "acceleration"}
    n = SHORT.n_samples
    for q in ("displacement", "velocity"):
        tests = out[q]
        assert [t.outputs for t in tests] == [("S2:1",), ("S2:2",)]
        for t in tests:
            assert isinstance(t, ImpactTest)
            assert t.input == "S2:1" and t.quantity == q and t.fs == SHORT.fs
            assert t.forces.shape == (3, n) and t.responses.shape == (3, 1, n)
    (acc,) = out["acceleration"]
    assert acc.outputs == ("S2:1", "S2:2") and acc.responses.shape == (3, 2, n)
    # d and v of one laser series come from the same impacts
    for k in range(2):
        np.testing.assert_array_equal(out["displacement"][k].forces, out["velocity"][k].forces)
    assert not np.array_equal(out["velocity"][0].forces, out["velocity"][1].forces)


def test_records_are_raw_with_pretrigger():
    (acc,) = measure_rod("S1", 0.3, "aluminium", "vinyl", config=SHORT)["acceleration"]
    n_pre = SHORT.n_pretrigger
    for f in acc.forces:
        first = np.flatnonzero(f > SHORT.trigger_level)[0]
        assert abs(first - n_pre) <= 1  # the level trigger sits at the pre-trigger length
        assert np.abs(f[: n_pre - 200]).max() < 0.2  # only noise before the impact


def test_same_seed_same_records_different_seed_different():
    a = measure_rod("S1", 0.3, "aluminium", "steel", seed=7, config=SHORT)
    b = measure_rod("S1", 0.3, "aluminium", "steel", seed=7, config=SHORT)
    c = measure_rod("S1", 0.3, "aluminium", "steel", seed=8, config=SHORT)
    for q in a:
        for ta, tb, tc in zip(a[q], b[q], c[q], strict=True):
            np.testing.assert_array_equal(ta.forces, tb.forces)
            np.testing.assert_array_equal(ta.responses, tb.responses)
            assert not np.array_equal(ta.forces, tc.forces)
            assert not np.array_equal(ta.responses, tc.responses)


def test_series_reproducible_on_their_own():
    exp = paper_experiment("pom", "vinyl", seed=5, config=SHORT)
    assert set(exp.rods) == {"S1", "S2", "S0"}
    assert [exp.rods[k].length for k in ("S1", "S2", "S0")] == pytest.approx([0.3, 0.6, 0.9])
    ratio = exp.foam_ratios["S0"]  # the reference lies on its own foam pieces
    assert ratio != 1.0
    alone = measure_rod("S0", 0.9, "pom", "vinyl", seed=5, config=SHORT, foam_ratio=ratio)
    for q, tests in alone.items():
        for t_alone, t_exp in zip(tests, exp.series["S0"][q], strict=True):
            np.testing.assert_array_equal(t_alone.responses, t_exp.responses)
    assert exp.series["S0"]["velocity"][1].outputs == ("S0:2",)


# -- the rod's truth, seen in the records --------------------------------------------
@pytest.mark.parametrize("material", ["aluminium", "pom"])
def test_reference_first_eigenfrequency(material):
    """The 900 mm rod's measured FRF peaks within 1 % of c/(2ℓ).

    The accelerometers' 1.5 g lower it by 2m/M ≈ 1e-3 (POM 2e-3), POM's constant-Q
    modulus at 780 Hz by 0.24 %; the foam raises it by ≈ 1e-5.
    """
    cfg = LabConfig(duration=0.3, n_impacts=2)  # 3.3 Hz bins, zero-padded to 0.8 Hz
    scen = RodScenario("S0", 0.9, material, "vinyl", cfg)
    _, forces, resp = _series(scen, "accelerometers")
    f1 = scen.rod.f1
    n_fft = 4 * cfg.n_samples
    freq = np.fft.rfftfreq(n_fft, 1 / cfg.fs)
    spec_f = np.fft.rfft(forces, n_fft)
    spec_y = np.fft.rfft(resp["acceleration"][:, 0], n_fft)
    h1 = (np.conj(spec_f) * spec_y).sum(0) / (np.abs(spec_f) ** 2).sum(0)
    band = (freq > 0.5 * f1) & (freq < 1.5 * f1)
    peak = freq[band][np.argmax(np.abs(h1[band]))]
    assert abs(peak / f1 - 1) < 0.01


#: Impacts on the axis: no bending, the axial force is the contact force.
CENTRED = dict(angle_scatter=0.0, offset_scatter=0.0)


@pytest.mark.parametrize(("material", "tip"), [("aluminium", "steel"), ("pom", "vinyl")])
def test_rigid_body_velocity_is_impulse_over_mass(material, tip):
    """After the impact, the mean velocity over whole wave returns is I/m."""
    cfg = dataclasses.replace(SHORT, **CENTRED)
    scen = RodScenario("S0", 0.9, material, tip, cfg)
    rod = scen.rod
    for series in ("laser:1", "laser:2"):
        imp, forces, out = _series(scen, series)
        vel = out["velocity"]
        # the force sensor's resonance has unit static gain: the impulse is kept
        impulse = forces.sum(axis=1) / cfg.fs
        np.testing.assert_allclose(impulse, imp.impulse, rtol=1e-3)
        # the foam's rigid-body mode (ζ = η_f/2) starts to slow the rod down
        w_f = 2 * np.pi * cfg.foam_frequency(material)
        zeta = cfg.foam_loss_factor / 2
        sigma, w_d = zeta * w_f, w_f * np.sqrt(1 - zeta**2)
        for i in range(cfg.n_impacts):
            t_end = imp.start[i].max() + imp.duration[i].max() + 1e-4
            n0 = int(np.ceil(t_end * cfg.fs))
            n1 = n0 + round(2 * rod.t_return * cfg.fs)
            tau = np.arange(n0, n1) / cfg.fs - (imp.start[i, 0] + imp.duration[i, 0] / 2)
            rigid = np.exp(-sigma * tau) * (np.cos(w_d * tau) - sigma / w_d * np.sin(w_d * tau))
            expected = impulse[i] / rod.mass * rigid.mean()
            assert abs(vel[i, 0, n0:n1].mean() / expected - 1) < 0.02


@pytest.mark.parametrize(("material", "tip"), [("aluminium", "steel"), ("pom", "vinyl")])
def test_driving_point_velocity_is_force_over_impedance(material, tip):
    """Until the wave returns (2ℓ/c), the hammer end moves with v = F/(ρcA).

    The force sensor's and the decoder's own dynamics are off: the rod's impedance is
    compared here, the sensors in ``test_lab_effects.py``.
    """
    cfg = dataclasses.replace(SHORT.without("force_sensor", "laser_decoder"), **CENTRED)
    scen = RodScenario("S0", 0.9, material, tip, cfg)
    rod = scen.rod
    impedance = rod.material.rho * rod.material.c * rod.area
    imp, forces, out = _series(scen, "laser:1")
    vel = out["velocity"]
    for i in range(cfg.n_impacts):
        n0 = cfg.n_pretrigger - 100
        n1 = int((imp.start[i, 0] + 0.9 * rod.t_return) * cfg.fs)
        err = vel[i, 0, n0:n1] - forces[i, n0:n1] / impedance
        # POM's loss factor makes its impedance complex, Z √(1 + iη): a few per cent
        tol = 0.01 if material == "aluminium" else 0.03
        assert np.abs(err).max() < tol * np.abs(vel[i, 0, n0:n1]).max()


def test_periodisation_is_undone():
    """A 50 ms record equals the start of a 0.6 s record of the same impacts (no noise).

    Each is within 1e-6 of its peak of the band-limited response
    (``test_lab_effects.py::test_route_matches_the_imaginary_axis``): 2e-6 together.
    """
    short = dataclasses.replace(SHORT, n_impacts=2).without("noise", "quantisation")
    long_ = dataclasses.replace(short, duration=0.6)
    n = short.n_samples
    for material, series in (("aluminium", "accelerometers"), ("pom", "laser:2")):
        a = _series(RodScenario("S0", 0.9, material, "vinyl", short), series)
        b = _series(RodScenario("S0", 0.9, material, "vinyl", long_), series)
        np.testing.assert_array_equal(a[0].peak, b[0].peak)
        pairs = [(a[1], b[1][..., :n])] + [(a[2][q], b[2][q][..., :n]) for q in a[2]]
        for x, y in pairs:
            np.testing.assert_allclose(x, y, rtol=0, atol=2e-6 * np.abs(y).max())


# -- hammer --------------------------------------------------------------------------------
def test_pulse_spectrum_closed_form_matches_quadrature():
    peak, dur, start = 500.0, 0.4e-3, 1e-3
    w = 2 * np.pi * np.array([0.0, 1e3, 7.3e3, 40e3])
    got = hm.pulse_spectrum(w, [peak], [dur], [start])
    t = np.linspace(start, start + dur, 200001)
    f = hm.pulse(t, peak, dur, start)
    ref = [integrate.trapezoid(f * np.exp(-1j * wk * t), t) for wk in w]
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-9 * abs(ref[0]))


@pytest.mark.parametrize("analyser", ["delta_sigma", "analog"])
def test_windowed_force_spectra_equal_direct_evaluation(analyser):
    """The pulses filtered on an 80 ms window equal the filtered pulses on the whole
    period of a 0.3 s record, carried to the damped line alike.

    The window drops the band-limited pulse's tails beyond ±40 ms (its spectrum is cut at
    fs/2, 90–100 dB down) and the elliptic ring-down beyond it (its poles at the band
    edge ring longest): ≤ 1e-9 of the largest for the FIR, 1e-8 for the elliptic filter
    (measured 3e-9).
    """
    cfg = LabConfig(duration=0.3, analyser=analyser)
    scen = RodScenario("S1", 0.3, "aluminium", "steel", cfg)
    grid = ex._grid(cfg)
    assert grid.n_fft > ex._PULSE_WINDOW  # the windowed path
    imp = scen.draw_impacts(np.random.default_rng(1), 20)
    assert imp.double.any()
    fast = ex._force_spectra(imp, grid, analyser)
    gain = analyser_response(1j * grid.omega, cfg.fs, analyser)
    x = np.fft.irfft(imp.spectrum(grid.omega) * (gain * cfg.fs), n=grid.n_fft)
    direct = np.fft.rfft(x * grid.down, axis=-1)
    tol = {"delta_sigma": 1e-9, "analog": 1e-8}[analyser]
    np.testing.assert_allclose(fast, direct, rtol=0, atol=tol * np.abs(direct).max())


@pytest.mark.parametrize(("tip", "material"), COMBOS)
def test_contact_times_in_the_ranges(tip, material):
    lo, hi = CONTACT_TIME_RANGES[(tip, material)]
    for length in (0.3, 0.9):
        scen = RodScenario("S", length, material, tip)
        assert lo < scen.nominal_pulse()[1] < hi
        imp = scen.draw_impacts(np.random.default_rng(2), 1000)
        inside = (imp.duration[:, 0] > lo) & (imp.duration[:, 0] < hi)
        assert inside.mean() > 0.95


@pytest.mark.parametrize(("tip", "material"), [("steel", "aluminium"), ("vinyl", "pom")])
def test_recorded_pulse_width_is_the_contact_time(tip, material):
    scen = RodScenario("S1", 0.3, material, tip, SHORT)
    imp, forces, _ = _series(scen, "accelerometers")
    for i in np.flatnonzero(~imp.double):
        above = np.flatnonzero(forces[i] > 0.05 * forces[i].max())
        width = (above[-1] - above[0] + 1) / SHORT.fs
        # sin^1.5 exceeds 5 % of its peak for 91.2 % of its support; the width is
        # counted in samples (± 1: 7 % of the 15 samples of steel on aluminium) and the
        # force sensor's resonance and the FIR round the pulse's edges (≈ 2 %)
        expected = 0.912 * imp.duration[i, 0]
        assert abs(width / expected - 1) < 1 / (expected * SHORT.fs) + 0.03


def _count_doubles(forces: np.ndarray, fs: float) -> int:
    """Records with two contacts: runs above 2 % of the peak more than 0.2 ms apart
    (the drawn gaps are ≥ 0.3 ms; the force sensor's 22 kHz ring-down, 45 µs per
    period, crosses the level in bursts that this merges)."""
    gap = round(0.2e-3 * fs)
    count = 0
    for f in forces:
        above = np.flatnonzero(f > 0.02 * f.max())
        count += bool(np.any(np.diff(above) > gap))
    return count


def test_double_impact_rates():
    n = 200
    cfg = LabConfig(duration=0.045, n_impacts=n)
    counts = {}
    for tip in ("steel", "vinyl"):
        scen = RodScenario("S0", 0.9, "aluminium", tip, cfg)
        imp, forces, _ = _series(scen, "laser:1", seed=11)
        # every drawn double impact shows as two contacts in the record
        assert _count_doubles(forces, cfg.fs) == imp.double.sum()
        rate = cfg.double_impact_rate(tip)
        sd = np.sqrt(rate * (1 - rate) / n)
        assert abs(imp.double.mean() - rate) < 4 * sd
        counts[tip] = imp.double.sum()
    assert counts["steel"] > counts["vinyl"]


# -- sensors -------------------------------------------------------------------------------
def test_noise_levels_in_the_pretrigger():
    cfg = LabConfig(duration=0.1, pretrigger=0.045, n_impacts=4)
    out = measure_rod("S1", 0.3, "pom", "vinyl", seed=2, config=cfg)
    quiet = slice(0, cfg.n_pretrigger - 500)  # clear of the filter's pre-ringing
    checks = [
        (out["velocity"][0].forces, cfg.force_noise),
        (out["velocity"][0].responses, cfg.laser_velocity_noise),
        (out["velocity"][1].responses, cfg.laser_velocity_noise),
        (out["displacement"][0].responses, cfg.laser_displacement_noise),
        (out["acceleration"][0].responses, cfg.accelerometer_noise),
    ]
    for records, rms in checks:
        assert abs(records[..., quiet].std() / rms - 1) < 0.05


@pytest.mark.parametrize("analyser", ["delta_sigma", "analog"])
def test_noise_is_band_limited_by_the_antialias_filter(analyser):
    cfg = LabConfig(duration=0.2, n_impacts=2, analyser=analyser)
    (acc,) = measure_rod("S1", 0.3, "aluminium", "vinyl", config=cfg)["acceleration"]
    noise = acc.responses[..., : cfg.n_pretrigger - 500]
    noise = noise * np.hanning(noise.shape[-1])  # against the leakage of a rectangle
    power = (np.abs(np.fft.rfft(noise, axis=-1)) ** 2).mean(axis=(0, 1))
    freq = np.fft.rfftfreq(noise.shape[-1], 1 / cfg.fs)
    assert power[freq > 0.49 * cfg.fs].mean() < 1e-3 * power[freq < 0.35 * cfg.fs].mean()


def test_clipping_at_the_range_limit():
    cfg = dataclasses.replace(
        SHORT, accelerometer_range=50.0, laser_velocity_range=0.02, force_range=300.0
    )
    out = measure_rod("S1", 0.3, "aluminium", "steel", config=cfg)
    for records, limit in (
        (out["acceleration"][0].responses, 50.0),
        (out["velocity"][0].responses, 0.02),
        (out["velocity"][0].forces, 300.0),
    ):
        assert np.abs(records).max() == limit
        assert (np.abs(records) == limit).sum() > 3


def test_trapezoid_displacement_is_the_integral_of_the_velocity(roundoff):
    """Without the displacement decoder, displacement is the trapezoid of the velocity
    record (the former idealisation; ``test_lab_effects.py`` shows its drift)."""
    cfg = dataclasses.replace(SHORT, displacement_decoder=False)
    out = measure_rod("S0", 0.9, "aluminium", "steel", seed=4, config=cfg)
    for d, v in zip(out["displacement"], out["velocity"], strict=True):
        ref = integrate.cumulative_trapezoid(v.responses, dx=1 / v.fs, axis=-1, initial=0)
        # two running sums of the same trapezoids: κ = Σ |terms| / |sum| (they cancel)
        terms = np.cumsum(np.abs(v.responses), axis=-1) / v.fs
        for i in range(d.responses.shape[0]):
            kappa = terms[i].max() / np.abs(ref[i]).max()
            bound = roundoff_bound(kappa, v.n_samples, computations=2)
            roundoff.check(rel_err(d.responses[i], ref[i]), bound, f"impact {i}")
        assert d.units["response"] == "m"


# -- validation ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("fs", -1.0),
        ("n_impacts", 0),
        ("double_impact_rate_steel", 1.5),
        ("force_noise", -1.0),
        ("duration", 0.025),
        ("analyser", "sigma_delta"),
        ("adc_bits", 4),
        ("law", "hysteretic"),
        ("foam_piece_spread", 1.0),
        ("cross_axis", 1.0),
        ("loss_factor", -0.1),
        ("laser_filter_order", 0),
        ("force_sensor_resonance", -1.0),
        ("bending", "yes"),
        ("rebound_ratio", (0.3, 0.1)),
    ],
)
def test_config_rejects_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        LabConfig(**{field: value})


def test_without_switches_each_effect_off():
    cfg = LabConfig()
    ideal = cfg.without(*EFFECTS)
    for name, (_, settings) in EFFECTS.items():
        alone = cfg.without(name)
        for key, value in settings.items():
            assert getattr(alone, key) == value == getattr(ideal, key)
            assert getattr(cfg, key) != value  # on by default
    with pytest.raises(ValueError, match="effect"):
        cfg.without("gravity")


def test_scenario_rejects_unknown_names():
    with pytest.raises(ValueError, match="material"):
        RodScenario("S1", 0.3, "wood", "steel")
    with pytest.raises(ValueError, match="tip"):
        measure_rod("S1", 0.3, "pom", "rubber", config=SHORT)
    with pytest.raises(ValueError, match="seed"):
        measure_rod("S1", 0.3, "pom", "steel", seed=-1, config=SHORT)
    with pytest.raises(ValueError, match="series"):
        ex.simulate_series(RodScenario("S1", 0.3, "pom", "steel"), "laser:3", None)
    with pytest.raises(ValueError, match="quantity"):
        measure_rod("S1", 0.3, "pom", "steel", config=SHORT, quantities=("strain",))
