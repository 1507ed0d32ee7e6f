"""Constructed hit series for the hit-quality and gate tests: a linear two-output part
(two damped modes) struck by half-sine pulses of scattered amplitude, with small
measurement noise, and the same series with one fault injected into impact 4."""

import numpy as np

from pyibs import ImpactTest

FS, N, N_IMPACTS, WIDTH = 51_200, 2048, 12, 24


def _irf(n: int) -> np.ndarray:
    """Two outputs of a part with modes at 900 and 2300 Hz (m/s per N s)."""
    t = np.arange(n) / FS
    modes = [(900.0, 0.02, 1.0, 0.6), (2300.0, 0.03, 0.5, -0.8)]
    out = np.zeros((2, n))
    for f, zeta, a, b in modes:
        w = 2 * np.pi * f
        shape = np.exp(-zeta * w * t) * np.cos(w * np.sqrt(1 - zeta**2) * t)
        out[0] += a * shape
        out[1] += b * shape
    return out


def series(seed: int = 0, *, width: int = WIDTH) -> ImpactTest:
    """Clean hits: half sines at sample 200, amplitudes 80–120 N, 0.1 % noise."""
    rng = np.random.default_rng(seed)
    h = _irf(N)
    forces = np.zeros((N_IMPACTS, N))
    for i, a in enumerate(rng.uniform(80, 120, N_IMPACTS)):
        forces[i, 200 : 200 + width] = a * np.sin(np.pi * np.arange(width) / width)
    resp = np.stack([[np.convolve(f, hk)[:N] / FS for hk in h] for f in forces])
    resp += 1e-3 * resp.std() * rng.standard_normal(resp.shape)
    return ImpactTest(forces, resp, FS, ("P:1", "P:2"), "P:1", "velocity")


def faulted(kind: str) -> ImpactTest:
    t = series()
    f, r = t.forces.copy(), t.responses.copy()
    if kind == "double hit":  # a second blow 2 ms after the first, at half its force
        f[4, 300:324] = 0.5 * f[4, 200:224]
    elif kind == "clipped":  # the response converter at its range for 5 samples
        top = np.abs(r[4, 0]).max()
        r[4, 0] = np.clip(r[4, 0], -0.6 * top, 0.6 * top)
    elif kind == "pulse shape":  # a glancing blow: three times as long
        f[4] = 0.0
        f[4, 200:272] = 100 * np.sin(np.pi * np.arange(72) / 72)
        r[4] = series(width=72).responses[0] * 100 / series(width=72).forces[0].max()
    elif kind == "sign flip":
        r[4] *= -1
    elif kind == "sensitivity":  # one channel 10 × too small in one hit
        r[4, 1] *= 0.1
    return t.replace(forces=f, responses=r)
