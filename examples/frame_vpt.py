"""A 3-D job at virtual points: virtual hammer tests of the frame-and-beam benchmark,
written as files with a position table, coupled by ``pyibs run`` through the ``[vpt]``
table of ``frame_job.toml``, and checked against LM-FBS with ``pyibs fbs-check``.

Run: ``python examples/frame_vpt.py [--quick] [--out FOLDER]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _positions_csv(setup) -> str:
    rows = ["channel,node,x [mm],y [mm],z [mm],dx,dy,dz,kind"]
    for part in setup.parts.values():
        for kind, table in (("sensor", part.sensors), ("impact", part.impacts)):
            for lab, p, d, node in zip(
                table.labels, table.positions, table.directions, table.nodes, strict=True
            ):
                xyz = ",".join(f"{1e3 * x:.6f}" for x in p)
                rows.append(f"{lab},{node},{xyz},{','.join(f'{x:.12f}' for x in d)},{kind}")
    return "\n".join(rows) + "\n"


def _job_text(setup, files) -> str:
    text = (HERE / "frame_job.toml").read_text()
    for name, names in files.items():
        text = text.replace(f'["{name}_*.npz"]', json.dumps(names))
    points = []
    for name, vps in setup.points.items():
        for p in vps:
            points += [
                "[[vpt.point]]",
                f'substructure = "{name}"',
                f'name = "{p.name}"',
                f"position = {json.dumps([float(x) for x in p.position])}",
                f"sensors = {json.dumps(list(p.sensors))}",
                f"impacts = {json.dumps(list(p.impacts))}",
                "",
            ]
    # [[vpt.point]] belongs to [vpt]: put the tables right after it
    head, tail = text.split("[load]", 1)
    return head + "\n".join(points) + "\n[load]" + tail


def write_case(out: Path, *, quick: bool = False, ideal: bool = False, seed: int = 0) -> Path:
    """Records, positions.csv and frame_job.toml in ``out``; returns the job file.
    ``ideal``: the laboratory without its effects (no noise, tilt, cross-axis …)."""
    from pyibs import io as pio
    from pyibs.lab import EFFECTS, LabConfig, frame_and_beam_setup, measure_frame
    from pyibs.lab.frame_tests import assembled
    from pyibs.models import frame_and_beam

    cfg = LabConfig(
        fs=25600.0,
        duration=0.05,
        pretrigger=0.005,
        n_impacts=3 if quick else 5,
        accelerometer_range=1e5,
    )
    cfg = cfg.without(*EFFECTS) if ideal else cfg
    setup = frame_and_beam_setup(frame_and_beam(rayleigh=(30.0, 1e-7)), config=cfg)
    out.mkdir(parents=True, exist_ok=True)
    files = {}
    for name, part in setup.parts.items():
        files[name] = []
        for k, test in enumerate(
            measure_frame(part, config=cfg, tip="plastic", seed=seed).values()
        ):
            path = out / f"{name}_{k:02d}.npz"
            pio.write(test, path)
            files[name].append(path.name)
    truth = assembled(list(setup.parts.values()), setup.node_interface)
    ref = measure_frame(
        truth,
        hits=[setup.load],
        channels=[setup.load, setup.response],
        config=cfg,
        tip="plastic",
        seed=seed + 1,
    )[setup.load]
    pio.write(ref, out / "reference.npz")
    (out / "positions.csv").write_text(_positions_csv(setup))
    job = out / "frame_job.toml"
    job.write_text(_job_text(setup, files))
    return job


def main(argv=None) -> dict:
    from pyibs.cli import main as pyibs

    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--ideal", action="store_true", help="the idealised laboratory")
    parser.add_argument("--out", default="frame-job")
    args = parser.parse_args(argv)
    job = write_case(Path(args.out), quick=args.quick, ideal=args.ideal)
    rc_run = pyibs(["run", str(job)])
    results = json.loads((job.parent / "results" / "results.json").read_text())
    rc_check = pyibs(["fbs-check", str(job)])
    check = json.loads((job.parent / "results" / "fbs_check.json").read_text())
    print(f"job {job}: pyibs run -> {rc_run}, pyibs fbs-check -> {rc_check}")
    return {"job": job, "rc": (rc_run, rc_check), "results": results, "fbs_check": check}


if __name__ == "__main__":
    main(sys.argv[1:])
