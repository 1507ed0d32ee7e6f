"""Tests of the virtual laboratory: truth from physics, statistics from the seed."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy import integrate

from pyibs.lab import (
    CONTACT_TIME_RANGES,
    LabConfig,
    RodScenario,
    measure_rod,
    paper_experiment,
)
from pyibs.lab import experiment as ex
from pyibs.lab import hammer as hm
from pyibs.lab.acquisition import second_order
from pyibs.lab.rod import rod_receptance
from pyibs.signals import ImpactTest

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
    assert [exp.rods[k].length for k in ("S1", "S2", "S0")] == [0.3, 0.6, 0.9]
    alone = measure_rod("S0", 0.9, "pom", "vinyl", seed=5, config=SHORT)
    for q, tests in alone.items():
        for t_alone, t_exp in zip(tests, exp.series["S0"][q], strict=True):
            np.testing.assert_array_equal(t_alone.responses, t_exp.responses)
    assert exp.series["S0"]["velocity"][1].outputs == ("S0:2",)


# -- the rod's truth ---------------------------------------------------------------------
@pytest.mark.parametrize("material", ["aluminium", "pom"])
def test_reference_first_eigenfrequency(material):
    """The 900 mm rod's measured FRF peaks within 1 % of c/(2ℓ) (foam shift ≈ 1e-5)."""
    cfg = LabConfig(n_impacts=2)  # full 1.2 s records: 0.83 Hz resolution
    scen = RodScenario("S0", 0.9, material, "vinyl", cfg)
    _, forces, resp = _series(scen, "accelerometers")
    f1 = scen.rod.f1
    freq = np.fft.rfftfreq(cfg.n_samples, 1 / cfg.fs)
    spec_f = np.fft.rfft(forces)
    h1 = (np.conj(spec_f) * np.fft.rfft(resp[:, 0])).sum(0) / (np.abs(spec_f) ** 2).sum(0)
    band = (freq > 0.5 * f1) & (freq < 1.5 * f1)
    peak = freq[band][np.argmax(np.abs(h1[band]))]
    assert abs(peak / f1 - 1) < 0.01


def test_receptance_mass_line_and_first_mode():
    """Between foam and first mode the rod is a free mass: H ≈ −1/(mω²) at both ends."""
    scen = RodScenario("S0", 0.9, "aluminium", "steel")
    modes = scen.modes()
    assert abs(modes.frequencies[1] / scen.rod.f1 - 1) < 1e-4
    assert modes.frequencies[-1] >= 1.4 * scen.config.fs
    w = 2 * np.pi * np.array([200.0])
    h = rod_receptance(modes, w)
    m = scen.rod.mass
    # the elastic modes add the static flexibility ±Σ 2/(m ω_n²) ≈ ℓ/(3EA), ℓ/(6EA)
    ea = scen.rod.material.E * scen.rod.area
    expected = -1 / (m * w**2) + np.array([[0.9 / (3 * ea)], [-0.9 / (6 * ea)]])
    np.testing.assert_allclose(h.real, expected, rtol=2e-3)


@pytest.mark.parametrize(("material", "tip"), [("aluminium", "steel"), ("pom", "vinyl")])
def test_rigid_body_velocity_is_impulse_over_mass(material, tip):
    """After the impact, the mean velocity over whole wave returns is I cosθ/m."""
    cfg = dataclasses.replace(SHORT, angle_scatter=0.0, location_scatter=0.0)
    scen = RodScenario("S0", 0.9, material, tip, cfg)
    rod = scen.rod
    for series in ("laser:1", "laser:2"):
        imp, forces, vel = _series(scen, series)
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
    """Until the wave returns (2ℓ/c), the hammer end moves with v = F/(ρcA)."""
    cfg = dataclasses.replace(SHORT, angle_scatter=0.0, location_scatter=0.0)
    scen = RodScenario("S0", 0.9, material, tip, cfg)
    rod = scen.rod
    impedance = rod.material.rho * rod.material.c * rod.area
    imp, forces, vel = _series(scen, "laser:1")
    for i in range(cfg.n_impacts):
        n0 = cfg.n_pretrigger - 100
        n1 = int((imp.start[i, 0] + 0.9 * rod.t_return) * cfg.fs)
        err = vel[i, 0, n0:n1] - forces[i, n0:n1] / impedance
        # POM's loss factor makes its impedance complex, Z √(1 + iη): a few per cent
        tol = 0.01 if material == "aluminium" else 0.03
        assert np.abs(err).max() < tol * np.abs(vel[i, 0, n0:n1]).max()


def test_periodisation_is_undone():
    """A 50 ms record equals the start of a 0.6 s record of the same impacts (no noise)."""
    quiet = dict(force_noise=0.0, laser_velocity_noise=0.0, accelerometer_noise=0.0)
    short = dataclasses.replace(SHORT, n_impacts=2, **quiet)
    long_ = dataclasses.replace(short, duration=0.6)
    for material, series in (("aluminium", "accelerometers"), ("pom", "laser:2")):
        a = _series(RodScenario("S0", 0.9, material, "vinyl", short), series)
        b = _series(RodScenario("S0", 0.9, material, "vinyl", long_), series)
        n = short.n_samples
        np.testing.assert_array_equal(a[0].peak, b[0].peak)
        for x, y in ((a[1], b[1][..., :n]), (a[2], b[2][..., :n])):
            np.testing.assert_allclose(x, y, atol=2e-5 * np.abs(y).max())


# -- hammer --------------------------------------------------------------------------------
def test_pulse_spectrum_closed_form_matches_quadrature():
    peak, dur, start = 500.0, 0.4e-3, 1e-3
    w = 2 * np.pi * np.array([0.0, 1e3, 7.3e3, 40e3])
    got = hm.pulse_spectrum(w, [peak], [dur], [start])
    t = np.linspace(start, start + dur, 200001)
    f = hm.pulse(t, peak, dur, start)
    ref = [integrate.trapezoid(f * np.exp(-1j * wk * t), t) for wk in w]
    np.testing.assert_allclose(got, ref, rtol=1e-6, atol=1e-9 * abs(ref[0]))


def test_windowed_force_spectra_equal_direct_evaluation():
    scen = RodScenario("S1", 0.3, "aluminium", "steel", LabConfig(duration=0.3))
    grid = ex._grid(scen.config)
    imp = scen.draw_impacts(np.random.default_rng(1), 20)
    assert imp.double.any()
    fast = ex._force_spectra(imp, grid, scen.config.antialias_passband)
    direct = imp.spectrum(grid.omega) * (grid.gain * grid.fs)
    np.testing.assert_allclose(fast, direct, atol=1e-6 * np.abs(direct).max())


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
        # sin^1.5 exceeds 5 % of its peak for 91.2 % of its support
        assert abs(width / (0.912 * imp.duration[i, 0]) - 1) < 0.08


def _count_doubles(forces: np.ndarray) -> int:
    count = 0
    for f in forces:
        above = f > 0.02 * f.max()
        starts = np.flatnonzero(np.diff(above.astype(int)) == 1)
        count += starts.size > 1
    return count


def test_double_impact_rates():
    n = 200
    cfg = LabConfig(duration=0.045, n_impacts=n)
    counts = {}
    for tip in ("steel", "vinyl"):
        scen = RodScenario("S0", 0.9, "aluminium", tip, cfg)
        imp, forces, _ = _series(scen, "laser:1", seed=11)
        # every drawn double impact shows as two contacts in the record
        assert _count_doubles(forces) == imp.double.sum()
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
        (out["acceleration"][0].responses, cfg.accelerometer_noise),
    ]
    for records, rms in checks:
        assert abs(records[..., quiet].std() / rms - 1) < 0.05


def test_noise_is_band_limited_by_the_antialias_filter():
    cfg = LabConfig(duration=0.2, n_impacts=2)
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


def test_laser_displacement_is_the_integral_of_the_velocity(roundoff):
    out = measure_rod("S0", 0.9, "aluminium", "steel", seed=4, config=SHORT)
    for d, v in zip(out["displacement"], out["velocity"], strict=True):
        ref = integrate.cumulative_trapezoid(v.responses, dx=1 / v.fs, axis=-1, initial=0)
        # two running sums of the same trapezoids: κ = Σ |terms| / |sum| (they cancel)
        terms = np.cumsum(np.abs(v.responses), axis=-1) / v.fs
        for i in range(d.responses.shape[0]):
            kappa = terms[i].max() / np.abs(ref[i]).max()
            bound = roundoff_bound(kappa, v.n_samples, computations=2)
            roundoff.check(rel_err(d.responses[i], ref[i]), bound, f"impact {i}")
        assert d.units["response"] == "m"


def test_gain_scatter_is_small_and_present():
    """Velocity per impulse right after the impact scatters by the gain (≈ 0.5 %)."""
    cfg = dataclasses.replace(SHORT, n_impacts=40)
    scen = RodScenario("S0", 0.9, "aluminium", "vinyl", cfg)
    imp, forces, vel = _series(scen, "laser:1")
    n0 = int(np.ceil((imp.start + imp.duration).max() * cfg.fs)) + 10
    n1 = n0 + round(4 * scen.rod.t_return * cfg.fs)
    ratio = vel[:, 0, n0:n1].mean(axis=1) / forces.sum(axis=1)
    spread = ratio.std() / ratio.mean()
    assert 1e-3 < spread < 0.02
    quiet = dataclasses.replace(cfg, angle_scatter=0.0, location_scatter=0.0)
    imp, forces, vel = _series(RodScenario("S0", 0.9, "aluminium", "vinyl", quiet), "laser:1")
    ratio = vel[:, 0, n0:n1].mean(axis=1) / forces.sum(axis=1)
    assert ratio.std() / ratio.mean() < spread / 3


# -- validation ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("fs", -1.0),
        ("n_impacts", 0),
        ("double_impact_rate_steel", 1.5),
        ("force_noise", -1.0),
        ("duration", 0.025),
        ("antialias_ratio", 0.6),
    ],
)
def test_config_rejects_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        LabConfig(**{field: value})


def test_scenario_rejects_unknown_names():
    with pytest.raises(ValueError, match="material"):
        RodScenario("S1", 0.3, "steel", "steel")
    with pytest.raises(ValueError, match="tip"):
        measure_rod("S1", 0.3, "pom", "rubber", config=SHORT)
    with pytest.raises(ValueError, match="seed"):
        measure_rod("S1", 0.3, "pom", "steel", seed=-1, config=SHORT)
    with pytest.raises(ValueError, match="series"):
        ex.simulate_series(RodScenario("S1", 0.3, "pom", "steel"), "laser:3", None)


def test_receptance_far_modes_interpolated_exactly():
    scen = RodScenario("S0", 0.9, "pom", "steel", LabConfig(duration=0.3))
    grid = ex._grid(scen.config)
    modes = scen.modes()
    exact = rod_receptance(modes, grid.omega)
    fast = rod_receptance(modes, grid.omega, smooth_above=0.0)
    np.testing.assert_allclose(fast, exact, rtol=1e-8, atol=1e-8 * np.abs(exact[:, -1]).max())


def test_double_precision_agrees_with_single():
    quiet = dict(force_noise=0.0, laser_velocity_noise=0.0, accelerometer_noise=0.0)
    single = dataclasses.replace(SHORT, **quiet)
    double = dataclasses.replace(single, precision="double")
    a = measure_rod("S1", 0.3, "pom", "steel", config=single)["acceleration"][0]
    b = measure_rod("S1", 0.3, "pom", "steel", config=double)["acceleration"][0]
    np.testing.assert_allclose(a.responses, b.responses, atol=1e-5 * np.abs(b.responses).max())
    assert not np.array_equal(a.responses, b.responses)


def test_sensor_dynamics_filter_the_responses_only():
    """With sensor dynamics, measured FRF / ideal FRF = the sensor's second-order transfer.

    POM on a heavily damped foam (ζ = 0.9), 0.3 s records: every mode has decayed by
    the record's end, so the record's spectrum is the response's spectrum.
    """
    quiet = dict(force_noise=0.0, accelerometer_noise=0.0, laser_velocity_noise=0.0)
    ideal = LabConfig(duration=0.3, n_impacts=1, precision="double", foam_loss_factor=1.8, **quiet)
    with_res = dataclasses.replace(ideal, accelerometer_resonance=30e3, laser_bandwidth=20e3)
    for series, f_r, zeta in (("accelerometers", 30e3, 0.03), ("laser:1", 20e3, 0.5**0.5)):
        _, fa, ya = _series(RodScenario("S1", 0.3, "pom", "steel", ideal), series)
        _, fb, yb = _series(RodScenario("S1", 0.3, "pom", "steel", with_res), series)
        np.testing.assert_array_equal(fa, fb)  # the force sensor is unaffected
        freq = np.fft.rfftfreq(ideal.n_samples, 1 / ideal.fs)
        spec_a, spec_b = np.fft.rfft(ya[0, 0]), np.fft.rfft(yb[0, 0])
        # away from the nulls of the pulse spectrum, where the ratio is undefined
        band = (freq > 2e3) & (freq < 35e3) & (np.abs(spec_a) > 1e-3 * np.abs(spec_a).max())
        expected = second_order(2 * np.pi * freq[band], f_r, zeta)
        np.testing.assert_allclose(spec_b[band] / spec_a[band], expected, rtol=0.01)
