"""The committed split-conformal calibration of the prediction bands
(:func:`pyibs.uncertainty.calibrated_band`): its scores, constants and levels, read from
package data (the public names live in :mod:`pyibs.uncertainty`)."""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from importlib import resources
from types import MappingProxyType

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "CALIBRATED_RECIPES",
    "CALIBRATION_FILE",
    "N_PEAKS",
    "Calibration",
    "check_level",
    "finite_levels",
    "load_calibration",
    "order_statistic",
]

#: Peaks of the prediction given a band (the first five, as the issue scores).
N_PEAKS = 5
#: The committed calibration (package data next to this module).
CALIBRATION_FILE = "uncertainty_calibration.toml"


def check_level(level) -> float:
    """A band's level as a float in (0, 1); a ValueError naming it otherwise."""
    if isinstance(level, bool) or not isinstance(level, (int, float)) or not 0 < level < 1:
        raise ValueError(f"level={level!r} must be a number in (0, 1)")
    return float(level)


def order_statistic(scores: Sequence[float], level: float) -> float:
    """The split-conformal constant: the ⌈(n+1)·level⌉-th smallest of ``n`` scores.

    ``inf`` when ⌈(n+1)·level⌉ > n (too few calibration scores for the level).
    """
    level = check_level(level)
    s = np.sort(np.asarray(scores, float))
    if s.ndim != 1 or not np.isfinite(s).all():
        raise ValueError("scores must be a 1-D sequence of finite numbers")
    rank = math.ceil((s.size + 1) * level - 1e-12)
    return float(s[rank - 1]) if 1 <= rank <= s.size else math.inf


@dataclass(frozen=True, eq=False)
class Calibration:
    """Split-conformal nonconformity scores of a calibration set, per quantity.

    Attributes
    ----------
    peaks : dict[str, tuple of tuple of float]
        Per quantity and peak number k = 1 … :data:`N_PEAKS`, the scores
        ``|y_k − ŷ_k| / max |ŷ|`` of the calibration scenarios (those with a k-th peak).
    time : dict[str, dict[float, float]]
        Per quantity and level, the time-domain constant ``c_t`` (half-width over
        max |ŷ|).
    meta : dict
        Set, set hash, rules hash, date, command.
    """

    peaks: Mapping[str, tuple[tuple[float, ...], ...]]
    time: Mapping[str, Mapping[float, float]]
    meta: Mapping[str, object]

    def peak_constant(self, quantity: str, k: int, level: float) -> float:
        rows = self.peaks.get(quantity)
        if not rows:
            raise ValueError(f"quantity={quantity!r}: no calibration ({tuple(self.peaks)})")
        scores = rows[min(k, len(rows)) - 1]
        return order_statistic(scores, level) if scores else math.inf

    def time_constant(self, quantity: str, level: float) -> float:
        levels = self.time.get(quantity, {})
        for lev, c in levels.items():
            if abs(lev - level) < 1e-9:
                return c
        raise ValueError(
            f"level={level!r}: the time-domain band is calibrated at levels "
            f"{sorted(levels)} only ({CALIBRATION_FILE})"
        )


#: The recipes the committed calibration holds scores for.
CALIBRATED_RECIPES = ("recommended", "paper")


def load_calibration(path=None, *, recipe: str = "recommended") -> Calibration:
    """The committed calibration of ``recipe``'s predictions (package data
    :data:`CALIBRATION_FILE`), or that of a file."""
    if path is None:
        text = resources.files(__package__).joinpath(CALIBRATION_FILE).read_text("utf-8")
        where = CALIBRATION_FILE
    else:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
        where = str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{where}: not a pyibs uncertainty calibration: {exc}") from None
    tables = data.get("conformal", {})
    if recipe not in tables:
        raise ValueError(
            f"recipe={recipe!r}: {where} calibrates the predictions of "
            f"{sorted(tables)} only; a band of another recipe or of fixed settings is not "
            "calibrated"
        )
    try:
        rec = tables[recipe]
        peaks = {
            q: tuple(tuple(float(x) for x in row) for row in t["peak_scores"])
            for q, t in rec.items()
        }
        times = {
            q: dict(
                zip(map(float, t["time_levels"]), map(float, t["time_constants"]), strict=True)
            )
            for q, t in rec.items()
        }
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise ValueError(f"{where}: conformal.{recipe}: not a calibration table: {exc}") from None
    if data.get("meta", {}).get("scale") != "window":
        raise ValueError(f'{where}: meta.scale must be "window" (scores over max |ŷ|)')
    for q, rows in peaks.items():
        if len(rows) != N_PEAKS:
            raise ValueError(
                f"{where}: conformal.{recipe}.{q}.peak_scores must hold {N_PEAKS} rows"
            )
    meta = {**data.get("meta", {}), "recipe": recipe}
    return Calibration(MappingProxyType(peaks), MappingProxyType(times), meta)


def finite_levels(calibration: Calibration, quantity: str | None = None) -> tuple[float, ...]:
    """The calibrated levels at which every peak's constant is finite, for ``quantity``
    (default: every quantity): a level needs ⌈(n+1)·level⌉ ≤ n scores at every peak."""
    levels = sorted({a for q in calibration.time.values() for a in q})
    qs = tuple(calibration.peaks) if quantity is None else (quantity,)
    return tuple(
        a
        for a in levels
        if all(
            q in calibration.peaks and math.isfinite(calibration.peak_constant(q, k, a))
            for q in qs
            for k in range(1, N_PEAKS + 1)
        )
    )
