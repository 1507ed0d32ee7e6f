"""Synthetic measurement files for the recipes' job tests (numpy only: the same files
on every commit, so that a job's results can be compared across commits within the
round-off policy of tests/tolerance.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

FS = 20480.0
N_PRE, N_REC, N_IMPACTS = 200, 1400, 3


def _bounces(period: int, n: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity IRFs of a free rod (driving point, far end), wave returns every
    ``period`` samples, smoothed over three samples and slightly damped."""
    h11, h21 = np.zeros(n), np.zeros(n)
    h11[0] = 1.0
    for j in range(1, n // period + 1):
        if j * period < n:
            h11[j * period] += 2.0 * 0.97**j
        k = j * period - period // 2
        if 0 <= k < n:
            h21[k] += 2.0 * 0.97**j
    kernel = np.array([0.25, 0.5, 0.25])
    return scale * np.convolve(h11, kernel)[:n], scale * np.convolve(h21, kernel)[:n]


def series(name: str, period: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Forces (impacts, samples) and responses (impacts, 2, samples) of one rod."""
    rng = np.random.default_rng(seed)
    n = N_PRE + N_REC
    h11, h21 = _bounces(period, n, 1.0 / 400.0)
    forces = np.zeros((N_IMPACTS, n))
    resp = np.zeros((N_IMPACTS, 2, n))
    for i in range(N_IMPACTS):
        m = 9 + i
        pulse = rng.uniform(200, 300) * np.sin(np.pi * (np.arange(m) + 0.5) / m) ** 1.5
        start = N_PRE + int(rng.integers(0, 3))
        forces[i, start : start + m] = pulse
        resp[i, 0] = np.convolve(forces[i], h11)[:n] + 1e-5 * rng.standard_normal(n)
        resp[i, 1] = np.convolve(forces[i], h21)[:n] + 1e-5 * rng.standard_normal(n)
        forces[i] += 0.05 * rng.standard_normal(n)
    return forces, resp


JOB = """\
[job]
name = "synthetic rods"
quantity = "velocity"
{recipe}
[[substructure]]
name = "S1"
files = ["S1.npz"]
symmetry = {{ "S1:1" = "S1:2", "S1:2" = "S1:1" }}

[[substructure]]
name = "S2"
files = ["S2.npz"]
symmetry = {{ "S2:1" = "S2:2", "S2:2" = "S2:1" }}

[[interface]]
a = "S1:2"
b = "S2:1"

[load]
dof = "S1:1"

[reference]
files = ["S0.npz"]
compare = {{ "S1:1" = "S0:1", "S2:2" = "S0:2" }}

[coupling]
duration = 0.006

[output]
folder = "results"
figures = false
"""


def write_files(folder, recipe: str | None = None, *, whole: bool = False) -> Path:
    """The three rods' files and a job with only the required keys (plus ``recipe``, and
    with ``whole`` the whole records: ``[preprocess] record_length = "whole"``)."""
    from pyibs import ImpactTest
    from pyibs.io import write

    folder = Path(folder)
    for seed, (name, period) in enumerate((("S1", 20), ("S2", 40), ("S0", 60))):
        f, y = series(name, period, seed)
        test = ImpactTest(f, y, FS, (f"{name}:1", f"{name}:2"), f"{name}:1", "velocity")
        write(test, folder / f"{name}.npz")
    line = "" if recipe is None else f'recipe = "{recipe}"\n'
    if whole:
        line += '\n[preprocess]\nrecord_length = "whole"\n'
    job = folder / "job.toml"
    job.write_text(JOB.format(recipe=line), encoding="utf-8")
    return job
