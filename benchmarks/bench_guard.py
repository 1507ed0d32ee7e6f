"""The coupling's divergence guard before and after issue 28, on the quick study's couplings.

Run: ``python benchmarks/bench_guard.py [--seeds 0 1 ...] [--lab-duration 0.1]``.

Every case of ``StudyConfig.quick()`` (the laboratory of ``pyibs demo --quick``:
``LabConfig(duration=0.1)``) is run twice through the study's own runner, with the
coupling's guard at the old growth factor (10⁴) and at the new one
(:data:`pyibs.assembly.COUPLING_GROWTH`: 3, 10 for displacements); no reference enters
the guard. For each coupling the benchmark records the relative RMS error against the
reference with the old guard (the full response), the new guard's verdict, and — for
couplings that are not integrated accelerations — LM-FBS on the same IRFs and force
(:func:`pyibs.fbs.cross_check`), scored against the same reference.

A coupling *agrees* with its reference when its error is within 1.5 × LM-FBS's (where
LM-FBS is computed). Printed: the alarm rate of the new guard on agreeing couplings
(acceptance: no alarm in ≥ 95 %), and the couplings off by more than 3 still called
stable by either guard (acceptance: none with the new one).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

import pyibs.assembly as assembly
from pyibs import fbs, metrics
from pyibs.lab import LabConfig, paper_experiment
from pyibs.study import INTERFACE, StudyConfig
from pyibs.study import variants as study_variants
from pyibs.study.runner import Runner

OLD_GROWTH = dict.fromkeys(("displacement", "velocity", "acceleration"), 1e4)


def _fbs_error(runner: Runner, case) -> float:
    """LM-FBS on the case's IRFs and force, scored as the study scores IBS (NaN for
    integrated accelerations, whose coupled quantity is not the reference's)."""
    c, _ = study_variants.effective_case(runner, case)
    if c.integrated or case.interface == "joint":
        return float("nan")
    parts = [runner.irf(c, "S1"), runner.irf(c, "S2")]
    f_drive, y_drive, _, _ = runner.reference(c, "S0:1", c.bandwidth, c.factor)
    n, _ = runner._steps(c, parts[0], y_drive)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check = fbs.cross_check(parts, INTERFACE, {"S1:1": f_drive}, n)
    off = check.ibs.offset
    ref = np.asarray(y_drive)[off : off + n]
    return float(metrics.rms_error(np.asarray(check.fbs["S1:1"][:n]), ref))


def _run(runner: Runner, case, growth: float):
    assembly.COUPLING_GROWTH = growth
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = runner.run(case)
    finally:
        assembly.COUPLING_GROWTH = NEW_GROWTH
    return r.errors["error_rms"], bool(r.info["stable"])


NEW_GROWTH = assembly.COUPLING_GROWTH


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--lab-duration", type=float, default=0.1)
    opts = parser.parse_args()
    config = StudyConfig.quick()
    lab = LabConfig(duration=opts.lab_duration)
    rows = []
    t0 = time.perf_counter()
    for seed in opts.seeds:
        for group in config.groups():
            exp = paper_experiment(*group, seed=seed, config=lab)
            runner = Runner({group: exp}, config)
            for case in config.cases(group):
                old_err, old_stable = _run(runner, case, OLD_GROWTH)
                new_err, new_stable = _run(runner, case, NEW_GROWTH)
                rows.append((seed, case, old_err, old_stable, new_err, new_stable,
                             _fbs_error(runner, case)))  # fmt: skip
    wall = time.perf_counter() - t0
    fbs_rows = [r for r in rows if np.isfinite(r[6])]
    agree = [r for r in fbs_rows if r[2] <= 1.5 * r[6]]
    alarms = [r for r in agree if not r[5]]
    print(f"{len(rows)} couplings ({len(opts.seeds)} seeds), {wall:.0f} s")
    print(f"LM-FBS computed for {len(fbs_rows)}; agreeing (IBS ≤ 1.5 × LM-FBS): {len(agree)}")
    rate = 1 - len(alarms) / max(len(agree), 1)
    print(f"new guard: no alarm on {len(agree) - len(alarms)} of {len(agree)} ({rate:.1%})")
    for label, cut in (("off by at most 3", 3.0), ("off by less than 1", 1.0)):
        sub = [r for r in agree if r[2] <= cut]
        bad = [r for r in sub if not r[5]]
        print(f"  of those {label}: no alarm on {len(sub) - len(bad)} of {len(sub)} "
              f"({1 - len(bad) / max(len(sub), 1):.1%})")  # fmt: skip
    for r in alarms:
        print(f"  alarm: seed {r[0]} {r[1]} error {r[2]:.3g} (LM-FBS {r[6]:.3g})")
    for label, err, stable in (("old", 2, 3), ("new", 4, 5)):
        off = [r for r in rows if not (r[err] <= 3)]
        still = [r for r in off if r[stable]]
        print(f"{label} guard: {len(off)} couplings off by > 3, {len(still)} of them stable")
        for r in still:
            print(f"  stable beside error {r[err]:.3g}: seed {r[0]} {r[1]}")
    off_old = [r for r in rows if not (r[2] <= 3)]
    caught = [r for r in off_old if not r[5]]
    print(f"off by > 3 with the old guard's full response: {len(off_old)}, "
          f"the new guard stops {len(caught)}")  # fmt: skip
    flipped = [r for r in rows if r[3] and not r[5]]
    print(f"stable before, diverged now: {len(flipped)} of {len(rows)}")
    for r in flipped:
        ratio = r[2] / r[6] if np.isfinite(r[6]) else float("nan")
        print(f"  seed {r[0]} {r[1]}: error {r[2]:.3g} → {r[4]:.3g}, IBS/LM-FBS {ratio:.3g}")


if __name__ == "__main__":
    main()
