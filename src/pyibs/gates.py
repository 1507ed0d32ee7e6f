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
driving-point sign        the work of the force on a driving point (:mod:`pyibs.channels`)
arrival order             how much earlier than the driving point another DOF starts
offset and drift          the pre-trigger mean and its change over the pre-trigger noise
resonances                how far apart two channels of a part see its resonances
apparent mass             the ratio of a part's apparent masses along one line
========================  ==========================================================

The thresholds (:data:`THRESHOLDS`, each ``(pass at or beyond, fail beyond)``) of the
hit quality, coherence and whole-channel gates were set on the development set of the
fault-injection benchmark (``benchmarks/bench_faults.py``, issue 29, item 4; the
protocol, the figures on clean and faulted cases and the margins in ``docs/gates.md``),
and measured once on its fresh set (``benchmarks/faults_log.md``; three rounds, each
with its own fresh set, the third changing no rule). Reciprocity and
virtual-point consistency, which the benchmark's rods cannot exercise (one hit DOF, no
virtual point), keep pyibs's stated choices.

Examples
--------
>>> g = coherence_gate({"S1": {"S1:1": 0.97, "S1:2": 0.45}})
>>> g.status, g.figure
('fail', 'S1 S1:2: coherence 0.45 (pass ≥ 0.7, fail < 0.5)')
>>> reciprocity_gate({}).status
'not checked'
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .channels import peak_shift

__all__ = [
    "HARD_REASONS",
    "MIN_OUTLIERS",
    "STATUSES",
    "THRESHOLDS",
    "Gate",
    "arrival_gate",
    "band_gate",
    "certificate_gate",
    "coherence_gate",
    "consistency_gate",
    "coupling_gate",
    "hit_gate",
    "mass_gate",
    "offset_gate",
    "overall",
    "reciprocity",
    "reciprocity_gate",
    "resonance_gate",
    "sign_gate",
]

Status = Literal["pass", "warn", "fail", "not checked"]
#: From best to worst; :func:`overall` is the worst of the checked gates.
STATUSES: tuple[Status, ...] = ("pass", "warn", "fail", "not checked")
#: ``(pass, fail)`` per gate (module docstring; set on bench_faults' development set,
#: seeds 0–3 in round 1, the figures and margins below unless they say round 2; in
#: round 2 also 100–109, where the hit and resonance rules were re-derived): a
#: higher-is-better figure passes at or above the first and fails below the second; a
#: lower-is-better one (hits rejected, reciprocity) passes at or below the first and
#: fails above the second.
THRESHOLDS = {
    # share of a series' hits flagged: none passes, more than a fifth (and two) fails
    # (a fifth of a 20-hit series is 4 hits; pyibs's choice)
    "hits": (0.0, 0.2),
    # coherence near 1 in the excited band is the usual sign of a clean FRF estimate; the
    # laboratory's clean series (every effect on) give 0.80-0.94 on the development set,
    # so 0.7 passes and below 0.5 fails (0.8 warned on a clean case)
    "coherence": (0.7, 0.5),
    # relative difference: 10 % passes, above 30 % fails (pyibs's choice)
    "reciprocity": (0.1, 0.3),
    # the consistencies are 1 for rigid virtual points; estimated IRFs give 0.86-0.99 on
    # idealised records (docs/vpt.md): 0.8 passes, below 0.6 fails (pyibs's choice)
    "consistency": (0.8, 0.6),
    # driving-point work: clean 0.73-0.99 on the development set, sign flips -1.0 to
    # -0.73; passes at 0.3 (0.43 below the clean minimum), fails below 0
    "work": (0.3, 0.0),
    # lead in samples: clean -21 to -3.1 (the far end later), swapped channels and
    # mislabelled DOFs +3.0 to +42; 1 passes, above 2 fails
    "arrival": (1.0, 2.0),
    # offset or drift over the pre-trigger noise: clean 0.14-0.24, 2 x noise gives
    # 1.4-2.1, 30 x gives 22-30; 0.6 passes (2.5 x the clean maximum), above 3 fails
    "offset": (0.6, 3.0),
    # resonances apart (relative), peaks sought within 30 dB of the force's maximum
    # (pyibs.channels.PEAK_BAND_DB; round 2, seeds 0-3 and 100-109): clean up to 0.64 %
    # but for one case at 1.6 %, a 3 % shift (the gross loose sensor) 2.8-3.2 %; 1 %
    # passes (1.6 x the clean bulk's maximum, a third of the gross fault), above 2 %
    # fails. A 0.5 % shift (subtle) lies among the clean cases and is not sought. Round
    # 1's (0.4 %, 1 %) on the 20 dB band gave 4 clean alarms at 0.41-0.44 %.
    "resonance": (0.01, 0.02),
    # apparent-mass ratio: clean 1.001-1.015, 20 % sensitivity 1.19-1.22, 10 x 9.9-10.1;
    # 1.05 passes, above 1.5 fails
    "mass": (1.05, 1.5),
}


@dataclass(frozen=True)
class Gate:
    """One gate's verdict: ``name``, ``status``, the ``figure`` it judged (words and
    number, the worst case first), ``advice`` (what to do; empty when it passes) and
    ``value``, the number the thresholds judged (NaN where none was)."""

    name: str
    status: Status
    figure: str
    advice: str = ""
    value: float = float("nan")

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


def _judged(
    name: str,
    gate: str,
    value: float,
    higher_is_better: bool,
    figure: str,
    advice: str,
    limits: str | None = None,
) -> Gate:
    """Gate ``name`` judged on ``value`` by :data:`THRESHOLDS` ``[gate]``: its figure
    followed by the limits (default :func:`_limits`), its advice only where it does not
    pass (the one place of that rule for the threshold gates)."""
    status = _judge(value, gate, higher_is_better)
    limits = _limits(gate, higher_is_better) if limits is None else limits
    return Gate(name, status, f"{figure} {limits}", "" if status == "pass" else advice, value)


def _limits(gate: str, higher_is_better: bool) -> str:
    good, bad = THRESHOLDS[gate]
    return (
        f"(pass ≥ {good:g}, fail < {bad:g})"
        if higher_is_better
        else (f"(pass ≤ {good:g}, fail > {bad:g})")
    )


#: Reasons of :func:`pyibs.hits.select_hits` that are findings about one hit (a second
#: blow, a channel at its range), each of which counts; the others are statistical
#: outliers of the series.
HARD_REASONS = ("double hit", "clipped")
#: Statistical outliers a series must hold before they count (the modified z-score's
#: reasons: pulse shape, response, gain). One alone is what the rule gives by chance on
#: the laboratory's clean series: 5 of the 336 clean series of bench_faults' development
#: set (seeds 0–3 and 100–109, 16 hits each) had one, none had two; it is named in the
#: figure and passes (pyibs's choice; range 2–3).
MIN_OUTLIERS = 2


def _flagged(selection, handled: Sequence[str]) -> list[tuple[str, ...]]:
    """Per counted hit its reasons, those the job already handles left out; hits with
    statistical reasons only count where the series holds :data:`MIN_OUTLIERS`."""
    kept = [tuple(r for r in rs if r.split(" (")[0] not in handled) for rs in selection.reasons]
    kept = [rs for rs in kept if rs]
    soft = [rs for rs in kept if not any(r.split(" (")[0] in HARD_REASONS for r in rs)]
    return kept if len(soft) >= MIN_OUTLIERS else [rs for rs in kept if rs not in soft]


def hit_gate(
    selections: Mapping[str, Sequence], handled: Sequence[str] = (), *, dropped: bool = False
) -> Gate:
    """Hit quality: ``selections[part]`` is the :class:`pyibs.hits.HitSelection` of each
    of the part's series (by the ``"outliers"`` rule, whether or not the job applied it);
    hits flagged only for a reason in ``handled`` (``"double hit"`` where the job drops
    double hits) do not count, nor a lone statistical outlier (:data:`MIN_OUTLIERS`).
    One counted hit warns; more than the threshold's share, and at least two, fail.
    With ``dropped`` (the job drops the flagged hits) the data pass, and a series that
    lost more than that share warns (fewer hits to average)."""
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
        + (
            f" ({', '.join(handled)}: dropped by the job, not counted)"
            if handled and not dropped
            else ""
        )
        + f" (pass: none, or one outlier alone; fail: over {THRESHOLDS['hits'][1]:.0%} and"
        " at least two)"
    )
    too_many = share > THRESHOLDS["hits"][1] and len(flagged) >= 2
    if dropped:
        status = "warn" if too_many else "pass"
        advice = "" if status == "pass" else "re-measure: too few good hits are left to average"
        return Gate("hit quality", status, figure, advice, share)
    status = "pass" if not flagged else ("fail" if too_many else "warn")
    advice = (
        ""
        if status == "pass"
        else (
            "re-measure the flagged hits, or let the job drop them "
            '(`[preprocess] hits = "outliers"`)'
        )
    )
    return Gate("hit quality", status, figure, advice, share)


def coherence_gate(coherence: Mapping[str, Mapping[str, float]]) -> Gate:
    """FRF coherence: ``coherence[part][output]`` (:attr:`pyibs.hits.HitQuality.coherence`,
    the lowest over the part's series)."""
    rows = [(p, o, c) for p, outs in coherence.items() for o, c in outs.items() if c == c]
    if not rows:  # no series, or single-impact series only (NaN: one average is 1)
        return Gate("FRF coherence", "not checked", "no series of two impacts or more")
    part, out, c = min(rows, key=lambda r: r[2])
    advice = (
        "low coherence in the hammer's band: check the sensor's mounting and cable, the "
        "force level against the noise, and the hits' repeatability"
    )
    return _judged(
        "FRF coherence", "coherence", c, True, f"{part} {out}: coherence {c:.3g}", advice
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
    advice = (
        "H_ij and H_ji differ: check the hit positions and directions, the sensors' "
        "orientation and sensitivity at both DOFs"
    )
    figure = f"{part} {a}/{b}: relative difference {e:.3g}"
    return _judged("reciprocity", "reciprocity", e, False, figure, advice)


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
    advice = (
        f"the {kind}s of {point} do not move as one rigid point: check their positions "
        "and directions in the position table, and the rigidity of the point's region"
    )
    figure = f"{part} {point}: {kind} consistency {x:.3g}"
    return _judged("virtual-point consistency", "consistency", x, True, figure, advice)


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


def coupling_gate(coupled) -> Gate:
    """The coupling itself: stable over its steps (pass) or diverged inside them (fail:
    the prediction after the divergence is zeros)."""
    if coupled.stable:
        return Gate("coupling", "pass", f"stable over all {coupled.n_steps} steps")
    t = coupled.n_valid * coupled.dt * 1e3
    return Gate(
        "coupling",
        "fail",
        f"diverged at step {coupled.n_valid} of {coupled.n_steps} ({t:.4g} ms): zeros after it",
        "do not use the prediction past the divergence: downsample (bandwidth.factor), "
        "shorten the window, and read the passivity gate",
    )


def _outside_unlikely(n_out: int, n: int, level: float) -> bool:
    """Whether ``n_out`` or more of ``n`` peaks outside a band of nominal ``level`` has
    less than a 5 % chance (binomial, the peaks taken as independent)."""
    p = 1.0 - level
    tail = sum(math.comb(n, k) * p**k * (1 - p) ** (n - k) for k in range(n_out, n + 1))
    return tail < 0.05


def band_gate(band=None, *, reason: str = "", inside: Sequence[bool] = ()) -> Gate:
    """The prediction band: calibrated for this recipe and its rules and, with a
    reference, holding it at its peaks about as often as its level says (pass); stale, or
    the reference outside at more peaks than the level makes likely (warn); none
    reported (not checked, with ``reason``). ``inside``: per peak of the band, whether the
    reference lies in it."""
    if band is None:
        return Gate("band", "not checked", f"no band reported{': ' + reason if reason else ''}")
    stale = bool(band.info.get("stale", False))
    figure = f"{band.method} band at {band.dof}, level {band.level:g}"
    n_out = sum(not ok for ok in inside)
    if inside:
        n_in = len(inside) - n_out
        figure += f"; the reference inside at {n_in} of the band's {len(inside)} peaks"
    if inside and _outside_unlikely(n_out, len(inside), band.level):
        return Gate(
            "band",
            "warn",
            figure + " (under 5 % likely at this level)",
            "the band is too narrow for this case: treat the intervals as optimistic",
        )
    if stale:
        return Gate(
            "band",
            "warn",
            figure + ", calibrated with other rules",
            "recalibrate (benchmarks/bench_uncertainty.py --calibrate)",
        )
    return Gate("band", "pass", figure)


# -- whole-channel gates (pyibs.channels): faults every hit of a channel shares ---------


def _series(checks: Mapping[str, Sequence]):
    """``(part, series number, ChannelChecks)`` of every series."""
    return [(p, k, c) for p, cs in checks.items() for k, c in enumerate(cs)]


def sign_gate(checks: Mapping[str, Sequence]) -> Gate:
    """Driving-point sign: ``checks[part]`` the :class:`pyibs.channels.ChannelChecks` of
    the part's series; every output that is its series' input is judged by the median,
    over the hits, of the work the force does on it (positive at a passive driving
    point). A sign flip of the channel, or of the force, makes it negative."""
    rows = [
        (p, k, out, float(np.median(c.work[:, j])))
        for p, k, c in _series(checks)
        for j, out in enumerate(c.outputs)
        if out == c.input
    ]
    if not rows:
        return Gate("driving-point sign", "not checked", "no driving point measured")
    part, k, out, w = min(rows, key=lambda r: r[3])
    advice = (
        f"{out} moves against the force: check the sign of its sensitivity and of the "
        "force's, and the sensor's mounting direction"
    )
    figure = f"{part} series {k + 1} {out}: driving-point work {w:.2f}"
    return _judged("driving-point sign", "work", w, True, figure, advice)


def _onsets(checks) -> dict:
    """Per part and hit DOF: ``(series, output, median onset in s, is driving point)``
    (onsets of series hit at other points are not comparable)."""
    out: dict[tuple[str, str], list] = {}
    for p, k, c in _series(checks):
        for j, label in enumerate(c.outputs):
            onset = float(np.median(c.onset[:, j]))
            out.setdefault((p, c.input), []).append((k, label, onset, label == c.input))
    return out


def _leads(rows, dt: float):
    """``(samples, series a, DOF a, series b, DOF b)``: how much earlier b starts than
    the driving point a, and how far apart two series of one DOF start."""
    for i, (ka, a, t_a, a_dp) in enumerate(rows):
        for kb, b, t_b, b_dp in rows:
            if a_dp and not b_dp and b != a:
                yield (t_a - t_b) / dt, ka, a, kb, b
        for kb, b, t_b, _ in rows[i + 1 :]:
            if b == a:
                yield abs(t_a - t_b) / dt, ka, a, kb, b


def arrival_gate(checks: Mapping[str, Sequence], dt: Mapping[str, float]) -> Gate:
    """Arrival order: a point away from the hit starts moving after the driving point
    (the wave must travel there), and a DOF starts at one time whichever series measured
    it. Per part (``dt[part]`` its sampling interval), the largest lead, in samples, of
    another output's median onset over a driving point's
    (:attr:`pyibs.channels.ChannelChecks.onset`), or difference between two series of one
    DOF, among the series hit at one DOF. Swapped channels, or a DOF label naming another
    point, make a "driving point" start late or one DOF start at two times."""
    found = [
        (*lead, part)
        for (part, _), rows in _onsets(checks).items()
        for lead in _leads(rows, dt[part])
    ]
    if not found:
        return Gate(
            "arrival order", "not checked", "no DOF measured with a driving point or twice"
        )
    lead, ka, a, kb, b, part = max(found, key=lambda r: r[0])
    advice = (
        f"{b} and {a} start in the wrong order: check for swapped channels and the DOF "
        "labels of the hit and the sensors"
    )
    # a point away from the hit lags the driving point (a negative lead): said so
    how = "starts apart from" if a == b else ("leads" if lead >= 0 else "lags")
    figure = f"{part} {b} (series {kb + 1}) {how} {a} (series {ka + 1}) by {abs(lead):.1f} samples"
    limits = f"(lead {lead:.1f}; {_limits('arrival', False)[1:]}"
    return _judged("arrival order", "arrival", lead, False, figure, advice, limits)


def offset_gate(checks: Mapping[str, Sequence]) -> Gate:
    """DC offset and drift before the trigger: per series and channel (the force too),
    the larger of the medians, over the hits, of the pre-trigger mean and of its change
    along the window, each over the pre-trigger noise
    (:attr:`pyibs.channels.ChannelChecks.offset`, ``drift``)."""
    rows = []
    for p, k, c in _series(checks):
        for j, label in enumerate(c.channels):
            off, dri = float(np.median(c.offset[:, j])), float(np.median(c.drift[:, j]))
            if np.isfinite(off) and np.isfinite(dri):
                rows.append((p, k, label, off, dri))
    if not rows:
        return Gate("offset and drift", "not checked", "no pre-trigger samples")
    part, k, label, off, dri = max(rows, key=lambda r: max(r[3], r[4]))
    advice = (
        f"{label} does not rest at zero before the hit: check the sensor's bias and "
        "cable, let AC coupling settle, remove the pre-trigger mean"
    )
    figure = (
        f"{part} series {k + 1} {label}: offset {off:.2g}, drift {dri:.2g} × the pre-trigger noise"
    )
    return _judged("offset and drift", "offset", max(off, dri), False, figure, advice)


def resonance_gate(checks: Mapping[str, Sequence]) -> Gate:
    """Resonances: every channel of a part shows the part's resonances at the same
    frequencies; per part, the largest :func:`pyibs.channels.peak_shift` between two of
    its channels (over all its series), of their peaks in the band both were sought in.
    A loose sensor, or one whose mass loads the part, moves its channel's peaks."""
    worst = None
    for part, cs in checks.items():
        peaks = [(k, out, c.peaks[out], c.band) for k, c in enumerate(cs) for out in c.outputs]
        for i, (ka, a, pa, band_a) in enumerate(peaks):
            for kb, b, pb, band_b in peaks[i + 1 :]:
                lo, hi = max(band_a[0], band_b[0]), min(band_a[1], band_b[1])
                shift = peak_shift(pa[(pa >= lo) & (pa <= hi)], pb[(pb >= lo) & (pb <= hi)])
                if np.isfinite(shift) and (worst is None or shift > worst[0]):
                    worst = (shift, part, ka, a, kb, b)
    if worst is None:
        return Gate("resonances", "not checked", "no resonance peak in the hammer's band")
    shift, part, ka, a, kb, b = worst
    advice = (
        f"{a} and {b} see the part's resonances at different frequencies: check each "
        "sensor's mounting (a loose sensor adds a resonance, a heavy one moves the "
        "part's)"
    )
    figure = (
        f"{part} {a} (series {ka + 1}) vs {b} (series {kb + 1}): peaks {100 * shift:.2g} % apart"
    )
    good, bad = THRESHOLDS["resonance"]
    limits = f"(pass ≤ {100 * good:g} %, fail > {100 * bad:g} %)"
    return _judged("resonances", "resonance", shift, False, figure, advice, limits)


def mass_gate(checks: Mapping[str, Sequence], masses: Mapping[str, float] | None = None) -> Gate:
    """Apparent mass: a free part takes an impulse as the momentum of its rigid body, so
    every DOF along the hit's line moves at ``J / m`` on average
    (:attr:`pyibs.channels.ChannelChecks.mass`). Per part, the ratio of the largest to
    the smallest apparent mass of its outputs (median over the series measuring each),
    and of each to ``masses[part]`` where given: a channel whose sensitivity is off by a
    factor shows that factor. Only for parts measured along one line (a rod's axis)."""
    masses = {} if masses is None else masses
    rows = []
    for part, cs in checks.items():
        per: dict[str, list] = {}
        for c in cs:
            for out, m in c.mass.items():
                if np.isfinite(m) and m > 0:
                    per.setdefault(out, []).append(m)
        apparent = {out: float(np.median(ms)) for out, ms in per.items()}
        if part in masses:
            apparent["stated mass"] = float(masses[part])
        if len(apparent) >= 2:
            hi = max(apparent, key=apparent.get)
            lo = min(apparent, key=apparent.get)
            rows.append((apparent[hi] / apparent[lo], part, hi, lo, apparent))
    if not rows:
        return Gate("apparent mass", "not checked", "fewer than two DOFs of one part")
    ratio, part, hi, lo, apparent = max(rows, key=lambda r: r[0])
    advice = (
        f"{hi} and {lo} disagree on the part's mass by {ratio:.3g} ×: check the "
        "sensitivities (units, mV/g against mV/(m/s²)) of the channels and the hammer"
    )
    figure = f"{part} {hi} {apparent[hi]:.3g} kg vs {lo} {apparent[lo]:.3g} kg: ratio {ratio:.3g}"
    return _judged("apparent mass", "mass", ratio, False, figure, advice)
