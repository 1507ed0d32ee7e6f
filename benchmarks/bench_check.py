"""Time of ``pyibs config --check`` on the tutorial's files (issue 18, item 3; aim < 2 s).

Exports the tutorial's series (UFF 58 ASCII, velocity, 0.2 s records of 10 impacts, seed
0) into a temporary folder, then times the check three ways: the whole command in a
fresh interpreter (imports included, what a user waits for), the check in-process
(headers of the six files against the job), and, for scale, the full readers of the
same files. ``python benchmarks/bench_check.py``.
"""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pyibs.cli import main
from pyibs.job import check_job, load_job, read_records


def best(fn, repeats=3) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def run() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "data"
        args = ["lab", "export", "--out", str(data), "--format", "uff", "--quantity"]
        main([*args, "velocity", "--acquisition-time", "0.2", "--impacts", "10", "-q"])
        job_file = data / "job.toml"
        job = load_job(job_file)
        size = sum(f.stat().st_size for f in data.glob("*.uff")) / 2**20
        cmd = [sys.executable, "-m", "pyibs.cli.main", "config", "--check", str(job_file)]
        env = {**os.environ, "MPLBACKEND": "Agg"}
        command = best(lambda: subprocess.run(cmd, check=True, capture_output=True, env=env))
        check = best(lambda: check_job(job))
        full = best(
            lambda: (
                [read_records(s.records) for s in job.substructures]
                + [read_records(job.reference.records)]
            ),
            repeats=1,
        )
    print(f"tutorial files: 6 UFF 58 ASCII files, {size:.1f} MiB")
    print("| what | s |")
    print("|---|---|")
    print(f"| `pyibs config --check data/job.toml` (fresh interpreter) | {command:.2f} |")
    print(f"| `check_job` in-process (headers of the 6 files) | {check:.3f} |")
    print(f"| the full readers of the same files, for scale | {full:.2f} |")


if __name__ == "__main__":
    run()
