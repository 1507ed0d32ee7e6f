"""Why time-domain IBS fails for accelerations where it works for velocities.

In the study, couplings of accelerations predict few of the driving-point peaks of the
assembled rod S0 that velocity couplings of the same rods predict. This script separates
three possible causes, for one material and tip (aluminium, steel), in two parts.

(a) Noise and estimation. The virtual laboratory is made noise-free: no force, laser or
    accelerometer noise, no scatter of hammer angle or location, no double impacts, double
    precision. S1 and S2 are estimated with time-domain IRFs at full bandwidth and coupled
    by IBS, for velocities and accelerations, with the paper's index convention (delay 1)
    and the instantaneous one (delay 0); the prediction at S1:1 is scored against the
    measured S0:1 (correct peaks out of the reference's, relative RMS error) and the
    stability check reports the growth of the interface kernel's reciprocal series
    (``max |X| / |X[0]|``; 1 is benign). If accelerations still fail where velocities
    succeed, measurement noise is not the cause.

(b) The laboratory itself. The rods' exact receptances (the modal truth the laboratory
    samples from) are coupled in the frequency domain by LM-FBS,
    ``Y_c = Y − Y Bᵀ (B Y Bᵀ)⁻¹ B Y`` at one rigid interface S1:2 = S2:1, and the coupled
    driving-point velocity and acceleration under a smooth force pulse are compared with
    those of S0's own receptance over the study's window. A small error means that S1 and
    S2 as the laboratory simulates them do assemble into its S0, so the reference is a
    fair target. The laboratory gives each rod viscous modal damping fitted to the loss
    factor at that rod's own resonances, which is not a material law, so coupled parts
    need not carry S0's damping: the ratio of the coupled to S0's peak receptance at S0's
    first elastic resonance shows by how much. For a lightly damped material (aluminium)
    damping has little time to act within the short study window; for a lossy one (POM,
    printed alongside) it does.

(c) The cure, measured on the same noise-free records: every acceleration record kept
    from the impulse's onset (0.2 ms before the trigger — at the 5 % trigger a driving
    point's acceleration, following df/dt, is already near half its peak, while the IRF
    assumes rest at the first sample), and the accelerations identified and coupled as
    their exact band-limited integral, the prediction differentiated back
    (:mod:`pyibs.quantities`), as the study's variants "auto-stability+onset" and
    "auto-stability+onset+integrated" do.

Where (a) fails for accelerations on noise-free data and (b) holds, what is left is how
the records are turned into IRFs, and (c) separates two causes. The record cut at the
trigger is not at rest in acceleration. And until the first reflection returns, a rod's
driving-point mobility is ``1 / Z`` (Z = ρcA, its wave impedance): a delta in time, which
band-limited and sampled is a single sample at t = 0; its accelerance ``iω / Z`` is the
derivative of that delta, which band-limited and sampled has tails on both sides of
t = 0: it is not causal, and a one-sided IRF (with either index convention) cannot carry
it, while its integral, the velocity, can.

Run: ``python examples/acceleration_limit.py`` (``--quick`` for short records).
"""

from __future__ import annotations

import sys

import numpy as np
from rich.console import Console
from rich.table import Table

from pyibs import metrics, study
from pyibs.lab import (
    EFFECTS,
    PAPER_RODS,
    LabConfig,
    RodScenario,
    paper_experiment,
    receptance,
)
from pyibs.lab.config import WINDOWS

MATERIAL, TIP = "aluminium", "steel"
QUANTITIES = ("velocity", "acceleration")
DELAYS = (1, 0)
#: Duration in s of the smooth (sin^1.5) force pulse of part (b), near a steel tip's
#: contact time on these rods.
PULSE_DURATION = 0.5e-3
#: Start of the pulse in s (the comparison window begins here).
PULSE_START = 1e-3
#: FFT length of part (b) at the laboratory's sampling rate (1.28 s at 102.4 kHz): long
#: enough that the ring-down of aluminium's lightly damped modes wrapping around the
#: period does not enter the comparison window (shorter grids inflate its error).
N_FFT = 2**17


def noise_free(**kw) -> LabConfig:
    """The idealised laboratory: every effect of the measurement chain (noise included),
    impact scatter and double impact switched off."""
    ideal = LabConfig(
        angle_scatter=0.0,
        offset_scatter=0.0,
        double_impact_rate_steel=0.0,
        double_impact_rate_plastic=0.0,
        double_impact_rate_vinyl=0.0,
        **kw,
    )
    return ideal.without(*EFFECTS)


# --------------------------------------------------------------------------- (a) IBS
#: The cure, as the study's variants (full bandwidth here: no other factor is offered):
#: records kept from the impulse's onset, and accelerations coupled in their exact integral.
CURES = ("auto-stability+onset", "auto-stability+onset+integrated")


def ibs_cases(config: LabConfig, seed: int = 0) -> dict:
    """Time-domain IBS at full bandwidth per quantity × delay, as the paper processes the
    records and with each cure → ``{(q, delay): CaseResult}`` and
    ``{(q, delay, cure): CaseResult}``."""
    exp = paper_experiment(MATERIAL, TIP, seed=seed, config=config)
    grid = study.StudyConfig(
        materials=(MATERIAL,),
        tips=(TIP,),
        quantities=QUANTITIES,
        domains=("time",),
        delays=DELAYS,
        bandwidths=(),
        factors={MATERIAL: ()},
        average_materials=(),
        variants=CURES,
    )
    result = study.run_study({(MATERIAL, TIP): exp}, grid)
    plain = {(r.case.quantity, r.case.delay): r for r in result.results if not r.case.extended}
    cured = {(r.case.quantity, r.case.delay, r.case.variant): r
             for r in result.results if r.case.extended}  # fmt: skip
    return plain, cured


# ------------------------------------------------------------------- (b) exact coupling
def rod_matrix(name: str, material: str, config: LabConfig, omega: np.ndarray) -> np.ndarray:
    """A rod's exact 2×2 end receptance in m/N, shape (n_freq, 2, 2), on the per-length
    foam (no foam pieces: the parts then couple exactly into S0)."""
    scen = RodScenario(name, PAPER_RODS[name], material, TIP, config)
    return receptance(scen.rod, omega, config=scen.receptance_config())


def lm_fbs(y1: np.ndarray, y2: np.ndarray) -> np.ndarray:
    """S1 and S2 coupled rigidly at S1:2 = S2:1 by LM-FBS; shape (n_freq, 4, 4).

    DOF order S1:1, S1:2, S2:1, S2:2; ``Y_c = Y − Y Bᵀ (B Y Bᵀ)⁻¹ B Y``.
    """
    y = np.zeros((y1.shape[0], 4, 4), complex)
    y[:, :2, :2], y[:, 2:, 2:] = y1, y2
    b = np.array([[0.0, 1.0, -1.0, 0.0]])
    yb = y @ b.T  # (n_freq, 4, 1)
    return y - yb @ np.linalg.solve(b @ yb, b @ y)


def pulse(t: np.ndarray) -> np.ndarray:
    """A smooth half-sine^1.5 force pulse of unit peak (N) from PULSE_START."""
    s = (t - PULSE_START) / PULSE_DURATION
    return np.where((s >= 0) & (s <= 1), np.sin(np.pi * np.clip(s, 0, 1)) ** 1.5, 0.0)


def exact_coupling_errors(material: str, config: LabConfig) -> dict[str, float]:
    """Relative RMS error of the LM-FBS driving point against S0's, per quantity."""
    fs = config.fs
    t = np.arange(N_FFT) / fs
    omega = 2 * np.pi * np.fft.rfftfreq(N_FFT, 1 / fs)[1:]  # DC: zero velocity and accel.
    y0 = rod_matrix("S0", material, config, omega)[:, 0, 0]
    yc = lm_fbs(*(rod_matrix(r, material, config, omega) for r in ("S1", "S2")))[:, 0, 0]
    force = np.fft.rfft(pulse(t))[1:]
    window = (t >= PULSE_START) & (t < PULSE_START + WINDOWS[material])
    out = {}
    for power, q in ((1, "velocity"), (2, "acceleration")):
        ref, cpl = (
            np.fft.irfft(np.r_[0, h * (1j * omega) ** power * force], N_FFT)[window]
            for h in (y0, yc)
        )
        out[q] = metrics.rms_error(cpl, ref)
    return out


def first_peak_ratio(material: str, config: LabConfig) -> tuple[float, float]:
    """S0's first elastic resonance in Hz and the coupled / S0 peak receptance there.

    Peaks are taken on a fine grid ±3 % around the resonance (the coupled one lies there).
    """
    rod = RodScenario("S0", PAPER_RODS["S0"], material, TIP, config).rod
    w1 = np.pi * rod.material.c / rod.length  # c/(2ℓ), in rad/s
    omega = np.linspace(0.97 * w1, 1.03 * w1, 4001)
    y0 = rod_matrix("S0", material, config, omega)[:, 0, 0]
    yc = lm_fbs(*(rod_matrix(r, material, config, omega) for r in ("S1", "S2")))[:, 0, 0]
    w_peak = omega[np.argmax(np.abs(y0))]
    return w_peak / (2 * np.pi), float(np.abs(yc).max() / np.abs(y0).max())


# ------------------------------------------------------------------------------ main
def main(argv=None) -> dict:
    quick = "--quick" in (sys.argv[1:] if argv is None else argv)
    config = noise_free(duration=0.1, n_impacts=4) if quick else noise_free()
    console = Console()

    ibs, cured = ibs_cases(config)
    table = Table(
        title=f"(a) idealised laboratory, {MATERIAL} × {TIP}: time-domain IBS at full "
        "bandwidth, S1:1 vs S0:1",
        caption="growth: max |X| / |X[0]| of the reciprocal series of the interface "
        "kernel (stability check; 1 is benign)",
    )
    for col in ("quantity", "delay", "correct peaks", "outcome", "rms error", "growth"):
        table.add_column(col, justify="left" if col in ("quantity", "outcome") else "right")
    for (q, d), r in ibs.items():
        s = r.score
        growth = r.info.get("stability_growth")
        table.add_row(q, str(d), f"{s.peaks} / {s.n_reference_peaks}", s.outcome,
                      f"{r.errors['error_rms']:.3f}",
                      "—" if growth is None else f"{growth:.3g}")  # fmt: skip
    console.print(table)

    materials = ("aluminium", "pom")
    fbs = {mat: exact_coupling_errors(mat, config) for mat in materials}
    peaks = {mat: first_peak_ratio(mat, config) for mat in materials}
    table = Table(
        title="(b) exact receptances: LM-FBS of S1 + S2 vs S0, driving point",
        caption="velocity, acceleration: relative rms error of the coupled time response "
        "to a smooth force pulse over the study window; peak ratio: max |Y_c| / max |Y_S0| "
        "around S0's first elastic resonance f1",
    )
    for col in ("material", "window", *QUANTITIES, "S0 f1", "peak ratio"):
        table.add_column(col, justify="left" if col == "material" else "right")
    for mat in materials:
        f1, ratio = peaks[mat]
        errors = (f"{fbs[mat][q]:.2e}" for q in QUANTITIES)
        table.add_row(mat, f"{WINDOWS[mat] * 1e3:g} ms", *errors, f"{f1:.0f} Hz",
                      f"{ratio:.3f}")  # fmt: skip
    console.print(table)
    table = Table(
        title="(c) the cure on the same records: onset kept, accelerations integrated",
        caption="onset: records start 0.2 ms before the trigger (accelerations); "
        "integrated: accelerations identified and coupled as their exact integral, the "
        "prediction differentiated back (pyibs.quantities)",
    )
    for col in ("quantity", "delay", "variant", "correct peaks", "rms error"):
        table.add_column(col, justify="left" if col in ("quantity", "variant") else "right")
    for (q, d, var), r in cured.items():
        if q == "acceleration":
            table.add_row(q, str(d), var.removeprefix("auto-stability+"),
                          f"{r.score.peaks} / {r.score.n_reference_peaks}",
                          f"{r.errors['error_rms']:.3f}")  # fmt: skip
    console.print(table)

    return {"ibs": ibs, "cured": cured, "fbs": fbs, "peak_ratio": peaks}


if __name__ == "__main__":
    main()
