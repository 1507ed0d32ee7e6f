"""Quality gates: whether a job's data can be trusted, judged before its prediction.

Each gate turns one check of the measured data into ``pass``, ``warn``, ``fail`` or
``not checked``, with the figure it judged and, where it does not pass, what to do:

========================  ==========================================================
gate                      figure (per part, worst case)
========================  ==========================================================
hit quality               share of hits :func:`pyibs.hits.select_hits` rejects
FRF coherence             the force–response coherence over the hammer's band
reciprocity               ``‖H_ij − H_ji‖ / max(‖H_ij‖, ‖H_ji‖)`` where both were measured
virtual-point consistency the sensor and impact consistency of :func:`pyibs.vpt.consistency`
passivity                 the coupling-horizon certificate (``not checked`` without one)
band                      whether the prediction band is calibrated for this recipe
========================  ==========================================================

**The thresholds are provisional** (:data:`THRESHOLDS`, each ``(pass at or beyond, fail
beyond)``): general rules of impact testing, not yet set on the fault-injection
benchmark's development set (issue 29, item 4), which will replace them and say so here.
Where no source is named the value is pyibs's choice.

Examples
--------
>>> g = coherence_gate({"S1": {"S1:1": 0.97, "S1:2": 0.55}})
>>> g.status, g.figure
('fail', 'S1 S1:2: coherence 0.55 (pass ≥ 0.8, fail < 0.6)')
>>> reciprocity_gate({}).status
'not checked'
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = [
    "STATUSES",
    "THRESHOLDS",
    "Gate",
    "band_gate",
    "certificate_gate",
    "coherence_gate",
    "consistency_gate",
    "hit_gate",
    "overall",
    "reciprocity",
    "reciprocity_gate",
]

Status = Literal["pass", "warn", "fail", "not checked"]
#: From best to worst; :func:`overall` is the worst of the checked gates.
STATUSES: tuple[Status, ...] = ("pass", "warn", "fail", "not checked")
#: ``(pass, fail)`` per gate (provisional, module docstring): a higher-is-better figure
#: passes at or above the first and fails below the second; a lower-is-better one (hits
#: rejected, reciprocity) passes at or below the first and fails above the second.
THRESHOLDS = {
    # share of a series' hits flagged: none passes, more than a fifth (and two) fails
    # (a fifth of a 20-hit series is 4 hits; pyibs's choice)
    "hits": (0.0, 0.2),
    # coherence near 1 in the excited band is the usual sign of a clean FRF estimate;
    # 0.8 and 0.6 are pyibs's choice
    "coherence": (0.8, 0.6),
    # relative difference: 10 % passes, above 30 % fails (pyibs's choice)
    "reciprocity": (0.1, 0.3),
    # the consistencies are 1 for rigid virtual points; estimated IRFs give 0.86-0.99 on
    # idealised records (docs/vpt.md): 0.8 passes, below 0.6 fails (pyibs's choice)
    "consistency": (0.8, 0.6),
}


@dataclass(frozen=True)
class Gate:
    """One gate's verdict: ``name``, ``status``, the ``figure`` it judged (words and
    number, the worst case first) and ``advice`` (what to do; empty when it passes)."""

    name: str
    status: Status
    figure: str
    advice: str = ""

    def as_dict(self) -> dict:
        return {
            "gate": self.name,
            "status": self.status,
            "figure": self.figure,
            "advice": self.advice,
        }


def overall(gates: Sequence[Gate]) -> Status:
    """The worst status of the gates that were checked ("not checked" if none was)."""
    checked = [g.status for g in gates if g.status != "not checked"]
    return max(checked, key=STATUSES.index) if checked else "not checked"


def _judge(value: float, gate: str, higher_is_better: bool) -> Status:
    good, bad = THRESHOLDS[gate]
    if higher_is_better:
        return "pass" if value >= good else ("fail" if value < bad else "warn")
    return "pass" if value <= good else ("fail" if value > bad else "warn")


def _limits(gate: str, higher_is_better: bool) -> str:
    good, bad = THRESHOLDS[gate]
    return (
        f"(pass ≥ {good:g}, fail < {bad:g})"
        if higher_is_better
        else (f"(pass ≤ {good:g}, fail > {bad:g})")
    )


def _flagged(selection, handled: Sequence[str]) -> list[tuple[str, ...]]:
    """Per flagged hit its reasons, those the job already handles left out."""
    kept = [tuple(r for r in rs if r.split(" (")[0] not in handled) for rs in selection.reasons]
    return [rs for rs in kept if rs]


def hit_gate(
    selections: Mapping[str, Sequence], handled: Sequence[str] = (), *, dropped: bool = False
) -> Gate:
    """Hit quality: ``selections[part]`` is the :class:`pyibs.hits.HitSelection` of each
    of the part's series (by the ``"outliers"`` rule, whether or not the job applied it);
    hits flagged only for a reason in ``handled`` (``"double hit"`` where the job drops
    double hits) do not count. One flagged hit warns; more than the threshold's share,
    and at least two, fail. With ``dropped`` (the job drops the flagged hits) the data
    pass, and a series that lost more than that share warns (fewer hits to average)."""
    rows = [(part, k, s) for part, sels in selections.items() for k, s in enumerate(sels)]
    if not rows:
        return Gate("hit quality", "not checked", "no series")
    part, k, worst = max(rows, key=lambda r: len(_flagged(r[2], handled)) / r[2].reject.size)
    flagged = _flagged(worst, handled)
    share = len(flagged) / worst.reject.size
    reasons = sorted({r.split(" (")[0] for rs in flagged for r in rs})
    figure = (
        f"{part} series {k + 1}: {len(flagged)} of {worst.reject.size} hits flagged"
        + (f" ({', '.join(reasons)})" if reasons else "")
        + ("; dropped by the job" if dropped and flagged else "")
        + (f"; {', '.join(handled)} dropped by the job" if handled and not dropped else "")
        + f" {_limits('hits', False)}"
    )
    too_many = share > THRESHOLDS["hits"][1] and len(flagged) >= 2
    if dropped:
        status = "warn" if too_many else "pass"
        advice = "" if status == "pass" else "re-measure: too few good hits are left to average"
        return Gate("hit quality", status, figure, advice)
    status = "pass" if not flagged else ("fail" if too_many else "warn")
    advice = (
        ""
        if status == "pass"
        else (
            "re-measure the flagged hits, or let the job drop them "
            '(`[preprocess] hits = "outliers"`)'
        )
    )
    return Gate("hit quality", status, figure, advice)


def coherence_gate(coherence: Mapping[str, Mapping[str, float]]) -> Gate:
    """FRF coherence: ``coherence[part][output]`` (:attr:`pyibs.hits.HitQuality.coherence`,
    the lowest over the part's series)."""
    rows = [(p, o, c) for p, outs in coherence.items() for o, c in outs.items()]
    if not rows:
        return Gate("FRF coherence", "not checked", "no series")
    part, out, c = min(rows, key=lambda r: r[2])
    status = _judge(c, "coherence", True)
    advice = (
        ""
        if status == "pass"
        else (
            "low coherence in the hammer's band: check the sensor's mounting and cable, the "
            "force level against the noise, and the hits' repeatability"
        )
    )
    return Gate(
        "FRF coherence",
        status,
        f"{part} {out}: coherence {c:.2g} {_limits('coherence', True)}",
        advice,
    )


def reciprocity(irf, measured=None) -> dict[tuple[str, str], float]:
    """``‖H_ij − H_ji‖ / max(‖H_ij‖, ‖H_ji‖)`` of every pair of DOFs an IRF holds both
    ways (an output that is also an input, i ≠ j), among the ``measured`` inputs only
    (default: every input; a column completed by symmetry is reciprocal by
    construction, so it proves nothing)."""
    out = {}
    hit = irf.inputs if measured is None else [d for d in irf.inputs if d in measured]
    both = [d for d in irf.outputs if d in hit]
    for a_i, a in enumerate(both):
        for b in both[a_i + 1 :]:
            hab, hba = irf.entry(a, b), irf.entry(b, a)
            scale = max(np.linalg.norm(hab), np.linalg.norm(hba))
            if scale > 0:
                out[(a, b)] = float(np.linalg.norm(hab - hba) / scale)
    return out


def reciprocity_gate(irfs: Mapping, measured: Mapping | None = None) -> Gate:
    """Reciprocity where both directions were measured: ``irfs[part]`` an IRF matrix,
    ``measured[part]`` the inputs hit (default: every input of the IRF)."""
    measured = {} if measured is None else measured
    rows = [
        (p, pair, e)
        for p, h in irfs.items()
        for pair, e in reciprocity(h, measured.get(p)).items()
    ]
    if not rows:
        return Gate("reciprocity", "not checked", "no pair measured both ways")
    part, (a, b), e = max(rows, key=lambda r: r[2])
    status = _judge(e, "reciprocity", False)
    advice = (
        ""
        if status == "pass"
        else (
            "H_ij and H_ji differ: check the hit positions and directions, the sensors' "
            "orientation and sensitivity at both DOFs"
        )
    )
    figure = f"{part} {a}/{b}: relative difference {e:.2g} {_limits('reciprocity', False)}"
    return Gate("reciprocity", status, figure, advice)


def consistency_gate(consistency: Mapping[str, Mapping[str, Mapping[str, float | None]]]) -> Gate:
    """Virtual-point consistency: ``consistency[part]`` is
    :meth:`pyibs.vpt.Consistency.summary` (per point, the overall ``sensor`` and
    ``impact`` indicators; None where a point has no such side)."""
    rows = [
        (p, kind, point, float(x))
        for p, points in consistency.items()
        for point, kinds in points.items()
        for kind, x in kinds.items()
        if x is not None
    ]
    if not rows:
        return Gate("virtual-point consistency", "not checked", "no virtual point")
    part, kind, point, x = min(rows, key=lambda r: r[3])
    status = _judge(x, "consistency", True)
    advice = (
        ""
        if status == "pass"
        else (
            f"the {kind}s of {point} do not move as one rigid point: check their positions "
            "and directions in the position table, and the rigidity of the point's region"
        )
    )
    figure = f"{part} {point}: {kind} consistency {x:.2g} {_limits('consistency', True)}"
    return Gate("virtual-point consistency", status, figure, advice)


def certificate_gate(certificate=None) -> Gate:
    """Passivity of the parts' interface kernels: ``certificate`` is the
    :class:`pyibs.passivity.PassivityCertificate` of the coupling (None: not checked);
    "not certified" warns (the certificate is sufficient for stability, not necessary)."""
    if certificate is None:
        return Gate("passivity", "not checked", "no certificate computed")
    passive = bool(certificate.certified)
    advice = (
        ""
        if passive
        else (
            "not certified passive: the coupling may diverge past the record; downsample, "
            "shorten the horizon or repair the kernels"
        )
    )
    return Gate("passivity", "pass" if passive else "warn", str(certificate.summary), advice)


def band_gate(band=None) -> Gate:
    """The prediction band: calibrated for this recipe and its rules (pass), stale
    (warn), none reported (not checked)."""
    if band is None:
        return Gate("band", "not checked", "no band reported")
    stale = bool(band.info.get("stale", False))
    figure = f"{band.method} band at {band.dof}, level {band.level:g}"
    if stale:
        return Gate(
            "band",
            "warn",
            figure + ", calibrated with other rules",
            "recalibrate (benchmarks/bench_uncertainty.py --calibrate)",
        )
    return Gate("band", "pass", figure)
