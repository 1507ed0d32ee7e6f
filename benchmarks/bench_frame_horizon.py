"""The frame case with continued IRFs: 5 and 15 ms against LM-FBS and exact IRFs (issue 28).

Run: ``python benchmarks/bench_frame_horizon.py [--seeds 0] [--starts 1 8] [--rtol 1e-3]
[--decays 1e-3] [--margins 0]`` (``--starts`` with no value: no realised variants).

The case of ``pyibs demo --case frame`` (``pyibs.cli.frame``: every effect on, 25.6 kHz,
30 ms records, integrated accelerations coupled as velocities, VPT, 12 pairs, 384
steps = 15 ms), rebuilt here from the public API so that its IRFs can be continued:

- **IBS**: the case's own coupling (:func:`pyibs.prediction.predict_irfs`);
- **continued from the record's end** (``start`` = N): identical within 15 ms (the window
  ends before the record; reported to show it);
- **realised from ``start``** (the record's first ``start`` samples kept, the rest the
  ERA realisation of samples 1 … ``--last`` − 1 (the records' last 100 samples grow
  fiftyfold: the estimator's end), Hankel singular values above ``rtol``; no rigid
  term: the case's Rayleigh damping damps the rigid modes, which ERA takes as poles):
  the state-space continuation as a model of the kernel, which drops what no
  low-order model explains; its certificate (:func:`pyibs.continuation.
  certify_continuation` at each part's interface DOFs, ``start`` 1 only) is printed;
- **repaired** (:func:`pyibs.positive_real.repair_passivity`, ``predict_irfs(repair=True)``
  at the defaults; other ``decay`` / ``margin`` values through the function): each part's
  interface kernel projected onto the passive kernels; alone, with the continuation from
  the record's end, and on the exact IRFs (left unchanged). Printed per part: the change
  against the reciprocity defect's noise estimate and against the actual error (the
  estimated kernel less the exact one over the exact IRFs' samples, same balanced units),
  and the repair's time;
- **LM-FBS** on the same IRFs and **IBS with exact IRFs** (Newmark, through the case's
  VPT), as the demo reports them.

Errors are relative RMS against the assembled truth's record at A:301+Z (the load) and
B:311+Z (the response), over 15 ms and over the first 5 ms. Acceptance (issue 28): IBS
over 15 ms ≤ 0.44 / 0.92 and over the first 5 ms ≤ 0.186 / 0.377.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

import pyibs
from pyibs import fbs, pipeline, vpt
from pyibs.continuation import fit_continuation
from pyibs.lab import LabConfig, frame_and_beam_setup, measure_frame
from pyibs.lab.frame_tests import assembled
from pyibs.models import frame_and_beam, newmark_irf
from pyibs.positive_real import certify_continuation, repair_passivity
from pyibs.prediction import predict_irfs

FS = 25600.0
N_STEPS = 384
EARLY = round(0.005 * FS)
RAYLEIGH = (30.0, 1e-7)


def measure(seed: int):
    """The setup, the parts' raw series and the assembly's raw load series of one seed
    (``benchmarks/bench_frame_factor.py`` measures its cases here too)."""
    cfg = LabConfig(fs=FS, duration=0.05, pretrigger=0.005, n_impacts=5,
                    accelerometer_range=1e5)  # fmt: skip
    setup = frame_and_beam_setup(frame_and_beam(rayleigh=RAYLEIGH), config=cfg)
    tests = {n: measure_frame(p, config=cfg, tip="plastic", seed=seed)
             for n, p in setup.parts.items()}  # fmt: skip
    truth_part = assembled(list(setup.parts.values()), setup.node_interface)
    raw = measure_frame(truth_part, hits=[setup.load], channels=[setup.load, setup.response],
                        config=cfg, tip="plastic", seed=seed + 1)[setup.load]  # fmt: skip
    return setup, tests, raw


def case(seed: int):
    """IRFs at the virtual points, exact IRFs, load, truth and interface of one seed."""
    setup, tests, raw = measure(seed)
    settings = pipeline.Settings(record_length=0.03, onset_margin=pipeline.ONSET_MARGIN,
                                 integrate=True)  # fmt: skip
    irfs, exact = vp_irfs(setup, tests, settings, FS, N_STEPS + 1)
    ref = pipeline.process_series(raw, settings)[0]
    labels = [setup.load, setup.response]
    truth = {lab: ref.responses[0, ref.outputs.index(lab), :N_STEPS] for lab in labels}
    return irfs, exact, {setup.load: ref.forces[0]}, truth, setup.interface, labels


def vp_irfs(setup, tests, settings, fs: float, n_exact: int, delay: int = 1):
    """Each part's IRFs at its virtual points, estimated from ``tests`` at ``settings``,
    and the exact (Newmark) ones at sampling rate ``fs``, ``n_exact`` samples."""
    irfs, exact = [], []
    for name, part in setup.parts.items():
        cols = [
            pipeline.estimate_column(pipeline.process_series(t, settings)[0], settings)
            for t in tests[name].values()
        ]
        keep = [setup.load] if name == "A" else [setup.response]
        tr = vpt.transformation(setup.points[name], part.sensors, part.impacts, keep=keep)
        irfs.append(vpt.transform(pyibs.ImpulseResponse.from_blocks(cols), tr))
        dofs = list(dict.fromkeys(tr.channels + tr.impacts))
        h = newmark_irf(part.model, 1 / fs, n_exact, "velocity", dofs, delay=delay)
        exact.append(vpt.transform(h, tr))
    return irfs, exact


def rms(y, ref, n=None) -> float:
    y, ref = np.asarray(y)[:n], np.asarray(ref)[:n]
    return float(np.sqrt(np.mean((y - ref) ** 2) / np.mean(ref**2)))


def interface_dofs(part, interface) -> list[str]:
    return [d for pair in interface for d in pair[:2] if d is not None and d in part.inputs]


def _balanced(k, scale):
    d = 1.0 / np.sqrt(scale)
    return k * d[:, None, None] * d[None, :, None]


def actual_error(est, exact, dofs) -> float:
    """RMS of the estimated interface kernel less the exact one over the exact kernel's RMS
    (balanced by the exact driving points, the exact record's samples)."""
    k = est.data[np.ix_([est.outputs.index(d) for d in dofs], [est.inputs.index(d) for d in dofs])]
    e = exact.data[np.ix_([exact.outputs.index(d) for d in dofs],
                          [exact.inputs.index(d) for d in dofs])]  # fmt: skip
    scale = np.sqrt(np.mean(np.einsum("iij->ij", e) ** 2, axis=1))
    k, e = _balanced(k[..., : e.shape[-1]], scale), _balanced(e, scale)
    return float(np.sqrt(np.mean((k - e) ** 2) / np.mean(e**2)))


def repaired_variants(irfs, exact, interface, force, labels, opts) -> dict:
    """The repair at each decay and margin, with the continuation, and on exact IRFs."""
    out = {}
    for decay in opts.decays:
        for margin in opts.margins:
            rep = repair_passivity(irfs, interface, decay=decay, margin=margin)
            name = f"repaired, decay {decay:g}, margin {margin:g}"
            for p, h, e in zip(rep.parts, irfs, exact, strict=True):
                before = actual_error(h, e, p.dofs)
                after = actual_error(rep.irfs[irfs.index(h)], e, p.dofs)
                ratio = "–" if p.change_over_noise is None else f"{p.change_over_noise:.2f}"
                print(f"  {name}, part {p.part}: ratio {p.before:.3f} -> {p.after:.2g}, "
                      f"change {p.change:.3f} (noise estimate {p.noise:.3f}: "
                      f"{ratio}; actual error {before:.3f} -> {after:.3f}), "
                      f"{p.iterations} iterations")  # fmt: skip
            print(f"  {name}: {rep.seconds:.2f} s")
            out[name] = predict_irfs(list(rep.irfs), interface, force, N_STEPS,
                                     outputs=labels).coupled  # fmt: skip
            if decay == opts.decays[0] and margin == opts.margins[0]:
                end = [fit_continuation(h) for h in rep.irfs]
                out[name + ", continued from the end"] = pyibs.couple(
                    list(rep.irfs), interface, force, N_STEPS, outputs=labels, continuations=end
                )
    t0 = time.perf_counter()
    rep = repair_passivity(exact, interface)
    same = all(a is b for a, b in zip(rep.irfs, exact, strict=True))
    print(f"  exact IRFs repaired: unchanged {same} ({time.perf_counter() - t0:.2f} s)")
    out["IBS, exact IRFs, repaired"] = predict_irfs(
        exact, interface, force, N_STEPS, outputs=labels, repair=True
    ).coupled
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--starts", type=int, nargs="*", default=[1, 24])
    parser.add_argument("--decays", type=float, nargs="+", default=[1e-3])
    parser.add_argument("--margins", type=float, nargs="+", default=[0.0])
    parser.add_argument(
        "--last",
        type=int,
        default=500,
        help="the fit window's end (the records grow from about sample 650)",
    )
    parser.add_argument("--rtol", type=float, nargs="+", default=[1e-2, 1e-3])
    opts = parser.parse_args()
    rows: dict[str, list] = {}
    for seed in opts.seeds:
        t0 = time.perf_counter()
        irfs, exact, force, truth, interface, labels = case(seed)
        print(f"seed {seed}: case built in {time.perf_counter() - t0:.1f} s; IRFs of "
              f"{irfs[0].n_samples} samples")  # fmt: skip
        n = N_STEPS
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", pyibs.InstabilityWarning)
            variants = {
                "IBS": predict_irfs(irfs, interface, force, n, outputs=labels).coupled,
                "IBS, exact IRFs": predict_irfs(
                    exact, interface, force, n, outputs=labels
                ).coupled,
            }
            check = fbs.cross_check(irfs, interface, force, n)
            end = [fit_continuation(h) for h in irfs]
            variants["continued from the record's end"] = pyibs.couple(
                irfs, interface, force, n, outputs=labels, continuations=end
            )
            variants.update(repaired_variants(irfs, exact, interface, force, labels, opts))
            for start in opts.starts:
                for rtol in opts.rtol:
                    t0 = time.perf_counter()
                    conts = [fit_continuation(h, start=start, rtol=rtol, window=(1, opts.last))
                             for h in irfs]  # fmt: skip
                    t_fit = time.perf_counter() - t0
                    t0 = time.perf_counter()
                    pairs = zip(irfs, conts, strict=True) if start == 1 else ()
                    certs = [certify_continuation(h, c, interface_dofs(h, interface))
                             for h, c in pairs]  # fmt: skip
                    t_cert = time.perf_counter() - t0
                    name = f"realised from {start}, rtol {rtol:g}"
                    res = pyibs.couple(irfs, interface, force, n, outputs=labels,
                                       continuations=conts)  # fmt: skip
                    variants[name] = res
                    print(f"  {name}: orders {[c.order for c in conts]}, clipped "
                          f"{[c.clipped for c in conts]}, misfit "
                          f"{[round(c.misfit, 4) for c in conts]}, certificate "
                          f"{[(c.status, round(c.lower, 4)) for c in certs]}, fit {t_fit:.2f} s, "
                          f"certificate {t_cert:.2f} s, stable {res.stable}")  # fmt: skip
        for name, res in variants.items():
            rows.setdefault(name, []).append(
                [rms(res.responses[lab], truth[lab]) for lab in labels]
                + [rms(res.responses[lab], truth[lab], EARLY) for lab in labels]
                + [res.stable]
            )
        rows.setdefault("LM-FBS", []).append(
            [rms(check.fbs[lab][:n], truth[lab]) for lab in labels]
            + [rms(check.fbs[lab][:n], truth[lab], EARLY) for lab in labels]
            + [True]
        )
    print(f"\nseeds {opts.seeds}: median relative RMS error against the assembled truth\n")
    print("| variant | A:301+Z 15 ms | B:311+Z 15 ms | A 5 ms | B 5 ms | stable |")
    print("|---|---|---|---|---|---|")
    for name, vals in rows.items():
        arr = np.array([v[:4] for v in vals])
        med = np.median(arr, axis=0)
        stab = sum(bool(v[4]) for v in vals)
        print(f"| {name} | {med[0]:.3f} | {med[1]:.3f} | {med[2]:.3f} | {med[3]:.3f} | "
              f"{stab}/{len(vals)} |")  # fmt: skip


if __name__ == "__main__":
    main()
