"""The data rows of a CSV file (:mod:`pyibs.io.csvfile`): their numbers, each bad row or
cell named by its real line, and a file cut short (``head -c``, a copy that stopped)
named truncated.

A file is called truncated, not merely ragged, where its broken row is its last and the
file does not end with a line end (pyibs, spreadsheets and analysers end every row with
one), or where its last impact has fewer rows than its first (rows of one impact are
contiguous and every impact has the same time column, the module docstring of
:mod:`pyibs.io.csvfile`).
"""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np

__all__ = [
    "Extent",
    "Row",
    "check_blocks",
    "check_sampled_blocks",
    "data_rows",
    "extent",
    "values",
]

_SEP_NAMES = {";": "';'", "\t": "tab", ",": "','"}


class Row(NamedTuple):
    """A data row: its line in the file (from 1), its number among the data rows (from
    1) and its text."""

    line: int
    number: int
    text: str


class Extent(NamedTuple):
    """How far a file's data rows go: their count, the line of the last, and whether the
    file ends without a line end (cut inside its last row, or written without one)."""

    n_rows: int
    last_line: int
    cut: bool


def _is_data(line: str) -> bool:
    return bool(line.strip()) and not line.lstrip().startswith("#")


def extent(text: str, lines: list[str], k: int) -> Extent:
    """The extent of the data rows ``lines[k:]`` (blank and comment lines out)."""
    n = sum(1 for ln in lines[k:] if _is_data(ln))
    last = next((i + 1 for i in range(len(lines) - 1, k - 1, -1) if _is_data(lines[i])), k)
    return Extent(n, last, bool(text) and not text.endswith(("\n", "\r")))


def data_rows(lines: list[str], k: int, *, sample: bool = False) -> list[Row]:
    """The data rows of ``lines[k:]`` numbered; ``sample``: the first two and the last."""
    rows = []
    for i in range(k, len(lines)):
        if _is_data(lines[i]):
            rows.append(Row(i + 1, len(rows) + 1, lines[i]))
            if sample and len(rows) == 2:
                break
    if sample:
        last = extent("", lines, k)
        if last.n_rows > len(rows):
            rows.append(Row(last.last_line, last.n_rows, lines[last.last_line - 1]))
    return rows


def values(
    p: Path, lines, k: int, sep: str, names, trailing: bool, cut: bool, rows=None
) -> np.ndarray:
    """The numbers of the data rows ``lines[k:]`` (or of ``rows``, numbered); any bad cell
    is an error naming the line, the data row and the column (the file truncated where it
    is the last row of a ``cut`` file)."""
    comma = sep != "," and any("," in ln for ln in lines[k : k + 50])
    if rows is None:  # the fast path: loadtxt skips blank and comment lines itself
        table = _load(_clean(lines[k:], sep, comma, trailing), sep)
        if table is not None and table.shape[1] == len(names) and np.isfinite(table).all():
            return table
        rows = data_rows(lines, k)  # the slow path, for the error message
    body = _clean([r.text for r in rows], sep, comma, trailing)
    table = _load(body, sep)
    if table is None or table.shape[1] != len(names):
        _explain(p, rows, body, sep, names, cut)
    bad = ~np.isfinite(table)
    if bad.any():
        r, c = (int(i[0]) for i in np.nonzero(bad))
        cell = body[r].split(sep)[c].strip()
        raise ValueError(
            f"{_where(p, rows[r])}, column {names[c]!r}: {cell!r} is not a finite number"
            f"{_truncated(rows, r, cut)}"
        )
    return table


def _where(p: Path, row: Row) -> str:
    return f"{str(p)!r} line {row.line} (data row {row.number})"


def _truncated(rows: list[Row], r: int, cut: bool) -> str:
    if cut and r == len(rows) - 1:
        return ": the file is truncated (it ends inside this, its last line, with no line end)"
    return ""


def _clean(lines, sep: str, comma: bool, trailing: bool) -> list[str]:
    """Data lines with a decimal comma made a point and a closing separator dropped."""
    if comma:
        lines = [ln.replace(",", ".") for ln in lines]
    if trailing:
        lines = [ln.rstrip()[: -len(sep)] if ln.rstrip().endswith(sep) else ln for ln in lines]
    return lines


def _load(lines, sep: str) -> np.ndarray | None:
    if not lines:
        return None
    try:
        return np.loadtxt(lines, delimiter=sep, ndmin=2, dtype=float, comments="#")
    except ValueError:
        return None


def _explain(p: Path, rows: list[Row], body, sep: str, names, cut: bool) -> None:
    """Raise the error of the first bad row or cell (or of an empty table)."""
    if not rows:
        raise ValueError(f"{str(p)!r}: need at least 2 rows of {len(names)} values, got 0")
    for r, (row, text) in enumerate(zip(rows, body, strict=True)):
        cells = text.split(sep)
        where, end = _where(p, row), _truncated(rows, r, cut)
        if len(cells) != len(names) and end:
            raise ValueError(
                f"{where} has {len(cells)} of the header's {len(names)} values{end}; the "
                f"{row.number - 1} data rows before it are complete"
            )
        if len(cells) != len(names):
            raise ValueError(
                f"{where} has {len(cells)} values, the header has {len(names)} columns "
                f"({', '.join(names)}; separator {_SEP_NAMES[sep]}): a ragged row"
            )
        for name, cell in zip(names, cells, strict=True):
            if not cell.strip():
                raise ValueError(f"{where}, column {name!r} is empty (a missing value){end}")
            try:
                float(cell)
            except ValueError:
                raise ValueError(
                    f"{where}, column {name!r}: {cell.strip()!r} is not a number{end}"
                ) from None
    raise ValueError(f"{str(p)!r}: cannot read the values")  # pragma: no cover


def _short_last(where: str, n_first: int, n_last: int, n_impacts: int, extent: Extent):
    raise ValueError(
        f"{where} is truncated: its last impact (impact {n_impacts - 1} of the file's "
        f"column 'impact') has {n_last} rows, the first {n_first}; the file ends at line "
        f"{extent.last_line}" + (" inside a row (no line end)" if extent.cut else "")
    )


def check_blocks(where: str, impact: np.ndarray, extent: Extent) -> None:
    """The impacts of a whole table (``impact``: its impact column): the last shorter
    than the first, the others whole and contiguous, is a truncated file."""
    change = np.flatnonzero(np.diff(impact)) + 1
    starts = np.concatenate([[0], change])
    if starts.size < 2:
        return
    lengths = np.diff(np.concatenate([starts, [impact.size]]))
    if np.all(lengths[:-1] == lengths[0]) and lengths[-1] < lengths[0]:
        _short_last(where, int(lengths[0]), int(lengths[-1]), starts.size, extent)


def check_sampled_blocks(where: str, table, ii: int, ti: int, fs: float, extent: Extent):
    """The same from the first two and the last rows (``table``; ``ii`` its impact and
    ``ti`` its time column): the last row's time says how long the last impact is."""
    n_impacts = int(table[-1, ii]) + 1
    if n_impacts < 2:
        return
    n_last = round((table[-1, ti] - table[0, ti]) * fs) + 1
    n_first = (extent.n_rows - n_last) / (n_impacts - 1)
    if n_last < n_first:
        _short_last(where, round(n_first), n_last, n_impacts, extent)
