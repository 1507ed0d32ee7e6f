"""Preprocessing of hammer-impact records: trigger alignment, force window, rejection.

The paper aligns the records (pre-trigger removed) and force-windows the excitation,
keeping the impulse with unaltered magnitudes (``METHOD.md`` §5). Order of the pipeline:
bandwidth limiting (:mod:`pyibs.filtering`) on the raw records, then
:func:`align_to_trigger`, then :func:`force_window`, then :func:`pyibs.estimate_irf`.
Double impacts and clipping are best detected on the raw records.

All thresholds are relative to each impact's force peak ``max |f|``.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping

import numpy as np

from . import _validation as v
from .signals import ImpactTest

__all__ = ["TRIGGER_LEVEL", "WINDOW_THRESHOLD", "impulse_bounds", "trigger_samples"]


class DoubleImpactWarning(UserWarning):
    """Some impacts hit the structure more than once."""


class ClippingWarning(UserWarning):
    """Some records are stuck at the measurement range limit (overload)."""


def _fraction(name: str, value) -> float:
    x = v.positive(name, value)
    if x > 1:
        raise ValueError(f"{name}={value!r} must be in (0, 1] (relative to the force peak)")
    return x


def _peaks(forces: np.ndarray) -> np.ndarray:
    peak = np.abs(forces).max(axis=1)
    zero = np.flatnonzero(peak == 0)
    if zero.size:
        raise ValueError(f"the force of impact(s) {zero.tolist()} is zero everywhere")
    return peak


#: Trigger level relative to each impact's force peak: the trigger is the first sample
#: with ``|f| ≥ TRIGGER_LEVEL · max |f|``. The paper aligns "to the trigger" without a
#: level (METHOD.md §5); 5 % is pyibs's choice, used by the study and the jobs alike.
TRIGGER_LEVEL = 0.05
#: Force-window threshold relative to the peak: the impulse ends where ``|f|`` has
#: fallen below 1 % of its peak (:func:`force_window`; the paper keeps "the impulse with
#: unaltered magnitudes", METHOD.md §5, without a threshold).
WINDOW_THRESHOLD = 0.01


def trigger_samples(forces: np.ndarray, level: float = TRIGGER_LEVEL) -> np.ndarray:
    """The trigger sample of each impact: the first with ``|f| ≥ level · max |f|``.

    The one trigger rule of pyibs (alignment, record crops, noise estimates).

    Parameters
    ----------
    forces : ndarray, shape (n_impacts, n_samples)
    level : float
        Relative to each impact's peak, in (0, 1].

    Returns
    -------
    ndarray of int, shape (n_impacts,)
    """
    f = np.abs(forces)
    return np.argmax(f >= level * f.max(axis=-1, keepdims=True), axis=-1)


def align_to_trigger(
    test: ImpactTest, *, level: float = TRIGGER_LEVEL, pretrigger: int = 0
) -> ImpactTest:
    """Cut every impact so that its force crosses the trigger level at the same sample.

    Parameters
    ----------
    test : ImpactTest
    level : float
        Trigger level relative to each impact's force peak, in (0, 1]; the trigger is
        the first sample with ``|f| ≥ level · max |f|``.
    pretrigger : int
        Samples kept before the trigger (0 removes the pre-trigger, as in the paper).

    Returns
    -------
    ImpactTest
        Impact i starts at ``trigger_i − pretrigger``; all impacts are cut to the
        shortest remaining length.

    Examples
    --------
    Two impacts struck 30 and 50 samples into their records, aligned with two samples
    of pre-trigger kept:

    >>> import numpy as np
    >>> import pyibs
    >>> forces = np.zeros((2, 200))
    >>> forces[0, 30:40] = forces[1, 50:60] = 100.0 * np.hanning(12)[1:-1]  # N
    >>> responses = forces[:, None] * 1e-5  # m/s
    >>> test = pyibs.ImpactTest(forces, responses, 51_200, ("A:1",), "A:1", "velocity")
    >>> aligned = pyibs.align_to_trigger(test, pretrigger=2)
    >>> aligned.n_samples, [int(np.argmax(f)) for f in aligned.forces]
    (152, [6, 6])
    """
    level = _fraction("level", level)
    pre = v.positive_int("pretrigger", pretrigger, minimum=0)
    f = test.forces
    _peaks(f)  # refuses a force that is zero everywhere
    trig = trigger_samples(f, level)
    start = trig - pre
    short = np.flatnonzero(start < 0)
    if short.size:
        i = int(short[0])
        raise ValueError(
            f"pretrigger={pre} exceeds the {int(trig[i])} samples before the trigger of impact {i}"
        )
    n = int(test.n_samples - start.max())
    rows = start[:, None] + np.arange(n)
    idx = np.arange(test.n_impacts)[:, None]
    return test.replace(
        forces=f[idx, rows],
        responses=np.take_along_axis(test.responses, rows[:, None, :], axis=2),
    )


def impulse_bounds(
    forces: np.ndarray, *, threshold: float = 0.01, padding: int = 2
) -> tuple[np.ndarray, np.ndarray]:
    """Start and end (exclusive) sample of the main impulse of each force record.

    From the peak ``p`` of ``|f|`` the window extends backwards and forwards to the
    first sample with ``|f| < threshold · |f[p]|`` on each side (that sample excluded),
    widened by ``padding`` samples and clipped to the record.

    Parameters
    ----------
    forces : ndarray, shape (n_impacts, n_samples)
    threshold : float
        In (0, 1], relative to the peak.
    padding : int
        Samples added on both sides (≥ 0).

    Returns
    -------
    start, end : ndarray of int, shape (n_impacts,)
    """
    threshold = _fraction("threshold", threshold)
    pad = v.positive_int("padding", padding, minimum=0)
    f = np.abs(np.asarray(forces, dtype=float))
    peak = _peaks(f)
    n = f.shape[1]
    start = np.empty(f.shape[0], dtype=int)
    end = np.empty(f.shape[0], dtype=int)
    for i, (row, top) in enumerate(zip(f, peak, strict=True)):
        p = int(np.argmax(row))
        below = row < threshold * top
        after = np.flatnonzero(below[p:])
        if after.size == 0:
            raise ValueError(
                f"force window not found for impact {i}: |f| stays above "
                f"threshold={threshold} of its peak from sample {p} to the end of the record"
            )
        before = np.flatnonzero(below[:p])
        first = before[-1] + 1 if before.size else 0
        start[i] = max(first - pad, 0)
        end[i] = min(p + after[0] + pad, n)
    return start, end


def force_window(
    test: ImpactTest, *, threshold: float = WINDOW_THRESHOLD, padding: int = 2
) -> ImpactTest:
    """Keep the main impulse of every force with unaltered samples, zero elsewhere.

    The window of each impact is found by :func:`impulse_bounds`; responses are not
    changed. A later :func:`pyibs.estimate_irf` takes the force length ``M_i`` as the
    index of the last non-zero sample + 1.

    Parameters
    ----------
    test : ImpactTest
        Aligned records.
    threshold : float
        End (and start) of the impulse: first sample below ``threshold · max |f|``.
    padding : int
        Samples kept beyond that point on each side.

    Returns
    -------
    ImpactTest
    """
    start, end = impulse_bounds(test.forces, threshold=threshold, padding=padding)
    k = np.arange(test.n_samples)
    keep = (k >= start[:, None]) & (k < end[:, None])
    return test.replace(forces=np.where(keep, test.forces, 0.0))


def detect_double_impact(
    test: ImpactTest, *, threshold: float = 0.01, level: float = 0.1, warn: bool = True
) -> np.ndarray:
    """Flag impacts whose force rises again after the main impulse has decayed.

    An impact is a double impact when, after the first sample past the peak with
    ``|f| < threshold · max |f|``, the force again reaches ``level · max |f|``.

    Parameters
    ----------
    test : ImpactTest
        Records with their whole force history (before :func:`force_window`).
    threshold : float
        Decay level that ends the first impulse, relative to the peak.
    level : float
        Level of a second hit, relative to the peak (above the noise floor).
    warn : bool
        Issue a :class:`DoubleImpactWarning` naming the flagged impacts.

    Returns
    -------
    ndarray of bool, shape (n_impacts,)
        True for a double impact.
    """
    level = _fraction("level", level)
    f = np.abs(test.forces)
    peak = _peaks(f)
    threshold = _fraction("threshold", threshold)
    mask = np.zeros(test.n_impacts, dtype=bool)
    for i, (row, top) in enumerate(zip(f, peak, strict=True)):
        p = int(np.argmax(row))
        after = np.flatnonzero(row[p:] < threshold * top)
        if after.size:
            mask[i] = bool(np.any(row[p + after[0] :] >= level * top))
    if warn and mask.any():
        warnings.warn(
            f"double impact in impact(s) {np.flatnonzero(mask).tolist()} of "
            f"{test.n_impacts}; exclude them with exclude_impacts",
            DoubleImpactWarning,
            stacklevel=2,
        )
    return mask


def _runs_at_limit(x: np.ndarray, limit: np.ndarray, rtol: float, min_run: int) -> np.ndarray:
    """Whether each row of ``x`` has ``min_run`` consecutive samples with |x| ≥ limit."""
    at = np.abs(x) >= (limit * (1 - rtol))[..., None]
    if min_run == 1:
        return at.any(axis=-1)
    # a run of length ≥ m exists iff some window of m samples is all True
    c = np.cumsum(at, axis=-1, dtype=np.int64)
    c = np.concatenate([np.zeros((*c.shape[:-1], 1), np.int64), c], axis=-1)
    window = c[..., min_run:] - c[..., :-min_run]
    return (window == min_run).any(axis=-1)


def detect_clipping(
    test: ImpactTest,
    *,
    range_limit: float | Mapping[str, float] | None = None,
    min_run: int = 3,
    rtol: float = 0.0,
    warn: bool = True,
) -> np.ndarray:
    """Flag impacts in which a force or response record is stuck at its range limit.

    Parameters
    ----------
    test : ImpactTest
        Raw records (filtering smears a flat top).
    range_limit : float or dict[str, float], optional
        Measurement range in the channel's SI unit, one value for every channel or
        ``{label: limit}`` per channel (the input label for the force, output labels
        for responses; channels not named are checked without a limit). Without a
        limit, a channel's own extreme ``max |x|`` over the impact is taken as the limit:
        an overloaded converter repeats its extreme value.
    min_run : int
        Consecutive samples at the limit that count as clipping.
    rtol : float
        Relative tolerance: samples with ``|x| ≥ limit · (1 − rtol)`` are at the limit.
        The default 0 needs exact repetition of the extreme value.
    warn : bool
        Issue a :class:`ClippingWarning` naming the flagged impacts and channels.

    Returns
    -------
    ndarray of bool, shape (n_impacts,)
        True where any channel of the impact is clipped.
    """
    run = v.positive_int("min_run", min_run)
    if not (0 <= rtol < 1):
        raise ValueError(f"rtol={rtol!r} must be in [0, 1)")
    labels = (test.input, *test.outputs)
    x = np.concatenate([test.forces[:, None, :], test.responses], axis=1)
    limit = np.abs(x).max(axis=-1)  # (n_impacts, n_channels)
    if range_limit is not None:
        given = (
            dict(range_limit)
            if isinstance(range_limit, Mapping)
            else dict.fromkeys(labels, range_limit)
        )
        for lab, val in given.items():
            if lab not in labels:
                raise ValueError(f"range_limit names {lab!r}, not a channel of {labels}")
            limit[:, labels.index(lab)] = v.positive(f"range_limit[{lab!r}]", val)
    flat = _runs_at_limit(x, limit, rtol, run) & (limit > 0)
    mask = flat.any(axis=1)
    if warn and mask.any():
        where = {
            int(i): [labels[c] for c in np.flatnonzero(flat[i])] for i in np.flatnonzero(mask)
        }
        warnings.warn(
            f"clipped records (impact: channels) {where}; exclude them with exclude_impacts",
            ClippingWarning,
            stacklevel=2,
        )
    return mask


def exclude_impacts(test: ImpactTest, mask) -> ImpactTest:
    """The test without the impacts where ``mask`` is True (e.g. from the detectors).

    Parameters
    ----------
    test : ImpactTest
    mask : array_like of bool, shape (n_impacts,)

    Returns
    -------
    ImpactTest
    """
    m = np.asarray(mask)
    if m.dtype != bool or m.shape != (test.n_impacts,):
        raise ValueError(
            f"mask must be a boolean array of shape ({test.n_impacts},), got "
            f"{m.dtype} of shape {m.shape}"
        )
    if m.all():
        raise ValueError(f"mask excludes all {test.n_impacts} impacts")
    return test.select(~m)
