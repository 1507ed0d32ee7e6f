"""Universal File Format data set 58 / 58b (function at nodal DOF): impact time records.

Reading and writing go through `pyuff <https://github.com/ladisk/pyuff>`_, a core
dependency of pyibs (pure Python; UFF 58 is what analysers write). Only time records are
read: a data set 58 whose function type (record 6, field 1) is not 1 "time response",
or whose ordinate is complex, is refused with an error naming the data set. Other data
set types (geometry, units …) are skipped.

What is read from each record
-----------------------------
- **DOF label** from the response entity name, node and direction (record 6 fields 5-7):
  ``"<entity>:<node><dir>"``, where the entity part is left out when it is ``NONE``
  and ``<dir>`` is ``+X``, ``-Y``, ``+RZ`` … (empty for direction 0, scalar). So a rod
  end written as entity ``S1``, node 1, direction 0 reads as ``"S1:1"``, and a Testlab
  point 12 in +Z as ``"12+Z"``. ``rename={"12+Z": "S1:1"}`` maps labels afterwards.
- **Force or response**: with ``force=None`` a record is the force when its ordinate is a
  force: specific data type 13 (excitation force) or 9 (reaction force), or a general
  type with a force unit (``N``, ``kN``, ``lbf``). ``force`` may instead be a DOF label,
  a response entity name or an ID line 1 text (a record matching it that is not a
  displacement / velocity / acceleration record), a ``(node, direction)`` pair, or a
  callable taking the pyuff dictionary and returning True for force records.
- **Quantity** of the responses from their specific data type (8 displacement,
  11 velocity, 12 acceleration) or their unit; ``quantity=`` where neither says it.
- **Units** from the ordinate units label (record 9 field 6); values are converted to
  SI (``mm/s``, ``g``, ``kN`` … see ``pyibs.io._common.UNITS``) and the labels kept as
  the display units of the test. ``NONE`` means SI.
- **Sampling**: the abscissa increment (record 7 field 5, only 6 significant digits in
  the file), or the abscissa values of uneven records when they are evenly spaced.
  Files written by pyibs carry the exact ``fs`` in ID line 5 (``pyibs fs=<repr>``),
  which is used when it agrees with the increment; ``fs=`` overrides both. The
  abscissa minimum (pre-trigger time) is ignored: sample 0 is t = 0.

How records form impacts (``impact_key``)
-----------------------------------------
Each impact is one force record plus one record per response DOF.

``"load_case"``
    records sharing the load case number (record 6 field 4) form one impact;
``"version"``
    the same with the version / sequence number (record 6 field 3);
``"sequence"``
    file order: each force record opens a new impact and the records that follow it,
    up to the next force record, are its responses;
``"auto"`` (default)
    the first of the above that gives every impact exactly one force record and
    distinct response DOFs.

Impacts with the same force DOF, response DOFs and quantity form one
:class:`~pyibs.signals.ImpactTest` (:func:`read_uff_series` returns them all,
:func:`read_uff` the only one); they must share the number of samples and the sampling
interval. Impacts of one force DOF whose response DOFs differ but overlap (one impact
lacks a channel its siblings have) are an error, not a separate series.

What is verified (a file is read whole or not at all)
------------------------------------------------------
- the file ends where a data set ends: a last data set without its closing ``-1``
  line, or text after the last complete one, is reported as a truncated file with the
  number of the data set and its line;
- every data set holds the number of samples its header announces (record 7 field 2);
- files written by pyibs number their records (``set=k/N`` in ID line 5): a file that
  ends before record N of a write (cut between data sets) is reported as truncated
  even where the cut falls between two impacts;
- Ctrl-C while pyuff parses is passed on as ``KeyboardInterrupt``, never reported as a
  bad file, and leaves no file open (the reader closes what pyuff's frames held).
A file cut exactly between two impacts that pyibs did not write cannot be told from a
shorter measurement: the job's ``results.json`` and report list the impacts read per
file.

Precision: ASCII 58 stores each value with 12 significant digits (relative error below
5e-12); binary 58b stores float64 exactly. The sample spacing in the header has 6
significant digits (see above for how files written by pyibs keep ``fs`` exact).

What is written
---------------
:func:`write_uff` writes, per impact, the force record (specific data type 13) followed
by one record per output DOF (8 / 11 / 12), double precision, even abscissa, SI units,
load case and version number = impact number (from 1, running over all tests),
reference node / direction = the force DOF, ID line 5 ``pyibs fs=<repr> set=<k>/<N>``
(the exact sampling frequency; record k of the N written). DOF labels must follow the label rule
above (``"S1:1"``, ``"7+Z"``, ``"S2:3-RX"``; entity at most 10 characters).
"""

from __future__ import annotations

import io
import re
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Literal

import numpy as np

from .._files import interrupts_deferred, pause_point
from .._version import __version__
from ..signals import SI_UNITS, ImpactTest, Quantity
from ._common import UNITS, atomic_write, even_spacing, optional_import, source_path
from ._uff_checks import check_channels, check_complete, check_numbering, interrupted

__all__ = ["dof_fields"]

ImpactKey = Literal["auto", "load_case", "version", "sequence"]
ForceSelector = str | tuple[int, int] | Callable[[dict], bool] | None

_DIRS = {1: "+X", 2: "+Y", 3: "+Z", 4: "+RX", 5: "+RY", 6: "+RZ"}
_DIRS.update({-k: "-" + s[1:] for k, s in list(_DIRS.items())})
_DIR_CODES = {s: k for k, s in _DIRS.items()}
_LABEL = re.compile(r"^(?:(?P<ent>[^:\s]{1,10}):)?(?P<node>\d{1,9})(?P<dir>[+-]R?[XYZ])?$")

#: UFF specific data type → dimension, and back.
_SPEC_DIM = {8: "displacement", 11: "velocity", 12: "acceleration", 13: "force", 9: "force"}
_DIM_SPEC = {"displacement": 8, "velocity": 11, "acceleration": 12, "force": 13}
_FUNC_TYPES = {
    0: "general or unknown",
    1: "time response",
    2: "auto spectrum",
    3: "cross spectrum",
    4: "frequency response function",
    5: "transmissibility",
    6: "coherence",
    7: "auto correlation",
    8: "cross correlation",
    9: "power spectral density",
    12: "spectrum",
}
_FS_TAG = re.compile(r"pyibs fs=(\S+)")
_SET_TAG = re.compile(r"\bset=(\d+)/(\d+)\b")
_CUT = "it ends the file"


def _pyuff():
    return optional_import("pyuff", "uff")


# -- reading ---------------------------------------------------------------------------
def read_uff_series(
    path,
    *,
    force: ForceSelector = None,
    impact_key: ImpactKey = "auto",
    quantity: Quantity | None = None,
    fs: float | None = None,
    rename: Mapping[str, str] | None = None,
) -> list[ImpactTest]:
    """Read the impact series of a UFF file.

    Impacts with the same force DOF, the same response DOFs and the same response
    quantity form one test (a roving hammer gives one test per force DOF; a laser that
    sees one rod end per series gives one test per series).

    Parameters
    ----------
    path : str or path-like
        ``.uff`` / ``.unv`` file of data sets 58 (ASCII) or 58b (binary).
    force : str, (int, int), callable or None
        Which records hold the hammer force (see the module docstring).
    impact_key : {"auto", "load_case", "version", "sequence"}
        How records are grouped into impacts (see the module docstring).
    quantity : {"displacement", "velocity", "acceleration"}, optional
        Response quantity where the file does not tell it; must agree where it does.
    fs : float, optional
        Sampling frequency in Hz, overriding the file's abscissa increment.
    rename : mapping, optional
        ``{label in file: label to use}`` applied to every DOF label.

    Returns
    -------
    list of ImpactTest
        In the order in which the series first appear in the file.
    """
    if impact_key not in ("auto", "load_case", "version", "sequence"):
        raise ValueError(
            f"impact_key={impact_key!r} must be one of ('auto', 'load_case', 'version', "
            "'sequence')"
        )
    p = source_path(path, what="UFF file")
    records = [_Record(p, n, d, rename or {}) for n, d in _read_58(p)]
    check_numbering(p, records)
    groups = _group(p, records, force, impact_key)
    check_channels(p, groups)
    # impacts with the same force DOF, response DOFs and quantities form one test
    series: dict[tuple, list] = {}
    for frc, resp in groups:
        key = (frc.label, frozenset(r.label for r in resp), frozenset(r.dim for r in resp))
        series.setdefault(key, []).append((frc, resp))
    try:
        return [_build_test(p, key[0], grp, quantity, fs) for key, grp in series.items()]
    except ValueError as exc:
        if str(p) in str(exc):
            raise
        raise ValueError(f"{str(p)!r}: {exc}") from exc  # e.g. non-finite samples


def read_uff(
    path,
    *,
    input: str | None = None,
    force: ForceSelector = None,
    impact_key: ImpactKey = "auto",
    quantity: Quantity | None = None,
    fs: float | None = None,
    rename: Mapping[str, str] | None = None,
) -> ImpactTest:
    """Read the one impact series of a UFF file (or the one at force DOF ``input``).

    An error lists the series when the file (or the force DOF) holds several; the other
    options are those of :func:`read_uff_series`.

    Examples
    --------
    Three impacts written as binary UFF 58b (float64: exact) and read back:

    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from pyibs import ImpactTest
    >>> from pyibs.io import read_uff, write_uff
    >>> rng = np.random.default_rng(1)
    >>> forces, responses = rng.normal(size=(3, 100)), rng.normal(size=(3, 2, 100))
    >>> test = ImpactTest(forces, responses, 102_400, ("S2:1", "S2:2"), "S2:1", "displacement")
    >>> with tempfile.TemporaryDirectory() as folder:
    ...     path = write_uff(test, Path(folder) / "S2.uff", binary=True)
    ...     back = read_uff(path)
    >>> back.n_impacts, back.outputs, back.input, back.quantity, back.fs
    (3, ('S2:1', 'S2:2'), 'S2:1', 'displacement', 102400.0)
    >>> bool(np.array_equal(back.forces, forces) and np.array_equal(back.responses, responses))
    True
    """
    tests = read_uff_series(
        path, force=force, impact_key=impact_key, quantity=quantity, fs=fs, rename=rename
    )
    inputs = [t.input for t in tests]
    if input is not None:
        if input not in inputs:
            raise ValueError(f"input={input!r} is not a force DOF of {str(path)!r}: {inputs}")
        tests = [t for t in tests if t.input == input]
    if len(tests) > 1:
        found = [(t.input, t.outputs, t.quantity) for t in tests]
        raise ValueError(
            f"{str(path)!r} holds {len(tests)} impact series (input, outputs, quantity) "
            f"{found}; choose the force DOF with input=... or use read_uff_series"
        )
    return tests[0]


def _read_58(p: Path) -> list[tuple[int, dict]]:
    """The data sets 58 of ``p`` as pyuff reads them, with their indices in the file.

    pyuff opens the file itself, once per data set, and an interrupt between its
    ``open`` and its ``try`` leaves that handle to the garbage collector. Whatever ends
    the read (an error, Ctrl-C anywhere), every file still open in a pyuff frame of the
    exception's traceback is closed here before the exception goes on.
    """
    try:
        return _parse_58(p)
    except BaseException as exc:
        _close_pyuff_files(exc)
        raise


def _close_pyuff_files(exc: BaseException) -> None:
    """Close the files left open in pyuff's frames of ``exc`` and the exceptions behind it."""
    seen: set[int] = set()
    pending: list[BaseException | None] = [exc]
    while pending:
        e = pending.pop()
        if e is None or id(e) in seen:
            continue
        seen.add(id(e))
        pending += [e.__context__, e.__cause__]
        tb = e.__traceback__
        while tb is not None:
            frame = tb.tb_frame
            if str(frame.f_globals.get("__name__", "")).startswith("pyuff"):
                for value in list(frame.f_locals.values()):
                    if isinstance(value, io.IOBase) and not value.closed:
                        value.close()
            tb = tb.tb_next


def _parse_58(p: Path) -> list[tuple[int, dict]]:
    pyuff = _pyuff()
    marks = check_complete(p)
    where = "the file"
    try:
        # pyuff's scan of the data set types ignores any exception of a block (``except:
        # pass``), Ctrl-C included: that data set would silently vanish. The scan is
        # quick; an interrupt meanwhile is delivered after it.
        with interrupts_deferred():
            uff = pyuff.UFF(str(p))
            types = [int(t) for t in uff.get_set_types()]
        idx = [i for i, t in enumerate(types) if t == 58]
        lost = [k + 1 for k in marks if k < len(types) and types[k] != 58]
        if lost:
            raise ValueError(
                f"{str(p)!r}: data set #{lost[0]} is a data set 58 whose header pyuff "
                f"cannot read ({len(lost)} such); the file is damaged"
            )
        if not idx:
            raise ValueError(
                f"{str(p)!r} holds no UFF data set 58 (function at nodal DOF); "
                f"data set types found: {sorted(set(types)) or 'none'}"
            )
        sets = []
        for i in idx:  # one at a time: an error names its data set
            where = f"data set #{i + 1}"
            sets.append(uff.read_sets(i))
            pause_point("uff-read")  # test hook: Ctrl-C while a file is read
    except ValueError:
        raise
    except Exception as exc:  # pyuff raises bare Exception on malformed files ...
        if interrupted(exc):  # ... and on Ctrl-C, which its bare excepts swallow
            raise KeyboardInterrupt from None
        raise ValueError(f"{str(p)!r}: pyuff cannot read {where}: {exc}") from exc
    return list(zip(idx, sets, strict=True))


class _Record:
    """One data set 58, checked and classified."""

    def __init__(self, p: Path, index: int, d: dict, rename: Mapping[str, str]):
        self.d = d
        ent = str(d.get("rsp_ent_name", "NONE")).strip()
        node, direction = int(d.get("rsp_node", 0)), int(d.get("rsp_dir", 0))
        raw = f"{'' if ent.upper() in ('', 'NONE') else ent + ':'}{node}{_DIRS.get(direction, '')}"
        self.label = rename.get(raw, raw)
        self.name = f"data set #{index + 1} (58, DOF {raw}, {d.get('id1', '')!r})"
        self.where = f"{str(p)!r}: {self.name}"
        ftype = int(d.get("func_type", -1))
        if ftype != 1:
            name = _FUNC_TYPES.get(ftype, "unknown")
            raise ValueError(
                f"{self.where} has function type {ftype} ({name}); pyibs reads time "
                "records only (function type 1, time response)"
            )
        values = np.asarray(d["data"])
        if np.iscomplexobj(values) or int(d.get("ord_data_type", 4)) in (5, 6):
            raise ValueError(f"{self.where} has complex ordinates; time records are real")
        announced = int(d.get("num_pts", values.size))
        if values.size != announced:
            raise ValueError(
                f"{self.where} holds {values.size} samples, its header announces "
                f"{announced} (record 7): the data set is cut short or damaged"
            )
        self.values = values.astype(float)
        self.index = index
        if int(d.get("abscissa_spacing", 1)) == 1:
            self.dt = float(d["abscissa_inc"])
            if not self.dt > 0:
                raise ValueError(f"{self.where} has abscissa increment {self.dt!r}")
        else:
            self.dt = even_spacing(d["x"], where=self.where, rtol=1e-5)
        match = _FS_TAG.search(str(d.get("id5", "")))
        self.fs_tag = float(match.group(1)) if match else None
        match = _SET_TAG.search(str(d.get("id5", "")))
        self.set_tag = (int(match.group(1)), int(match.group(2))) if match else None
        self.node, self.direction = node, direction
        self.dim, self.scale, self.unit = self._dimension()

    def _dimension(self) -> tuple[str | None, float, str | None]:
        d = self.d
        spec_dim = _SPEC_DIM.get(int(d.get("ordinate_spec_data_type", 0)))
        unit = str(d.get("ordinate_axis_units_lab", "NONE")).strip()
        if unit.upper() in ("", "NONE"):
            return spec_dim, 1.0, None
        if unit not in UNITS:
            raise ValueError(
                f"{self.where}: unknown ordinate unit {unit!r}; known units are {tuple(UNITS)}"
            )
        dim, scale = UNITS[unit]
        if spec_dim is not None and spec_dim != dim:
            raise ValueError(
                f"{self.where}: unit {unit!r} is a {dim}, the specific data type a {spec_dim}"
            )
        return dim, scale, unit

    def is_force(self, force: ForceSelector) -> bool:
        if force is None:
            return self.dim == "force"
        if callable(force):
            return bool(force(self.d))
        if self.dim in SI_UNITS:  # a motion record is never the force
            return False
        if isinstance(force, tuple):
            return (self.node, self.direction) == tuple(force)
        names = (self.label, str(self.d.get("rsp_ent_name", "")).strip())
        return force in names or force == str(self.d.get("id1", "")).strip()


def _group(p: Path, records: list[_Record], force, impact_key: ImpactKey):
    flags = [r.is_force(force) for r in records]
    if not any(flags):
        raise ValueError(
            f"{str(p)!r}: no record is a force with force={force!r}; records: "
            f"{[(r.label, r.dim) for r in records]}"
        )
    keys = ("load_case", "version", "sequence") if impact_key == "auto" else (impact_key,)
    problems = []
    for key in keys:
        groups, problem = _group_by(records, flags, key)
        if problem is None:
            return groups
        problems.append(f"{key}: {problem}")
    hint = "the last impact is incomplete (a truncated file?): " if _CUT in problems[-1] else ""
    raise ValueError(
        f"{str(p)!r}: {hint}cannot group the records into impacts ({'; '.join(problems)})"
    )


def _group_by(records, flags, key: str):
    """[(force record, [response records])] or (None, the reason it does not work)."""
    members: dict[object, list[int]] = {}
    seq = 0  # impacts in file order are numbered from 1, as in the other messages
    for i, (rec, is_force) in enumerate(zip(records, flags, strict=True)):
        if key == "sequence":
            seq += bool(is_force)
            if seq < 1:
                return None, f"{rec.where} comes before any force record"
            k = seq
        else:
            k = int(rec.d.get("load_case_id" if key == "load_case" else "ver_num", 0))
        members.setdefault(k, []).append(i)
    groups = []
    for k, idx in members.items():
        forces = [i for i in idx if flags[i]]
        if len(forces) != 1:
            return None, f"impact {k} has {len(forces)} force records"
        resp = [records[i] for i in idx if not flags[i]]
        labels = [r.label for r in resp]
        if not resp:
            last = idx[-1] == len(records) - 1
            return None, (
                f"impact {k} has a force record and no response record"
                + (f" ({_CUT})" if last else "")
            )
        if len(set(labels)) != len(labels):
            return None, f"impact {k} has response DOFs {labels}"
        groups.append((records[forces[0]], resp))
    return groups, None


def _build_test(p, label, groups, quantity, fs) -> ImpactTest:
    first_f, first_r = groups[0]
    outputs = [r.label for r in first_r]
    where = f"{str(p)!r}, force DOF {label!r}"
    known = {r.dim for _, resp in groups for r in resp if r.dim is not None}
    if known - set(SI_UNITS) or len(known) > 1:
        raise ValueError(f"{where}: responses must share one motion quantity, got {sorted(known)}")
    if quantity is not None:
        if known and known != {quantity}:
            raise ValueError(f"{where}: quantity={quantity!r} but the file holds {known.pop()}")
        qty = quantity
    elif known:
        qty = known.pop()
    else:
        raise ValueError(f"{where}: the file does not say the response quantity; pass quantity=")
    n = first_f.values.size
    forces, responses = [], []
    for frc, resp in groups:
        if sorted(r.label for r in resp) != sorted(outputs):
            raise ValueError(
                f"{where}: impacts have different response DOFs: "
                f"{outputs} and {[r.label for r in resp]}"
            )
        order = {r.label: r for r in resp}
        chans = [frc] + [order[o] for o in outputs]
        for r in chans:
            if r.values.size != n:
                raise ValueError(f"{r.where} has {r.values.size} samples, expected {n}")
            if not np.isclose(r.dt, first_f.dt, rtol=1e-9, atol=0.0):
                raise ValueError(f"{r.where} has sample spacing {r.dt!r}, expected {first_f.dt!r}")
        forces.append(frc.values * frc.scale)
        responses.append([order[o].values * order[o].scale for o in outputs])
    rate = 1.0 / first_f.dt if fs is None else fs
    tag = first_f.fs_tag
    if fs is None and tag is not None and abs(tag * first_f.dt - 1.0) < 1e-5:
        rate = tag
    units = {"force": first_f.unit or "N", "response": first_r[0].unit or SI_UNITS[qty]}
    return ImpactTest(
        forces=np.array(forces),
        responses=np.array(responses),
        fs=rate,
        outputs=tuple(outputs),
        input=label,
        quantity=qty,
        units=units,
    )


# -- writing ---------------------------------------------------------------------------
def write_uff(tests: ImpactTest | Sequence[ImpactTest], path, *, binary: bool = False) -> Path:
    """Write impact series as UFF data sets 58 (``binary=False``) or 58b.

    Parameters
    ----------
    tests : ImpactTest or sequence of ImpactTest
        Several tests (e.g. hammer at different DOFs) go into one file, impacts numbered
        on from test to test.
    path : str or path-like
        Destination, written atomically.
    binary : bool
        Binary 58b (float64 exact) instead of ASCII 58 (12 significant digits).

    Returns
    -------
    pathlib.Path
    """
    pyuff = _pyuff()
    if isinstance(tests, ImpactTest):
        tests = [tests]
    elif isinstance(tests, (list, tuple)):
        tests = list(tests)
    else:
        tests = [tests]
    if not tests or not all(isinstance(t, ImpactTest) for t in tests):
        raise ValueError(
            f"cannot write {[type(t).__name__ for t in tests]} to {str(path)!r}: "
            "the UFF writer takes one or more ImpactTest"
        )
    dsets = []
    impact = 0
    for t in tests:
        if t.n_samples < 2:
            raise ValueError(
                f"UFF needs at least 2 samples per record, the test has {t.n_samples}"
            )
        ref = dof_fields(t.input)
        x = np.arange(t.n_samples) / t.fs
        for i in range(t.n_impacts):
            impact += 1
            chans = [(t.input, "force", t.forces[i])]
            chans += [(o, t.quantity, t.responses[i, k]) for k, o in enumerate(t.outputs)]
            for label, dim, values in chans:
                dsets.append(_record(label, dim, values, x, ref, impact, len(dsets) + 1, t))
    for d in dsets:  # numbered k/N: a reader tells a file cut between data sets
        d["binary"] = int(bool(binary))
        d["id5"] = f"{d['id5']} set={d['func_id']}/{len(dsets)}"

    def writer(tmp: Path) -> None:
        with warnings.catch_warnings():
            # pyuff leaves file handles to the garbage collector
            warnings.simplefilter("ignore", ResourceWarning)
            try:
                # mode "add" on the fresh empty file: pyuff's "overwrite" truncates the
                # ASCII header of a first binary record
                pyuff.UFF(str(tmp)).write_sets(dsets, mode="add")
            except Exception as exc:
                raise ValueError(f"pyuff failed to write {str(path)!r}: {exc}") from exc

    return atomic_write(path, writer)


def dof_fields(label: str) -> tuple[str, int, int]:
    """Entity (``"NONE"`` when absent), node and direction code (0, ±1 … ±6) of a DOF
    label following the label rule of this module; ValueError for any other label."""
    m = _LABEL.match(label)
    if m is None:
        raise ValueError(
            f"DOF label {label!r} cannot be written to UFF: use '<node>[dir]' or "
            "'<entity>:<node>[dir]' with an integer node, e.g. 'S1:1' or '12+Z'"
        )
    ent = m.group("ent") or "NONE"
    return ent, int(m.group("node")), _DIR_CODES[m.group("dir")] if m.group("dir") else 0


def _record(label, dim, values, x, ref, impact, number, t: ImpactTest) -> dict:
    ent, node, direction = dof_fields(label)
    unit = "N" if dim == "force" else SI_UNITS[dim]
    return {
        "type": 58,
        "func_type": 1,
        "func_id": number,
        "ver_num": impact,
        "load_case_id": impact,
        "id1": f"{label} {dim}",
        "id2": f"pyibs {__version__}",
        "id4": f"impact {impact}",
        "id5": f"pyibs fs={t.fs!r}",
        "rsp_ent_name": ent,
        "rsp_node": node,
        "rsp_dir": direction,
        "ref_ent_name": ref[0],
        "ref_node": ref[1],
        "ref_dir": ref[2],
        "abscissa_spacing": 1,
        "abscissa_spec_data_type": 17,
        "abscissa_axis_lab": "Time",
        "abscissa_axis_units_lab": "s",
        "ordinate_spec_data_type": _DIM_SPEC[dim],
        "ordinate_axis_lab": dim.capitalize(),
        "ordinate_axis_units_lab": unit,
        "orddenom_spec_data_type": 0,
        "z_axis_spec_data_type": 0,
        "data": np.array(values, dtype=float),
        "x": x,
    }
