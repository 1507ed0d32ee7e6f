"""Impact resamples of a prediction: the one bootstrap engine.

A resample draws, per part and per series, as many impacts as the series holds, *with
replacement*, from the processed records of the full-data prediction; identifies each
part again at the full-data settings, IRF length included; and predicts through
:func:`pyibs.prediction.predict_irfs` with the same loads, steps and shift decision::

    resample r:  seed of r  →  per series, impacts i₁ … iₙ drawn from 0 … n−1
                 →  identify (same settings, same IRF length)  →  predict_irfs
                 →  Draw: responses, interface forces, scores, stable or not

Resamples are tasks of :func:`pyibs.execution.run_tasks` (serial, a local process pool or
Dask, with the records sent once per worker); a resample's draw depends only on the seed
and its index, so the result is the same whatever runs it, and a ``store`` keeps the
finished resamples for a resumed run. :func:`pyibs.uncertainty.bootstrap_band` (the band
of a :class:`pyibs.Prediction`) and :func:`pyibs.job.bootstrap` (a job's bands and peak
intervals) both run their resamples here.

A resample is *diverged* when one of its couplings stopped, or a response or interface
force is not finite or exceeds :data:`pyibs.metrics.DIVERGENCE_FACTOR` times the
full-data prediction's largest value there (:func:`divergence_bound`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from . import metrics
from .execution import DASK_TIMEOUT, Sweep, SweepProgress, run_tasks
from .pipeline import Settings, identify_processed
from .signals import Coupled, ImpactTest

__all__ = [
    "RECOMMENDED_RESAMPLES",
    "RESAMPLES",
    "TAIL_RESAMPLES",
    "Draw",
    "Resampled",
    "Resampling",
    "divergence_bound",
    "draw_of",
    "fixed_length",
    "min_resamples",
    "of_prediction",
    "resample",
    "resample_indices",
    "run_resamples",
    "too_few_resamples",
]

#: Resamples by default (200 give stable percentile bands at the 90 % and 95 % levels).
RESAMPLES = 200
#: Fewest resamples beyond each end of a two-sided percentile interval: its ends are
#: then order statistics at least this deep in each tail, so the count beyond an end
#: (binomial, mean (1 − level)/2 · N) is known to about 1/√10 ≈ 30 %; with fewer the end
#: is the most extreme resamples, not a percentile. At level 0.9 this asks for
#: :data:`RESAMPLES` = 200 (0.8: 100; 0.95: 400).
TAIL_RESAMPLES = 10
#: The count the bootstrap literature recommends for percentile intervals: about 1000
#: (Efron & Tibshirani, An Introduction to the Bootstrap, 1993: B ≈ 1000 a rough minimum
#: for percentile intervals, against 25–200 for a standard error; Davison & Hinkley,
#: Bootstrap Methods and their Application, 1997: R = 999 for 90–95 % intervals).
RECOMMENDED_RESAMPLES = 1000


def min_resamples(level: float) -> int:
    """Fewest resamples for a two-sided percentile interval at ``level``: ``(1 − level)/2
    · N ≥`` :data:`TAIL_RESAMPLES` (200 at 0.9).

    >>> min_resamples(0.9), min_resamples(0.95)
    (200, 400)
    """
    return int(np.ceil(TAIL_RESAMPLES / ((1.0 - level) / 2) - 1e-9))


def too_few_resamples(n: int, level: float, what: str) -> str | None:
    """The warning for ``n`` resamples at ``level`` (``what``: where ``n`` was given), or
    None where ``n`` meets :func:`min_resamples`."""
    need = min_resamples(level)
    if n >= need:
        return None
    return (
        f"{what} gives {n} resamples: too few for a {level:.0%} percentile band, which "
        f"needs at least {need} ((1 − {level:g})/2 · N ≥ {TAIL_RESAMPLES} resamples beyond "
        f"each end; about {RECOMMENDED_RESAMPLES} recommended, Efron & Tibshirani 1993, "
        f"Davison & Hinkley 1997): its band and intervals are the extremes of {n} "
        "predictions, not percentiles"
    )


#: The namespace of the resamples' store keys and seeds (kept as the job's bootstrap
#: named it, so that its stores and draws stay valid).
NAME = "pyibs.bootstrap"


@dataclass(frozen=True, eq=False)
class Resampling:
    """What every resample shares (sent once per worker).

    Attributes
    ----------
    names : tuple of str
        The parts, in coupling order.
    tests : tuple of tuple of ImpactTest
        Per part, its processed series (the impacts drawn from).
    settings : tuple of Settings
        Per part, the identification settings (IRF length fixed to the full data's).
    symmetry : tuple
        Per part, its symmetry dict (DOF → mirror DOF) or None.
    interface : tuple
        As for :func:`pyibs.couple`.
    forces : tuple of dict
        One coupling per entry (DOF → applied force in N), the main one first.
    references : tuple of dict
        Per coupling, compared DOF → the reference's window (``n_steps`` samples).
    time_tols : tuple of float or None
        Per coupling, the score's peak time tolerance in s.
    n_steps : int
        Steps of the window.
    labels : tuple of str
        The DOFs whose responses a draw keeps (the main coupling's).
    bound : ndarray
        Per label, then per interface pair: the divergence bound (:func:`divergence_bound`).
    method, shift, integrate, max_steps
        As for :func:`pyibs.prediction.predict_irfs` (``shift`` fixed to the full-data
        decision).
    """

    names: tuple[str, ...]
    tests: tuple[tuple[ImpactTest, ...], ...]
    settings: tuple[Settings, ...]
    symmetry: tuple
    interface: tuple
    forces: tuple[Mapping[str, np.ndarray], ...]
    references: tuple[Mapping[str, np.ndarray], ...]
    time_tols: tuple[float | None, ...]
    n_steps: int
    labels: tuple[str, ...]
    bound: np.ndarray
    method: str = "auto"
    shift: bool | str = "auto"
    integrate: bool = False
    max_steps: int | None = None


@dataclass(frozen=True, eq=False)
class Draw:
    """One resample's prediction.

    Attributes
    ----------
    responses : ndarray, shape (n_labels, n)
        The main coupling's response at each of :attr:`Resampling.labels`.
    interface_forces : ndarray, shape (n_pairs, n)
        The main coupling's interface forces in N.
    stable : bool
        No coupling diverged (module docstring).
    compared : tuple of dict
        Per coupling, compared DOF → its response.
    symbols, matched : tuple of dict
        Per coupling, compared DOF → the score's symbol and its matched peaks.
    """

    responses: np.ndarray
    interface_forces: np.ndarray
    stable: bool
    compared: tuple[dict, ...]
    symbols: tuple[dict, ...]
    matched: tuple[dict, ...]


@dataclass(frozen=True, eq=False)
class Resampled:
    """The resamples that ran (``draws``), the last line of each failure, and the sweep."""

    draws: tuple[Draw, ...]
    errors: tuple[str, ...]
    sweep: Sweep

    @property
    def stable(self) -> tuple[Draw, ...]:
        return tuple(d for d in self.draws if d.stable)


def resample_indices(rng: np.random.Generator, counts) -> list[np.ndarray]:
    """Impacts of one resample: ``n`` indices drawn from ``0 … n−1`` per series count ``n``."""
    return [rng.integers(0, n, n) for n in counts]


def divergence_bound(coupled: Coupled, labels: Sequence[str]) -> np.ndarray:
    """Per label, then per interface pair: :data:`pyibs.metrics.DIVERGENCE_FACTOR` times
    the largest magnitude of ``coupled`` there (no bound where that is zero)."""
    ymax = np.array([np.abs(coupled.response(d)).max(initial=0.0) for d in labels])
    lmax = np.abs(coupled.interface_forces).max(axis=1, initial=0.0)
    bound = metrics.DIVERGENCE_FACTOR * np.concatenate([ymax, lmax])
    bound[bound == 0] = np.inf
    return bound


def resample(inp: Resampling, index: int, seed: int) -> Draw:
    """Resample ``index`` (a task of :func:`pyibs.execution.run_tasks`, ``seed`` its own):
    the parts identified from drawn impacts, then :func:`draw_of` them."""
    rng = np.random.default_rng(seed)
    parts = []
    for name, tests, s, sym in zip(inp.names, inp.tests, inp.settings, inp.symmetry, strict=True):
        picks = resample_indices(rng, [t.n_impacts for t in tests])
        drawn = [t.select(p) for t, p in zip(tests, picks, strict=True)]
        parts.append(identify_processed(drawn, s, sym, name=f"substructure {name!r}"))
    return draw_of(inp, parts)


def draw_of(inp: Resampling, parts) -> Draw:
    """The prediction of ``parts`` (IRFs in the order of :attr:`Resampling.names`) with
    the loads, steps and references of ``inp``, and whether it diverged."""
    from .prediction import predict_irfs

    preds = [
        predict_irfs(
            parts,
            inp.interface,
            dict(f),
            inp.n_steps,
            integrated=inp.integrate,
            method=inp.method,
            shift=inp.shift,
            max_steps=inp.max_steps,
            references=refs,
            window_references=True,
            time_tol=tol,
        )
        for f, refs, tol in zip(inp.forces, inp.references, inp.time_tols, strict=True)
    ]
    main = preds[0].coupled
    y = np.stack([np.asarray(main.response(d)) for d in inp.labels])
    stack = np.concatenate([y, main.interface_forces])
    stable = (
        all(p.coupled.stable for p in preds)
        and bool(np.isfinite(stack).all())
        and bool((np.abs(stack).max(axis=1) <= inp.bound).all())
    )
    scores = [p.validation or {} for p in preds]
    return Draw(
        responses=y,
        interface_forces=np.asarray(main.interface_forces),
        stable=stable,
        compared=tuple(
            {dof: np.asarray(p.coupled.response(dof)) for dof in s}
            for p, s in zip(preds, scores, strict=True)
        ),
        symbols=tuple({dof: x.symbol for dof, x in s.items()} for s in scores),
        matched=tuple({dof: tuple(x.matched) for dof, x in s.items()} for s in scores),
    )


def run_resamples(
    inp: Resampling,
    n_resamples: int,
    seed: int = 0,
    *,
    jobs: int = 1,
    executor=None,
    scheduler: str | None = None,
    store=None,
    progress: Callable[[SweepProgress], None] | None = None,
    dask_timeout: float = DASK_TIMEOUT,
) -> Resampled:
    """Run resamples ``0 … n_resamples − 1`` of ``inp``: ``jobs``, ``executor``,
    ``scheduler``, ``store``, ``progress`` and ``dask_timeout`` as for
    :func:`pyibs.execution.run_tasks`."""
    sweep = run_tasks(
        resample,
        range(n_resamples),
        inputs=inp,
        seed=seed,
        jobs=jobs,
        executor=executor,
        scheduler=scheduler,
        store=store,
        progress=progress,
        dask_timeout=dask_timeout,
        name=NAME,
        label=lambda k: f"resample {k}",
    )
    draws = tuple(o.value for o in sweep.outcomes if o.ok)
    errors = tuple(o.error.strip().splitlines()[-1] for o in sweep.failed)
    return Resampled(draws, errors, sweep)


def fixed_length(settings: Settings, n_samples: int) -> Settings:
    """``settings`` with the IRF length fixed to ``n_samples`` (a resample's IRFs are as
    long as the full data's, whatever rule chose that length)."""
    return dataclasses.replace(settings, n_samples=n_samples, duration=None, n_averages=None)


def first_impacts(tests: Sequence[ImpactTest], n_averages: int | None) -> tuple:
    """The impacts a full-data estimate averaged (the first ``n_averages``; all when None):
    those a resample draws from."""
    if n_averages is None:
        return tuple(tests)
    return tuple(t.select(np.arange(min(n_averages, t.n_impacts))) for t in tests)


def of_prediction(prediction) -> Resampling:
    """The resamples' inputs of a :class:`pyibs.Prediction` made from records
    (:func:`pyibs.predict`): its processed records, settings, IRF lengths, interface,
    symmetry, loads, window and references; the shift fixed to its decision."""
    p = prediction.plan
    if p is None:
        raise ValueError(
            "the bootstrap resamples the records of a prediction from pyibs.predict; this "
            "one was made from IRFs (pyibs.prediction.predict_irfs)"
        )
    res = prediction.coupled
    sym = prediction.symmetry or {}
    forces = dict(prediction.force)
    # the main coupling's references only: a DOF scored under another series' impact
    # (Prediction.others) is not resampled here
    refs, of = dict(prediction.references or {}), dict(prediction.coupling_of or {})
    return Resampling(
        names=tuple(p.parts),
        tests=tuple(first_impacts(part.tests, p.settings.n_averages) for part in p.parts.values()),
        settings=tuple(fixed_length(p.settings, part.irf.n_samples) for part in p.parts.values()),
        symmetry=tuple(None if sym.get(n) is None else dict(sym[n]) for n in p.parts),
        interface=tuple(prediction.interface),
        forces=(forces,),
        references=({d: y for d, y in refs.items() if of.get(d, 0) == 0},),
        time_tols=(prediction.time_tolerance,),
        n_steps=p.n_steps,
        labels=res.labels,
        bound=divergence_bound(res, res.labels),
        shift=bool(res.shifted),
        integrate=p.settings.integrate,
        max_steps=max(min(np.asarray(f).size for f in forces.values()), 1),
    )
