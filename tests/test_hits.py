"""Hit quality and selection (pyibs.hits) on constructed series: a linear two-output
part (two damped modes) struck by half-sine pulses of scattered amplitude, with small
measurement noise; each fault is injected into one impact and must be named."""

import numpy as np
import pytest

from pyibs import ImpactTest
from pyibs.hits import hit_quality, select_hits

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


def _rejected(test: ImpactTest) -> dict[int, tuple[str, ...]]:
    sel = select_hits(hit_quality(test))
    return {int(i): sel.reasons[i] for i in np.flatnonzero(sel.reject)}


def test_clean_series_keeps_every_hit():
    q = hit_quality(series())
    assert q.n_impacts == N_IMPACTS and q.gain_ratio.shape == (N_IMPACTS, 2)
    assert q.similarity.min() > 0.999 and q.pulse_error.max() < 0.01
    assert min(q.coherence.values()) > 0.99
    assert _rejected(series()) == {}


def _faulted(kind: str) -> ImpactTest:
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


@pytest.mark.parametrize(
    ("kind", "reason"),
    [
        ("double hit", "double hit"),
        ("clipped", "clipped"),
        ("pulse shape", "pulse shape"),
        ("sign flip", "response unlike the series'"),
        ("sensitivity", "P:2 gain 0.1"),
    ],
)
def test_each_fault_is_rejected_with_its_reason(kind, reason):
    rejected = _rejected(_faulted(kind))
    assert list(rejected) == [4]
    assert any(r.startswith(reason) for r in rejected[4]), rejected


def test_keep_the_most_similar_and_the_rules():
    q = hit_quality(_faulted("sign flip"))
    best = select_hits(q, keep=5)
    assert best.n_rejected == N_IMPACTS - 5 and best.reject[4]
    kept = np.flatnonzero(~best.reject)
    assert q.similarity[kept].min() >= np.sort(q.similarity)[-5]
    assert select_hits(q, "none").n_rejected == 0
    assert select_hits(hit_quality(_faulted("double hit")), "double").n_rejected == 1
    assert select_hits(q, "double").n_rejected == 0  # a sign flip is not a double hit
    assert "rejected 1" in repr(select_hits(q)) and len(repr(q)) < 200


def test_bad_input_is_named():
    q = hit_quality(series())
    with pytest.raises(ValueError, match="rule='best'"):
        select_hits(q, "best")
    with pytest.raises(ValueError, match="keep"):
        select_hits(q, keep=0)
    with pytest.raises(TypeError, match="raw must be an ImpactTest"):
        hit_quality(np.zeros((3, 10)))
