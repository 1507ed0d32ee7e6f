"""Position tables of sensor channels and impacts, for the virtual point transformation.

Three sources give a :class:`pyibs.vpt.Positions` table:

CSV (``read_positions("sensors.csv")``)
    One header row, then one row per channel; lines starting with ``#`` are comments::

        channel,node,x [mm],y [mm],z [mm],direction
        A:101+X,101,20,0,5,+X
        A:101+Y,101,20,0,5,+Y
        A:7+Z,7,-15,12,0,0.6 0 0.8

    ``channel`` (the DOF label of the channel in the IRF files) and ``x``, ``y``, ``z``
    are required; ``node`` (the sensor or node the channel belongs to) defaults to the
    channel. The direction is either a ``direction`` column (``+X``, ``-Z`` … in global
    axes, or three components separated by spaces) or three columns ``dx, dy, dz``.
    Lengths in ``m`` (default), ``mm`` or ``cm`` (the unit in square brackets). A
    ``kind`` column (``sensor`` / ``impact``) lets one table hold both:
    ``read_positions(path, kind="impact")`` keeps the impacts.

TOML (``read_positions("positions.toml")``)
    An optional ``unit = "mm"`` and one ``[[channel]]`` table per channel with the same
    keys (``position = [x, y, z]`` may replace ``x``, ``y``, ``z``; ``direction`` may
    be a string or a list of three numbers)::

        unit = "mm"
        [[channel]]
        channel = "A:101+X"
        node = 101
        position = [20, 0, 5]
        direction = "+X"

UFF geometry (``read_uff_positions("model.unv", channels)``)
    Nodes from data set 15 (single precision) or 2411 (double precision), coordinate
    systems from data set 18 (origin, a point on +x, a point in the +xz plane) or 2420
    (a 4 × 3 matrix: rows 1–3 the local x, y, z axes in global coordinates, row 4 the
    origin), both read through pyuff. A channel label follows the UFF label rule of
    :mod:`pyibs.io.uff` (``"101+X"``, ``"A:7-Z"``): its node's position (in its
    definition system) gives the position, its direction the node's displacement
    system's axis. Cartesian systems only.

Every reader refuses a bad table with a ``ValueError`` naming the file, the row or
channel and the value.
"""

from __future__ import annotations

import csv
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..vpt import Positions, direction_vector
from ._common import optional_import, source_path
from .uff import dof_fields

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = ["LENGTH_UNITS"]

#: Length units of position tables, factor to m.
LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2}
_KINDS = ("sensor", "impact")


def read_positions(path, *, kind: str | None = None) -> Positions:
    """Read a CSV or TOML position table (module docstring).

    Parameters
    ----------
    path : str or path-like
        ``.csv`` or ``.toml`` file.
    kind : {"sensor", "impact"}, optional
        Keep only the rows of this ``kind`` (the table must then have the column).

    Returns
    -------
    pyibs.vpt.Positions
    """
    p = source_path(path, what="position table")
    if kind is not None and kind not in _KINDS:
        raise ValueError(f"kind={kind!r} must be one of {_KINDS} or None")
    readers = {".csv": _csv_rows, ".toml": _toml_rows}
    reader = readers.get(p.suffix.lower())
    if reader is None:
        raise ValueError(f"position table {str(p)!r}: the suffix must be one of {tuple(readers)}")
    rows = reader(p)
    if not rows:
        raise ValueError(f"position table {str(p)!r} lists no channel")
    return _table(p, rows, kind)


def _unit(where: str, unit: str) -> float:
    if unit not in LENGTH_UNITS:
        raise ValueError(f"{where}: length unit {unit!r} must be one of {tuple(LENGTH_UNITS)}")
    return LENGTH_UNITS[unit]


def _number(where: str, value) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{where} = {value!r} must be a number") from None
    if not np.isfinite(out) or isinstance(value, bool):
        raise ValueError(f"{where} = {value!r} must be a finite number")
    return out


def _csv_rows(p: Path) -> list[tuple[str, dict]]:
    lines = [ln for ln in p.read_text(encoding="utf-8").splitlines() if ln.strip()]
    lines = [ln for ln in lines if not ln.lstrip().startswith("#")]
    if not lines:
        return []
    header = [h.strip() for h in next(csv.reader([lines[0]]))]
    names, scale = [], 1.0
    for h in header:
        name, _, unit = h.partition("[")
        name = name.strip().lower()
        if unit:
            unit = unit.rstrip("]").strip()
            if name in ("x", "y", "z"):
                scale = _unit(f"position table {str(p)!r}, column {h!r}", unit)
        names.append(name)
    if "channel" not in names:
        raise ValueError(f"position table {str(p)!r}: no 'channel' column in {header}")
    rows = []
    for k, values in enumerate(csv.reader(lines[1:]), start=2):
        if len(values) != len(names):
            raise ValueError(
                f"position table {str(p)!r}, line {k}: {len(values)} fields, the header "
                f"has {len(names)}"
            )
        row = {n: val.strip() for n, val in zip(names, values, strict=True)}
        row["_scale"] = scale
        rows.append((f"position table {str(p)!r}, line {k}", row))
    return rows


def _toml_rows(p: Path) -> list[tuple[str, dict]]:
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"position table {str(p)!r} is not valid TOML: {exc}") from exc
    where = f"position table {str(p)!r}"
    unknown = sorted(set(data) - {"unit", "channel"})
    if unknown:
        raise ValueError(f"{where}: unknown key {unknown[0]!r}; it takes unit, [[channel]]")
    scale = _unit(where, data.get("unit", "m"))
    entries = data.get("channel", [])
    if not isinstance(entries, list):
        raise ValueError(f"{where}: channel must be an array of tables [[channel]]")
    rows = []
    for k, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise ValueError(f"{where}: channel[{k}] must be a table")
        row = dict(entry)
        if "position" in row:
            pos = row.pop("position")
            if not isinstance(pos, list) or len(pos) != 3:
                raise ValueError(f"{where}, channel[{k}]: position = {pos!r} must be [x, y, z]")
            row.update(zip("xyz", pos, strict=True))
        row["_scale"] = scale
        rows.append((f"{where}, channel[{k}]", row))
    return rows


_KEYS = {"channel", "node", "x", "y", "z", "direction", "dx", "dy", "dz", "kind", "_scale"}


def _table(p: Path, rows, kind: str | None) -> Positions:
    labels, nodes, pos, dirs = [], [], [], []
    for where, row in rows:
        unknown = sorted(set(row) - _KEYS)
        if unknown:
            raise ValueError(f"{where}: unknown field {unknown[0]!r}")
        label = row.get("channel")
        if not isinstance(label, str) or not label:
            raise ValueError(f"{where}: channel = {label!r} must be a DOF label")
        where = f"{where} (channel {label!r})"
        row_kind = row.get("kind")
        if row_kind is not None and row_kind not in _KINDS:
            raise ValueError(f"{where}: kind = {row_kind!r} must be one of {_KINDS}")
        if kind is not None and row_kind is None:
            raise ValueError(f"{where}: no kind, but kind={kind!r} was asked for")
        if kind is not None and row_kind != kind:
            continue
        missing = [c for c in "xyz" if c not in row or row[c] == ""]
        if missing:
            raise ValueError(f"{where}: {missing[0]} is missing")
        scale = row["_scale"]
        pos.append([_number(f"{where}: {c}", row[c]) * scale for c in "xyz"])
        dirs.append(_direction(where, row))
        labels.append(label)
        nodes.append(str(row.get("node") or label))
    if not labels:
        raise ValueError(f"position table {str(p)!r} holds no channel of kind {kind!r}")
    try:
        return Positions(tuple(labels), np.array(pos), np.array(dirs), tuple(nodes))
    except ValueError as exc:
        raise ValueError(f"position table {str(p)!r}: {exc}") from exc


def _direction(where: str, row: dict) -> np.ndarray:
    comps = [row.get(c) for c in ("dx", "dy", "dz")]
    given = row.get("direction")
    if given not in (None, "") and any(c not in (None, "") for c in comps):
        raise ValueError(f"{where}: give direction or dx, dy, dz, not both")
    if given in (None, ""):
        if any(c in (None, "") for c in comps):
            raise ValueError(f"{where}: the direction is missing (direction or dx, dy, dz)")
        given = [_number(f"{where}: d{c}", val) for c, val in zip("xyz", comps, strict=True)]
    elif isinstance(given, str) and given.strip()[:1] not in "+-":
        parts = given.split()
        if len(parts) != 3:
            raise ValueError(f"{where}: direction = {given!r} must be '+X' … or three numbers")
        given = [_number(f"{where}: direction", x) for x in parts]
    try:
        return direction_vector(given, where=f"{where}: direction")
    except ValueError as exc:
        raise ValueError(str(exc)) from None


# ---------------------------------------------------------------------------- UFF
def read_uff_positions(path, channels: Sequence[str], *, unit: str = "m") -> Positions:
    """Positions of ``channels`` from the geometry data sets of a UFF file.

    Parameters
    ----------
    path : str or path-like
        UFF file with data set 15 or 2411 (nodes) and, where nodes refer to local
        systems, 18 or 2420 (coordinate systems).
    channels : sequence of str
        Channel labels by the UFF label rule (``"101+X"``, ``"A:7-Z"``): node and
        translational direction (±X, ±Y, ±Z of the node's displacement system).
    unit : {"m", "mm", "cm"}
        Length unit of the file's coordinates.

    Returns
    -------
    pyibs.vpt.Positions
        Labels ``channels``, nodes the node numbers as text, global coordinates in m.
    """
    p = source_path(path, what="UFF geometry file")
    scale = _unit(f"UFF geometry file {str(p)!r}", unit)
    pyuff = optional_import("pyuff", "uff")
    try:
        sets = pyuff.UFF(str(p)).read_sets()
    except Exception as exc:
        raise ValueError(f"pyuff cannot read {str(p)!r}: {exc}") from exc
    sets = sets if isinstance(sets, list) else [sets]
    nodes, systems = _uff_nodes(sets), _uff_systems(sets, p)
    if not nodes:
        raise ValueError(f"UFF geometry file {str(p)!r} holds no node data set (15 or 2411)")
    labels, pos, dirs, names = [], [], [], []
    for label in channels:
        where = f"UFF geometry file {str(p)!r}, channel {label!r}"
        try:
            _ent, node, code = dof_fields(label)
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        if abs(code) not in (1, 2, 3):
            raise ValueError(f"{where}: needs a translational direction ±X, ±Y or ±Z")
        if node not in nodes:
            raise ValueError(f"{where}: node {node} is not in the file's geometry")
        def_cs, disp_cs, xyz = nodes[node]
        for cs in (def_cs, disp_cs):
            if cs and cs not in systems:
                raise ValueError(
                    f"{where}: node {node} refers to coordinate system {cs}, "
                    "which the file does not define"
                )
        origin, axes = systems.get(def_cs, (np.zeros(3), np.eye(3)))
        pos.append((origin + axes.T @ xyz) * scale)
        _, disp_axes = systems.get(disp_cs, (np.zeros(3), np.eye(3)))
        dirs.append(np.sign(code) * disp_axes[abs(code) - 1])
        labels.append(label)
        names.append(str(node))
    return Positions(tuple(labels), np.array(pos), np.array(dirs), tuple(names))


def _uff_nodes(sets) -> dict[int, tuple[int, int, np.ndarray]]:
    nodes = {}
    for ds in sets:
        if ds.get("type") in (15, 2411):
            for k, num in enumerate(ds["node_nums"]):
                xyz = np.array([ds["x"][k], ds["y"][k], ds["z"][k]], dtype=float)
                nodes[int(num)] = (int(ds["def_cs"][k]), int(ds["disp_cs"][k]), xyz)
    return nodes


def _uff_systems(sets, p: Path) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """``{number: (origin, axes)}`` with ``axes`` rows the local x, y, z in global axes."""
    out = {}
    for ds in sets:
        if ds.get("type") == 2420:
            for k, num in enumerate(ds["CS_sys_labels"]):
                if int(ds["CS_types"][k]) != 0:
                    raise ValueError(
                        f"UFF geometry file {str(p)!r}: coordinate system {num} is not "
                        "Cartesian (type 0)"
                    )
                mat = np.asarray(ds["CS_matrices"][k], dtype=float)
                out[int(num)] = (mat[3], _orthonormal(mat[:3], p, num))
        elif ds.get("type") == 18:
            for k, num in enumerate(ds["cs_num"]):
                if int(ds["ref_cs_num"][k]) != 0:
                    raise ValueError(
                        f"UFF geometry file {str(p)!r}: coordinate system {int(num)} is "
                        "defined in another local system; only global references are read"
                    )
                origin = np.asarray(ds["ref_o"][k], dtype=float)
                ex = np.asarray(ds["x_point"][k], dtype=float) - origin
                exz = np.asarray(ds["xz_point"][k], dtype=float) - origin
                ey = np.cross(exz, ex)
                axes = np.array([ex, ey, np.cross(ex, ey)])
                norms = np.linalg.norm(axes, axis=1)
                if np.any(norms == 0):
                    raise ValueError(
                        f"UFF geometry file {str(p)!r}: coordinate system {int(num)} has "
                        "collinear definition points"
                    )
                out[int(num)] = (origin, axes / norms[:, None])
    return out


def _orthonormal(axes: np.ndarray, p: Path, num) -> np.ndarray:
    if not np.allclose(axes @ axes.T, np.eye(3), atol=1e-6):
        raise ValueError(
            f"UFF geometry file {str(p)!r}: the rotation of coordinate system {num} is not "
            f"orthonormal: {axes.tolist()}"
        )
    return axes
