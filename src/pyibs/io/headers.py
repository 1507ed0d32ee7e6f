"""What a measurement file holds, from its headers alone: DOFs, quantity, sampling, impacts.

:func:`read_headers` describes the impact series of a file without reading its data
blocks, so that a job can be checked against its files in a fraction of the time the
full readers take (``pyibs config --check``), and so that a file whose samples are
damaged still shows what it claims to hold. One small function per format:

- UFF 58 / 58b: every data set's header (pyuff's ``header_only`` reading: ID lines,
  DOF, load case, point count, abscissa increment, units); records form impacts and
  series by the rules of :func:`~pyibs.io.read_uff_series` (``impact_key``, ``force``,
  ``rename``).
- CSV: the ``# pyibs`` line, the header row, the first two rows (the sampling) and the
  last row (the number of impacts); the rows are counted, not parsed.
- MAT: the variable table (shapes) and the small variables (labels, ``fs``); the
  arrays of samples are not loaded.
- native ``.npz``: the JSON header and the shapes of the stored arrays.

The full readers check the samples; this module checks nothing that needs them.
"""

from __future__ import annotations

import json
import re
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import _validation as v
from ..signals import SI_UNITS
from ._common import UNITS, optional_import, source_path
from ._uff_checks import check_complete, check_numbering
from .csvfile import read_csv, read_csv_header
from .mat import read_mat
from .native import read_native
from .uff import read_uff

#: Published by :mod:`pyibs.io`, the one public home of this module's names.
__all__: list[str] = []


@dataclass(frozen=True)
class SeriesHeader:
    """One impact series as a file's headers describe it.

    Attributes
    ----------
    path : Path
    input : str
        DOF label of the force (hammer) channel.
    outputs : tuple of str
        DOF labels of the responses.
    quantity : str or None
        Response quantity (None where the headers do not tell it).
    fs : float
        Sampling frequency in Hz.
    n_impacts, n_samples : int
        Impacts in the series and samples per record.
    """

    path: Path
    input: str
    outputs: tuple[str, ...]
    quantity: str | None
    fs: float
    n_impacts: int
    n_samples: int

    def renamed(self, rename: Mapping[str, str]) -> SeriesHeader:
        """The header with DOF labels renamed (``{label in file: label to use}``)."""
        return SeriesHeader(
            self.path,
            rename.get(self.input, self.input),
            tuple(rename.get(o, o) for o in self.outputs),
            self.quantity,
            self.fs,
            self.n_impacts,
            self.n_samples,
        )


def read_headers(path, **options) -> list[SeriesHeader]:
    """The impact series of a measurement file, from its headers (module docstring).

    Parameters
    ----------
    path : str or path-like
        ``.uff .unv .uf``, ``.csv``, ``.mat`` or ``.npz``.
    **options
        The options of the format's full reader that the headers depend on (UFF:
        ``force``, ``impact_key``, ``quantity``, ``fs``, ``rename``; CSV: ``force``,
        ``quantity``; MAT: ``fs``, ``outputs``, ``input``, ``quantity``); its other
        options are accepted and ignored, a keyword it does not take is a TypeError.

    Returns
    -------
    list of SeriesHeader
    """
    p = source_path(path, what="measurement file")
    reader = _HEADERS.get(p.suffix.lower())
    if reader is None:
        raise ValueError(f"{str(p)!r}: suffix {p.suffix!r} is not one of {tuple(_HEADERS)}")
    full = _FULL_READERS[p.suffix.lower()]
    takes = v.keyword_names(full, skip=("path",))
    v.keywords("read_headers", options, takes, target=full.__name__)
    return reader(p, **options)


# -- UFF -------------------------------------------------------------------------------
_DIRS = {1: "+X", 2: "+Y", 3: "+Z", 4: "+RX", 5: "+RY", 6: "+RZ"}
_DIRS.update({-k: "-" + s[1:] for k, s in list(_DIRS.items())})
#: UFF specific data type → dimension
_SPEC = {8: "displacement", 11: "velocity", 12: "acceleration", 13: "force", 9: "force"}
_FS_TAG = re.compile(r"pyibs fs=(\S+)")
_SET_TAG = re.compile(r"\bset=(\d+)/(\d+)\b")  # as pyibs.io.uff writes it


def _uff_headers(
    p: Path,
    *,
    force=None,
    impact_key: str = "auto",
    quantity: str | None = None,
    fs: float | None = None,
    rename: Mapping[str, str] | None = None,
    **_,
) -> list[SeriesHeader]:
    pyuff = optional_import("pyuff", "uff")
    check_complete(p)  # a file cut inside a data set is named truncated, as read_uff does
    try:
        uff = pyuff.UFF(str(p))
        types = [int(t) for t in uff.get_set_types()]
        idx = [i for i, t in enumerate(types) if t == 58]
        sets = uff.read_sets(idx, header_only=True) if idx else []
    except Exception as exc:  # pyuff raises bare Exception on malformed headers
        raise ValueError(f"{str(p)!r}: the UFF headers cannot be read: {exc}") from exc
    if not idx:
        raise ValueError(f"{str(p)!r} holds no UFF data set 58 (function at nodal DOF)")
    heads = [_uff_record(p, n, d, rename or {}) for n, d in zip(idx, _listed(sets), strict=True)]
    # the record numbers pyibs writes (set=k/N) say how many records to expect: a file cut
    # between data sets is refused here, before the data blocks are read
    check_numbering(p, [_Numbered(p, h) for h in heads])
    impacts = _uff_impacts(p, heads, force, impact_key)
    series: dict[tuple, list] = {}
    for frc, resp in impacts:
        key = (frc["label"], frozenset(r["label"] for r in resp))
        series.setdefault(key, []).append((frc, resp))
    out = []
    for (label, _labels), group in series.items():
        frc, resp = group[0]
        dims = {r["dim"] for _, rs in group for r in rs if r["dim"] is not None}
        rate = fs if fs is not None else frc["fs"]
        out.append(
            SeriesHeader(
                p,
                label,
                tuple(r["label"] for r in resp),
                quantity if quantity is not None or len(dims) != 1 else dims.pop(),
                float(rate),
                len(group),
                int(frc["n"]),
            )
        )
    return out


class _Numbered:
    """A record header as :func:`~pyibs.io._uff_checks.check_numbering` reads it."""

    def __init__(self, p: Path, head: dict):
        d = head["d"]
        self.name = (
            f"data set #{head['index'] + 1} (58, DOF {head['label']}, {d.get('id1', '')!r})"
        )
        self.where = f"{str(p)!r}: {self.name}"
        match = _SET_TAG.search(str(d.get("id5", "")))
        self.set_tag = (int(match.group(1)), int(match.group(2))) if match else None


def _listed(sets) -> list:
    return [sets] if isinstance(sets, dict) else list(sets)


def _uff_record(p: Path, index: int, d: dict, rename: Mapping[str, str]) -> dict:
    ent = str(d.get("rsp_ent_name", "NONE")).strip()
    node, direction = int(d.get("rsp_node", 0)), int(d.get("rsp_dir", 0))
    raw = f"{'' if ent.upper() in ('', 'NONE') else ent + ':'}{node}{_DIRS.get(direction, '')}"
    unit = str(d.get("ordinate_axis_units_lab", "NONE")).strip()
    dim = _SPEC.get(int(d.get("ordinate_spec_data_type", 0)))
    if dim is None and unit in UNITS:
        dim = UNITS[unit][0]
    inc = float(d.get("abscissa_inc", 0.0) or 0.0)
    if not inc > 0:
        raise ValueError(f"{str(p)!r}: data set #{index + 1} has abscissa increment {inc!r}")
    tag = _FS_TAG.search(str(d.get("id5", "")))
    rate = 1.0 / inc
    if tag is not None and abs(float(tag.group(1)) * inc - 1.0) < 1e-5:
        rate = float(tag.group(1))
    return {
        "index": index,
        "label": rename.get(raw, raw),
        "dim": dim,
        "n": int(d.get("num_pts", 0)),
        "fs": rate,
        "node": node,
        "direction": direction,
        "names": (ent, str(d.get("id1", "")).strip()),
        "load_case": int(d.get("load_case_id", 0)),
        "version": int(d.get("ver_num", 0)),
        "d": d,
    }


def _is_force(rec: dict, force) -> bool:
    if force is None:
        return rec["dim"] == "force"
    if callable(force):
        return bool(force(rec["d"]))
    if rec["dim"] in SI_UNITS:  # a motion record is never the force
        return False
    if isinstance(force, (tuple, list)):
        return (rec["node"], rec["direction"]) == tuple(force)
    return force == rec["label"] or force in rec["names"]


def _uff_impacts(p: Path, heads: list[dict], force, impact_key: str):
    """[(force header, [response headers])], grouped as the full reader groups them."""
    flags = [_is_force(h, force) for h in heads]
    if not any(flags):
        raise ValueError(
            f"{str(p)!r}: no record is a force with force={force!r}; records: "
            f"{[(h['label'], h['dim']) for h in heads]}"
        )
    keys = ("load_case", "version", "sequence") if impact_key == "auto" else (impact_key,)
    problems = []
    for key in keys:
        members: dict[int, list[int]] = {}
        seq = -1
        for i, is_force in enumerate(flags):
            seq += bool(is_force)
            members.setdefault(seq if key == "sequence" else heads[i][key], []).append(i)
        groups, problem = [], None
        for k, ids in members.items():
            forces = [i for i in ids if flags[i]]
            labels = [heads[i]["label"] for i in ids if not flags[i]]
            if len(forces) != 1 or not labels or len(set(labels)) != len(labels):
                problem = f"impact {k}: {len(forces)} force record(s), response DOFs {labels}"
                break
            groups.append((heads[forces[0]], [heads[i] for i in ids if not flags[i]]))
        if problem is None:
            return groups
        problems.append(f"{key}: {problem}")
    raise ValueError(f"{str(p)!r}: cannot group the records into impacts ({'; '.join(problems)})")


# -- CSV -------------------------------------------------------------------------------
def _csv_headers(
    p: Path, *, force: str | None = None, quantity: str | None = None, **_
) -> list[SeriesHeader]:
    # the CSV reader's own header rules (every analyser style), on the header rows and
    # the first two and last data rows only
    h = read_csv_header(p, force=force, quantity=quantity)
    n_impacts = max(h["n_impacts"], 1)
    return [
        SeriesHeader(
            p,
            h["force"],
            h["outputs"],
            h["quantity"],
            h["fs"],
            n_impacts,
            h["n_rows"] // n_impacts,
        )
    ]


# -- MAT -------------------------------------------------------------------------------
def _mat_headers(
    p: Path,
    *,
    fs: float | None = None,
    outputs=None,
    input: str | None = None,
    quantity: str | None = None,
    variables: Mapping[str, str] | None = None,
    time_axis: str = "last",
    **_,
) -> list[SeriesHeader]:
    import scipy.io

    where = repr(str(p))
    names = dict(variables or {})
    var = {r: names.get(r, r) for r in ("forces", "fs", "outputs", "input", "quantity")}
    var["pyibs_kind"] = "pyibs_kind"
    v_forces = var["forces"]
    try:
        shapes = {name: shape for name, shape, _cls in scipy.io.whosmat(str(p))}
        small = [v for r, v in var.items() if r != "forces" and v in shapes]
        read = scipy.io.loadmat(str(p), variable_names=small, chars_as_strings=True)
        got = {r: read[v] for r, v in var.items() if v in read}
    except Exception as exc:  # scipy raises many kinds on a damaged file
        raise ValueError(f"{where}: the MAT variable table cannot be read: {exc}") from exc
    kind = _mat_text(got.get("pyibs_kind"))
    if kind not in (None, "ImpactTest"):
        raise ValueError(f"{where} holds a {kind}, not impact records")
    if v_forces not in shapes:
        raise ValueError(f"{where}: no variable {v_forces!r}; it holds {sorted(shapes)}")
    shape = shapes[v_forces] if time_axis == "last" else shapes[v_forces][::-1]
    n_impacts, n = (1, shape[-1]) if len(shape) < 2 else (shape[0], shape[-1])
    labels = outputs if outputs is not None else _mat_labels(got.get("outputs"))
    rate = fs if fs is not None else got.get("fs")
    if rate is None:
        raise ValueError(f"{where}: no variable 'fs'; pass fs=")
    return [
        SeriesHeader(
            p,
            input or _mat_text(got.get("input")) or "force",
            tuple(labels or ()),
            quantity or _mat_text(got.get("quantity")),
            float(np.asarray(rate, float).ravel()[0]),
            int(n_impacts),
            int(n),
        )
    ]


def _mat_text(value) -> str | None:
    if value is None:
        return None
    arr = np.asarray(value).ravel()
    return str(arr[0]).strip() if arr.size else None


def _mat_labels(value) -> tuple[str, ...]:
    if value is None:
        return ()
    return tuple(str(np.asarray(x).ravel()[0]).strip() for x in np.asarray(value).ravel())


# -- native ----------------------------------------------------------------------------
def _native_headers(p: Path, **_) -> list[SeriesHeader]:
    where = repr(str(p))
    try:
        with zipfile.ZipFile(p) as z:
            head = json.loads(str(np.load(z.open("header.npy"), allow_pickle=False)[()]))
            with z.open("forces.npy") as f:
                version = np.lib.format.read_magic(f)
                shape = _npy_shape(f, version)
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        raise ValueError(f"{where}: the native header cannot be read: {exc}") from exc
    if head.get("kind") != "ImpactTest":
        raise ValueError(f"{where} holds a {head.get('kind')}, not impact records")
    a = head["attrs"]
    return [
        SeriesHeader(
            p,
            a["input"],
            tuple(a["outputs"]),
            a["quantity"],
            float(a["fs"]),
            int(shape[0]),
            int(shape[-1]),
        )
    ]


def _npy_shape(f, version) -> tuple[int, ...]:
    read: Callable = (
        np.lib.format.read_array_header_1_0
        if version == (1, 0)
        else np.lib.format.read_array_header_2_0
    )
    return tuple(read(f)[0])


_HEADERS = {
    ".uff": _uff_headers,
    ".unv": _uff_headers,
    ".uf": _uff_headers,
    ".csv": _csv_headers,
    ".mat": _mat_headers,
    ".npz": _native_headers,
}
#: The full reader of each suffix (that of :func:`pyibs.io.read`): the options it takes
#: are those :func:`read_headers` accepts.
_FULL_READERS = {
    ".uff": read_uff,
    ".unv": read_uff,
    ".uf": read_uff,
    ".csv": read_csv,
    ".mat": read_mat,
    ".npz": read_native,
}
