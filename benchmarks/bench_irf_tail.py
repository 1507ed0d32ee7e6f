"""The spike at the last samples of a job's IRFs: which cause, and the ``irf.tail`` fix.

Issue 18, item 7. Two hypotheses: (1) the response to the IRF beyond its Q samples (its
tail), present in the rows the full form fits after ``y[Q − 1 + delay]``, piles into the
last coefficients; (2) the last coefficients are determined by few equations. The
laboratory's S1, hammer at S1:1, laser at S1:1; 0.2 s records of 10 impacts, seed 0,
processed as the tutorial's job (record_length 0.05 s, delay 1, n_samples "auto").
``python benchmarks/bench_irf_tail.py``.
"""

import numpy as np

from pyibs import ImpulseResponse, convolve, estimate_irf
from pyibs.estimation import force_lengths
from pyibs.job import IRFSettings, identify
from pyibs.lab import LabConfig, paper_experiment
from pyibs.pipeline import Settings, irf_samples, process_series


def end_ratio(h, m):
    """max |h| over the last m samples / max |h| from 1 ms to them."""
    return np.abs(h[-m:]).max() / np.abs(h[103:-m]).max()


def records(**noise):
    cfg = LabConfig(duration=0.2, n_impacts=10, **noise)
    raw = paper_experiment("aluminium", "steel", seed=0, config=cfg).series["S1"]["velocity"][0]
    return process_series(raw, Settings(record_length=0.05))[0].select(outputs=["S1:1"])


def synthetic(test, h):
    irf = ImpulseResponse(h[None, None], test.dt, test.outputs, (test.input,), test.quantity)
    y = [convolve(irf, {test.input: f}, test.n_samples)[test.outputs[0]] for f in test.forces]
    return test.replace(responses=np.array(y)[:, None])


def run() -> None:
    noisy = records()
    clean = records(force_noise=0.0, laser_velocity_noise=0.0, precision="double")
    n, m = noisy.n_samples, int(force_lengths(noisy.forces).max())
    q = irf_samples(noisy, Settings(record_length=0.05))
    print(f"records N = {n}, forces M = {m} samples, IRF Q = N − M + 1 − delay = {q}")
    truth = estimate_irf(clean, n - 1, form="truncated").data[0, 0]  # exact without noise
    rows = [
        ("full form (today), noisy records", noisy, "fit"),
        ("full form, noise-free records", clean, "fit"),
        (
            "full form, synthetic: IRF ends at Q",
            synthetic(clean, np.r_[truth[:q], 0 * truth[q:]]),
            "fit",
        ),
        ("full form, synthetic: IRF goes on", synthetic(clean, truth), "fit"),
        ('tail = "exclude", noisy records', noisy, "exclude"),
    ]
    print("| estimate | last 3 samples | end ratio | error, first 4 ms | error, whole IRF |")
    print("|---|---|---|---|---|")
    scale = np.abs(truth[:q]).max()
    for name, test, tail in rows:
        h = identify([test], irf=IRFSettings(tail=tail)).data[0, 0]
        e4 = np.abs(h[:410] - truth[:410]).max() / np.abs(truth[:410]).max()
        ew = np.abs(h - truth[:q]).max() / scale
        last = ", ".join(f"{x:.3g}" for x in h[-3:])
        print(f"| {name} | {last} | {end_ratio(h, m):.2f} | {e4:.2e} | {ew:.2e} |")


if __name__ == "__main__":
    run()
