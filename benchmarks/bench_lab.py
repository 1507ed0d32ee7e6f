"""Benchmark of the virtual laboratory: ``paper_experiment`` per material × tip.

Each call simulates the paper's three rods (S1, S2, S0) with three series of 20 impacts
(laser at end 1, laser at end 2, accelerometers at both ends) of 1.2 s at 102.4 kHz:
180 impacts, 420 recorded channels of 122 880 samples. The table gives the wall and
CPU time of each call (best of ``--repeat``), and the peak traced memory (tracemalloc)
of one call. A second table compares, side by side, the two exact routes to the
filtered force spectrum on the record's grid for one series of 20 impacts: the closed
form on every bin, and the closed form on a short window around the impact followed
by one FFT (what the laboratory uses), with their largest relative difference.
Run: ``python benchmarks/bench_lab.py``.
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np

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
    passband = scen.config.antialias_passband

    def direct():
        return imp.spectrum(grid.omega) * (grid.gain * grid.fs)

    def windowed():
        return ex._force_spectra(imp, grid, passband)

    t_direct, _ = time_call(direct, args.repeat)
    t_window, _ = time_call(windowed, args.repeat)
    ref = direct()
    err = np.abs(windowed() - ref).max() / np.abs(ref).max()
    print("\nfiltered force spectra of 20 impacts on the 1.2 s grid (61 441 bins)")
    print(f"{'route':<24} {'wall ms':>8} {'ratio':>6}")
    print(f"{'closed form, all bins':<24} {1e3 * t_direct:8.1f} {1.0:6.2f}")
    print(f"{'window + FFT (used)':<24} {1e3 * t_window:8.1f} {t_window / t_direct:6.2f}")
    print(f"max |difference| / max |F| = {err:.1e}")


if __name__ == "__main__":
    main()
