"""Cost of the passivity certificate beside the coupling it certifies (issue 28).

Run: ``python benchmarks/bench_certificate.py [--exponent 17] [--repeat 3]``.

The 12-pair bars of ``bench_couple.py`` (two free-free aluminium bars of 12 elements, 13
DOFs each, velocity Newmark IRFs at dt = 1/102400 s, 12 interface pairs, a Hann load of
20 samples), at 2^exponent steps: ``pyibs.couple`` (``method="fast"``, every response,
and ``outputs=`` the two end DOFs) against ``pyibs.certify_passivity`` over the same
horizon, once on the exact IRFs (a kernel that has not decayed: decided on the coarse
grid, "not certified") and once with 1 % seeded white noise on every IRF entry (not
passive: the Fejér mean is evaluated too). Times are the best of ``--repeat`` runs
(wall, and this process's CPU time); the certificate's share is its time over the
coupling's.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings

import numpy as np

import pyibs
from bench_couple import setup


def best(fn, repeat: int) -> tuple[float, float, object]:
    wall, cpu, out = np.inf, np.inf, None
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--exponent", type=int, default=17)
    parser.add_argument("--repeat", type=int, default=3)
    opts = parser.parse_args()
    k = 2**opts.exponent
    t0 = time.perf_counter()
    parts, interface, forces = setup(12, k + 1)
    print(f"setup (Newmark IRFs, 2 x 13 x 13 x {k + 1}): {time.perf_counter() - t0:.1f} s")
    rng = np.random.default_rng(0)
    noisy = [
        p.replace(data=p.data + 0.01 * np.abs(p.data).max() * rng.standard_normal(p.data.shape))
        for p in parts
    ]
    ends = (parts[0].inputs[0], parts[1].inputs[-1])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pyibs.InstabilityWarning)
        rows = {
            "couple, every response": best(
                lambda: pyibs.couple(parts, interface, forces, k, method="fast"), opts.repeat
            ),
            "couple, outputs=2": best(
                lambda: pyibs.couple(parts, interface, forces, k, method="fast", outputs=ends),
                opts.repeat,
            ),
        }
    rows["certificate, exact IRFs"] = best(
        lambda: pyibs.certify_passivity(parts, interface, k), opts.repeat
    )
    rows["certificate, 1 % noise"] = best(
        lambda: pyibs.certify_passivity(noisy, interface, k), opts.repeat
    )
    base = rows["couple, every response"]
    print(f"\nK = 2^{opts.exponent}, 12 pairs, load average {os.getloadavg()[0]:.2f}\n")
    print("| call | wall s | CPU s | / couple (wall) | / couple (CPU) |")
    print("|---|---|---|---|---|")
    for name, (wall, cpu, _) in rows.items():
        print(f"| {name} | {wall:.3f} | {cpu:.3f} | {wall / base[0]:.3f} | {cpu / base[1]:.3f} |")
    for name in ("certificate, exact IRFs", "certificate, 1 % noise"):
        print(f"\n{name}: {rows[name][2].summary}")


if __name__ == "__main__":
    main()
