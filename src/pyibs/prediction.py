"""Measured parts in, a coupled prediction and the recipe's decisions out:
:func:`predict` (the recipes themselves: :mod:`pyibs.recipes`)."""

from __future__ import annotations

import dataclasses
import hashlib
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from . import _validation as v
from . import metrics
from . import recipes as _recipes_module
from .assembly import InstabilityWarning, couple
from .pipeline import Settings, process_series
from .preprocess import detect_double_impact
from .quantities import differentiated, steps_with_tail, uncoupled_response
from .recipes import Decision, Plan, plan
from .signals import Coupled, ImpactTest, ImpulseResponse

__all__ = ["Prediction", "predict", "rules_hash"]


def rules_hash() -> str:
    """SHA-256 of the rules' code (the installed ``pyibs/recipes.py``), its first 16 hex
    digits: the hash every recipe evaluation and calibration names (``benchmarks/``,
    the demo's committed tables, the band's calibration)."""
    with open(_recipes_module.__file__, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()[:16]


# ------------------------------------------------------------------------ predict
@dataclass(frozen=True, eq=False)
class Prediction:
    """A coupled prediction from measured parts, with the recipe's decisions.

    Attributes
    ----------
    coupled : Coupled
        The coupling (accelerations differentiated back when the recipe integrated them).
    plan : Plan
        The recipe's settings, decisions, IRFs and stability verdict.
    force : dict[str, ndarray]
        The processed load, DOF → force samples in N.
    validation : dict[str, metrics.Score] or None
        Per compared DOF, the score against the reference (with a reference only).
    references : dict[str, ndarray] or None
        The reference responses the scores used, on the coupling's time base.
    """

    coupled: Coupled
    plan: Plan
    force: Mapping[str, np.ndarray]
    validation: Mapping[str, metrics.Score] | None = None
    references: Mapping[str, np.ndarray] | None = None

    @property
    def decisions(self) -> tuple[Decision, ...]:
        return self.plan.decisions

    @property
    def settings(self) -> Settings:
        return self.plan.settings

    @property
    def irfs(self) -> dict[str, ImpulseResponse]:
        return self.plan.irfs

    @property
    def announced(self) -> bool:
        """Whether the plan said the coupling is predicted to diverge."""
        return not self.plan.stable

    @property
    def diverged(self) -> bool:
        """The coupling stopped, or a validation score found it diverged."""
        scores = self.validation.values() if self.validation else ()
        return (not self.coupled.stable) or any(s.diverged_at is not None for s in scores)


def _load_force(value, settings: Settings, dof: str) -> np.ndarray:
    """A load's processed force: the first clean impact of a raw series."""
    if not isinstance(value, ImpactTest):
        raise ValueError(
            f"load[{dof!r}] must be the raw ImpactTest whose first clean impact is the "
            f"load, got {type(value).__name__}"
        )
    clean = np.flatnonzero(~detect_double_impact(value, warn=False))
    test = value.select([int(clean[0]) if clean.size else 0])
    keep = dataclasses.replace(settings, double_impacts="keep", integrate=False)
    test, _ = process_series(test, keep)
    return np.array(test.forces[0])


def predict(
    tests,
    interface: Sequence[tuple],
    load: Mapping[str, ImpactTest],
    *,
    recipe="recommended",
    reference: ImpactTest | Sequence[ImpactTest] | None = None,
    compare: Mapping[str, str] | None = None,
    symmetry: Mapping[str, Mapping[str, str]] | None = None,
    duration: float | None = None,
    n_steps: int | None = None,
    t_return: float | None = None,
    mass: float | None = None,
) -> Prediction:
    """Measured parts in, a coupled prediction and the recipe's decisions out.

    Parameters
    ----------
    tests : dict[str, ImpactTest or sequence of ImpactTest]
        Raw records of each substructure (see :func:`plan`); never the reference.
    interface : sequence of (a, b)
        As for :func:`pyibs.couple`.
    load : dict[str, ImpactTest]
        DOF → the raw series whose first clean impact's force is applied there (e.g.
        the reference's series, so that prediction and reference share the impact).
        It is processed as the parts' records are.
    recipe : {"recommended", "paper"}, Recipe or Settings
    reference : ImpactTest or sequence of ImpactTest, optional
        Raw series of the assembled structure; its first clean impact is compared.
    compare : dict[str, str], optional
        Coupled DOF → reference DOF (required with ``reference``).
    symmetry, duration, n_steps
        See :func:`plan`; ``duration`` (s) or ``n_steps`` is the coupling window.
    t_return : float, optional
        The assembled structure's wave-return time in s (the score's time tolerance,
        :func:`pyibs.metrics.time_tolerance`); default two samples.
    mass : float, optional
        The assembled structure's mass in kg: displacements and velocities are scored in
        the elastic frame (:func:`pyibs.metrics.rigid_body_motion`).

    Returns
    -------
    Prediction
        A coupling predicted to diverge is returned with ``plan.stable`` False and an
        :class:`~pyibs.assembly.InstabilityWarning`.

    Examples
    --------
    The laboratory's rods S1 and S2 (velocity, three impacts per series) predict the
    assembly's answer to the first impact on the reference rod S0:

    >>> import pyibs
    >>> from pyibs.lab import Scenario, simulate
    >>> lab = simulate(Scenario("doc", quantities=("velocity",), n_impacts=3, duration=0.05))
    >>> tests = {part: lab.series[part]["velocity"] for part in ("S1", "S2")}
    >>> mirror = {p: {f"{p}:1": f"{p}:2", f"{p}:2": f"{p}:1"} for p in tests}
    >>> load = {"S1:1": lab.series["S0"]["velocity"][0]}
    >>> pred = pyibs.predict(tests, [("S1:2", "S2:1")], load, symmetry=mirror, duration=0.002)
    >>> pred.plan.recipe, pred.plan.stable, pred.announced
    ('recommended', True, False)
    >>> [d.setting for d in pred.decisions][:2]
    ['record_length', 'delay']
    >>> sorted(pred.irfs), pred.coupled.stable
    (['S1', 'S2'], True)

    How sure it is: the calibrated 90 % band at the load DOF
    (:func:`pyibs.uncertainty.band`), whose peak intervals hold the predicted peaks.

    >>> from pyibs.uncertainty import band
    >>> b = band(pred)
    >>> b.method, b.level, b.dof, len(b.peaks) > 0
    ('conformal', 0.9, 'S1:1', True)
    >>> all(p.lower <= p.value <= p.upper for p in b.peaks)
    True
    """
    if not isinstance(load, Mapping) or not load:
        raise ValueError("load must map a DOF label to the ImpactTest of its force")
    if reference is not None and not compare:
        raise ValueError("compare is required with a reference: {coupled DOF: reference DOF}")
    p = plan(
        tests, interface, recipe=recipe, symmetry=symmetry, duration=duration, n_steps=n_steps
    )
    if not p.stable:
        warnings.warn(
            f"recipe {p.recipe!r}: no candidate is predicted stable "
            f"({p.verdict if p.verdict is not None else 'no verdict'}); the prediction "
            "may diverge",
            InstabilityWarning,
            stacklevel=2,
        )
    s = p.settings
    forces = {dof: _load_force(val, s, dof) for dof, val in load.items()}
    coupled = _couple(p, interface, forces)
    if reference is None:
        return Prediction(coupled, p, MappingProxyType(forces))
    scores, refs = _validate(p, coupled, forces, reference, compare, t_return, mass)
    return Prediction(
        coupled, p, MappingProxyType(forces), MappingProxyType(scores), MappingProxyType(refs)
    )


def _couple(p: Plan, interface, forces) -> Coupled:
    irfs = list(p.irfs.values())
    n = p.n_steps
    integrate = p.settings.integrate
    n_c = steps_with_tail(n, min(h.n_samples for h in irfs) - 1) if integrate else n
    n_f = min(f.size for f in forces.values())
    n_c = min(n_c, max(n_f, 1))
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore", InstabilityWarning)
        res = couple(irfs, [tuple(x) for x in interface], dict(forces), n_c, check=False)
    return differentiated(res, min(n, res.n_steps)) if integrate else res


def _validate(p: Plan, res: Coupled, forces, reference, compare, t_return, mass):
    series = (reference,) if isinstance(reference, ImpactTest) else tuple(reference)
    s = dataclasses.replace(p.settings, integrate=False)
    n, off, dt = res.n_steps, res.offset, res.dt
    tol = metrics.TIME_TOLERANCE_SAMPLES * dt if t_return is None else None
    if t_return is not None:
        tol = metrics.time_tolerance(v.positive("t_return", t_return), dt)
    ((load_dof, force),) = list(forces.items())[:1]
    scores, refs = {}, {}
    for dof, ref_dof in compare.items():
        found = [t for t in series if ref_dof in t.outputs]
        if not found:
            raise ValueError(f"compare[{dof!r}] = {ref_dof!r}: no reference series measures it")
        test, _ = process_series(found[0], s)
        y = np.array(test.responses[0, test.outputs.index(ref_dof)][off : off + n])
        if y.size < n:
            raise ValueError(f"reference {ref_dof!r} holds {y.size} samples, the coupling {n}")
        uncoupled = None
        if dof == load_dof:
            part = next(h for h in p.irfs.values() if dof in h.inputs)
            uncoupled = uncoupled_response(
                part, dof, force, n, offset=off, integrated=p.settings.integrate
            )
        rigid = None
        if mass is not None and res.quantity != "acceleration":
            rigid = metrics.rigid_body_motion(force, mass, dt, off + n, res.quantity)[off:]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            scores[dof] = metrics.score(
                y,
                np.array(res.response(dof)),
                dt,
                time_tol=tol,
                quantity=res.quantity,
                interface_force=res.interface_forces,
                applied_force=force,
                uncoupled=uncoupled,
                n_valid=res.n_valid,
                rigid_body=rigid,
            )
        refs[dof] = y
    return scores, refs
