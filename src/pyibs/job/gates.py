"""The job report's first section: "Can this data be trusted?" (:mod:`pyibs.gates`).

:func:`job_gates` judges a run's data before its prediction is read: the hits of every
series the job read (:func:`pyibs.hits.hit_quality`, judged by the ``"outliers"`` rule
whether or not the job drops them), the force–response coherence of those series, the
reciprocity of every part's IRF where a pair was measured both ways, the consistency of
its virtual points, the passivity certificate of the parts' interface kernels
(:mod:`pyibs.passivity`) and the prediction band; and the whole-channel checks of every series
(:func:`pyibs.channels.channel_checks`): the driving point's sign, the arrival order,
offset and drift; and, for parts measured along one line (DOF labels without a
direction, ``"S1:2"`` not ``"A:12+X"``), the resonances across a part's channels and the
apparent mass: along a rod's axis every channel sees the same modes and a free part's
rigid body moves every DOF alike; a 3-D part's channels in X, Y and Z see different
modes most strongly, and its rigid body rotates.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from .. import gates
from .._markdown import Table, to_markdown
from ..channels import channel_checks
from ..hits import hit_quality, select_hits
from .uncertainty_table import band_record, numbered_peaks

__all__ = ["gate_lines", "gates_record", "job_gates", "verdict_line"]


def job_gates(
    raw: Mapping[str, list], result, qualities: Mapping[int, object] | None = None
) -> tuple[gates.Gate, ...]:
    """The gates of a run: ``raw[part]`` the ``(path, ImpactTest)`` series as read,
    ``result`` the :class:`~pyibs.job.JobResult` (its IRFs, parts and band);
    ``qualities`` the :func:`pyibs.hits.hit_quality` of a series by its ``id`` where the
    run computed it (at the job's trigger level; computed here otherwise)."""
    known = {} if qualities is None else qualities
    level = result.job.preprocess.trigger_level
    selections, coherence, checks, dt = {}, {}, {}, {}
    for part, series in raw.items():
        checks[part] = [channel_checks(test, trigger_level=level) for _, test in series]
        dt[part] = series[0][1].dt if series else 1.0
        qualities = [
            known.get(id(test)) or hit_quality(test, trigger_level=level) for _, test in series
        ]
        selections[part] = [select_hits(q) for q in qualities]
        if result.job.preprocess.hits == "outliers":  # judge the hits the job kept
            qualities = [
                hit_quality(test.select(~s.reject), trigger_level=level) if s.reject.any() else q
                for (_, test), q, s in zip(series, qualities, selections[part], strict=True)
            ]
        lowest: dict[str, float] = {}
        for q in qualities:
            for out, c in q.coherence.items():
                lowest[out] = min(c, lowest.get(out, c))
        coherence[part] = lowest
    consistency = {
        name: rec.vpt_consistency
        for name, rec in result.parts.items()
        if rec.vpt_consistency is not None  # {"A:1001": {"sensor": x, "impact": y}}
    }
    line = {p: cs for p, cs in checks.items() if _one_line(cs)}
    handled = ("double hit",) if result.job.preprocess.double_impacts == "exclude" else ()
    # a part at virtual points: every VP input comes from measured impacts
    measured = {
        part: None if result.parts[part].vpt_consistency is not None else {t.input for t in tests}
        for part, tests in result.tests.items()
    }
    return (
        gates.hit_gate(selections, handled, dropped=result.job.preprocess.hits == "outliers"),
        gates.coherence_gate(coherence),
        gates.reciprocity_gate(result.irfs, measured),
        gates.consistency_gate(consistency),
        gates.sign_gate(checks),
        gates.arrival_gate(checks, dt),
        gates.offset_gate(checks),
        _along_a_line(gates.resonance_gate(line), checks, line),
        _along_a_line(gates.mass_gate(line), checks, line),
        gates.coupling_gate(result.coupled),
        gates.certificate_gate(result.certificate),
        _band_gate(result),
    )


def _along_a_line(gate: gates.Gate, checks, line) -> gates.Gate:
    """``gate``, saying why it was not checked where every part is a 3-D one."""
    if checks and not line:
        return dataclasses.replace(gate, figure="3-D parts only (DOF labels with directions)")
    return gate


def _one_line(checks) -> bool:
    """Whether every DOF of a part's series is labelled without a direction."""
    labels = {c.input for c in checks} | {o for c in checks for o in c.outputs}
    return bool(labels) and not any(("+" in x or "-" in x.split(":")[-1]) for x in labels)


def _band_gate(result) -> gates.Gate:
    """The band's gate with the reason a job reports none, and the reference's place at
    each of the band's peaks where the job has one (every peak: the band's claim is about
    each predicted peak; the figure says how many fall on the reference's peaks, the ones
    the report's table lists)."""
    rec = band_record(result)
    if result.band is None:
        return gates.band_gate(None, reason=rec.get("note", "") if rec else "")
    inside = [p["reference_inside"] for p in rec["peaks"] if "reference_inside" in p]
    gate = gates.band_gate(result.band, inside=inside)
    listed = len(numbered_peaks(result))
    if inside and listed < len(inside):
        on = f"{listed} on the reference's peaks (the report's table), the others in results.json"
        gate = dataclasses.replace(gate, figure=f"{gate.figure} ({on})")
    return gate


def gates_record(found) -> dict:
    """``meta.gates`` of ``results.json``: the overall verdict and every gate's."""
    return {"verdict": gates.overall(found), "gates": [g.as_dict() for g in found]}


def verdict_line(found) -> str:
    """One line for the terminal: the overall verdict and the gates that set it."""
    verdict = gates.overall(found)
    named = [f"{g.name} {g.status}s" for g in found if g.status in ("warn", "fail")]
    return f"can the data be trusted: {verdict}" + (f" ({', '.join(named)})" if named else "")


def gate_lines(found) -> list[str]:
    """The report's section: the overall verdict in words, then one row per gate."""
    if not found:
        return []
    verdict = gates.overall(found)
    words = {
        "pass": "**Yes, as far as these checks go**: every gate that could be checked passed.",
        "warn": "**With care**: at least one gate warns; read what it says before the prediction.",
        "fail": "**No**: at least one gate fails; the prediction below rests on data that "
        "did not pass it.",
        "not checked": "**Not checked**: none of the gates could be evaluated.",
    }
    table = Table(
        "Quality gates",
        ("gate", "status", "figure (worst case)", "what to do"),
        tuple((g.name, g.status, g.figure, g.advice or "–") for g in found),
        (
            "Thresholds (pyibs.gates.THRESHOLDS) set on the development set of the "
            "fault-injection benchmark (benchmarks/bench_faults.py, docs/gates.md); "
            "reciprocity and virtual-point consistency are pyibs's choice.",
        ),
    )
    return ["## Can this data be trusted?", "", words[verdict], "", to_markdown(table), ""]
