"""The paper's response peaks and a matching that cannot pick a neighbour.

The rule and its constants are stated in :mod:`pyibs.metrics` (``paper_peaks``,
``paper_score``); this module holds the arithmetic and the score record.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class PaperScore:
    """The paper-style verdict on one prediction (:func:`pyibs.metrics.paper_score`).

    Attributes
    ----------
    peaks : int
        The paper's count: reference peaks predicted in a row from the first; when the
        first is missed (the paper's ¹), the run from the second.
    initial_peak_wrong : bool
        The first reference peak is not predicted (the paper's ¹).
    matched : tuple of bool
        Per reference peak (in time order), whether it was predicted.
    n_matched : int
        Reference peaks predicted, in a row or not.
    n_reference_peaks : int
        The reference's paper peaks in the window (the paper: "6-7 response peaks").
    reference_peak_times : tuple of float
        Their times in s.
    errors : tuple of float
        Per reference peak, the relative amplitude error of the prediction's extremum it
        was matched to (``inf``: none within the time tolerance, or past a divergence).
    time_lags : tuple of float
        Per reference peak, the matched extremum's time minus the peak's, in s (``nan``
        when unmatched in time).
    sign : int
        The sign of the scored peaks (+1 maxima, −1 minima).
    """

    peaks: int
    initial_peak_wrong: bool
    matched: tuple[bool, ...]
    n_matched: int
    n_reference_peaks: int
    reference_peak_times: tuple[float, ...]
    errors: tuple[float, ...]
    time_lags: tuple[float, ...]
    sign: int

    def as_dict(self) -> dict:
        """The score as a JSON-ready record (non-finite floats as they are)."""
        return {
            "paper_peaks": self.peaks,
            "initial_peak_wrong": self.initial_peak_wrong,
            "n_matched": self.n_matched,
            "n_reference_peaks": self.n_reference_peaks,
            "matched": list(self.matched),
        }


def local_extrema(y: np.ndarray, sign: int) -> np.ndarray:
    """Sample indices of every interior local extremum of ``sign`` (+1 maxima, −1
    minima) of ``y``, a plateau at its middle (:func:`scipy.signal.find_peaks`)."""
    from scipy import signal as ss  # lazily: scipy.signal takes 0.9 s to import

    idx, _ = ss.find_peaks(sign * y)
    return idx


def dominant_sign(y: np.ndarray) -> int:
    """+1 when the largest excursion of ``y`` is a maximum, −1 when a minimum."""
    return 1 if y[int(np.argmax(np.abs(y)))] >= 0 else -1


def peak_indices(y: np.ndarray, level: float, separation: float) -> tuple[np.ndarray, int]:
    """``(indices, sign)`` of the paper peaks of ``y`` (feature frame).

    The local extrema of the dominant sign whose magnitude is at least ``level`` × max
    |y|, taken largest first, each kept only when at least ``separation`` samples from
    every one kept before; returned in time order.
    """
    sign = dominant_sign(y)
    idx = local_extrema(y, sign)
    idx = idx[sign * y[idx] >= level * float(np.abs(y).max(initial=0.0))]
    order = idx[np.argsort(-sign * y[idx], kind="stable")]
    kept: list[int] = []
    for i in order:
        if all(abs(int(i) - k) >= separation for k in kept):
            kept.append(int(i))
    return np.array(sorted(kept), dtype=int), sign


def nearest_one_to_one(ref_idx: np.ndarray, cand: np.ndarray, tol: float) -> np.ndarray:
    """For each reference peak, the candidate index matched to it (−1: none).

    Pairs (reference peak, candidate extremum) within ``tol`` samples are taken in order
    of their time distance (ties: the earlier reference peak first), each reference peak
    and each candidate at most once: every peak gets the nearest candidate not nearer to
    another peak, never a farther neighbour when its own is there.
    """
    out = np.full(ref_idx.size, -1, dtype=int)
    if not ref_idx.size or not cand.size:
        return out
    dist = np.abs(ref_idx[:, None] - cand[None, :]).astype(float)
    pairs = np.argwhere(dist <= tol)
    order = np.lexsort((pairs[:, 0], dist[pairs[:, 0], pairs[:, 1]]))
    used: set[int] = set()
    for j, c in pairs[order]:
        if out[j] < 0 and c not in used:
            out[j] = cand[c]
            used.add(int(c))
    return out


def paper_count(matched: np.ndarray) -> tuple[int, bool]:
    """``(count, initial wrong)``: the run of matched peaks from the first, or from the
    second when the first is missed (the paper's ✓¹)."""
    if not matched.size:
        return 0, True
    start = 0 if matched[0] else 1
    rest = matched[start:]
    miss = np.flatnonzero(~rest)
    return int(miss[0] if miss.size else rest.size), not bool(matched[0])


def score_peaks(peaks, safe, feature, stop, tol, amplitude_tolerance, dt) -> PaperScore:
    """The :class:`PaperScore` of a prediction ``safe`` (zero from ``stop``, its feature
    frame ``feature``) for the reference's paper ``peaks`` (an ``Extrema``), ``tol`` in
    samples."""
    sign = int(peaks.kinds[0]) if len(peaks) else 1
    cand = local_extrema(feature, sign)
    hit = nearest_one_to_one(peaks.indices, cand[cand < stop], tol)
    errors = np.full(len(peaks), np.inf)
    ok = (hit >= 0) & (peaks.indices < stop)
    errors[ok] = np.abs(safe[hit[ok]] - peaks.values[ok]) / np.abs(peaks.values[ok])
    matched = errors <= amplitude_tolerance
    count, initial_wrong = paper_count(matched)
    lags = np.where(hit >= 0, (hit - peaks.indices) * dt, np.nan)
    return PaperScore(
        peaks=count,
        initial_peak_wrong=initial_wrong,
        matched=tuple(bool(x) for x in matched),
        n_matched=int(matched.sum()),
        n_reference_peaks=len(peaks),
        reference_peak_times=tuple(float(i * dt) for i in peaks.indices),
        errors=tuple(float(e) for e in errors),
        time_lags=tuple(float(x) for x in lags),
        sign=sign,
    )
