"""The execution layer: the study grid and a bootstrap on three executors, side by side.

Run: ``python benchmarks/bench_sweep.py [--quick] [--resamples 200]``.

1. Overhead: empty tasks sharing a 16 MiB input (sent once per worker); start-up and
   cost per task from sweeps of 20 and 1020 tasks.
2. The study grid (``StudyConfig()``, the paper's laboratory; ``--quick``: the reduced
   grid on 0.1 s records), one task per (material, tip) group — laboratory, then every
   case of the group (its caches live in the task; ``group_task``, what
   ``run_paper_study`` and ``pyibs demo --jobs N`` run) — serial, on 2 local processes and
   on a 2-worker ``dask.distributed.LocalCluster`` (processes, one thread each). The
   results are compared for bit identity. Overhead per task:
   ``(wall × workers − Σ task times) / tasks`` (start-up, transfers and idle workers).
3. 200 bootstrap resamples of one laboratory case (aluminium, steel tip, velocity,
   20 impacts, 50 ms used per record), on the same three executors.

Peak memory: the largest resident set of this process and of its finished children.
"""

from __future__ import annotations

import argparse
import logging
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np


def empty_task(inputs, params, seed):
    return params


def _peak_mib() -> tuple[float, float]:
    me = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return me, kids


def _executors(client):
    return [("serial", {}), ("2 processes", {"jobs": 2}), ("LocalCluster 2", {"executor": client})]


def overhead(client) -> list[tuple]:
    """Start-up and per-task cost from sweeps of 20 and 1020 empty tasks (linear fit)."""
    from pyibs.execution import run_tasks

    shared = np.ones(2 * 1024 * 1024)  # 16 MiB
    rows = []
    for name, kw in _executors(client):
        walls = {}
        for n in (20, 1020):
            sweep = run_tasks(empty_task, range(n), inputs=shared, **kw)
            walls[n] = sweep.wall_time
        per = (walls[1020] - walls[20]) / 1000
        start = walls[20] - 20 * per
        rows.append((name, sweep.workers, f"{walls[1020]:.2f}", f"{start:.2f}",
                     f"{per * 1e3:.2f}"))  # fmt: skip
    return rows


def study(client, quick: bool) -> tuple[list[tuple], int]:
    from pyibs.execution import run_tasks
    from pyibs.lab import LabConfig
    from pyibs.study import StudyConfig
    from pyibs.study.runner import group_task

    config = StudyConfig.quick() if quick else StudyConfig()
    lab = LabConfig(duration=0.1) if quick else None
    # longest groups first: the workers take the cases in this order
    groups = sorted(config.groups(), key=lambda g: -len(config.cases(g)))
    rows, first = [], None
    for name, kw in _executors(client):
        t0 = time.process_time()
        sweep = run_tasks(group_task, groups, inputs=(0, lab, config), **kw)
        cpu_here = time.process_time() - t0
        assert not sweep.failed, sweep.failed[0].error
        busy = sum(o.seconds for o in sweep.outcomes)
        cpu = sum(o.cpu_seconds for o in sweep.outcomes)
        per = (sweep.wall_time * sweep.workers - busy) / len(groups)
        same = "reference" if first is None else str(_identical(first, sweep.values))
        first = first or sweep.values
        n_cases = sum(len(v[0]) for v in sweep.values)
        rows.append((name, sweep.workers, len(groups), n_cases, f"{sweep.wall_time:.1f}",
                     f"{busy:.1f}", f"{cpu:.1f}", f"{per:.2f}", f"{cpu_here:.1f}",
                     same))  # fmt: skip
    return rows, len(config.cases())


def _identical(a, b) -> bool:
    for (ra, _, _), (rb, _, _) in zip(a, b, strict=True):
        for x, y in zip(ra, rb, strict=True):
            tx, ty = x.traces, y.traces
            rec_x = {
                k: val for k, val in x.study_record().as_dict().items() if not k.endswith("time_s")
            }
            rec_y = {
                k: val for k, val in y.study_record().as_dict().items() if not k.endswith("time_s")
            }
            if rec_x != rec_y:
                return False
            for f in ("drive_ibs", "far_ibs", "interface_force"):
                if not np.array_equal(getattr(tx, f), getattr(ty, f), equal_nan=True):
                    return False
    return True


def bootstrap_case(client, n: int) -> tuple[list[tuple], str]:
    from pyibs.job import load_job, run_job
    from pyibs.job.bootstrap import bootstrap
    from pyibs.lab import LabConfig, paper_experiment
    from pyibs.lab.export import export_experiment

    with tempfile.TemporaryDirectory() as tmp:
        exp = paper_experiment("aluminium", "steel", seed=0, config=LabConfig(duration=0.1))
        export_experiment(exp, tmp, format="native", quantities=("velocity",))
        job = load_job(Path(tmp) / "job.toml")
        t0 = time.perf_counter()
        full = run_job(job, write=False)
        t_full = time.perf_counter() - t0
        rows, first = [], None
        for name, kw in _executors(client):
            boot = bootstrap(job, n, seed=0, result=full, **kw)
            same = (
                "reference"
                if first is None
                else str(
                    all(np.array_equal(first.samples[d], boot.samples[d]) for d in boot.samples)
                )
            )
            first = first or boot
            wall = boot.info.wall_time
            rows.append((name, boot.info.workers, n, f"{wall:.2f}", f"{wall / n * 1e3:.1f}",
                         f"{boot.info.task_wall:.2f}", f"{boot.info.task_cpu:.2f}",
                         f"{boot.diverged_fraction:.1%}", same))  # fmt: skip
        from pyibs.job.bootstrap_report import peak_table
        from pyibs.study.tables import to_markdown

        table = to_markdown(peak_table(first))
    return rows, f"Full-data run (identify + couple + score): {t_full:.3f} s.\n\n{table}"


def _table(header, rows) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="the reduced study grid")
    parser.add_argument("--resamples", type=int, default=200)
    opts = parser.parse_args()
    from distributed import Client, LocalCluster

    load = os.getloadavg()[0]
    with (
        LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
            silence_logs=logging.ERROR,
        ) as cluster,
        Client(cluster) as client,
    ):  # fmt: skip
        t_over = overhead(client)
        t_boot, peaks = bootstrap_case(client, opts.resamples)
        t_study, n_cases = study(client, opts.quick)
    me, kids = _peak_mib()
    print(f"load average at start {load:.2f}, at end {os.getloadavg()[0]:.2f}\n")
    print("Empty tasks sharing a 16 MiB input (sweeps of 20 and 1020 tasks)\n")
    print(_table(("executor", "workers", "wall s (1020 tasks)", "start-up s",
                  "ms per task"), t_over))  # fmt: skip
    print(f"\nStudy grid ({'quick' if opts.quick else 'full'}: {n_cases} cases), one task "
          "per (material, tip) group\n")  # fmt: skip
    print(_table(("executor", "workers", "tasks", "cases", "wall s", "Σ task wall s",
                  "Σ task CPU s", "overhead s per task", "CPU s here", "bit-identical"),
                 t_study))  # fmt: skip
    print(f"\nBootstrap of one laboratory case, {opts.resamples} resamples\n")
    print(_table(("executor", "workers", "resamples", "wall s", "ms per resample",
                  "Σ task wall s", "Σ task CPU s", "diverged", "bit-identical"),
                 t_boot))  # fmt: skip
    print(f"\n{peaks}")
    print(f"peak RSS: this process {me:.0f} MiB, largest finished child {kids:.0f} MiB")


if __name__ == "__main__":
    main()
