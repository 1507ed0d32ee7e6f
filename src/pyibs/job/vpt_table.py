"""The ``[vpt]`` table of a job: coupling at virtual points (``docs/vpt.md``).

::

    [vpt]
    positions = "positions.csv"     # CSV or TOML with a kind column (sensor / impact)
    pairs = [["A:1001", "B:1001"]]  # two virtual points joined rigidly: six pairs
    keep = { A = ["A:301+Z"] }      # DOFs passed through the transformation

    [[vpt.point]]                   # one per virtual point
    substructure = "A"
    name = "A:1001"
    position = [0.0, 0.0, 0.0]      # m
    sensors = ["A:101+X", ...]      # channels of the position table
    impacts = ["A:201-X", ...]      # impacts of the position table
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

__all__ = ["VPTSettings", "VirtualPointSpec", "parse_vpt"]

_KEYS = ("positions", "point", "keep", "pairs")
_POINT_KEYS = ("substructure", "name", "position", "sensors", "impacts")


@dataclass(frozen=True, eq=False)
class VirtualPointSpec:
    """One ``[[vpt.point]]``: a substructure's virtual point, its channels and impacts."""

    substructure: str
    name: str
    position: tuple[float, float, float]
    sensors: tuple[str, ...]
    impacts: tuple[str, ...]


@dataclass(frozen=True, eq=False)
class VPTSettings:
    """The ``[vpt]`` table: positions file, virtual points, kept DOFs, VP pairs.

    ``positions`` is a CSV or TOML table with a ``kind`` column (sensor / impact,
    :func:`pyibs.io.read_positions`); ``keep`` maps a substructure to the DOFs passed
    through the transformation (measured as a channel and hit); ``pairs`` join two
    virtual points rigidly (six interface pairs each, :func:`pyibs.vpt.vp_pairs`), or
    ground one (a pair of one name).
    """

    positions: Path
    points: tuple[VirtualPointSpec, ...]
    keep: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    pairs: tuple[tuple[str, str | None], ...] = ()

    def interface(self) -> list[tuple[str, str | None]]:
        """The interface pairs of :attr:`pairs`, six per joined (or grounded) point."""
        from ..vpt import vp_pairs

        return [pair for a, b in self.pairs for pair in vp_pairs(a, b)]


def _labels(val) -> bool:
    return isinstance(val, list) and all(isinstance(x, str) and x for x in val)


def _unknown(table: dict, keys: Sequence[str], fail, where: str) -> None:
    extra = sorted(set(table) - set(keys))
    if extra:
        fail(f"unknown key '{where}.{extra[0]}'; {where} takes {', '.join(keys)}")


def parse_vpt(
    data,
    substructures: Sequence[str],
    base: Path,
    source: str,
    check_files: bool = True,
) -> VPTSettings | None:
    """Validate the ``[vpt]`` table (None when the job has none).

    Errors are ``ValueError`` s naming ``source``, the key and the value.
    """
    if data is None:
        return None

    def fail(message: str):
        raise ValueError(f"{source}: {message}")

    if not isinstance(data, dict):
        fail(f"vpt must be a table, got {data!r}")
    _unknown(data, _KEYS, fail, "vpt")
    value = data.get("positions")
    if not isinstance(value, str) or not value:
        fail(f"vpt.positions = {value!r} must be a file path (required)")
    positions = (base / value).resolve() if not Path(value).is_absolute() else Path(value)
    if check_files and not positions.is_file():
        raise FileNotFoundError(f"{source}: vpt.positions = {value!r}: no file {str(positions)!r}")
    raw_points = data.get("point")
    if not isinstance(raw_points, list) or not raw_points:
        fail("vpt.point must list at least one [[vpt.point]] table")
    points = []
    for k, raw in enumerate(raw_points):
        where = f"vpt.point[{k}]"
        if not isinstance(raw, dict):
            fail(f"{where} must be a table, got {raw!r}")
        _unknown(raw, _POINT_KEYS, fail, where)
        for key in _POINT_KEYS:
            if key not in raw:
                fail(f"{where}.{key} is required")
        sub, name, pos = raw["substructure"], raw["name"], raw["position"]
        if sub not in substructures:
            fail(f"{where}.substructure = {sub!r} must be one of {list(substructures)}")
        if not isinstance(name, str) or not name:
            fail(f"{where}.name = {name!r} must be a non-empty string")
        ok = isinstance(pos, list) and len(pos) == 3
        ok = ok and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in pos)
        if not ok or not np.all(np.isfinite(pos)):
            fail(f"{where}.position = {pos!r} must be three numbers (m)")
        for key in ("sensors", "impacts"):
            if not _labels(raw[key]):
                fail(f"{where}.{key} = {raw[key]!r} must be a list of labels")
        points.append(
            VirtualPointSpec(
                sub,
                name,
                tuple(float(x) for x in pos),
                tuple(raw["sensors"]),
                tuple(raw["impacts"]),
            )
        )
    keep = data.get("keep", {})
    if not isinstance(keep, dict):
        fail(f"vpt.keep = {keep!r} must be a table {{ substructure = [labels] }}")
    for sub, labs in keep.items():
        if sub not in substructures or not _labels(labs):
            fail(f"vpt.keep[{sub!r}] = {labs!r} must list DOFs of one of {list(substructures)}")
    names = [p.name for p in points]
    if len(set(names)) != len(names):
        fail(f"vpt.point names {names} must be unique")
    pairs = []
    for k, pair in enumerate(data.get("pairs", [])):
        ok = isinstance(pair, list) and len(pair) in (1, 2) and all(x in names for x in pair)
        if not ok:
            fail(f"vpt.pairs[{k}] = {pair!r} must name one or two virtual points {names}")
        pairs.append((pair[0], pair[1] if len(pair) == 2 else None))
    return VPTSettings(
        positions,
        tuple(points),
        MappingProxyType({k: tuple(x) for k, x in keep.items()}),
        tuple(pairs),
    )
