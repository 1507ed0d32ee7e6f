"""IRF error against the truth and cost of each estimator and filter variant.

Run: ``python benchmarks/bench_variants.py`` (well under a minute on 2 cores). Prints
Markdown tables for ``benchmarks/RESULTS.md``.

Synthetic raw hammer records at 102.4 kHz, side by side in one process: a damped
six-mode IRF pair (two outputs, modes 0.5–25 kHz, ζ 0.2–1 %), 20 impacts with a 0.3 ms
Hertz-like pulse and 10 ms of pre-trigger, exact discrete responses
(:func:`pyibs.convolution.convolve_arrays`), white noise on the response (0.1 % of its
peak) and on the force (0.01 %). Each variant runs the pipeline bandwidth → align → force window
→ estimate. Errors: ``‖h − h_true‖ / ‖h_true‖`` over the IRF at full bandwidth; after
downsampling the FRF ``Σ h[j] e^{−2πif(j+1)dt} dt`` against the truth's over
``f ≤ 0.5 · corner`` (the filters change the IRF by design, and alias nothing there).
Times: best of 3 runs of the estimate alone; peak memory: ``tracemalloc`` above the start.
"""

from __future__ import annotations

import datetime
import platform
import subprocess
import time
import tracemalloc

import numpy as np

from pyibs import (
    ImpactTest,
    align_to_trigger,
    choose_regularization,
    cutoff_frequency,
    downsample,
    estimate_irf,
    force_window,
)
from pyibs.bandwidth import pretrigger_noise
from pyibs.convolution import convolve_arrays
from pyibs.filtering import DESIGNS

FS = 102_400.0
DT = 1 / FS
N_PRE, N_REC, Q = 1024, 1024 + 4096, 3000


def truth(n: int) -> np.ndarray:
    rng = np.random.default_rng(0)
    t = np.arange(n) * DT
    modes = rng.uniform([500, 0.002, 0], [25_000, 0.01, np.pi], size=(6, 3))
    h = np.zeros((2, 1, n))
    for o in range(2):
        for f, z, ph in modes:
            h[o, 0] += (
                rng.uniform(0.3, 1)
                * np.exp(-z * 2 * np.pi * f * t)
                * np.sin(2 * np.pi * f * t + ph)
            )
    return h


def raw_test(h, *, noise_y=1e-3, noise_f=1e-4, seed=1) -> ImpactTest:
    rng = np.random.default_rng(seed)
    f = np.zeros((20, N_REC))
    for i in range(20):
        m = 31
        k = np.arange(m)
        f[i, N_PRE : N_PRE + m] = rng.uniform(100, 300) * np.sin(np.pi * (k + 0.5) / m) ** 1.5
    y = np.moveaxis(convolve_arrays(h, f[None], N_REC, dt=DT), 1, 0)
    y = y + noise_y * np.abs(y).max() * rng.standard_normal(y.shape)
    f = f + noise_f * np.abs(f).max() * rng.standard_normal(f.shape)
    return ImpactTest(f, y, FS, ("S1:1", "S1:2"), "S1:1", "velocity")


def prepared(test: ImpactTest) -> ImpactTest:
    return force_window(align_to_trigger(test, level=0.05), threshold=0.01)


def timed(fn, repeats=3):
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    fn()
    peak = (tracemalloc.get_traced_memory()[1] - base) / 1e6
    tracemalloc.stop()
    return best, peak, out


def irf_error(est, h) -> float:
    q = est.n_samples
    return float(np.linalg.norm(est.data - h[:, :, :q]) / np.linalg.norm(h[:, :, :q]))


def frf(data: np.ndarray, dt: float, freqs: np.ndarray) -> np.ndarray:
    """``H(f) = Σ_j h[j] exp(−2πi f (j + 1) dt) dt`` (delay 1) per output."""
    j = np.arange(data.shape[-1]) + 1
    return data[:, 0] @ np.exp(-2j * np.pi * np.outer(j * dt, freqs)) * dt


def band_error(est, h, corner) -> float:
    """FRF error against the unfiltered truth over f ≤ 0.5 · corner (every design's
    passband, the Butterworth within 0.01 dB)."""
    freqs = np.linspace(0, 0.5 * corner, 400)[1:]
    truth_frf = frf(h[:, :, : est.n_samples * round(est.dt / DT)], DT, freqs)
    diff = frf(est.data, est.dt, freqs) - truth_frf
    return float(np.linalg.norm(diff) / np.linalg.norm(truth_frf))


def estimators(h, factor=1):
    raw = downsample(raw_test(h), factor)
    test = prepared(raw)
    corner = cutoff_frequency(FS, factor)
    f_rms, y_rms = pretrigger_noise(raw)
    ratio = y_rms / f_rms
    rows = []
    cases = {
        "least squares (paper)": {},
        "Tikhonov, GCV": {"regularization": "gcv"},
        "Tikhonov, L-curve": {"regularization": "lcurve"},
        "total least squares": {"estimator": "tls", "noise_ratio": ratio},
        "exponential window τ = 5 ms": {"exponential_window": 5e-3},
    }
    for name, kw in cases.items():
        t, peak, est = timed(lambda kw=kw: estimate_irf(test, Q // factor, **kw))
        err = irf_error(est, h) if factor == 1 else band_error(est, h, corner)
        rows.append((name, err, t, peak))
    alpha = choose_regularization(test, Q // factor).alpha
    return rows, alpha


def designs(h, factor=4):
    raw = raw_test(h)
    rows = []
    for d in DESIGNS:
        t_f, peak_f, low = timed(lambda d=d: downsample(raw, factor, design=d))
        test = prepared(low)
        q = Q // factor
        est = estimate_irf(test, q)
        gcv = estimate_irf(test, q, regularization="gcv")
        corner = cutoff_frequency(FS, factor)
        rows.append((d, band_error(est, h, corner), band_error(gcv, h, corner), t_f, peak_f))
    return rows


def main() -> None:
    h = truth(N_REC)
    cpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    model = next(
        (ln.split(":", 1)[1].strip() for ln in cpu.splitlines() if "Model name" in ln), "?"
    )
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    print(f"Run {now}; {platform.machine()}, {model}; numpy {np.__version__}.\n")
    for factor in (1, 4):
        rows, alpha = estimators(h, factor)
        print(
            f"#### Estimators, factor {factor}, Q = {Q // factor}, 20 impacts, "
            "0.1 % response noise, 0.01 % force noise\n"
        )
        what = "IRF error" if factor == 1 else "FRF error, f ≤ 0.5 corner"
        print(f"| estimator | {what} | time [s] | peak [MB] |\n|---|---|---|---|")
        for name, err, t, peak in rows:
            print(f"| {name} | {err:.3g} | {t:.3g} | {peak:.1f} |")
        print(f"\nGCV's α per output: {', '.join(f'{a:.2g}' for a in alpha)}.\n")
    print("#### Low-pass designs, factor 4 (FRF error against the truth, f ≤ 0.5 · corner)\n")
    print("| design | LS error | GCV error | filter time [s] | filter peak [MB] |")
    print("|---|---|---|---|---|")
    for d, e, eg, t, peak in designs(h):
        print(f"| {d} | {e:.3g} | {eg:.3g} | {t:.3g} | {peak:.1f} |")


if __name__ == "__main__":
    main()
