"""From recorded files to a coupled shock prediction, through the job API.

``pyibs lab export`` and ``pyibs run`` in Python: the laboratory's series are written as
files (UFF here; CSV, MAT and native work alike), the job file written with them is
loaded, run, and its prediction compared with :mod:`couple_rods` run on the same
experiment in memory.

Run: ``python examples/from_files.py [--quick] [--format uff|csv|mat|native] [--out DIR]``
"""

from __future__ import annotations

import argparse
import runpy
import tempfile
from pathlib import Path

import numpy as np

from pyibs.job import load_job, run_job
from pyibs.lab import LabConfig, paper_experiment
from pyibs.lab.export import export_experiment
from pyibs.pipeline import IRF_DURATION


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--format", default="uff", choices=("uff", "csv", "mat", "native"))
    parser.add_argument("--out", help="folder for the files (default: a temporary one)")
    args = parser.parse_args(argv)
    config = LabConfig(duration=0.08, n_impacts=4) if args.quick else LabConfig()
    record = 0.02 if args.quick else IRF_DURATION
    exp = paper_experiment("aluminium", "steel", seed=1, config=config)

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(args.out or tmp)
        written = export_experiment(
            exp, folder, format=args.format, quantities=("velocity",), record_length=record
        )
        print(f"exported {len(written) - 1} {args.format} files and job.toml to {folder}")
        result = run_job(load_job(folder / "job.toml"))
        for c in result.comparisons:
            print(f"{c.dof} vs {c.reference_dof}: {c.score.symbol}, rms error "
                  f"{c.score.error_rms:.3f}")  # fmt: skip
        api = runpy.run_path(str(Path(__file__).with_name("couple_rods.py")))
        coupled, _ = api["predict"](exp, "velocity", record)
        job_y, api_y = result.coupled.response("S1:1"), coupled.response("S1:1")
        diff = float(np.abs(job_y - api_y).max() / np.abs(api_y).max())
        print(f"job on {args.format} files vs Python API: max relative difference {diff:.2e}")
    return {"result": result, "difference": diff}


if __name__ == "__main__":
    main()
