"""A job's recipe: the settings its file does not state, decided from the parts' records.

:func:`apply_recipe` is the step of :func:`pyibs.job.run_job` between reading the
records and identifying the parts (:mod:`pyibs.recipes` holds the rules).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from ..recipes import plan
from .config import RECIPE_KEYS, Bandwidth, Job
from .steps import in_context

__all__ = ["apply_recipe"]


def apply_recipe(job: Job, raw: Mapping[str, list]) -> tuple[Job, dict, dict]:
    """The job with the recipe's decisions for every key the file does not state.

    ``recipe = "paper"``: the tables as written (their documented defaults), except that
    ``bandwidth.factor = "auto"`` takes the recommended bandwidth rule. ``"recommended"``:
    :func:`pyibs.recipes.plan` on the raw records of every substructure (never the
    reference) decides delay, pretrigger, record length, bandwidth and the treatment of
    accelerations, each unless the file states it. All parts, the load and the reference
    then share the settings (one ``dt``). Returns the job, the bandwidth entry and the
    recipe entry of ``results.json``.
    """
    bw = job.bandwidth
    auto = bw.factor == "auto"
    if job.vpt is not None and job.recipe == "recommended" and not auto:
        # the rules judge candidate settings by the coupling's stability, which needs the
        # virtual points' square IRFs: not defined before the transformation
        info = {"mode": bw.mode, "factor": bw.factor, "chosen": False}
        reason = (
            "not applied: a job at virtual points couples the transformed IRFs, and the "
            "recommended rules (judged by the stability of the coupling) are defined for "
            "point DOFs only; the job's tables apply"
        )
        decision = {"setting": "recipe", "value": "tables", "reason": reason}
        return job, info, {"name": "recommended", "decisions": [decision]}
    if job.recipe == "paper" and not auto:
        info = {"mode": bw.mode, "factor": bw.factor, "chosen": False}
        return job, info, {"name": "paper", "decisions": []}
    tests = {s.name: [t for _, t in raw[s.name]] for s in job.substructures}
    symmetry = {s.name: s.symmetry for s in job.substructures if s.symmetry}
    c = job.coupling
    where = f'recipe "{job.recipe}"' if job.recipe != "paper" else 'bandwidth.factor = "auto"'
    p = in_context(
        where,
        plan,
        tests,
        [pair.entry() for pair in job.interface],
        recipe="recommended",
        symmetry=symmetry,
        duration=c.duration,
        n_steps=c.n_steps,
    )
    s = p.settings
    fs = next(iter(tests.values()))[0].fs
    stated = job.stated if job.recipe == "recommended" else frozenset(RECIPE_KEYS)
    if auto:  # "auto": the rule decides the factor
        stated = stated - {"bandwidth.factor"}
    decided = {
        "job.delay": s.delay,
        "preprocess.pretrigger": s.pretrigger + round(s.onset_margin * fs / s.factor),
        "preprocess.record_length": s.record_length,
        "bandwidth.mode": s.bandwidth,
        "bandwidth.factor": s.factor,
        "irf.integrate": bool(s.integrate and job.quantity == "acceleration"),
    }
    use = {k: val for k, val in decided.items() if k not in stated}
    factor = use.get("bandwidth.factor", bw.factor)
    mode = use.get("bandwidth.mode", bw.mode)
    if factor == 1 and "bandwidth.mode" not in stated:
        mode = "original"
    elif factor != 1 and mode == "original":
        mode = "downsample"
    job = dataclasses.replace(
        job,
        delay=use.get("job.delay", job.delay),
        preprocess=dataclasses.replace(
            job.preprocess,
            pretrigger=use.get("preprocess.pretrigger", job.preprocess.pretrigger),
            record_length=use.get("preprocess.record_length", job.preprocess.record_length),
        ),
        bandwidth=Bandwidth(mode, factor),
        irf=dataclasses.replace(job.irf, integrate=use.get("irf.integrate", job.irf.integrate)),
    )
    info_bw = {"mode": mode, "factor": factor, "chosen": "bandwidth.factor" in use}
    if info_bw["chosen"]:
        info_bw["reason"] = "; ".join(str(d) for d in p.decisions if d.setting == "factor")
    info_recipe = {
        "name": job.recipe,
        "decisions": [d.as_dict() for d in p.decisions],
        "applied": sorted(use),
        "stated_in_file": sorted(k for k in decided if k in stated),
        "predicted_stable": p.stable,
        "verdict": None if p.verdict is None else str(p.verdict),
    }
    return job, info_bw, info_recipe
