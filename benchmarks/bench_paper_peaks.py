"""The paper's peak count (``metrics.paper_score``) beside the raw one (``metrics.score``).

For each named laboratory (``LabConfig.ideal()``, ``LabConfig.v1()``: today's), seeds
0-2, the paper's four material x tip cases and d, v, a: the reference's peaks in the
window (raw rule, paper rule) and the peaks a full-bandwidth time-domain IBS prediction
(recipe "paper") gets under each rule. Then the 24 development scenarios' references
scored against themselves at every study bandwidth (the acceptance's "all its peaks").

    python benchmarks/bench_paper_peaks.py [--seeds 0 1 2] [--duration 0.1] [--out FILE]

Records are ``--duration`` s long (the time-domain IRFs use 50 ms of them), 20 impacts.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
import warnings

import numpy as np

import pyibs
from pyibs import downsample, metrics
from pyibs.lab import LabConfig, paper_experiment, scenario_set, simulate
from pyibs.lab.config import coupling_window
from pyibs.study import PAPER_FACTORS

QUANTITIES = ("displacement", "velocity", "acceleration")
CASES = [(m, t) for m in ("aluminium", "pom") for t in ("vinyl", "steel")]
SERIES = {"displacement": 0, "velocity": 0, "acceleration": 0}


def _mirror(parts):
    return {p: {f"{p}:1": f"{p}:2", f"{p}:2": f"{p}:1"} for p in parts}


def one_case(lab, quantity):
    """Raw and paper scores of the S1 + S2 prediction at S0's driving point."""
    parts = [p for p in lab.rods if p != "S0"]
    s0 = lab.rods["S0"]
    tests = {p: lab.series[p][quantity] for p in parts}
    ref = lab.series["S0"][quantity]
    interface = [(f"S{i}:2", f"S{i + 1}:1") for i in range(1, len(parts))]
    window = coupling_window(lab.material, s0)
    pred = pyibs.predict(
        tests, interface, {"S1:1": ref[0]}, recipe="paper", reference=ref,
        compare={"S1:1": "S0:1"}, symmetry=_mirror(parts), duration=window,
        t_return=s0.t_return, mass=s0.mass,
    )  # fmt: skip
    res, y = pred.coupled, pred.references["S1:1"]
    rigid = None
    if quantity != "acceleration":
        f = pred.force["S1:1"]
        rigid = metrics.rigid_body_motion(f, s0.mass, res.dt, res.offset + res.n_steps, quantity)
        rigid = rigid[res.offset :]
    paper = metrics.paper_score(
        y, np.array(res.response("S1:1")), res.dt, t_return=s0.t_return,
        time_tol=pred.time_tolerance, quantity=quantity, rigid_body=rigid,
        n_valid=res.n_valid,
    )  # fmt: skip
    return pred.validation["S1:1"], paper


def _self_scores(lab, quantity):
    """Paper peaks and whether the reference gets all of them against itself, per factor."""
    s0 = lab.rods["S0"]
    out = {}
    for factor in (1, *PAPER_FACTORS.get(lab.material, (2, 3, 4, 5))):
        test = downsample(lab.series["S0"][quantity][0], factor)
        dt = 1 / test.fs
        n = round(coupling_window(lab.material, s0) / dt)
        f = test.forces[0]
        k0 = max(int(np.flatnonzero(np.abs(f) > lab.config.trigger_level)[0]) - 3, 0)
        y = test.responses[0, 0, k0 : k0 + n]
        rigid = None
        if quantity != "acceleration":
            rigid = metrics.rigid_body_motion(f[k0:], s0.mass, dt, n, quantity)
        s = metrics.paper_score(
            y, y, dt, t_return=s0.t_return, quantity=quantity, rigid_body=rigid
        )
        raw = metrics.score(y, y, dt, time_tol=metrics.time_tolerance(s0.t_return, dt),
                            quantity=quantity, rigid_body=rigid)  # fmt: skip
        out[factor] = (s.n_reference_peaks, s.peaks == s.n_reference_peaks > 0,
                       raw.n_reference_peaks, raw.peaks)  # fmt: skip
    return out


def paper_cases(seeds, duration):
    rows = []
    for name, make in (("ideal", LabConfig.ideal), ("v1", LabConfig.v1)):
        cfg = dataclasses.replace(make(), duration=duration)
        for material, tip in CASES:
            for seed in seeds:
                lab = paper_experiment(material, tip, seed=seed, config=cfg)
                for q in QUANTITIES:
                    raw, paper = one_case(lab, q)
                    rows.append((name, material, tip, seed, q, raw, paper))
                    print(
                        f"{name:5s} {material:9s} {tip:5s} {seed} {q[:4]}  ref peaks raw "
                        f"{raw.n_reference_peaks:3d} paper {paper.n_reference_peaks:2d}  "
                        f"predicted raw {raw.symbol:6s} ({raw.peaks}) paper {paper.peaks}"
                        f"{'¹' if paper.initial_peak_wrong else ''}",
                        flush=True,
                    )
    return rows


def development(duration):
    rows = []
    for scen in scenario_set("development"):
        scen = dataclasses.replace(scen, duration=duration, n_impacts=1)
        lab = simulate(scen, config=LabConfig.v1())
        for q in scen.quantities:
            for factor, (n_p, all_p, n_raw, raw_peaks) in _self_scores(lab, q).items():
                rows.append((scen.name, q, factor, n_p, all_p, n_raw, raw_peaks))
    return rows


def _paper_symbol(p):
    return f"{p.peaks}{'¹' if p.initial_peak_wrong else ''}"


def _summary(rows):
    head = (
        "| laboratory | material | tip | q | reference peaks raw | paper | predicted raw | paper |"
    )
    lines = [head, "|---|---|---|---|---|---|---|---|"]
    groups = {}
    for name, mat, tip, _, q, raw, paper in rows:
        groups.setdefault((name, mat, tip, q), []).append((raw, paper))
    for (name, mat, tip, q), items in groups.items():
        lines.append(
            f"| {name} | {mat} | {tip} | {q[0]} | "
            f"{', '.join(str(r.n_reference_peaks) for r, _ in items)} | "
            f"{', '.join(str(p.n_reference_peaks) for _, p in items)} | "
            f"{' '.join(r.symbol for r, _ in items)} | "
            f"{', '.join(_paper_symbol(p) for _, p in items)} |"
        )
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument("--duration", type=float, default=0.1)
    ap.add_argument("--out", default=None)
    ap.add_argument("--skip-development", action="store_true")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    warnings.simplefilter("ignore", pyibs.InstabilityWarning)  # the scores say it
    rows = paper_cases(args.seeds, args.duration)
    text = [_summary(rows)]
    if not args.skip_development:
        dev = development(0.05)
        bad = [r for r in dev if not r[4]]
        n_p = [r[3] for r in dev]
        text.append(
            f"\ndevelopment set (v1, 24 scenarios x quantities x study factors, {len(dev)} "
            f"references): all paper peaks against itself in {len(dev) - len(bad)}; paper "
            f"peaks per window {min(n_p)}-{max(n_p)} (median {int(np.median(n_p))}); raw rule "
            f"against itself all peaks in {sum(r[6] == r[5] > 0 for r in dev)}"
        )
        text += [f"  missed: {r}" for r in bad]
    text.append(f"\n{time.perf_counter() - t0:.0f} s")
    out = "\n".join(text)
    print(out)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(out + "\n")


if __name__ == "__main__":
    main()
