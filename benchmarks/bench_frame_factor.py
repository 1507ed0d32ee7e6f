"""The frame case at other downsampling factors, with and without the repair (issue 28).

Run: ``python benchmarks/bench_frame_factor.py [--seeds 0 1 2 3 4] [--factors 1 2 3 4]
[--modes downsample lowpass] [--no-repair] [--horizon] [--delay 0] [--padding 2]
[--regularization none 1e-4 gcv]``.

The case of ``pyibs demo --case frame`` (every effect on, 25.6 kHz, 30 ms records,
integrated accelerations coupled as velocities, VPT, 12 pairs, 15 ms), with the records
band-limited before the estimate by the seed paper's remedy (its section "Limiting the
Frequency Content by Downsampling with Low-Pass Filter": ``pyibs.filtering``, the
8th-order Chebyshev low-pass at 80 % of the new Nyquist frequency, zero-phase) through
``pipeline.Settings(bandwidth=..., factor=...)``: "downsample" couples at ``fs / factor``
(15 ms = ``round(0.015 fs / factor)`` steps), "lowpass" at ``fs``. The assembled truth is
processed with the same settings (the library's convention: a prediction is scored
against the reference record processed as the parts' records were), so above the
filter's corner neither carries content; ``truth above corner`` prints the share of the
full-rate truth's RMS (15 ms, factor 1 processing) that the low-pass removes — what a
comparison with the unfiltered truth would add to every error.

Per factor: IBS, IBS with the repair (``predict_irfs(repair=True)``), LM-FBS on the same
IRFs, IBS on the exact (Newmark, ``dt = factor / fs``) IRFs; relative RMS errors at
A:301+Z and B:311+Z over 15 ms and over the first 5 ms; the passivity certificate's
ratio per part; the repair's time; IBS's response growth (the largest magnitude over the
window's second half over the first half's, no reference: the truth's beside it). Other
choices of the estimate: ``--delay`` (the index
convention, ``pipeline.Settings.delay``; the exact IRFs follow it), ``--padding`` (the
force window's padding in samples), ``--regularization`` (Tikhonov α or a rule,
``pipeline.Settings.regularization``); ``--horizon`` repairs only the window's ``n + 1``
samples (the coupling reads no later ones, so everything past them is free). Table: median
over the seeds (seed 0 in brackets when it is among them). Acceptance (issue 28): IBS over
15 ms ≤ 0.44 / 0.92 and over the first 5 ms ≤ 0.186 / 0.377.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

import pyibs
from bench_frame_horizon import measure, vp_irfs  # the frame case's one measurement
from pyibs import fbs, pipeline
from pyibs.filtering import lowpass_array
from pyibs.prediction import predict_irfs

WINDOW, EARLY = 0.015, 0.005  # s


def settings_for(
    factor: int, mode: str, regularization=None, delay=1, padding=2
) -> pipeline.Settings:
    return pipeline.Settings(record_length=0.03, onset_margin=pipeline.ONSET_MARGIN,
                             integrate=True, bandwidth=pipeline.bandwidth_mode(factor, mode),
                             factor=factor, regularization=regularization,
                             delay=delay, window_padding=padding)  # fmt: skip


def process(setup, tests, raw, settings):
    """VP IRFs, exact VP IRFs, force, truth, steps and early steps at ``settings``."""
    ref = pipeline.process_series(raw, settings)[0]
    fs = ref.fs
    n, early = round(WINDOW * fs), round(EARLY * fs)
    irfs, exact = vp_irfs(setup, tests, settings, fs, n + 1, delay=settings.delay)
    labels = [setup.load, setup.response]
    truth = {lab: ref.responses[0, ref.outputs.index(lab), :n] for lab in labels}
    return irfs, exact, {setup.load: ref.forces[0]}, truth, labels, n, early


def above_corner(setup, raw, factor: int) -> list[float]:
    """Share of the full-rate truth's RMS over 15 ms that the factor's low-pass removes."""
    ref = pipeline.process_series(raw, settings_for(1, "original"))[0]
    n = round(WINDOW * ref.fs)
    out = []
    for lab in (setup.load, setup.response):
        y = ref.responses[0, ref.outputs.index(lab)]
        low = lowpass_array(y, factor)
        out.append(float(np.sqrt(np.mean((y - low)[:n] ** 2) / np.mean(y[:n] ** 2))))
    return out


def rms(y, ref, n=None) -> float:
    y, ref = np.asarray(y)[:n], np.asarray(ref)[:n]
    return float(np.sqrt(np.mean((y - ref) ** 2) / np.mean(ref**2)))


def errors(resp, truth, labels, early, stable) -> list:
    """15 ms and first-5-ms errors at each label, then the stability verdict."""
    return [
        *(rms(resp[lab], truth[lab]) for lab in labels),
        *(rms(resp[lab], truth[lab], early) for lab in labels),
        bool(stable),
    ]


def growth(result, label) -> float:
    """Largest magnitude over the second half of the (valid) window over the first half's:
    a reference-free figure (a coupling's or the truth's; NaN for a stop before half)."""
    y = np.asarray(result[label] if isinstance(result, dict) else result.responses[label])
    valid = y.size if isinstance(result, dict) else result.n_valid
    half = y.size // 2
    return float(np.abs(y[half:valid]).max() / np.abs(y[:half]).max()) if valid > half else np.nan


def _fmt(vals) -> str:
    return " / ".join(f"{x:.3f}" for x in vals[:4]) + f", stable {vals[4]}"


def variants(case, interface, repair: bool, horizon: bool = False):
    """Rows ``name -> [errors..., stable]`` and notes of one factor."""
    irfs, exact, force, truth, labels, n, early = case
    rows, notes = {}, []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", pyibs.InstabilityWarning)
        pred = predict_irfs(irfs, interface, force, n, outputs=labels, certify=True)
        rows["IBS"] = errors(pred.coupled.responses, truth, labels, early, pred.coupled.stable)
        grown = " / ".join(f"{growth(pred.coupled, lab):.2f}" for lab in labels)
        grown_truth = " / ".join(f"{growth(truth, lab):.2f}" for lab in labels)
        notes.append(f"IBS response growth (max over the second half / first half) {grown}, "
                     f"truth {grown_truth}")  # fmt: skip
        parts = pred.certificate.parts
        notes.append("certificate " + ", ".join(
            f"{p.part} {p.status} {p.ratio:.3f} at {p.worst_hz / 1e3:.2f} kHz" for p in parts
        ))  # fmt: skip
        if repair:
            t0 = time.perf_counter()
            cut = irfs
            if horizon:  # only the window's samples: everything past them is free
                cut = [h.replace(data=h.data[..., : n + 1]) for h in irfs]
            fixed = predict_irfs(cut, interface, force, n, outputs=labels, repair=True)
            sec = time.perf_counter() - t0
            c = fixed.coupled
            rows["IBS, repaired"] = errors(c.responses, truth, labels, early, c.stable)
            notes.append(f"repair {sec:.1f} s: " + ", ".join(
                f"{p.part} {p.before:.3f} -> {p.after:.2g}, change {p.change:.3f} "
                f"(noise {p.noise:.3f}), {p.iterations} it" for p in fixed.repair.parts
            ))  # fmt: skip
        check = fbs.cross_check(irfs, interface, force, n)
        lm = {k: x[:n] for k, x in check.fbs.items()}
        rows["LM-FBS"] = errors(lm, truth, labels, early, True)
        ex = predict_irfs(exact, interface, force, n, outputs=labels).coupled
        rows["IBS, exact IRFs"] = errors(ex.responses, truth, labels, early, ex.stable)
    return rows, notes


def _regularization(text: str):
    return None if text == "none" else (text if text in ("gcv", "lcurve") else float(text))


def _options():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--factors", type=int, nargs="+", default=[1, 2, 3, 4])
    parser.add_argument("--modes", nargs="+", default=["downsample"],
                        choices=["downsample", "lowpass"])  # fmt: skip
    parser.add_argument("--no-repair", action="store_true")
    parser.add_argument("--horizon", action="store_true",
                        help="repair the window's n + 1 samples only")  # fmt: skip
    parser.add_argument("--delay", type=int, default=1, choices=[0, 1])
    parser.add_argument("--padding", type=int, default=2, help="force window padding")
    parser.add_argument("--regularization", nargs="+", default=["none"],
                        help="Tikhonov alpha (float), gcv, lcurve or none")  # fmt: skip
    return parser.parse_args()


def _print_table(table, seeds) -> None:
    print(f"\nseeds {seeds}: median relative RMS error (seed 0 in brackets)\n")
    print("| factor | variant | A:301+Z 15 ms | B:311+Z 15 ms | A 5 ms | B 5 ms | stable |")
    print("|---|---|---|---|---|---|---|")
    for (factor, mode, reg, name), by_seed in table.items():
        med = np.median(np.array([v[:4] for v in by_seed.values()]), axis=0)
        zero = by_seed.get(0)
        cells = [f"{m:.3f}" + ("" if zero is None else f" ({zero[i]:.3f})")
                 for i, m in enumerate(med)]  # fmt: skip
        stab = sum(bool(v[4]) for v in by_seed.values())
        label = f"{factor} ({mode})" if factor > 1 else "1"
        label += "" if reg == "none" else f", regularization {reg}"
        print(f"| {label} | {name} | " + " | ".join(cells) + f" | {stab}/{len(by_seed)} |")


def main() -> None:
    opts = _options()
    table: dict[tuple, dict[int, list]] = {}
    for seed in opts.seeds:
        t0 = time.perf_counter()
        setup, tests, raw = measure(seed)
        print(f"seed {seed}: measured in {time.perf_counter() - t0:.1f} s", flush=True)
        runs = [(q, m, r) for q in opts.factors for r in opts.regularization
                for m in (opts.modes if q > 1 else ["original"])]  # fmt: skip
        for factor, mode, reg in runs:
            t0 = time.perf_counter()
            s = settings_for(factor, mode, _regularization(reg), opts.delay, opts.padding)
            case = process(setup, tests, raw, s)
            rows, notes = variants(case, setup.interface, not opts.no_repair, opts.horizon)
            high = above_corner(setup, raw, factor) if factor > 1 else [0.0, 0.0]
            print(f"  factor {factor} {mode}, regularization {reg}: {case[5]} steps, IRFs of "
                  f"{case[0][0].n_samples} samples, truth above corner {high[0]:.3f} / "
                  f"{high[1]:.3f}, {time.perf_counter() - t0:.1f} s", flush=True)  # fmt: skip
            for note in notes:
                print("    " + note)
            for name, vals in rows.items():
                print(f"    {name}: {_fmt(vals)}", flush=True)
                table.setdefault((factor, mode, reg, name), {})[seed] = vals
    _print_table(table, opts.seeds)


if __name__ == "__main__":
    main()
