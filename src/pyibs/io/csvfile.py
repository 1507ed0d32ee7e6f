"""CSV text files: a time column plus named channels, units in the header.

Convention
----------
Comma separated, one header row, then one row per sample. Every column name is
``NAME [UNIT]``; the unit in square brackets is converted to SI on reading
(``mm/s``, ``g``, ``kN`` … see ``pyibs.io._common.UNITS``). Lines starting with ``#``
before the header are comments; pyibs writes one, ``# pyibs {...}``, holding a JSON
object with the kind and the exact metadata (``fs`` or ``dt`` with ``repr`` precision,
``quantity``, ``delay`` …). Without it, a file is read as an :class:`ImpactTest`.
Values are written with 17 significant digits (``%.17g``), so a pyibs CSV round trip
is exact.

``ImpactTest``::

    impact,time [s],S1:1 force [N],S1:1 [m/s],S1:2 [m/s]
    0,0,0.5,0,0
    0,1.953125e-05,0.9,0.001,0

- ``time [s]`` (required) gives the sampling: it must be evenly spaced.
- ``impact`` (optional, no unit): the impact number of the row; rows of one impact
  are contiguous and every impact has the same time column. Without it the file holds
  one impact. (One impact per file works too; join tests with the same DOFs later.)
- The force column is the one named ``<DOF label> force`` (its label is the test's
  ``input``), else the only column with a force unit; ``force=`` names it (the column
  name or its DOF label) when neither rule applies.
- Every other column is a response; its name is its DOF label and its unit gives the
  quantity (``m``, ``m/s``, ``m/s^2`` …) unless ``quantity=`` is passed.

Files from analysers and spreadsheets
-------------------------------------
Read as an :class:`ImpactTest` of one impact (or several with an ``impact`` column):

- **header styles** ``NAME [UNIT]``, ``NAME[UNIT]`` and ``NAME (UNIT)`` (``Time (s)``,
  ``time[s]``, ``Force (N)``, ``Accel (m/s^2)``, ``Accel (g)``; a parenthesis counts
  as a unit only when it holds a known unit), or a second header row holding only the
  units (``s``, ``N``, ``g`` …); the time column is the one named ``time`` in any case;
- **separators** ``,``, ``;`` or tab, told from the header row; with ``;`` or tab a
  decimal comma (``0,5``) is read as a decimal point; a trailing separator on every
  row is ignored; the file may start with a UTF-8 byte-order mark or be Windows-1252
  text (``m/s²``, ``µm``);
- **force column**: named ``force`` or ``<DOF> force``, else the only column with a
  force unit; ``force=`` (the job's ``force``, ``pyibs identify --force``) chooses it by
  its header text, its name or its DOF label, ignoring case when only one column fits.

Every row is checked: a row with more or fewer values than the header has columns, an
empty cell, text that is not a number or a value that is not finite is an error naming
the file, the line, the data row and the column. A file cut short (its broken row its
last, with no line end; or its last impact shorter than its first) is named truncated,
at its last line, by :func:`read_csv` and by the header check alike.

``ImpulseResponse``: ``time [s]`` holds ``(j + delay) dt``; one column per entry,
named ``<output><-<input>`` with unit ``m/(N*s)``, ``(m/s)/(N*s)`` or
``(m/s^2)/(N*s)``, inputs outer, outputs inner.

``Coupled``: ``time [s]`` is ``Coupled.time``; one column per DOF (``S1:1 [m/s]``),
then ``lambda <a>|<b> [N]`` per interface pair (``<b>`` is ``ground`` for a grounded
DOF) and ``gap <a>|<b> [unit]``. Reading a Coupled CSV needs the ``# pyibs`` line.
"""

from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path

import numpy as np

from ..signals import SI_UNITS, Coupled, ImpactTest, ImpulseResponse, Quantity
from ._common import (
    IRF_UNITS,
    KINDS,
    UNITS,
    atomic_write,
    check_kind,
    even_spacing,
    source_path,
    unit_to_si,
)
from ._csv_rows import check_blocks, check_sampled_blocks, data_rows, extent, values

#: Published by :mod:`pyibs.io`, the one public home of this module's names.
__all__: list[str] = []

_VERSION = "1.0"
_COLUMN = re.compile(r"^\s*(?P<name>.*?)\s*(?:\[(?P<unit>[^\]]*)\])?\s*$")
_PAREN = re.compile(r"^\s*(?P<name>.*?)\s*\((?P<unit>[^()]*)\)\s*$")
_TIME_UNITS = {"s": 1.0, "sec": 1.0, "ms": 1e-3}
#: Separators told from the header row, in order of preference.
_SEPARATORS = (";", "\t", ",")


# -- writing ---------------------------------------------------------------------------
def write_csv(obj: ImpactTest | ImpulseResponse | Coupled, path) -> Path:
    """Write a container as CSV (convention in the module docstring), atomically."""
    check_kind(obj, tuple(KINDS.values()), path=path, fmt="CSV")
    meta, names, table = _TABLES[type(obj).__name__](obj)
    meta = {"kind": type(obj).__name__, "version": _VERSION, **meta}
    buf = io.StringIO()
    buf.write("# pyibs " + json.dumps(meta, ensure_ascii=False, allow_nan=False) + "\n")
    csv.writer(buf, lineterminator="\n").writerow(names)
    np.savetxt(buf, table, delimiter=",", fmt="%.17g")
    text = buf.getvalue()

    def writer(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")

    return atomic_write(path, writer)


def _table_impact(t: ImpactTest):
    force_unit, resp_unit = "N", SI_UNITS[t.quantity]
    names = ["impact", "time [s]", f"{t.input} force [{force_unit}]"]
    names += [f"{o} [{resp_unit}]" for o in t.outputs]
    n, m = t.n_impacts, t.n_samples
    cols = [np.repeat(np.arange(n), m), np.tile(t.time, n), t.forces.ravel()]
    cols += [t.responses[:, k].ravel() for k in range(t.n_outputs)]
    meta = {"fs": t.fs, "quantity": t.quantity, "units": dict(t.units)}
    return meta, names, np.column_stack(cols)


def _table_irf(h: ImpulseResponse):
    unit = IRF_UNITS[h.quantity]
    names, cols = ["time [s]"], [h.time]
    for c, inp in enumerate(h.inputs):
        for r, out in enumerate(h.outputs):
            names.append(f"{out}<-{inp} [{unit}]")
            cols.append(h.data[r, c])
    meta = {"dt": h.dt, "quantity": h.quantity, "delay": h.delay}
    return meta, names, np.column_stack(cols)


def _pair_name(a: str, b: str | None) -> str:
    return f"{a}|{'ground' if b is None else b}"


def _table_coupled(c: Coupled):
    lengths = {lab: np.shape(y) for lab, y in c.responses.items()}
    if any(s != (c.n_steps,) for s in lengths.values()):
        raise ValueError(f"CSV needs responses of {c.n_steps} samples each, got {lengths}")
    unit = SI_UNITS[c.quantity]
    names = ["time [s]"] + [f"{lab} [{unit}]" for lab in c.responses]
    names += [f"lambda {_pair_name(a, b)} [N]" for a, b in c.interface]
    names += [f"gap {_pair_name(a, b)} [{unit}]" for a, b in c.interface]
    cols = [c.time, *c.responses.values(), *c.interface_forces, *c.gaps]
    meta = {
        "dt": c.dt,
        "quantity": c.quantity,
        "delay": c.delay,
        "interface": [[a, b] for a, b in c.interface],
        "shifted": bool(c.shifted),
        "stable": bool(c.stable),
        "n_valid": int(c.n_valid),
        "method": c.method,
        "offset": int(c.offset),
    }
    return meta, names, np.column_stack(cols)


_TABLES = {"ImpactTest": _table_impact, "ImpulseResponse": _table_irf, "Coupled": _table_coupled}


# -- reading ---------------------------------------------------------------------------
def read_csv(
    path, *, force: str | None = None, quantity: Quantity | None = None
) -> ImpactTest | ImpulseResponse | Coupled:
    """Read a CSV file (convention in the module docstring).

    Parameters
    ----------
    path : str or path-like
    force : str, optional
        Header text, column name or DOF label of the force column of an impact test.
    quantity : {"displacement", "velocity", "acceleration"}, optional
        Response quantity of an impact test where the units do not tell it.
    """
    p = source_path(path, what="CSV file")
    meta, columns, table, span = _read_table(p)
    kind = meta.get("kind", "ImpactTest")
    if kind not in _READERS:
        raise ValueError(f"{str(p)!r}: unknown kind {kind!r} in the '# pyibs' line")
    where = repr(str(p))
    imp = [i for i, (name, *_) in enumerate(columns) if name.lower() == "impact"]
    if kind == "ImpactTest" and imp:
        check_blocks(where, table[:, imp[0]], span)  # a file cut short: truncated
    try:
        return _READERS[kind](where, meta, columns, table, force=force, quantity=quantity)
    except ValueError as exc:
        if str(exc).startswith(where):
            raise
        raise ValueError(f"{where}: {exc}") from exc  # e.g. non-finite samples


def read_force_csv(path) -> tuple[np.ndarray, float, str] | None:
    """A load file of a time column and one force column, in any style of :func:`read_csv`.

    Returns
    -------
    (force, fs, name) or None
        The force samples in N, the sampling frequency in Hz and the force column's
        name; None when the file holds other columns (read it with :func:`read_csv`).
    """
    p = source_path(path, what="CSV file")
    meta, columns, table, _ = _read_table(p)
    if meta or len(columns) != 2 or columns[0][0].lower() != "time":
        return None
    name, unit, _ = columns[1]
    dim, scale = UNITS.get(unit or "N", ("", 0.0))
    if dim != "force":
        return None
    where = repr(str(p))
    _, t = _time(where, columns, table)
    return table[:, 1] * scale, 1.0 / even_spacing(t, where=where), name or "force"


def _text(p: Path) -> str:
    raw = p.read_bytes()
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        try:  # what spreadsheets and Windows analysers write ("m/s²", "µm")
            return raw.decode("cp1252")
        except UnicodeDecodeError:
            raise ValueError(
                f"{str(p)!r} is not a UTF-8 or Windows-1252 text (CSV) file: {exc}"
            ) from exc


def _read_table(
    p: Path, *, sample: bool = False
) -> tuple[dict, list[tuple[str, str | None, str]], np.ndarray, int]:
    """The ``# pyibs`` metadata, the columns (name, unit, header text), the values and
    the number of data rows.

    ``sample``: only the first two and the last data rows are parsed (the header check
    of :func:`read_csv_header`); the table then has those three rows. Rows are named by
    their line in the file either way (:mod:`pyibs.io._csv_rows`).
    """
    text = _text(p)
    lines = text.splitlines()
    meta, k = {}, 0
    while k < len(lines) and (lines[k].startswith("#") or not lines[k].strip()):
        if lines[k].startswith("# pyibs "):
            try:
                meta = json.loads(lines[k][len("# pyibs ") :])
            except ValueError as exc:
                raise ValueError(
                    f"{str(p)!r} line {k + 1}: bad '# pyibs' metadata: {exc}"
                ) from exc
        k += 1
    if k == len(lines):
        raise ValueError(f"{str(p)!r} has no header row")
    sep = next((c for c in _SEPARATORS if c in lines[k]), ",")
    names = [n.strip() for n in next(csv.reader([lines[k]], delimiter=sep))]
    trailing = len(names) > 1 and names[-1] == ""  # "a;b;c;": every row ends with sep
    if trailing:
        names = names[:-1]
    k += 1
    units = None
    if k < len(lines) and _is_units_row(lines[k], sep, len(names), trailing):
        units = [u.strip() for u in next(csv.reader([lines[k]], delimiter=sep))]
        k += 1
    columns = [
        _parse_column(p, n, None if units is None else units[i]) for i, n in enumerate(names)
    ]
    span = extent(text, lines, k)
    rows = data_rows(lines, k, sample=True) if sample else None
    table = values(p, lines, k, sep, names, trailing, span.cut, rows)
    if table.shape[0] < 2:
        raise ValueError(
            f"{str(p)!r}: need at least 2 rows of {len(names)} values, got {table.shape[0]}"
        )
    return meta, columns, table, span


def _cells(line: str, sep: str, trailing: bool) -> list[str]:
    cells = line.split(sep)
    if trailing and len(cells) > 1 and not cells[-1].strip():
        cells = cells[:-1]
    return cells


def _is_units_row(line: str, sep: str, n: int, trailing: bool) -> bool:
    """A second header row of units only (``s;N;g``): every cell a unit or empty."""
    cells = [c.strip().strip("[]()") for c in _cells(line, sep, trailing)]
    if len(cells) != n or not any(cells):
        return False
    return all(not c or c in UNITS or c in _TIME_UNITS for c in cells)


def _parse_column(p: Path, name: str, unit_row: str | None = None) -> tuple[str, str | None, str]:
    """(name, unit, header text) of a header cell: ``NAME [UNIT]``, ``NAME (UNIT)`` with a
    known unit, or the unit from the units row."""
    m = _COLUMN.match(name)
    label, unit = m.group("name"), m.group("unit")
    if unit is None:
        paren = _PAREN.match(name)
        inner = paren.group("unit").strip() if paren else None
        if inner is not None and (inner in UNITS or inner in _TIME_UNITS):
            label, unit = paren.group("name"), inner
    if unit is None and unit_row:
        unit = unit_row.strip("[]() ")
    if not label:
        raise ValueError(f"{str(p)!r}: empty column name in the header ({name!r})")
    return label, None if unit is None else unit.strip(), name


def _time(where, columns, table) -> tuple[float, np.ndarray]:
    idx = [i for i, (name, *_) in enumerate(columns) if name.lower() == "time"]
    if len(idx) != 1:
        raise ValueError(f"{where}: need exactly one 'time [s]' column, found {len(idx)}")
    unit = columns[idx[0]][1] or "s"
    if unit not in _TIME_UNITS:
        raise ValueError(f"{where}: time unit {unit!r} must be one of {tuple(_TIME_UNITS)}")
    t = table[:, idx[0]] * _TIME_UNITS[unit]
    return idx[0], t


def _exact(dt: float, meta_value) -> float:
    """The metadata value where it agrees with the time column (it is exact)."""
    if meta_value is not None and abs(float(meta_value) - dt) <= 1e-9 * dt:
        return float(meta_value)
    return dt


def _read_impact(where, meta, columns, table, *, force, quantity) -> ImpactTest:
    ti, t = _time(where, columns, table)
    imp = [i for i, (name, *_) in enumerate(columns) if name.lower() == "impact"]
    impact_col = table[:, imp[0]] if imp else np.zeros(table.shape[0])
    _, first = np.unique(impact_col, return_index=True)
    starts = np.sort(first)
    n_imp = starts.size
    n = table.shape[0] // n_imp
    blocks = impact_col[: n * n_imp].reshape(n_imp, n)
    if (
        table.shape[0] % n_imp
        or np.any(starts != np.arange(n_imp) * n)
        or np.any(blocks != blocks[:, :1])
    ):
        raise ValueError(f"{where}: the impacts must be contiguous blocks of equal length")
    t0 = t[:n]
    if np.any(np.abs(t.reshape(n_imp, n) - t0) > 1e-9 * max(abs(t0[-1]), 1e-300)):
        raise ValueError(f"{where}: the impacts do not share one time column")
    dt = even_spacing(t0, where=where)
    fs_meta = meta.get("fs")
    exact = fs_meta is not None and abs(float(fs_meta) * dt - 1.0) <= 1e-9
    fs = float(fs_meta) if exact else 1.0 / dt
    chans = [i for i in range(len(columns)) if i != ti and i not in imp]
    fi, label, fscale, funit, outs, scales, qty, units = _impact_columns(
        where, columns, chans, force, quantity
    )
    resp_idx = [i for i in chans if i != fi]
    forces = table[:, fi].reshape(n_imp, n) * fscale
    responses = np.stack(
        [table[:, i].reshape(n_imp, n) * s for i, s in zip(resp_idx, scales, strict=True)], axis=1
    )
    disp_units = meta.get("units") or {"force": funit or "N", "response": units[0]}
    return ImpactTest(forces, responses, fs, tuple(outs), label, qty, disp_units)


def _impact_columns(where, columns, chans, force, quantity):
    """The force column and the responses of an impact table: ``(force index, force
    DOF, force scale, force unit, output names, output scales, quantity, output units)``."""
    fi = _force_column(where, columns, chans, force)
    label, funit, _ = columns[fi]
    label = _dof(label)
    fdim, fscale = unit_to_si(funit or "N", where=f"{where} column {columns[fi][0]!r}")
    if fdim != "force":
        raise ValueError(f"{where}: force column {columns[fi][0]!r} has a {fdim} unit {funit!r}")
    outs, scales, dims, units = [], [], set(), []
    for i in chans:
        if i == fi:
            continue
        name, unit, _ = columns[i]
        if unit is None:
            if quantity is None:
                raise ValueError(f"{where}: column {name!r} has no [unit]; pass quantity=")
            unit = SI_UNITS[quantity]
        dim, scale = unit_to_si(unit, where=f"{where} column {name!r}")
        outs.append(name)
        scales.append(scale)
        dims.add(dim)
        units.append(unit)
    if not outs:
        raise ValueError(f"{where}: no response column besides the force")
    if len(dims) != 1 or not dims <= set(SI_UNITS):
        raise ValueError(f"{where}: response columns must share one motion quantity: {dims}")
    qty = dims.pop()
    if quantity is not None and quantity != qty:
        raise ValueError(f"{where}: quantity={quantity!r} but the units say {qty}")
    return fi, label, fscale, funit, outs, scales, qty, units


def read_csv_header(path, *, force: str | None = None, quantity: Quantity | None = None) -> dict:
    """What an impact-test CSV file holds, from its header, first two and last rows.

    The same header rules as :func:`read_csv` (analyser styles included); the data rows
    between are not parsed. Returns ``{"force": DOF, "outputs": names, "quantity": ...,
    "fs": Hz, "n_impacts": ..., "n_samples": per impact}``.
    """
    p = source_path(path, what="CSV file")
    meta, columns, table, span = _read_table(p, sample=True)
    where = repr(str(p))
    if meta.get("kind", "ImpactTest") != "ImpactTest":
        raise ValueError(f"{where} holds a {meta['kind']}, not impact records")
    ti, t = _time(where, columns, table)
    imp = [i for i, (name, *_) in enumerate(columns) if name.lower() == "impact"]
    chans = [i for i in range(len(columns)) if i != ti and i not in imp]
    _, label, _, _, outs, _, qty, _ = _impact_columns(where, columns, chans, force, quantity)
    fs_meta = meta.get("fs")
    fs = float(fs_meta) if fs_meta is not None else 1.0 / (t[1] - t[0])
    n_impacts = int(table[-1, imp[0]]) + 1 if imp else 1
    if imp:
        check_sampled_blocks(where, table, imp[0], ti, fs, span)
    return {
        "force": label,
        "outputs": tuple(outs),
        "quantity": qty,
        "fs": fs,
        "n_impacts": n_impacts,
        "n_rows": span.n_rows,
    }


def _force_column(where, columns, chans, force) -> int:
    if force is not None:
        keys = {i: (columns[i][2], columns[i][0], _dof(columns[i][0])) for i in chans}
        hits = [i for i, k in keys.items() if force in k]
        if not hits:  # "force" for "Force (N)": ignoring case where that is unambiguous
            want = force.strip().lower()
            hits = [i for i, k in keys.items() if want in {x.lower() for x in k}]
        if len(hits) != 1:
            raise ValueError(
                f"{where}: force={force!r} matches {len(hits)} columns of "
                f"{[columns[i][2] for i in chans]}"
            )
        return hits[0]
    marked = [i for i in chans if _dof(columns[i][0]) != columns[i][0] or _is_force(columns[i])]
    if len(marked) == 1:
        return marked[0]
    by_unit = [i for i in chans if UNITS.get(columns[i][1] or "", ("",))[0] == "force"]
    if not marked and len(by_unit) == 1:
        return by_unit[0]
    raise ValueError(
        f"{where}: cannot tell the force column among {[columns[i][2] for i in chans]}; "
        "name it '<DOF> force [N]' or pass force="
    )


def _dof(name: str) -> str:
    """The DOF label of a force column named ``<DOF> force`` (else the name)."""
    return name[: -len(" force")] if name.lower().endswith(" force") else name


def _is_force(column) -> bool:
    """A column named just ``force`` (any case) with a force unit or none."""
    name, unit, _ = column
    return name.lower() == "force" and UNITS.get(unit or "N", ("",))[0] == "force"


def _read_irf(where, meta, columns, table, **_) -> ImpulseResponse:
    ti, t = _time(where, columns, table)
    dt = _exact(even_spacing(t, where=where), meta.get("dt"))
    delay = meta.get("delay", round(t[0] / dt))
    if delay not in (0, 1):
        raise ValueError(f"{where}: the time column starts at {t[0]!r} s, not 0 or dt")
    reverse = {u: q for q, u in IRF_UNITS.items()}
    entries, qtys = {}, set()
    for i, (name, unit, _) in enumerate(columns):
        if i == ti:
            continue
        if "<-" not in name or unit not in reverse:
            raise ValueError(
                f"{where}: IRF column {name!r} [{unit}] must be '<output><-<input> "
                f"[unit]' with a unit in {tuple(reverse)}"
            )
        out, inp = name.split("<-", 1)
        entries[(out, inp)] = table[:, i]
        qtys.add(reverse[unit])
    if len(qtys) != 1:
        raise ValueError(f"{where}: IRF columns mix quantities {sorted(qtys)}")
    outs = tuple(dict.fromkeys(o for o, _ in entries))
    ins = tuple(dict.fromkeys(i for _, i in entries))
    missing = [(o, i) for i in ins for o in outs if (o, i) not in entries]
    if missing:
        raise ValueError(f"{where}: IRF entries (output, input) {missing} are missing")
    data = np.array([[entries[(o, i)] for i in ins] for o in outs])
    return ImpulseResponse(data, dt, outs, ins, meta.get("quantity", qtys.pop()), delay)


def _read_coupled(where, meta, columns, table, **_) -> Coupled:
    try:
        interface = tuple((a, b) for a, b in meta["interface"])
        n_pairs = len(interface)
        ti, _ = _time(where, columns, table)
        labels = [
            name for i, (name, *_) in enumerate(columns[: len(columns) - 2 * n_pairs]) if i != ti
        ]
        body = np.delete(table, ti, axis=1).T
        n_lab = len(labels)
        return Coupled(
            responses={lab: body[k] for k, lab in enumerate(labels)},
            interface_forces=body[n_lab : n_lab + n_pairs].reshape(n_pairs, -1),
            gaps=body[n_lab + n_pairs :].reshape(n_pairs, -1),
            dt=meta["dt"],
            quantity=meta["quantity"],
            delay=meta["delay"],
            interface=interface,
            shifted=meta["shifted"],
            stable=meta["stable"],
            n_valid=meta["n_valid"],
            method=meta["method"],
            offset=meta["offset"],
        )
    except KeyError as exc:
        raise ValueError(f"{where}: the '# pyibs' line of a Coupled CSV lacks {exc}") from exc


_READERS = {"ImpactTest": _read_impact, "ImpulseResponse": _read_irf, "Coupled": _read_coupled}
