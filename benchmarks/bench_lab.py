"""Benchmark of the virtual laboratory: ``paper_experiment`` per material × tip.

Each call simulates the paper's three rods (S1, S2, S0) with three series of 20 impacts
(laser at end 1, laser at end 2, accelerometers at both ends) of 1.2 s at 102.4 kHz:
180 impacts, 540 recorded channels of 122 880 samples (the laser series record
velocity and displacement). The table gives the wall and
CPU time of each call (best of ``--repeat``), and the peak traced memory (tracemalloc)
of one call. A second table compares, side by side, the two exact routes to the
filtered force spectrum on the record's grid for one series of 20 impacts: the closed
form on every bin, and the closed form on a short window around the impact followed
by one FFT (what the laboratory uses), both on the damped frequency line of
:mod:`pyibs.lab.experiment`, with their largest relative difference.
Run: ``python benchmarks/bench_lab.py``.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np
from scipy import special

from pyibs.lab import LabConfig, RodScenario, paper_experiment
from pyibs.lab import experiment as ex

COMBOS = [(m, t) for m in ("aluminium", "pom") for t in ("steel", "vinyl")]


def time_call(fn, repeat: int) -> tuple[float, float]:
    best_wall, best_cpu = np.inf, np.inf
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        fn()
        best_wall = min(best_wall, time.perf_counter() - w)
        best_cpu = min(best_cpu, time.process_time() - c)
    return best_wall, best_cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    paper_experiment("pom", "steel")  # warm-up (imports, FFT plans)
    print("paper_experiment (3 rods × 3 series × 20 impacts × 1.2 s)")
    print(f"{'material':<10} {'tip':<6} {'wall s':>7} {'cpu s':>7} {'peak MiB':>9}")
    total = 0.0
    for material, tip in COMBOS:
        wall, cpu = time_call(lambda m=material, t=tip: paper_experiment(m, t), args.repeat)
        tracemalloc.start()
        paper_experiment(material, tip)
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        total += wall
        print(f"{material:<10} {tip:<6} {wall:7.2f} {cpu:7.2f} {peak:9.0f}")
    print(f"{'all four':<17} {total:7.2f}")

    scen = RodScenario("S0", 0.9, "pom", "vinyl", LabConfig())
    grid = ex._grid(scen.config)
    imp = scen.draw_impacts(np.random.default_rng(0), 20)

    def direct():
        # the closed form at every bin of the damped line (complex frequencies ω − iσ)
        return _pulses_at(imp, -1j * grid.s) * (grid.g_s * grid.fs)

    def windowed():
        return ex._force_spectra(imp, grid, scen.config.analyser)

    t_direct, _ = time_call(direct, args.repeat)
    t_window, _ = time_call(windowed, args.repeat)
    ref = direct()
    err = np.abs(windowed() - ref).max() / np.abs(ref).max()
    print(f"\nfiltered force spectra of 20 impacts on the damped line ({grid.s.size} bins)")
    print(f"{'route':<24} {'wall ms':>8} {'ratio':>6}")
    print(f"{'closed form, all bins':<24} {1e3 * t_direct:8.1f} {1.0:6.2f}")
    print(f"{'window + FFT (used)':<24} {1e3 * t_window:8.1f} {t_window / t_direct:6.2f}")
    print(f"max |difference| / max |X| = {err:.1e}")


def _pulses_at(imp, w):
    """``Σ_pulses ∫ f(t) e^{−iωt} dt`` at complex ``w`` (the sin^ν closed form with
    complex log-gamma), shape (n_impacts, len(w))."""
    nu = imp.exponent
    const = np.pi * special.gamma(nu + 1) * 2.0**-nu
    out = np.zeros((imp.n, w.size), dtype=complex)
    for k in range(2):
        p, d, t0 = (a[:, k, None] for a in (imp.peak, imp.duration, imp.start))
        beta = w * d / np.pi
        inv = np.exp(
            -special.loggamma(1 + (nu + beta) / 2) - special.loggamma(1 + (nu - beta) / 2)
        )
        out += np.where(p > 0, p * d / np.pi * const * inv * np.exp(-1j * w * (t0 + d / 2)), 0)
    return out


if __name__ == "__main__":
    main()
