"""Running the study: :func:`run_study` on given experiments, :func:`run_paper_study`
with the laboratory, in this process or on workers (:func:`pyibs.execution.run_tasks`)."""

from __future__ import annotations

import time as _time
from collections.abc import Mapping

from .. import _validation as v
from .._threads import one_thread
from ..execution import DASK_TIMEOUT, run_tasks
from . import runner
from .cases import Progress, StudyConfig, StudyResult

#: Published by :mod:`pyibs.study`, the one public home of this module's names.
__all__: list[str] = []


def run_study(
    experiments: Mapping[tuple[str, str], object],
    config: StudyConfig | None = None,
    *,
    progress: Progress | None = None,
) -> StudyResult:
    """Run every case of ``config`` on given laboratory experiments, in this process.

    Parameters
    ----------
    experiments : dict[(material, tip), PaperExperiment]
        From :func:`pyibs.lab.paper_experiment`; each has ``.rods`` and
        ``.series[rod][quantity]`` (lists of raw :class:`~pyibs.ImpactTest`).
    config : StudyConfig, optional
        The grid; default the paper's.
    progress : callable, optional
        ``progress(done, total, description)`` after each case.

    Returns
    -------
    StudyResult
    """
    config = StudyConfig() if config is None else config
    missing = [g for g in config.groups() if g not in experiments]
    if missing:
        raise ValueError(f"experiments lacks (material, tip) {missing}")
    total = len(config.cases())
    done = [0]

    def report(label):
        done[0] += 1
        if progress is not None:
            progress(done[0], total, label)

    t0 = _time.perf_counter()
    results, diags = [], {}
    with one_thread(None):
        for group in config.groups():
            group_runner = runner.Runner({group: experiments[group]}, config)
            res, diags[group] = runner.group_results(group_runner, group, config, report)
            results += res
    meta = {"n_cases": total, "study_time_s": _time.perf_counter() - t0}
    return StudyResult(config, tuple(results), diags, meta)


def run_paper_study(
    config: StudyConfig | None = None,
    *,
    seed: int = 0,
    lab_config=None,
    workers: int = 1,
    progress: Progress | None = None,
    executor=None,
    scheduler: str | None = None,
    store=None,
    dask_timeout: float = DASK_TIMEOUT,
) -> StudyResult:
    """Laboratory and study together: :func:`pyibs.lab.paper_experiment` per group.

    Parameters
    ----------
    config : StudyConfig, optional
        The grid; default the paper's.
    seed : int
        Seed of the laboratory (every group derives its records from it).
    lab_config : pyibs.lab.LabConfig, optional
        Laboratory settings; default the paper's experiment.
    workers : int
        Processes; the (material, tip) groups are independent and run in parallel when
        ``workers > 1`` (each worker single-threaded in BLAS, so that two small
        factorisations do not fight over the cores).
    progress : callable, optional
        ``progress(done, total, description)`` once at the start (0 done), then after
        each laboratory run and case (in this process); with workers, a cluster or a
        store, after each group.
    executor, scheduler, store
        As :func:`pyibs.execution.run_tasks`, which runs the groups whenever
        ``workers > 1`` or one of these is given: a ``dask.distributed.Client`` or a
        Dask scheduler address, and a folder keeping each finished group (a rerun
        computes only the groups missing).
    dask_timeout : float
        As :func:`pyibs.execution.run_tasks`: s a Dask run waits for a lost or silent
        worker before it stops (default :data:`pyibs.execution.DASK_TIMEOUT`).

    Returns
    -------
    StudyResult
        ``meta`` holds the laboratory and study wall times.
    """
    config = StudyConfig() if config is None else config
    workers = v.positive_int("workers", workers)
    groups = config.groups()
    total = len(config.cases()) + len(groups)
    t0 = _time.perf_counter()
    in_process = executor is None and scheduler is None and store is None
    here = in_process and (workers == 1 or len(groups) == 1)
    if progress is not None:  # from the start, with its total: a group takes a while
        n_groups, n_cases = len(groups), len(config.cases())
        steps = (
            f"{total} steps: {n_groups} laboratory group(s) and {n_cases} cases"
            if here
            else f"{n_groups} steps: laboratory groups of {n_cases} cases in all"
        )
        progress(0, total if here else n_groups, f"started: {steps}")
    if here:
        outputs = _groups_here(config, seed, lab_config, progress, total)
    else:
        outputs, workers = _groups_on_workers(
            config, seed, lab_config, workers, progress, executor, scheduler, store,
            dask_timeout,
        )  # fmt: skip
    results, diags = [], {}
    for g in groups:
        res, diags[g], _ = outputs[g]
        results += res
    meta = {
        "n_cases": len(results),
        "wall_time_s": _time.perf_counter() - t0,
        "lab_time_s": {f"{g[0]} {g[1]}": outputs[g][2] for g in groups},
        "workers": min(workers, len(groups)),
        "seed": seed,
    }
    return StudyResult(config, tuple(results), diags, meta)


def _groups_here(config: StudyConfig, seed: int, lab_config, progress, total: int):
    """Every group's laboratory and cases in this process, one group after the other
    (``progress`` counts to ``total``)."""
    done = 0

    def tick(label):
        nonlocal done
        done += 1
        if progress is not None:
            progress(done, total, label)

    return {
        g: runner.lab_group(g, seed, lab_config, config, _Ticker(tick)) for g in config.groups()
    }


def _groups_on_workers(
    config, seed, lab_config, workers, progress, executor, scheduler, store, dask_timeout
):
    """Every group as a task of :func:`run_tasks`: ``(outputs per group, workers used)``."""
    # longest first (most cases), so that the workers finish together
    order = sorted(config.groups(), key=lambda g: -len(config.cases(g)))

    def group_done(p) -> None:
        if progress is not None:
            progress(p.done + p.failed, p.total, p.label)

    sweep = run_tasks(
        runner.group_task,
        order,
        inputs=(seed, lab_config, config),
        jobs=workers,
        executor=executor,
        scheduler=scheduler,
        store=store,
        progress=group_done,
        dask_timeout=dask_timeout,
        name="pyibs.study.group",
        label=lambda g: f"{g[0]} {g[1]} done",
    )
    if sweep.failed:
        bad = sweep.failed[0]
        raise RuntimeError(f"study group {bad.params} failed:\n{bad.error}")
    return {tuple(o.params): o.value for o in sweep.outcomes}, sweep.workers or workers


class _Ticker:
    """The in-process stand-in for the workers' progress queue."""

    def __init__(self, tick):
        self.tick = tick

    def put(self, item):
        self.tick(item[1])
