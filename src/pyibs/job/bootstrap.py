"""How sure is the prediction? Bootstrap confidence bands of a coupling job.

:func:`bootstrap` answers how much a coupled prediction would move had other impacts
been recorded. Each resample draws, per substructure and per series, as many impacts
as were kept, *with replacement*, and runs them through the job's estimation and
coupling (the load and the reference stay as measured)::

    full data:  run_job(job)  →  IRFs, coupled response ŷ, scores
    resample r: per series, impacts i₁ … iₙ drawn from 0 … n−1 (seed of r)
                → identify (same IRF length) → couple (same load, steps, shift rule)
                → ŷ_r, λ_r, peaks of ŷ_r at the reference peaks, score

It returns percentile bands (``level``, default 95 %) of the coupled response at every
DOF and of the interface forces, an interval per scored reference peak (amplitude and
time), the share of resamples that predict each peak within ±10 %, the distribution
of the score symbols, and the fraction of resamples whose coupling diverges (kept out
of the bands, which describe the stable predictions).

The resamples are tasks of :func:`pyibs.execution.run_tasks` — serial, a local process
pool (``jobs``) or Dask (``executor`` / ``scheduler``) — with the processed records sent
once per worker; a resample's draw depends only on ``seed`` and its index, so the
result is identical whatever runs it, and ``store`` keeps finished resamples for a
resumed run.

The peak of a resample at a reference peak is the extreme of the same kind (maximum
for a maximum) of its prediction within the job's peak time tolerance around the
reference peak time.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from .. import _validation as v
from .. import metrics
from ..execution import SweepProgress, run_tasks

__all__ = ["BootstrapResult", "PeakInterval", "bootstrap", "resample_indices"]


# --------------------------------------------------------------------- containers
@dataclass(frozen=True, eq=False)
class PeakInterval:
    """The bootstrap interval of one scored reference peak.

    Attributes
    ----------
    dof, reference_dof : str
        Coupled and reference DOF of the comparison.
    number : int
        Peak number in the window (0: the initial peak).
    kind : int
        +1 maximum, −1 minimum.
    time : float
        Reference peak time in s.
    reference, estimate : float
        Reference value and full-data prediction's peak, in response units.
    lower, upper : float
        Percentile interval of the resampled peaks (stable resamples).
    time_lower, time_upper : float
        Percentile interval of the resampled peak times in s.
    matched : float
        Fraction of the resamples predicting this peak within ±10 % (the score's rule).
    estimate_matched : bool
        Whether the full-data prediction does.
    """

    dof: str
    reference_dof: str
    number: int
    kind: int
    time: float
    reference: float
    estimate: float
    lower: float
    upper: float
    time_lower: float
    time_upper: float
    matched: float
    estimate_matched: bool


@dataclass(frozen=True, eq=False)
class BootstrapResult:
    """Bands and intervals of :func:`bootstrap` (arrays on the coupling's time base).

    Attributes
    ----------
    full : JobResult
        The full-data run the bands refer to.
    n_resamples, seed, level : as requested
    time : ndarray, shape (n,)
        s, :attr:`Coupled.time` of the main coupling.
    lower, upper, median : dict[str, ndarray]
        Percentile band and median of the response at every coupled DOF.
    interface_lower, interface_upper : ndarray, shape (n_pairs, n)
        Band of the interface forces in N.
    samples : dict[str, ndarray]
        Response of each stable resample, shape (n_stable, n), per DOF.
    peaks : tuple of PeakInterval
        Per comparison with the reference and per reference peak.
    scores : dict[str, dict[str, float]]
        Per compared DOF, the fraction of resamples with each score symbol.
    n_diverged, n_failed : int
        Resamples whose coupling diverged; resamples whose estimation or coupling raised.
    errors : tuple of str
        Last line of each failure.
    info : dict
        Executor, workers, wall time, resamples read from a store.
    """

    full: object
    n_resamples: int
    seed: int
    level: float
    time: np.ndarray
    lower: Mapping[str, np.ndarray]
    upper: Mapping[str, np.ndarray]
    median: Mapping[str, np.ndarray]
    interface_lower: np.ndarray
    interface_upper: np.ndarray
    samples: Mapping[str, np.ndarray]
    peaks: tuple[PeakInterval, ...]
    scores: Mapping[str, Mapping[str, float]]
    n_diverged: int
    n_failed: int
    errors: tuple[str, ...]
    info: Mapping[str, object]

    @property
    def diverged_fraction(self) -> float:
        """Diverged resamples over the resamples that ran to the end (0 … 1)."""
        n = self.n_resamples - self.n_failed
        return self.n_diverged / n if n else float("nan")

    @property
    def n_stable(self) -> int:
        return self.n_resamples - self.n_failed - self.n_diverged

    def _dof(self, dof: str | None) -> str:
        dof = self.full.job.load.dof if dof is None else dof
        if dof not in self.lower:
            raise ValueError(f"dof={dof!r} is not a coupled DOF; known: {tuple(self.lower)}")
        return dof

    def width(self, dof: str | None = None) -> float:
        """Mean band width over the window at ``dof`` (default the load DOF)."""
        dof = self._dof(dof)
        return float(np.mean(self.upper[dof] - self.lower[dof]))

    def coverage(self, dof: str | None = None) -> float:
        """Fraction of the window's samples where the full-data prediction lies in the band."""
        dof = self._dof(dof)
        y = self.full.coupled.response(dof)
        return float(np.mean((y >= self.lower[dof]) & (y <= self.upper[dof])))

    def plot(self, *, dofs: Sequence[str] | None = None):
        """The band on the coupled response at ``dofs`` (default: the compared DOFs, or
        every coupled DOF), see :func:`pyibs.job.bootstrap_report.figure`."""
        from .bootstrap_report import figure

        return figure(self, dofs=dofs)


# ----------------------------------------------------------------------- the task
@dataclass(frozen=True, eq=False)
class _Inputs:
    """What every resample shares (sent once per worker)."""

    quantity: str
    delay: int
    interface: tuple  # entries of pyibs.couple's interface (joints included)
    load: str  # the load DOF
    method: str  # of pyibs.couple
    shift: bool  # the shift rule, fixed to the full-data decision
    names: tuple[str, ...]
    symmetry: tuple  # per substructure, its symmetry dict or None
    tests: tuple[tuple, ...]  # per substructure, its processed series
    irf: tuple  # per substructure, IRFSettings with the full-data IRF length
    forces: tuple[np.ndarray, ...]
    n_steps: int
    labels: tuple[str, ...]
    bound: np.ndarray  # per DOF then per pair: the divergence bound
    comparisons: tuple  # (dof, coupling, reference, tol, peak indices, kinds, uncoupled?)
    integrate: bool = False  # IRFs of integrated accelerations (pyibs.quantities)


def resample_indices(rng: np.random.Generator, counts) -> list[np.ndarray]:
    """Impacts of one resample: ``n`` indices drawn from ``0 … n−1`` per series count ``n``."""
    return [rng.integers(0, n, n) for n in counts]


def _peak_values(y: np.ndarray, idx: np.ndarray, kinds: np.ndarray, tol: int):
    """Per reference peak: the extreme of the same kind of ``y`` within ``±tol`` samples."""
    vals, where = np.empty(idx.size), np.empty(idx.size)
    for j, (i, kind) in enumerate(zip(idx, kinds, strict=True)):
        a, b = max(i - tol, 0), min(i + tol + 1, y.size)
        seg = y[a:b] * kind
        k = int(np.argmax(seg))
        vals[j], where[j] = y[a + k], a + k
    return vals, where


def _evaluate(inp: _Inputs, parts, tag: str) -> dict:
    """Couple ``parts`` with every load, then the bands' and peaks' quantities (each
    coupling and its scores: :func:`pyibs.prediction.predict_irfs`, as the job's)."""
    from ..prediction import predict_irfs

    preds = []
    for k, f in enumerate(inp.forces):
        mine = [c for c in inp.comparisons if c[1] == k]
        tols = {c[3] for c in mine}
        if len(tols) > 1:  # pragma: no cover - one job, one tolerance
            raise ValueError(f"coupling {k}: comparisons with several time tolerances {tols}")
        preds.append(
            predict_irfs(
                parts,
                inp.interface,
                {inp.load: f},
                inp.n_steps,
                integrated=inp.integrate,
                method=inp.method,
                shift=inp.shift,
                references={c[0]: c[2] for c in mine},
                window_references=True,
                time_tol=tols.pop() if tols else None,
            )
        )
    couplings = [p.coupled for p in preds]
    main = couplings[0]
    y = np.stack([main.response(d) for d in inp.labels])
    stack = np.concatenate([y, main.interface_forces])
    stable = (
        all(c.stable for c in couplings)
        and bool(np.isfinite(stack).all())
        and bool((np.abs(stack).max(axis=1) <= inp.bound).all())
    )
    comps = []
    for dof, k, _ref, tol_s, idx, kinds, _load in inp.comparisons:
        res = couplings[k]
        tol = int(np.floor(tol_s / res.dt + 1e-9))
        s = preds[k].validation[dof]
        vals, where = _peak_values(np.nan_to_num(res.response(dof)), idx, kinds, tol)
        comps.append({"symbol": s.symbol, "matched": s.matched, "values": vals, "at": where})
    return {"tag": tag, "y": y, "lam": main.interface_forces, "stable": stable, "comps": comps}


def _resample(inp: _Inputs, index: int, seed: int) -> dict:
    """One bootstrap resample (a task of :func:`pyibs.execution.run_tasks`)."""
    from .steps import identify

    rng = np.random.default_rng(seed)
    parts = []
    for name, tests, irf, sym in zip(inp.names, inp.tests, inp.irf, inp.symmetry, strict=True):
        picks = resample_indices(rng, [t.n_impacts for t in tests])
        drawn = [t.select(p) for t, p in zip(tests, picks, strict=True)]
        parts.append(
            identify(drawn, irf=irf, delay=inp.delay, symmetry=sym, name=f"substructure {name!r}")
        )
    return _evaluate(inp, parts, f"resample {index}")


# ------------------------------------------------------------------------ driver
def _inputs(full) -> _Inputs:
    job = full.job
    res = full.coupled
    irf = tuple(
        dataclasses.replace(job.irf, n_samples=h.n_samples, duration=None, n_averages=None)
        for h in full.irfs.values()
    )
    n_avg = job.irf.n_averages  # the impacts the full-data estimate averaged: drawn from
    tests = tuple(
        tuple(
            t if n_avg is None else t.select(np.arange(min(n_avg, t.n_impacts)))
            for t in full.tests[name]
        )
        for name in full.irfs
    )
    labels = res.labels
    ymax = np.array([np.abs(res.response(d)).max(initial=0.0) for d in labels])
    lmax = np.abs(res.interface_forces).max(axis=1, initial=0.0)
    bound = metrics.DIVERGENCE_FACTOR * np.concatenate([ymax, lmax])
    bound[bound == 0] = np.inf
    comps = []
    for c in full.comparisons:
        dt = res.dt
        idx = np.rint(np.asarray(c.score.reference_peak_times) / dt).astype(int)
        ref = np.asarray(c.reference)
        kinds = np.where(ref[idx] >= ref[np.maximum(idx - 1, 0)], 1, -1)
        comps.append((c.dof, c.coupling, ref, c.time_tolerance, idx, kinds, c.dof == job.load.dof))
    return _Inputs(
        quantity=job.quantity,
        delay=job.delay,
        interface=tuple(p.entry() for p in job.interface),
        load=job.load.dof,
        method=job.coupling.method,
        shift=bool(res.shifted),
        names=tuple(full.irfs),
        symmetry=tuple(
            None if s.symmetry is None else dict(s.symmetry) for s in job.substructures
        ),
        tests=tests,
        irf=irf,
        forces=tuple(np.asarray(f) for f in full.forces),
        n_steps=res.n_steps,
        labels=labels,
        bound=bound,
        comparisons=tuple(comps),
        integrate=job.irf.integrate,
    )


def bootstrap(
    job,
    n_resamples: int = 200,
    seed: int = 0,
    *,
    level: float = 0.95,
    result=None,
    executor=None,
    jobs: int = 1,
    scheduler: str | None = None,
    store=None,
    progress: Callable[[SweepProgress], None] | None = None,
) -> BootstrapResult:
    """Bootstrap the impacts of a coupling job: bands, peak intervals, divergence rate.

    Parameters
    ----------
    job : Job
        From :func:`pyibs.job.load_job`.
    n_resamples : int
        Resamples (200 gives stable 95 % bands).
    seed : int
        Seed of the draws; resample r always draws the same impacts for the same seed.
    level : float
        Coverage of the percentile bands and intervals, in (0, 1).
    result : JobResult, optional
        The full-data run of ``job`` (``run_job(job, write=False)`` when not given).
    executor, jobs, scheduler, store, progress
        As :func:`pyibs.execution.run_tasks`: a Dask ``Client``, local processes, a
        Dask scheduler address, a folder of finished resamples, a progress callback.

    Returns
    -------
    BootstrapResult
    """
    n_resamples = v.positive_int("n_resamples", n_resamples)
    level = float(level)
    if not 0 < level < 1:
        raise ValueError(f"level={level!r} must be in (0, 1)")
    if result is None:
        from .run import run_job

        result = run_job(job, write=False)
    elif result.job is not job:
        raise ValueError("result must be the full-data run of this job (result.job is job)")
    inp = _inputs(result)
    sweep = run_tasks(
        _resample,
        range(n_resamples),
        inputs=inp,
        seed=seed,
        jobs=jobs,
        executor=executor,
        scheduler=scheduler,
        store=store,
        progress=progress,
        name="pyibs.bootstrap",  # the namespace of the store keys and seeds, kept as it was
        label=lambda k: f"resample {k}",
    )
    draws = [o.value for o in sweep.outcomes if o.ok]
    errors = tuple(o.error.strip().splitlines()[-1] for o in sweep.failed)
    return _summarise(result, inp, draws, errors, n_resamples, seed, level, sweep)


def _band(x: np.ndarray, level: float, shape) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if not len(x):
        nan = np.full(shape, np.nan)
        return nan, nan.copy(), nan.copy()
    q = 50 * (1 - level), 50.0, 50 * (1 + level)
    lo, mid, hi = np.percentile(x, q, axis=0)
    return v.readonly(lo), v.readonly(mid), v.readonly(hi)


def _peak_intervals(c, c_i, spec, res, draws, stable, level) -> list[PeakInterval]:
    """The bands of one comparison's reference peaks over the stable resamples."""
    _, _, ref, tol_s, idx, kinds, _ = spec
    tol = int(np.floor(tol_s / res.dt + 1e-9))
    est, _ = _peak_values(np.nan_to_num(c.prediction), idx, kinds, tol)
    vals = np.array([d["comps"][c_i]["values"] for d in stable]).reshape(-1, idx.size)
    at = np.array([d["comps"][c_i]["at"] for d in stable]).reshape(-1, idx.size)
    p_lo, _, p_hi = _band(vals, level, (idx.size,))
    t_lo, _, t_hi = _band((at + res.offset) * res.dt, level, (idx.size,))
    matched = np.array([d["comps"][c_i]["matched"] for d in draws]).reshape(-1, idx.size)
    share = matched.mean(axis=0) if len(draws) else np.full(idx.size, np.nan)
    return [
        PeakInterval(
            dof=c.dof,
            reference_dof=c.reference_dof,
            number=j,
            kind=int(kinds[j]),
            time=float(c.time[idx[j]]),
            reference=float(ref[idx[j]]),
            estimate=float(est[j]),
            lower=float(p_lo[j]),
            upper=float(p_hi[j]),
            time_lower=float(t_lo[j]),
            time_upper=float(t_hi[j]),
            matched=float(share[j]),
            estimate_matched=bool(c.score.matched[j]),
        )
        for j in range(idx.size)
    ]


def _sweep_info(sweep, res, inp) -> dict:
    """How the resamples ran: executor, workers, times, shift and IRF lengths."""
    return {
        "executor": sweep.executor,
        "workers": sweep.workers,
        "wall_time_s": sweep.wall_time,
        "n_cached": sweep.n_cached,
        "task_wall_s": sum(o.seconds for o in sweep.outcomes if not o.cached),
        "task_cpu_s": sum(o.cpu_seconds for o in sweep.outcomes if not o.cached),
        "shift": bool(res.shifted),
        "irf_samples": {name: s.n_samples for name, s in zip(inp.names, inp.irf, strict=True)},
    }


def _summarise(full, inp, draws, errors, n_resamples, seed, level, sweep) -> BootstrapResult:
    res = full.coupled
    stable = [d for d in draws if d["stable"]]
    n = res.n_steps
    y = np.array([d["y"] for d in stable]).reshape(len(stable), len(inp.labels), n)
    lam = np.array([d["lam"] for d in stable]).reshape(len(stable), -1, n)
    lo, mid, hi = _band(y, level, (len(inp.labels), n))
    lam_lo, _, lam_hi = _band(lam, level, lam.shape[1:])
    peaks, scores = [], {}
    for c_i, (c, spec) in enumerate(zip(full.comparisons, inp.comparisons, strict=True)):
        peaks += _peak_intervals(c, c_i, spec, res, draws, stable, level)
        counts = Counter(d["comps"][c_i]["symbol"] for d in draws)
        scores[c.dof] = MappingProxyType(
            {s: k / len(draws) for s, k in counts.most_common()} if draws else {}
        )
    by_dof = lambda a: MappingProxyType(dict(zip(inp.labels, a, strict=True)))  # noqa: E731
    info = _sweep_info(sweep, res, inp)
    return BootstrapResult(
        full=full,
        n_resamples=n_resamples,
        seed=int(seed),
        level=level,
        time=v.readonly(np.array(res.time)),
        lower=by_dof(lo),
        upper=by_dof(hi),
        median=by_dof(mid),
        interface_lower=lam_lo,
        interface_upper=lam_hi,
        samples=by_dof([v.readonly(y[:, k]) for k in range(len(inp.labels))]),
        peaks=tuple(peaks),
        scores=MappingProxyType(scores),
        n_diverged=len(draws) - len(stable),
        n_failed=len(errors),
        errors=errors,
        info=info,
    )
