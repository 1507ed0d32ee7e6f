"""The suite's CPU time at two commits, side by side: the issues' "the suite's CPU time
grows by at most 15 %" measured as CI runs the suite.

Each commit is checked out into a fresh folder, installed as CI installs it (a new
virtual environment, ``pip install ".[test]"``: not editable, bytecode compiled by pip)
and its README test command (``python -m pytest``) is run with CI's environment, the
commits alternating (base, head, base, head, …) so that a drift of the machine's speed
falls on both. CPU time is every process's: the cgroup's ``cpuacct.usage`` where a
cgroup-v1 cpuacct hierarchy is writable (forkserver and Dask workers included), else the
run's and its reaped children's user + system time (workers not reaped are missed; said
in the output).

Usage::

    python benchmarks/bench_suite_cpu.py --base 8937ace --head HEAD --rounds 2

about 2.5 min per run on the 2-core VM (4 runs at ``--rounds 2``), plus the installs.
The machine's CPU figures vary by about ±10 % from run to run (the same suite: 110–145 s
CPU on 2026-12-25): judge the ratio of the sums over several rounds, not one pair.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CGROUP = Path("/sys/fs/cgroup/cpuacct")
ENV = {
    "MPLBACKEND": "Agg",
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "PY_IGNORE_IMPORTMISMATCH": "1",
}


def install(commit: str, folder: Path) -> Path:
    """A clone of the repository at ``commit`` in ``folder`` with CI's install."""
    subprocess.run(["git", "clone", "-q", str(ROOT), str(folder)], check=True)
    subprocess.run(["git", "-C", str(folder), "checkout", "-q", commit], check=True)
    venv = folder / ".ci-venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q"]
    for what in (["--upgrade", "pip"], [".[test]"]):
        done = subprocess.run([*pip, *what], cwd=folder, capture_output=True, text=True)
        if done.returncode != 0:
            raise SystemExit(f"pip install {' '.join(what)} at {commit} failed: {done.stderr}")
    return venv / "bin" / "python"


def run_suite(python: Path, folder: Path, name: str) -> tuple[float, float, str, bool]:
    """The suite once: (CPU s, wall s, its last line, whether the cgroup measured it)."""
    env = dict(os.environ, **ENV)
    # as on CI's fresh clone: bytecode may be written, and none of the tests' is there yet
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    for cache in folder.glob("tests/**/__pycache__"):
        shutil.rmtree(cache)
    cmd = [str(python), "-m", "pytest", "-q", "-p", "no:cacheprovider"]
    group = CGROUP / f"pyibs_suite_{name}_{time.time_ns()}"
    use_group = CGROUP.is_dir() and os.access(CGROUP, os.W_OK)
    if use_group:
        group.mkdir()
        cmd = ["sh", "-c", f'echo $$ > {group / "tasks"} && exec "$@"', "sh", *cmd]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(cmd, cwd=folder, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if use_group:
        cpu = int((group / "cpuacct.usage").read_text()) / 1e9
        with contextlib.suppress(OSError):  # busy while its last processes are reaped
            group.rmdir()
    last = out.stdout.strip().splitlines()[-1] if out.stdout.strip() else out.stderr[-200:]
    if out.returncode != 0:
        raise SystemExit(f"{name}: the suite failed ({out.returncode}): {last}")
    return cpu, wall, last, use_group


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", default="8937ace", help="the reference commit (issue 25's)")
    ap.add_argument("--head", default="HEAD")
    ap.add_argument("--rounds", type=int, default=2, help="base/head pairs, alternating")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error(f"--rounds {args.rounds} must be >= 1")
    tmp = Path(tempfile.mkdtemp(prefix="pyibs-suite-cpu-"))
    try:
        commits = {"base": args.base, "head": args.head}
        pythons = {}
        for name, commit in commits.items():
            print(f"installing {name} ({commit}) …", flush=True)
            pythons[name] = install(commit, tmp / name)
        cpu = {name: [] for name in commits}
        for k in range(args.rounds):
            for name in commits:
                c, w, last, grouped = run_suite(pythons[name], tmp / name, name)
                cpu[name].append(c)
                how = "cgroup" if grouped else "rusage, reaped children only"
                print(f"round {k + 1} {name}: {c:.1f} s CPU ({how}), {w:.1f} s wall: {last}",
                      flush=True)  # fmt: skip
        ratios = [h / b for b, h in zip(cpu["base"], cpu["head"], strict=True)]
        total = sum(cpu["head"]) / sum(cpu["base"])
        print(f"head / base per round: {', '.join(f'{r:.3f}' for r in ratios)}; "
              f"of the sums: {total:.3f}")  # fmt: skip
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
