"""CPU time of one job run (issue 26: "the job's CPU time drops"), in this install.

Run with each install to compare two commits on the same files::

    pyibs lab export --out /tmp/jobx --format native --quantity velocity   # once, by either
    BASE/.ci-venv/bin/python benchmarks/bench_job_cpu.py /tmp/jobx/job.toml
    HEAD/.ci-venv/bin/python benchmarks/bench_job_cpu.py /tmp/jobx/job.toml [--no-gates]

``run_job(load_job(JOB), write=False)`` once to warm up (imports, caches), then
``--repeat`` times; printed: the median process CPU time and every run's.
``--recommended`` runs the same job without its ``recipe = "paper"`` line (a copy beside
it, ``job_recommended.toml``). ``--no-gates`` replaces the job's quality gates and per-hit
quality (issue 29: ``pyibs.job.run.job_gates``, ``pyibs.job.run._quality``) by no-ops: a
measurement of the prediction path alone, not a product option (commits before the gates
have neither).
"""

from __future__ import annotations

import argparse
import re
import statistics
import time
from pathlib import Path

from pyibs.job import load_job, run_job


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("job", type=Path)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--recommended", action="store_true")
    parser.add_argument("--no-gates", action="store_true")
    opts = parser.parse_args()
    if opts.no_gates:  # where run_job looks them up, as a test's monkeypatch does
        from unittest import mock

        mock.patch("pyibs.job.run.job_gates", lambda *args, **kw: ()).start()
        mock.patch("pyibs.job.run._quality", lambda job, raw: None).start()
    path = opts.job
    if opts.recommended:
        text = re.sub(r'(?m)^recipe = "paper".*\n', "", path.read_text(encoding="utf-8"))
        path = path.with_name("job_recommended.toml")
        path.write_text(text, encoding="utf-8")
    run_job(load_job(path), write=False)
    times = []
    for _ in range(opts.repeat):
        t0 = time.process_time()
        run_job(load_job(path), write=False)
        times.append(time.process_time() - t0)
    what = ("recommended" if opts.recommended else "the job's recipe") + (
        ", gates replaced by no-ops" if opts.no_gates else ""
    )
    runs = ", ".join(f"{t:.2f}" for t in times)
    print(f"{path.name} ({what}): median {statistics.median(times):.3f} s CPU ({runs})")


if __name__ == "__main__":
    main()
