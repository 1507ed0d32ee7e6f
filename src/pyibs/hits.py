"""Hit quality and selection: which impacts of a series to trust.

A test engineer rejects hits that did not excite the part as the others did: double hits,
overloads, a pulse of another shape (a glancing blow, a tip that slipped), a response that
does not resemble the series' (a loose sensor, a hit off its point). :func:`hit_quality`
measures, per impact of one raw series (before any cut or filter):

- **double hit** (:func:`pyibs.preprocess.detect_double_impact`) and **clipping**
  (:func:`pyibs.preprocess.detect_clipping`: a channel stuck at its extreme);
- **pulse error**: the force pulse around its trigger, scaled to unit peak, against the
  series' median pulse (RMS of the difference over that of the median);
- **peak ratio**: the force peak over the series' median peak (reported, not judged: the
  parts are linear, so a harder hit is not a worse one);
- **gain ratio**: per output, the response's RMS per unit impulse (``|Σ f| dt``) over the
  series' median (a channel whose sensitivity or mounting changed between hits);
- **similarity**: the median, over the other impacts, of the cosine similarity of the
  responses from the trigger on (each output channel scaled by its median RMS, so that
  no channel dominates by its unit); it is scale-free, so a harder hit is not penalised.

and, per output of the series, the ordinary **coherence** of the force and the response
(averaged over the impacts, mean over the band where the force spectrum is within
:data:`FORCE_BAND_DB` of its maximum).

:func:`select_hits` applies one stated rule. ``"outliers"`` rejects double hits, clipped
hits and the hits whose pulse error, response difference (``√(2 (1 − similarity))``, the
relative RMS difference of unit-norm responses) or ``|log gain ratio|`` is an outlier of
the series by the modified z-score of Iglewicz & Hoaglin (*How to Detect and Handle
Outliers*, ASQC 1993: ``0.6745 (x − median) / MAD > 3.5``), at least :data:`MIN_EXCESS`
times the series' median, *and* beyond an absolute floor (:data:`MIN_PULSE_ERROR` for the
pulse, :data:`MIN_DIFFERENCE` for the responses, a factor :data:`MIN_EXCESS` for the
gain): a series of nearly identical hits,
whose MAD is tiny, does not lose a hit to a harmless difference. ``keep=k`` then keeps the
k most similar of the hits left. ``"double"`` rejects double hits only (the pipeline's
default, :attr:`pyibs.pipeline.Settings.double_impacts`).

The z-score is the literature's general-purpose outlier rule; :data:`MIN_EXCESS` and
:data:`MIN_PULSE_ERROR` were set on the development set of the fault-injection benchmark
(``benchmarks/bench_faults.py``, ``docs/gates.md``): with the former 2 and 0.05 the
laboratory's clean series (hand velocity scatter 15 %, tilt 3°, every effect on) lost a
hit in 59 % of the cases, a harder hit's shorter pulse counted as another shape.

Examples
--------
Ten clean half-sine hits on a one-mode part, then the fifth with its response reversed
(a sensor mounted the other way round for one hit):

>>> import numpy as np
>>> from pyibs import ImpactTest
>>> t = np.arange(1024) / 51_200
>>> h = np.exp(-60 * t) * np.cos(2 * np.pi * 900 * t)  # m/s per N s
>>> forces = np.zeros((10, 1024))
>>> forces[:, 100:124] = np.outer(np.linspace(80, 120, 10), np.sin(np.pi * np.arange(24) / 24))
>>> resp = np.stack([[np.convolve(f, h)[:1024] / 51_200] for f in forces])
>>> resp[4] *= -1
>>> q = hit_quality(ImpactTest(forces, resp, 51_200, ("P:1",), "P:1", "velocity"))
>>> np.round(q.similarity[3:6], 3)
array([ 1.,  -1.,  1.])
>>> sel = select_hits(q)
>>> sel.n_rejected, sel.reasons[4]
(1, ("response unlike the series' (similarity -1.000, median 1.000)",))
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from . import _validation as v
from .preprocess import TRIGGER_LEVEL, detect_clipping, detect_double_impact, trigger_samples
from .signals import ImpactTest

__all__ = [
    "FORCE_BAND_DB",
    "MIN_DIFFERENCE",
    "MIN_EXCESS",
    "MIN_PULSE_ERROR",
    "OUTLIER_Z",
    "HitQuality",
    "HitSelection",
    "hit_quality",
    "select_hits",
]

#: The modified z-score beyond which a value is an outlier (Iglewicz & Hoaglin 1993).
OUTLIER_Z = 3.5
#: An outlier is also at least this many times the series' median pulse error or
#: response difference, and a gain at least this factor off the median (set on
#: bench_faults' development set, range 2–3: at 2 the laboratory's clean series lost a
#: hit in 38 % of the cases for the responses' scatter, at 3 in none).
MIN_EXCESS = 3.0
#: ... and a response difference (relative RMS) above this: pyibs's choice, half of
#: pyibs's ±10 % amplitude tolerance of a correct peak (:data:`pyibs.metrics.
#: AMPLITUDE_TOLERANCE`; the paper states none); range 0.02–0.1.
MIN_DIFFERENCE = 0.05
#: ... and a pulse error above this (set on bench_faults' development set: the
#: laboratory's clean hits reach 0.29, a hand's 15 % velocity scatter changing the
#: contact time; a glancing blow three times as long gives 1.4, tests/hit_series.py).
MIN_PULSE_ERROR = 0.3
#: The coherence is averaged where the force's auto-spectrum is within this many dB of
#: its maximum (the band the hammer excites; 20 dB is the usual usable-band criterion of
#: impact testing, e.g. Avitabile, *Modal Testing*, Wiley 2017, ch. 4).
FORCE_BAND_DB = 20.0
#: Samples of the pulse compared before the trigger.
_PULSE_BEFORE = 2

Rule = Literal["none", "double", "outliers"]


@dataclass(frozen=True, eq=False)
class HitQuality:
    """Per impact of one series: ``double_hit``, ``clipped``, ``pulse_error``,
    ``peak_ratio``, ``similarity`` (arrays of length ``n_impacts``), ``gain_ratio``
    (n_impacts × n_outputs); per output,
    ``coherence`` (the band mean, label → value); ``outputs`` and ``input`` name them."""

    input: str
    outputs: tuple[str, ...]
    double_hit: np.ndarray
    clipped: np.ndarray
    pulse_error: np.ndarray
    peak_ratio: np.ndarray
    gain_ratio: np.ndarray
    similarity: np.ndarray
    coherence: dict

    @property
    def n_impacts(self) -> int:
        return int(self.double_hit.size)

    def __repr__(self) -> str:
        return (
            f"HitQuality({self.input} → {len(self.outputs)} outputs, {self.n_impacts} "
            f"impacts: {int(self.double_hit.sum())} double, {int(self.clipped.sum())} "
            f"clipped, similarity ≥ {self.similarity.min():.3f})"
        )


@dataclass(frozen=True, eq=False)
class HitSelection:
    """The outcome of :func:`select_hits`: ``reject`` (True: drop the impact), one
    ``reasons`` tuple per impact (empty where kept), the ``rule`` and ``keep``."""

    reject: np.ndarray
    reasons: tuple[tuple[str, ...], ...]
    rule: str
    keep: int | None

    @property
    def n_rejected(self) -> int:
        return int(self.reject.sum())

    def __repr__(self) -> str:
        return f"HitSelection({self.rule!r}, keep={self.keep}, rejected {self.n_rejected})"


def _pulse_window(forces: np.ndarray, trig: np.ndarray) -> tuple[np.ndarray, int]:
    """Each impact's pulse start (:data:`_PULSE_BEFORE` samples before its trigger) and
    the common length: four times the median rise from trigger to peak, at least 8."""
    start = np.maximum(trig - _PULSE_BEFORE, 0)
    length = int(max(8, 4 * np.median(np.argmax(np.abs(forces), axis=1) - trig + 1)))
    return start, min(length, forces.shape[1] - int(start.max()))


def _pulses(forces: np.ndarray, trig: np.ndarray) -> np.ndarray:
    """Each impact's force around its trigger, scaled to unit peak, on a common length."""
    start, length = _pulse_window(forces, trig)
    out = np.stack([forces[i, s : s + length] for i, s in enumerate(start)])
    return out / np.abs(out).max(axis=1, keepdims=True)


def _similarity(responses: np.ndarray, trig: np.ndarray) -> np.ndarray:
    """Median cosine similarity of each impact's responses to the other impacts'."""
    n_imp, _, n = responses.shape
    length = n - int(trig.max())
    y = np.stack([responses[i, :, t : t + length] for i, t in enumerate(trig)])
    scale = np.median(np.sqrt(np.mean(y**2, axis=2)), axis=0)  # per output
    y = (y / np.where(scale > 0, scale, 1.0)[None, :, None]).reshape(n_imp, -1)
    norm = np.linalg.norm(y, axis=1)
    unit = y / np.where(norm > 0, norm, 1.0)[:, None]
    s = unit @ unit.T
    if n_imp < 2:
        return np.ones(n_imp)
    others = s[~np.eye(n_imp, dtype=bool)].reshape(n_imp, n_imp - 1)
    return np.median(others, axis=1)


def _gain(raw: ImpactTest, trig: np.ndarray) -> np.ndarray:
    """Per impact and output: the response's RMS from the trigger over a common window,
    per unit impulse of the pulse (its baseline, the pre-trigger mean, removed): a force
    offset over a long record does not enter."""
    start, pulse = _pulse_window(raw.forces, trig)
    length = raw.n_samples - int(trig.max())
    gain = np.empty((raw.n_impacts, len(raw.outputs)))
    for i, (s, t) in enumerate(zip(start, trig, strict=True)):
        base = raw.forces[i, :s].mean() if s > 0 else 0.0
        impulse = abs(float(np.sum(raw.forces[i, s : s + pulse] - base))) * raw.dt
        rms = np.sqrt(np.mean(raw.responses[i, :, t : t + length] ** 2, axis=1))
        gain[i] = rms / max(impulse, 1e-300)
    return gain


def _coherence(test: ImpactTest) -> dict:
    """Per output, the band mean of the ordinary coherence over the impacts (NaN with
    one impact: a single average's coherence is 1 whatever the data)."""
    if test.n_impacts < 2:
        return dict.fromkeys(test.outputs, float("nan"))
    f = np.fft.rfft(test.forces, axis=-1)
    y = np.fft.rfft(test.responses, axis=-1)
    gff = np.mean(np.abs(f) ** 2, axis=0)
    band = 10 * np.log10(np.maximum(gff, 1e-300) / gff.max()) >= -FORCE_BAND_DB
    out = {}
    for k, label in enumerate(test.outputs):
        gfy = np.mean(np.conj(f) * y[:, k], axis=0)
        gyy = np.mean(np.abs(y[:, k]) ** 2, axis=0)
        coh = np.abs(gfy) ** 2 / np.maximum(gff * gyy, 1e-300)
        out[label] = float(np.mean(coh[band]))
    return out


def hit_quality(raw: ImpactTest, *, trigger_level: float = TRIGGER_LEVEL) -> HitQuality:
    """The quality of every impact of one raw series (module docstring).

    Parameters
    ----------
    raw : ImpactTest
        The series as read (before any crop, filter or force window).
    trigger_level : float
        The trigger rule's level (:func:`pyibs.preprocess.trigger_samples`).
    """
    if not isinstance(raw, ImpactTest):
        raise TypeError(f"raw must be an ImpactTest, got {type(raw).__name__}")
    level = v.positive("trigger_level", trigger_level)
    if level > 1:
        raise ValueError(f"trigger_level={trigger_level!r} must be in (0, 1]")
    zero = np.flatnonzero(np.abs(raw.forces).max(axis=1) == 0)
    if zero.size:
        raise ValueError(f"the force of impact(s) {zero.tolist()} is zero everywhere")
    trig = trigger_samples(raw.forces, level)
    pulses = _pulses(raw.forces, trig)
    median = np.median(pulses, axis=0)
    ref = np.linalg.norm(median)
    error = np.linalg.norm(pulses - median, axis=1) / (ref if ref > 0 else 1.0)
    peaks = np.abs(raw.forces).max(axis=1)
    gain = _gain(raw, trig)
    return HitQuality(
        input=raw.input,
        outputs=tuple(raw.outputs),
        double_hit=detect_double_impact(raw, warn=False),
        clipped=detect_clipping(raw, warn=False),
        pulse_error=error,
        peak_ratio=peaks / np.median(peaks),
        gain_ratio=gain / np.where(np.median(gain, axis=0) > 0, np.median(gain, axis=0), 1.0),
        similarity=_similarity(raw.responses, trig),
        coherence=_coherence(raw),
    )


def _outliers(x: np.ndarray, floor: float) -> np.ndarray:
    """High outliers of ``x``: modified z-score, :data:`MIN_EXCESS` × median, ``floor``."""
    med = float(np.median(x))
    mad = float(np.median(np.abs(x - med)))
    z = 0.6745 * (x - med) / mad if mad > 0 else np.where(x > med, np.inf, 0.0)
    return (z > OUTLIER_Z) & (x > MIN_EXCESS * med) & (x > floor)


def select_hits(
    quality: HitQuality, rule: Rule = "outliers", *, keep: int | None = None, double: bool = True
):
    """The impacts to reject by ``rule`` (module docstring), then at most ``keep`` kept.

    Parameters
    ----------
    quality : HitQuality
    rule : {"outliers", "double", "none"}
    keep : int, optional
        Keep the ``keep`` most similar of the hits the rule leaves (all when fewer).
    double : bool
        Whether "outliers" rejects double hits too (False where the caller keeps them:
        ``Settings.double_impacts = "keep"``).

    Returns
    -------
    HitSelection
    """
    if rule not in ("none", "double", "outliers"):
        raise ValueError(f"rule={rule!r} must be one of ('none', 'double', 'outliers')")
    if keep is not None:
        keep = v.positive_int("keep", keep)
    q = quality
    reasons: list[list[str]] = [[] for _ in range(q.n_impacts)]
    if rule == "double" or (rule == "outliers" and double):
        for i in np.flatnonzero(q.double_hit):
            reasons[i].append("double hit")
    if rule == "outliers":
        for i in np.flatnonzero(q.clipped):
            reasons[i].append("clipped")
        med_e = float(np.median(q.pulse_error))
        for i in np.flatnonzero(_outliers(q.pulse_error, MIN_PULSE_ERROR)):
            reasons[i].append(f"pulse shape (error {q.pulse_error[i]:.3f}, median {med_e:.3f})")
        diff = np.sqrt(2.0 * np.clip(1.0 - q.similarity, 0.0, None))
        med_s = float(np.median(q.similarity))
        for i in np.flatnonzero(_outliers(diff, MIN_DIFFERENCE)):
            reasons[i].append(
                f"response unlike the series' (similarity {q.similarity[i]:.3f}, median "
                f"{med_s:.3f})"
            )
        off = np.abs(np.log(np.maximum(q.gain_ratio, 1e-300)))
        for k, label in enumerate(q.outputs):
            for i in np.flatnonzero(_outliers(off[:, k], np.log(MIN_EXCESS))):
                reasons[i].append(f"{label} gain {q.gain_ratio[i, k]:.3g} × the series' median")
    reject = np.array([bool(r) for r in reasons], dtype=bool)
    if keep is not None and (~reject).sum() > keep:
        left = np.flatnonzero(~reject)
        order = left[np.argsort(-q.similarity[left], kind="stable")]
        for i in order[keep:]:
            reasons[i].append(f"not among the {keep} most similar")
            reject[i] = True
    if reject.all():
        raise ValueError(
            f"rule={rule!r} rejects all {q.n_impacts} impacts: "
            + "; ".join(f"{i}: {', '.join(r)}" for i, r in enumerate(reasons))
        )
    return HitSelection(reject, tuple(tuple(r) for r in reasons), rule, keep)
