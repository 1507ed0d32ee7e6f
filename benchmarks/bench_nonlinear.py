"""Benchmark of IBS with non-linear interface laws: stepping vs fast, against linear fast.

Setup: an aluminium FE bar of 300 mm (12 elements) on a grounding spring at its end 2,
and a 200 mm bar (8 elements) behind it; velocity Newmark IRFs at dt = 1/102.4 kHz, one
interface pair (striker end 2 to target end 1). A Hann force pulse of 40 samples (300 N)
on the striker's free end every 2048 steps. Two laws: a penalty ``Contact`` with 2 µm
clearance (it closes and opens with every pulse; most steps are out of contact) and a
hardening ``CubicSpring`` (every step solves the law). The linear reference is the same
coupling with a linear ``Joint`` of the same stiffness and ``method="fast"``: the linear
leaf, no per-step solve.

Reported: ``couple`` wall times (best of ``--repeat``), the ratio non-linear fast /
linear fast, Newton iterations per step, the fitted time exponents of non-linear fast
between 2^14 and 2^16 steps, and peak traced memory (tracemalloc) of the non-linear fast
call. Stepping runs up to :data:`STEPPING_MAX` steps (and must agree with fast). The
small sizes give the crossover used by ``method="auto"`` (``NONLINEAR_FAST_MIN_STEPS``).
Run: ``python benchmarks/bench_nonlinear.py`` (a minute or two).
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np

import pyibs._nonlinear as nl
from pyibs import Contact, CubicSpring, Joint, couple
from pyibs.assembly import NONLINEAR_FAST_MIN_STEPS
from pyibs.models import EN_AW_7075, Rod, bar, newmark_irf

DT = 1.0 / 102_400
STEPPING_MAX = 2**13
STIFFNESS = 5e7
LAWS = {
    "contact": Contact(STIFFNESS, gap=2e-6),
    "cubic": CubicSpring(STIFFNESS, 1e19),
}


def setup(n: int):
    target = bar("S1", Rod(EN_AW_7075, 0.3), 12, rayleigh=(2.0, 2e-8), springs={"S1:2": 2e6})
    striker = bar("S2", Rod(EN_AW_7075, 0.2), 8, rayleigh=(2.0, 2e-8))
    parts = [newmark_irf(m, DT, n, "velocity") for m in (target, striker)]
    force = np.zeros(n)
    for k in range(0, n, 2048):
        m = min(40, n - k)
        force[k : k + m] = 300.0 * np.hanning(40)[:m]
    return parts, {"S2:1": force}


def timed(repeat: int, *args, **kw):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = couple(*args, **kw)
        best = min(best, time.perf_counter() - t0)
    return best, out


def iterations_per_step(parts, interface, forces, n) -> float:
    """Newton iterations per step of one fast run (the closer's counter)."""
    seen = []
    orig = nl.LawCloser.__post_init__

    def hook(self):
        orig(self)
        seen.append(self)

    nl.LawCloser.__post_init__ = hook
    try:
        couple(parts, interface, forces, n, method="fast")
    finally:
        nl.LawCloser.__post_init__ = orig
    return seen[-1].iterations / n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--max-exp", type=int, default=16)
    args = ap.parse_args()
    rep = args.repeat
    linear = [("S2:2", "S1:1", Joint(stiffness=STIFFNESS))]
    sizes = [64, 128, 256, 512, 1024, *(2**e for e in range(12, args.max_exp + 1))]
    print(f"NONLINEAR_FAST_MIN_STEPS = {NONLINEAR_FAST_MIN_STEPS}")
    print(
        f"{'law':>7} {'steps':>7} {'stepping s':>10} {'fast s':>8} {'linear s':>8} "
        f"{'nl/lin':>7} {'auto':>8} {'edges':>5} {'it/step':>7} {'peak MiB':>8}"
    )
    exponents = {}
    for name, law in LAWS.items():
        interface = [("S2:2", "S1:1", law)]
        fast_times = {}
        for n in sizes:
            parts, forces = setup(n)
            t_fast, res = timed(rep, parts, interface, forces, n, method="fast")
            t_step = np.nan
            if n <= STEPPING_MAX:
                t_step, ref = timed(rep, parts, interface, forces, n, method="stepping")
                diff = np.abs(ref.interface_forces - res.interface_forces).max()
                assert diff <= 1e-8 * np.abs(ref.interface_forces).max(), diff
            t_lin, _ = timed(rep, parts, linear, forces, n, method="fast")
            auto = couple(parts, interface, forces, n).method
            edges = int(np.count_nonzero(np.diff((res.interface_forces[0] < 0).astype(int))))
            its, peak = np.nan, np.nan
            if n >= 2**12:
                its = iterations_per_step(parts, interface, forces, n)
                tracemalloc.start()
                couple(parts, interface, forces, n, method="fast")
                peak = tracemalloc.get_traced_memory()[1] / 2**20
                tracemalloc.stop()
            fast_times[n] = t_fast
            print(
                f"{name:>7} {n:>7} {t_step:>10.4f} {t_fast:>8.4f} {t_lin:>8.4f} "
                f"{t_fast / t_lin:>7.1f} {auto:>8} {edges:>5} {its:>7.2f} {peak:>8.1f}"
            )
        lo, hi = 2**14, 2**args.max_exp
        if lo in fast_times and hi in fast_times and hi > lo:
            exponents[name] = np.log(fast_times[hi] / fast_times[lo]) / np.log(hi / lo)
    for name, expo in exponents.items():
        print(f"time exponent of non-linear fast ({name}) between 2^14 and 2^16: {expo:.2f}")


if __name__ == "__main__":
    main()
