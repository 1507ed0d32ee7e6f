"""Couple the paper's two rods through the Python API, step by step.

The virtual laboratory measures S1 (0.3 m), S2 (0.6 m) and the reference S0 (0.9 m);
each series is cleaned, aligned and force-windowed, the IRF columns are estimated in
the time domain and completed by the rods' symmetry, and S1 and S2 are coupled at
("S1:2", "S2:1") under the force of the first clean S0 impact. The prediction at S1:1
is compared with the measured S0:1. These are the settings ``pyibs lab export`` writes
into its job.toml, so ``pyibs run`` on the exported files gives the same numbers.

Run: ``python examples/couple_rods.py`` (``--quick`` for short records).
"""

from __future__ import annotations

import sys

import pyibs
from pyibs import (
    align_to_trigger,
    detect_double_impact,
    estimate_irf,
    exclude_impacts,
    force_window,
    metrics,
)
from pyibs.estimation import force_lengths
from pyibs.lab import LabConfig, paper_experiment
from pyibs.lab.config import WINDOWS
from pyibs.pipeline import IRF_DURATION, crop_records
from pyibs.preprocess import TRIGGER_LEVEL, WINDOW_THRESHOLD


def process(raw: pyibs.ImpactTest, record_length: float) -> pyibs.ImpactTest:
    """Double impacts out, crop, align to the trigger, force window, keep the record."""
    mask = detect_double_impact(raw, warn=False)
    test = exclude_impacts(raw, mask) if mask.any() else raw
    test = crop_records(test, record_length)  # first trigger − margin .. last + record + margin
    test = align_to_trigger(test, level=TRIGGER_LEVEL)
    test = force_window(test, threshold=WINDOW_THRESHOLD)
    n = round(record_length * test.fs)
    return test.replace(forces=test.forces[:, :n], responses=test.responses[:, :, :n])


def rod_irf(series, rod: str, record_length: float) -> pyibs.ImpulseResponse:
    """The rod's 2×2 IRF: one column block per series, completed by symmetry."""
    columns = []
    for raw in series:
        test = process(raw, record_length)
        q = test.n_samples - int(force_lengths(test.forces).max())  # N − M + 1 − delay
        columns.append(estimate_irf(test, q, method="time", delay=1))
    mirror = {f"{rod}:1": f"{rod}:2", f"{rod}:2": f"{rod}:1"}
    return pyibs.ImpulseResponse.from_blocks(columns).completed_by_symmetry(mirror)


def predict(experiment, quantity: str = "velocity", record_length: float = IRF_DURATION):
    """Coupled S1 + S2 under the reference force; returns (Coupled, reference at S0:1)."""
    parts = [rod_irf(experiment.series[r][quantity], r, record_length) for r in ("S1", "S2")]
    ref = process(experiment.series["S0"][quantity][0], record_length)  # laser at S0:1
    dt = parts[0].dt
    n = min(round(WINDOWS[experiment.material] / dt), parts[0].n_samples - 1,
            ref.n_samples - 1)  # fmt: skip
    coupled = pyibs.couple(parts, [("S1:2", "S2:1")], {"S1:1": ref.forces[0]}, n)
    off = coupled.offset
    return coupled, ref.responses[0, ref.outputs.index("S0:1"), off : off + n]


def main(argv=None) -> dict:
    quick = "--quick" in (sys.argv[1:] if argv is None else argv)
    config = LabConfig(duration=0.08, n_impacts=4) if quick else LabConfig()
    record = 0.02 if quick else IRF_DURATION
    exp = paper_experiment("aluminium", "steel", seed=1, config=config)
    coupled, reference = predict(exp, "velocity", record)
    prediction = coupled.response("S1:1")
    tol = metrics.time_tolerance(exp.rods["S0"].t_return, coupled.dt)
    score = metrics.score(reference, prediction, coupled.dt, time_tol=tol, quantity="velocity")
    print(f"S1 + S2 coupled in velocity: {coupled.n_steps} steps, stable {coupled.stable}")
    print(f"driving point S1:1 vs S0:1: {score.symbol} ({score.peaks} peaks), "
          f"rms error {score.error_rms:.3f}")  # fmt: skip
    return {"coupled": coupled, "reference": reference, "score": score}


if __name__ == "__main__":
    main()
