"""Benchmark of the file formats of ``pyibs.io`` on a laboratory-sized impact series.

Setup: one ImpactTest of 10 impacts, a force and 2 response channels, 16384 samples at
102.4 kHz (seeded random values, velocity in m/s). Each format writes it to a temporary
folder and reads it back in the same process; the table gives wall times, the CPU time
of a read (the least of 5: it stays meaningful on a machine shared with other jobs, where
wall times are not), file size, the largest relative round-trip error and the peak
traced memory (tracemalloc) of a second, traced read. Run: ``python
benchmarks/bench_io.py`` (under a minute). The reads include the readers' checks of a
file against its own structure (``pyibs.io.uff``: the data sets are complete and
numbered; ``pyibs.io.csvfile``: every row).
"""

from __future__ import annotations

import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np

from pyibs import ImpactTest, io

FS = 102_400.0
CASES = [
    ("native .npz", "t.npz", {}),
    ("MAT v5", "t.mat", {}),
    ("CSV %.17g", "t.csv", {}),
    ("UFF 58b", "t.uff", {"binary": True}),
    ("UFF 58 ASCII", "t.uff", {}),
]


def series(n_impacts=10, n=16_384, seed=1) -> ImpactTest:
    rng = np.random.default_rng(seed)
    return ImpactTest(
        rng.uniform(0, 100, (n_impacts, n)),
        rng.normal(0, 1e-3, (n_impacts, 2, n)),
        FS,
        ("S1:1", "S1:2"),
        "S1:1",
        "velocity",
    )


def main() -> None:
    test = series()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name, fname, kw in CASES:
            path = Path(tmp) / fname
            t0 = time.perf_counter()
            io.write(test, path, **kw)
            t_write = time.perf_counter() - t0
            t0 = time.perf_counter()
            back = io.read(path)
            t_read = time.perf_counter() - t0
            cpu = []
            for _ in range(5):
                c0 = time.process_time()
                io.read(path)
                cpu.append(time.process_time() - c0)
            tracemalloc.start()  # a second, traced read: tracing slows Python code down
            io.read(path)
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            err = max(
                np.max(np.abs(back.forces - test.forces) / np.abs(test.forces).max()),
                np.max(np.abs(back.responses - test.responses) / np.abs(test.responses).max()),
            )
            size = path.stat().st_size / 2**20
            exact = back.fs == test.fs
            rows.append((name, t_write, t_read, min(cpu), size, err, exact, peak / 2**20))
    print(
        f"ImpactTest {test.n_impacts} impacts x {1 + test.n_outputs} channels x "
        f"{test.n_samples} samples ({test.forces.nbytes * 3 / 2**20:.1f} MiB float64)\n"
    )
    print(
        "| format | write s | read s | read CPU s | file MiB | max rel. error | fs exact "
        "| read peak MiB |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name, tw, tr, cpu, size, err, exact, peak in rows:
        print(
            f"| {name} | {tw:.3f} | {tr:.3f} | {cpu:.3f} | {size:.2f} | {err:.1e} | {exact} "
            f"| {peak:.0f} |"
        )


if __name__ == "__main__":
    main()
