"""Recipes: named, frozen sets of processing rules from the parts' raw records to a
coupled prediction, and :func:`predict`, the one call that applies one.

A recipe chooses the arguments of the pipeline's stages (:class:`pyibs.pipeline.Settings`:
convention, alignment, treatment of accelerations, bandwidth, IRF length); the stage
functions keep their own documented defaults. Two recipes are defined:

``"paper"``
    The paper's method exactly as the study reproduces it (:class:`Settings` ``()``:
    time-domain least-squares IRFs, full form, delay 1, alignment at the trigger,
    original bandwidth, 50 ms records): nothing is decided from the data.
``"recommended"``
    Data-driven rules (:data:`RULES`) that read the substructures' records and the
    IRFs estimated from them — never the reference — and decide each setting, with a
    reason per decision. The rules were designed on the laboratory's development set
    only and judged on its holdout set (``docs/validation.md``,
    ``benchmarks/bench_recipes.py``). A choice the stability diagnostic
    (:func:`pyibs.check_stability`, growth limit :data:`GROWTH_LIMIT`) predicts to diverge
    is rejected; when no candidate is predicted stable the plan says so
    (:attr:`Plan.stable` False, a decision "stability") and :func:`predict` warns with
    :class:`~pyibs.assembly.InstabilityWarning` instead of returning a curve silently.

:func:`plan` applies a recipe to the parts' records (decisions, settings, IRFs);
:func:`predict` also processes the load, couples and, given a reference, scores the
prediction (:func:`pyibs.metrics.score`).
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from . import _validation as v
from . import metrics
from .assembly import InstabilityWarning, couple
from .pipeline import IRF_DURATION, ONSET_MARGIN, Part, Settings, identify_part, process_series
from .preprocess import detect_double_impact
from .quantities import differentiated, steps_with_tail, uncoupled_response
from .signals import Coupled, ImpactTest, ImpulseResponse
from .stability import StabilityVerdict, check_stability

__all__ = [
    "GROWTH_LIMIT",
    "RECIPES",
    "RULES",
    "Decision",
    "Plan",
    "Prediction",
    "Recipe",
    "plan",
    "predict",
]

#: Largest growth of the reciprocal series still predicted stable: the score's own
#: divergence factor (as :mod:`pyibs.study.variants` uses it).
GROWTH_LIMIT = metrics.DIVERGENCE_FACTOR


@dataclass(frozen=True)
class Decision:
    """One setting a recipe chose, its value and why (``str``: "delay 0: ...")."""

    setting: str
    value: object
    reason: str

    def __str__(self) -> str:
        return f"{self.setting} {self.value}: {self.reason}"

    def as_dict(self) -> dict:
        return {"setting": self.setting, "value": _plain(self.value), "reason": self.reason}


@dataclass(frozen=True)
class Recipe:
    """A named, frozen set of processing rules.

    Attributes
    ----------
    name : str
    summary : str
        One sentence: what the recipe does.
    settings : Settings
        The fixed settings (those no rule decides).
    rules : tuple of str
        The settings decided from the data, in the order they are decided (keys of
        :data:`RULES`); empty for a fixed recipe.
    """

    name: str
    summary: str
    settings: Settings = Settings()
    rules: tuple[str, ...] = ()

    def __post_init__(self):
        for r in self.rules:
            v.choice("rules", r, tuple(RULES))


#: The rules of the recommended recipe, setting → what it reads and decides.
RULES = {
    "length": "IRF record length: max(IRF_DURATION, 4 × the coupling window)",
    "delay": "the convention, from the driving-point IRFs' direct term",
    "alignment": "samples kept before the trigger",
    "accelerations": "accelerations coupled as they are or as their exact integral",
    "bandwidth": "the downsampling factor; choices predicted to diverge rejected",
}

RECIPES: Mapping[str, Recipe] = MappingProxyType(
    {
        "paper": Recipe(
            "paper",
            "the paper's method as the study reproduces it: time-domain IRFs of 50 ms "
            "records, delay 1, aligned at the trigger, original bandwidth",
        ),
        "recommended": Recipe(
            "recommended",
            "rules that decide convention, alignment, accelerations, bandwidth and IRF "
            "length from the parts' records, rejecting choices predicted to diverge",
            rules=tuple(RULES),
        ),
    }
)


def _plain(x):
    if isinstance(x, (np.integer, np.floating, np.bool_)):
        return x.item()
    return x


# ------------------------------------------------------------------------- the plan
@dataclass(frozen=True, eq=False)
class Plan:
    """A recipe applied to the parts' records.

    Attributes
    ----------
    recipe : str
    settings : Settings
        Every choice, as the pipeline takes it.
    decisions : tuple of Decision
        Each setting the recipe decided, with its reason.
    parts : dict[str, Part]
        Each part's IRF and processed records at ``settings``.
    verdict : StabilityVerdict or None
        :func:`pyibs.check_stability` of the parts at ``settings`` over ``n_steps``
        (None where it could not be made).
    stable : bool
        Whether the coupling is predicted stable (``verdict`` within the growth limit).
    n_steps : int
        Coupling steps at the chosen sampling rate.
    """

    recipe: str
    settings: Settings
    decisions: tuple[Decision, ...]
    parts: Mapping[str, Part]
    verdict: StabilityVerdict | None
    stable: bool
    n_steps: int

    @property
    def irfs(self) -> dict[str, ImpulseResponse]:
        return {name: p.irf for name, p in self.parts.items()}

    def summary(self) -> list[str]:
        """One line per decision ("delay 0: ...")."""
        return [str(d) for d in self.decisions]


def _as_series(tests) -> dict[str, tuple[ImpactTest, ...]]:
    if not isinstance(tests, Mapping) or not tests:
        raise ValueError("tests must map each part's name to its ImpactTest(s)")
    out = {}
    for name, series in tests.items():
        series = (series,) if isinstance(series, ImpactTest) else tuple(series)
        if not series or not all(isinstance(t, ImpactTest) for t in series):
            raise ValueError(f"tests[{name!r}] must be an ImpactTest or a sequence of them")
        out[str(name)] = series
    qs = {t.quantity for s in out.values() for t in s}
    if len(qs) != 1:
        raise ValueError(f"tests hold several quantities {sorted(qs)}; a coupling has one")
    fss = {t.fs for s in out.values() for t in s}
    if len(fss) != 1:
        raise ValueError(f"tests are sampled at several rates {sorted(fss)} Hz")
    return out


class _Context:
    """The parts' raw records and what the rules compute from them (cached per settings)."""

    def __init__(self, series, interface, symmetry, duration, n_steps):
        self.series = series
        self.interface = tuple(tuple(p) for p in interface)
        self.symmetry = symmetry or {}
        self.duration = duration
        self.n_steps_req = n_steps
        self.quantity = next(iter(series.values()))[0].quantity
        self.fs = next(iter(series.values()))[0].fs
        self._parts: dict[Settings, dict[str, Part]] = {}
        self._verdicts: dict[Settings, StabilityVerdict | None] = {}

    def parts(self, settings: Settings) -> dict[str, Part]:
        if settings not in self._parts:
            self._parts[settings] = {
                name: identify_part(raw, settings, self.symmetry.get(name), name=name)
                for name, raw in self.series.items()
            }
        return self._parts[settings]

    def n_steps(self, settings: Settings) -> int:
        irfs = [p.irf for p in self.parts(settings).values()]
        limit = max(1, min(h.n_samples for h in irfs) - 1)
        dt = irfs[0].dt
        if self.n_steps_req is not None:
            n = self.n_steps_req
        elif self.duration is not None:
            n = max(1, round(self.duration / dt))
        else:
            n = limit
        if settings.onset_margin:  # the window ends at the same time after the trigger
            n += round(settings.onset_margin / dt)
        return min(n, limit)

    def verdict(self, settings: Settings) -> StabilityVerdict | None:
        if settings not in self._verdicts:
            irfs = [p.irf for p in self.parts(settings).values()]
            try:
                with warnings.catch_warnings(), np.errstate(all="ignore"):
                    warnings.simplefilter("ignore")
                    self._verdicts[settings] = check_stability(
                        irfs, self.interface, self.n_steps(settings), growth_limit=GROWTH_LIMIT
                    )
            except (ValueError, np.linalg.LinAlgError):
                self._verdicts[settings] = None
        return self._verdicts[settings]

    def stable(self, settings: Settings) -> bool:
        verdict = self.verdict(settings)
        return verdict is not None and verdict.stable


def _resolve(recipe) -> Recipe | Settings:
    if isinstance(recipe, (Recipe, Settings)):
        return recipe
    if isinstance(recipe, str) and recipe in RECIPES:
        return RECIPES[recipe]
    raise ValueError(
        f"recipe={recipe!r} must be one of {tuple(RECIPES)}, a Recipe or a pipeline.Settings"
    )


def plan(
    tests,
    interface: Sequence[tuple],
    *,
    recipe="recommended",
    symmetry: Mapping[str, Mapping[str, str]] | None = None,
    duration: float | None = None,
    n_steps: int | None = None,
) -> Plan:
    """Apply a recipe to the parts' raw records: its decisions, settings and IRFs.

    Parameters
    ----------
    tests : dict[str, ImpactTest or sequence of ImpactTest]
        Raw records (pre-trigger included, neither aligned nor windowed) of each
        substructure, one series per hammer DOF. Never the reference.
    interface : sequence of (a, b)
        As for :func:`pyibs.couple`.
    recipe : {"recommended", "paper"}, Recipe or Settings
        A name of :data:`RECIPES`, a :class:`Recipe`, or fixed ``Settings``.
    symmetry : dict[str, dict[str, str]], optional
        Per part, DOF → mirror DOF completing its IRF matrix
        (:meth:`ImpulseResponse.completed_by_symmetry`).
    duration, n_steps : optional
        Coupling window in s or steps (the horizon of the stability verdicts); default
        as far as the IRFs reach.
    """
    series = _as_series(tests)
    if duration is not None:
        duration = v.positive("duration", duration)
    if n_steps is not None:
        n_steps = v.positive_int("n_steps", n_steps)
    ctx = _Context(series, interface, symmetry, duration, n_steps)
    rec = _resolve(recipe)
    if isinstance(rec, Settings):
        name, settings, decisions = "settings", rec, ()
    elif not rec.rules:
        name, settings, decisions = rec.name, rec.settings, ()
    else:
        name = rec.name
        settings, decisions = _recommended(ctx, rec.settings)
    stable = ctx.stable(settings)
    return Plan(
        recipe=name,
        settings=settings,
        decisions=tuple(decisions),
        parts=MappingProxyType(ctx.parts(settings)),
        verdict=ctx.verdict(settings),
        stable=stable,
        n_steps=ctx.n_steps(settings),
    )


# ------------------------------------------------------------------ recommended rules
#: Direct-term share (``|h[0]| / max |h|`` of a delay-0 driving-point IRF over the
#: window) from which a part's records call for the instantaneous convention.
DIRECT_SHARE = 0.5
#: Alignments the rule may choose: samples kept before the trigger, or the onset margin.
ALIGNMENTS = {"trigger": {}, "pre2": {"pretrigger": 2}, "onset": {"onset_margin": ONSET_MARGIN}}
#: The order in which the recommended rule tries (alignment, accelerations integrated,
#: downsampling factor) per quantity; the first predicted stable is taken. Chosen on the
#: development set (benchmarks/bench_recipes.py, docs/validation.md).
LADDER = {
    "displacement": (("pre2", False, 1), ("pre2", False, 2), ("pre2", False, 3)),
    "velocity": (("pre2", False, 1), ("pre2", False, 2), ("pre2", False, 3)),
    "acceleration": (("pre2", False, 1), ("pre2", False, 2), ("pre2", False, 3)),
}


def _driving_points(irf: ImpulseResponse) -> list[np.ndarray]:
    return [irf.entry(dof, dof) for dof in irf.inputs if dof in irf.outputs]


def _convention(ctx: _Context, s: Settings) -> Decision:
    """delay 0 when every part's delay-0 driving-point IRF has a direct term
    (``|h[0]| ≥ DIRECT_SHARE · max |h|`` over the window), else delay 1."""
    s0 = dataclasses.replace(s, delay=0)
    n = ctx.n_steps(s0)
    shares = {}
    for name, part in ctx.parts(s0).items():
        vals = [
            abs(h[0]) / max(np.abs(h[: n + 1]).max(), 1e-300) for h in _driving_points(part.irf)
        ]
        shares[name] = min(vals) if vals else 0.0
    weakest = min(shares, key=shares.get)
    share = shares[weakest]
    if share >= DIRECT_SHARE:
        why = (
            f"the driving-point IRFs have a direct term (|h[0]| ≥ {share:.2f} of their "
            f"peak, at least {DIRECT_SHARE:g}; weakest {weakest})"
        )
        return Decision("delay", 0, why)
    why = (
        f"no direct term in {weakest}'s driving-point IRF (|h[0]| = {share:.2f} of its "
        f"peak < {DIRECT_SHARE:g}): the response starts one sample after the force"
    )
    return Decision("delay", 1, why)


def _candidate(s: Settings, align: str, integrate: bool, factor: int) -> Settings:
    bw = "original" if factor == 1 else "downsample"
    kw = {"pretrigger": 0, "onset_margin": 0.0, **ALIGNMENTS[align]}
    return dataclasses.replace(s, integrate=integrate, bandwidth=bw, factor=factor, **kw)


def _recommended(ctx: _Context, base: Settings) -> tuple[Settings, list[Decision]]:
    """The recommended rules (module docstring, :data:`RULES`)."""
    decisions: list[Decision] = []
    record = IRF_DURATION
    if ctx.duration is not None:
        record = max(IRF_DURATION, 4 * ctx.duration)
    s = dataclasses.replace(base, record_length=record)
    decisions.append(
        Decision(
            "record_length",
            record,
            f"{record * 1e3:.3g} ms of record per impact: at least the study's "
            f"{IRF_DURATION * 1e3:g} ms and four coupling windows",
        )
    )
    conv = _convention(ctx, s)
    decisions.append(conv)
    s = dataclasses.replace(s, delay=conv.value)
    acc = ctx.quantity == "acceleration"
    ladder = [c for c in LADDER[ctx.quantity] if acc or not c[1]]
    tried = []
    chosen = None
    for align, integrate, factor in ladder:
        cand = _candidate(s, align, integrate, factor)
        if not ctx.interface or ctx.stable(cand):
            chosen = (align, integrate, factor, cand)
            break
        tried.append((align, integrate, factor, cand))
    if chosen is None:
        growth = [
            (ctx.verdict(c).growth if ctx.verdict(c) is not None else np.inf, i)
            for i, (*_, c) in enumerate(tried)
        ]
        chosen = tried[min(growth)[1]]
    align, integrate, factor, s = chosen
    unstable = [f"{a} {'integrated' if i else 'direct'} ×{f}" for a, i, f, _ in tried]
    skipped = f" ({', '.join(unstable)} predicted to diverge)" if unstable else ""
    first = "the first candidate" if not tried else "the first candidate predicted stable"
    decisions.append(Decision("alignment", align, _ALIGN_REASON[align]))
    if acc:
        decisions.append(
            Decision(
                "accelerations",
                "integrated" if integrate else "direct",
                "coupled as their exact integral and differentiated back"
                if integrate
                else "coupled as measured",
            )
        )
    if not ctx.interface:
        stab = "no interface given: stability not checked"
    elif ctx.stable(s):
        stab = f"{first} of the rule's order{skipped}"
    else:
        stab = (
            "NO candidate is predicted stable; the least unstable one is used "
            f"(growth {ctx.verdict(s).growth:.3g})"
            if ctx.verdict(s) is not None
            else "NO candidate is predicted stable and no verdict could be made"
        )
    decisions.append(Decision("factor", factor, stab))
    if ctx.interface:
        verdict = ctx.verdict(s)
        decisions.append(
            Decision(
                "stability",
                "predicted stable" if ctx.stable(s) else "predicted to DIVERGE",
                "no verdict" if verdict is None else str(verdict),
            )
        )
    return s, decisions


_ALIGN_REASON = {
    "trigger": "records start at the trigger",
    "pre2": "two samples kept before the trigger: the record starts at rest",
    "onset": f"{ONSET_MARGIN * 1e3:g} ms kept before the trigger: the pulse's onset",
}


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
