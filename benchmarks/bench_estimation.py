"""IRF estimation cost: pyibs against OpenIRF 0.6, a sparse stacked F, and IFFT(H1).

Run: ``python benchmarks/bench_estimation.py`` (about two minutes on 2 cores; OpenIRF
at Q = 2048 alone takes a large part of it and is measured once). Prints Markdown tables
for ``benchmarks/RESULTS.md``.

Synthetic data, side by side in one process: a damped six-mode IRF pair (two outputs)
at 102.4 kHz, 20 aligned and force-windowed Hertz-like impacts of 24–35 samples, the
responses from :func:`pyibs.convolution.convolve_arrays` with 0.1 % noise. Times are
the best of a few repeats (one run for OpenIRF); peak memory is the ``tracemalloc``
peak above the memory held before the call (NumPy reports its buffers to tracemalloc).
"""

from __future__ import annotations

import argparse
import datetime
import platform
import subprocess
import time
import tracemalloc
import warnings

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from pyibs import ImpactTest, align_to_trigger, downsample, estimate_irf, force_window
from pyibs.convolution import convolve_arrays
from pyibs.estimation import force_lengths

FS = 102_400.0
DT = 1 / FS
N_IMPACTS = 20
L_TIME = 5120  # 50 ms, the paper's time-domain record
L_FREQ = 122_880  # 1.2 s, the paper's frequency-domain record


def synthetic(n_rec: int, seed: int = 0) -> ImpactTest:
    """20 impacts, two outputs, records of ``n_rec`` samples (the same impacts for any length)."""
    rng = np.random.default_rng(seed)
    t = np.arange(L_FREQ) * DT
    modes = rng.uniform([500, 0.002, 0], [25_000, 0.01, np.pi], size=(6, 3))
    h = np.zeros((2, 1, L_FREQ))
    for o in range(2):
        w = rng.uniform(0.3, 1.0, 6)
        for (f, z, ph), a in zip(modes, w, strict=True):
            h[o, 0] += a * np.exp(-z * 2 * np.pi * f * t) * np.sin(2 * np.pi * f * t + ph)
    forces = np.zeros((N_IMPACTS, L_FREQ))
    for i in range(N_IMPACTS):
        m = int(rng.integers(24, 36))
        k = np.arange(m)
        forces[i, :m] = rng.uniform(50, 300) * np.sin(np.pi * (k + 1) / (m + 1)) ** 1.5
    y = np.moveaxis(convolve_arrays(h, forces[None], L_FREQ, dt=DT), 1, 0)
    y += 1e-3 * np.abs(y).max() * rng.standard_normal(y.shape)
    return ImpactTest(forces[:, :n_rec], y[:, :, :n_rec], FS, ("S1:1", "S1:2"), "S1:1", "velocity")


def measure(fn, repeats: int = 5, budget: float = 0.5):
    """(best time in s, tracemalloc peak above the start in MB, result).

    The minimum over at least ``repeats`` runs (more, up to 100, while the total stays
    under ``budget`` s): robust against other processes on a shared machine.
    """
    best, spent, n = np.inf, 0.0, 0
    while n < repeats or (spent < budget and n < 100):
        t0 = time.perf_counter()
        out = fn()
        elapsed = time.perf_counter() - t0
        best, spent, n = min(best, elapsed), spent + elapsed, n + 1
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    fn()
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    return best, peak / 1e6, out


def measure_once(fn):
    """One traced run: (time in s, peak in MB, result) for slow references."""
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    t0 = time.perf_counter()
    out = fn()
    elapsed = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    return elapsed, peak / 1e6, out


def openirf_default(test: ImpactTest, q: int) -> np.ndarray:
    import openirf

    y = np.moveaxis(test.responses, 0, 1)[:, None]  # (n_resp, n_exc, n_avg, n_t)
    exp = openirf.ExperimentalIRF(y, test.forces[None], test.time)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        exp.calculate_IRF(q * DT, extract_impulse=False, verbose=False)
    return np.asarray(exp.H)[:, 0]


def sparse_stacked(test: ImpactTest, q: int) -> np.ndarray:
    """The paper's stated approach: stacked sparse F (full form, delay 1), spsolve(FᵀF)."""
    blocks, rhs = [], []
    for f, y, m in zip(test.forces, test.responses, force_lengths(test.forces), strict=True):
        n = q + m - 1
        blocks.append(sp.diags(list(f[:m]), -np.arange(m), shape=(n, q), format="csr"))
        rhs.append(y[:, 1 : 1 + n].T)
    big = sp.vstack(blocks, format="csc")
    h = spla.spsolve((big.T @ big).tocsc(), big.T @ np.vstack(rhs))
    return h.T / DT


def rel(a, b) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


def section_openirf(rows_out, short: bool) -> None:
    print("\n### Square zero-delay form: pyibs vs OpenIRF 0.6 `calculate_IRF` default\n")
    print(
        "| Q | OpenIRF [s] | pyibs [s] | speed-up | OpenIRF peak [MB] | pyibs peak [MB] "
        "| max rel. diff |"
    )
    print("|---|---|---|---|---|---|---|")
    openirf_default(synthetic(128), 64)  # warm-up: imports and first-call costs
    notes = []
    for q in (512, 1024) if short else (512, 1024, 2048):
        test = synthetic(q + 64).first(N_IMPACTS)
        t_ref, m_ref, ref = measure_once(lambda test=test, q=q: openirf_default(test, q))

        def ours(test=test, q=q):
            return estimate_irf(test, q, form="truncated", delay=0).data[:, 0]

        t_us, m_us, us = measure(ours)
        rows_out[q] = t_ref / t_us
        print(
            f"| {q} | {t_ref:.3g} | {t_us:.3g} | {t_ref / t_us:.0f}× | {m_ref:.0f} | "
            f"{m_us:.2f} | {rel(us, ref):.1e} |"
        )
        if q == 512:  # which of the two is accurate: a backward-stable dense QR least squares
            stacked = np.vstack([sla.toeplitz(f[:q], np.zeros(q)) for f in test.forces])
            rhs = np.vstack([y[:, :q].T for y in test.responses])
            qr = np.linalg.lstsq(stacked, rhs, rcond=None)[0].T / DT
            notes.append(
                f"At Q = 512 against dense QR `lstsq` on the stacked F: pyibs "
                f"{rel(us, qr):.1e}, OpenIRF {rel(ref, qr):.1e} (max rel. diff)."
            )
    print("\n" + "\n".join(notes))


def section_large() -> dict:
    print("\n### pyibs alone, 20 impacts, 2 outputs\n")
    print("| Q | form | time [s] | peak [MB] |")
    print("|---|---|---|---|")
    found = {}
    for q in (5120, 32768):
        test = synthetic(q + 40)
        for form in ("full", "truncated"):
            t, m, _ = measure(lambda test=test, q=q, form=form: estimate_irf(test, q, form=form))
            found[(q, form)] = (t, m)
            print(f"| {q} | {form} | {t:.3g} | {m:.1f} |")
    return found


def section_sparse() -> None:
    print("\n### Full form: pyibs (banded Cholesky) vs stacked sparse F + `spsolve`\n")
    print(
        "| Q | sparse [s] | pyibs [s] | speed-up | sparse peak [MB] | pyibs peak [MB] "
        "| max rel. diff |"
    )
    print("|---|---|---|---|---|---|---|")
    for q in (512, 2048, 5120):
        test = synthetic(q + 40)
        t_ref, m_ref, ref = measure(lambda test=test, q=q: sparse_stacked(test, q), repeats=3)
        t_us, m_us, us = measure(lambda test=test, q=q: estimate_irf(test, q).data[:, 0])
        print(
            f"| {q} | {t_ref:.3g} | {t_us:.3g} | {t_ref / t_us:.0f}× | {m_ref:.0f} | "
            f"{m_us:.1f} | {rel(us, ref):.1e} |"
        )


def section_domains() -> float:
    print(
        "\n### Time domain (50 ms records) vs frequency domain (1.2 s records), "
        "20 impacts, 2 outputs\n"
    )
    short, long_ = synthetic(L_TIME), synthetic(L_FREQ)
    q = L_TIME - int(force_lengths(short.forces).max())  # the longest full form that fits
    t_td, m_td, _ = measure(lambda: estimate_irf(short, q))
    t_fd, m_fd, _ = measure(lambda: estimate_irf(long_, q, method="frequency"))
    print("| method | record | Q | time [s] | peak [MB] |")
    print("|---|---|---|---|---|")
    print(f"| time, full form | {L_TIME} samples (50 ms) | {q} | {t_td:.3g} | {m_td:.1f} |")
    print(
        f"| frequency, IFFT(H1), n_fft = next_fast_len(2L−1) | {L_FREQ} samples (1.2 s) | {q} | "
        f"{t_fd:.3g} | {m_fd:.1f} |"
    )
    print(f"\nTime domain is {t_fd / t_td:.1f}× faster (the paper found it about 10× slower).")
    return t_fd / t_td


def section_cost() -> None:
    print(
        "\n### Cost against n_avg and downsampling factor (full form, 50 ms), "
        "normalised to n_avg = 20, factor 1 (the paper's cost figure)\n"
    )
    # raw records with a 100-sample pre-trigger, through the pipeline order:
    # bandwidth limiting, then trigger alignment, then the force window
    aligned = synthetic(L_TIME)
    pad = np.zeros((N_IMPACTS, 100))
    raw = aligned.replace(
        forces=np.concatenate([pad, aligned.forces], axis=1),
        responses=np.concatenate([np.zeros((N_IMPACTS, 2, 100)), aligned.responses], axis=2),
    )
    times, sizes = {}, {}
    for factor in (1, 2, 3, 4, 5):
        test = force_window(align_to_trigger(downsample(raw, factor)), threshold=0.01)
        q = test.n_samples - int(force_lengths(test.forces).max())
        sizes[factor] = (q, int(force_lengths(test.forces).max()))
        for n_avg in (1, 3, 5, 10, 20):
            times[factor, n_avg] = measure(
                lambda test=test, q=q, n=n_avg: estimate_irf(test, q, n_averages=n)
            )[0]
    ref = times[1, 20]
    print(f"Reference: {ref * 1e3:.2f} ms. (Q, max M) per factor: {sizes}.\n")
    print("| n_avg | " + " | ".join(f"factor {f}" for f in range(1, 6)) + " |")
    print("|---|" + "---|" * 5)
    for n_avg in (1, 3, 5, 10, 20):
        cells = " | ".join(f"{times[f, n_avg] / ref:.2f}" for f in range(1, 6))
        print(f"| {n_avg} | {cells} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--short", action="store_true", help="skip OpenIRF at Q = 2048")
    args = parser.parse_args()
    cpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    model = next(
        (ln.split(":", 1)[1].strip() for ln in cpu.splitlines() if ln.startswith("Model name")),
        platform.processor(),
    )
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    import os

    print(f"Run {now}; {os.cpu_count()} cores, {model}; numpy {np.__version__}.")
    speedups: dict = {}
    section_openirf(speedups, args.short)
    large = section_large()
    section_sparse()
    ratio = section_domains()
    section_cost()
    print("\n### Acceptance\n")
    if 2048 in speedups:
        print(
            f"- speed-up over OpenIRF at Q = 2048, 20 impacts: {speedups[2048]:.0f}× "
            f"(target ≥ 100×)"
        )
    print(
        f"- peak memory at Q = 5120, 20 impacts, 2 outputs: {large[5120, 'full'][1]:.1f} MB "
        f"full form, {large[5120, 'truncated'][1]:.1f} MB truncated (target < 100 MB)"
    )
    print(f"- time domain (50 ms) vs frequency domain (1.2 s): {ratio:.1f}× faster (target ≥ 5×)")


if __name__ == "__main__":
    main()
