"""What the UFF reader verifies, so that a file is read whole or not at all.

A truncated file (``head -c``, a copy that stopped) must never read as a shorter
measurement: :func:`check_complete` finds the data sets the way pyuff does and refuses a
file that ends inside one; :func:`check_numbering` uses the record numbers pyibs writes
(``set=k/N`` in ID line 5) to refuse a file cut between data sets;
:func:`check_channels` refuses impacts that lack a channel their siblings have;
:func:`interrupted` tells a Ctrl-C that pyuff's bare ``except:`` turned into an
``Exception``. See the docstring of :mod:`pyibs.io.uff`.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "DELIMITER",
    "check_channels",
    "check_complete",
    "check_numbering",
    "delimiters",
    "interrupted",
]

#: The line that opens and closes every UFF data set.
DELIMITER = b"    -1"


def interrupted(exc: BaseException | None) -> bool:
    """Whether a KeyboardInterrupt is in the chain of causes of ``exc``."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def delimiters(data: bytes) -> list[int]:
    """Offsets of the ``    -1`` lines that open and close data sets (pyuff's rule: the
    six characters followed by a line end, the end of the file or blanks to column 80)."""
    found, n, k = [], len(data), -1
    blanks = b" " * 74
    while True:
        k = data.find(DELIMITER, k + 1)
        if k < 0:
            return found
        end = k + len(DELIMITER)
        if end == n or (end < n and data[end] in (10, 13)) or data[end : k + 80] == blanks:
            found.append(k)


def check_complete(p: Path) -> list[int]:
    """Refuse a file that ends inside a data set (a truncated file, ``head -c``).

    Returns the positions (from 0) of the data sets whose second line says 58 / 58b.
    """
    data = p.read_bytes()
    marks = delimiters(data)
    if not marks:
        return []  # no data set at all: reported with the types found
    n_sets = len(marks) // 2

    def line(offset: int) -> int:
        return data.count(b"\n", 0, offset) + 1

    if len(marks) % 2:
        raise ValueError(
            f"{str(p)!r} ends inside data set #{n_sets + 1} (it opens at line "
            f"{line(marks[-1])} and is never closed by a '    -1' line): the file is "
            f"truncated; only the {n_sets} data set(s) before it are complete"
        )
    tail = data[marks[-1] + len(DELIMITER) :]
    if tail.strip():
        raise ValueError(
            f"{str(p)!r} ends with text that is not a data set ({tail.strip()[:20]!r}) "
            f"after data set #{n_sets}, closed at line {line(marks[-1])}: the file is "
            "truncated inside the next data set's opening line, or damaged"
        )
    start = len(DELIMITER)
    kinds = [data[marks[2 * k] + start : marks[2 * k] + start + 16].split() for k in range(n_sets)]
    return [k for k, w in enumerate(kinds) if w and w[0].rstrip(b"bB") == b"58"]


def check_numbering(p: Path, records: list) -> None:
    """Records written by pyibs run 1..N per write: a file cut between data sets lacks
    the last ones (records from other writers carry no number and are not checked).

    ``records``: the reader's records in file order, each with ``set_tag`` ((k, N) or
    None), ``where`` (file and data set) and ``name`` (the data set).
    """
    expected, total, last = 1, None, None
    for rec in records:
        if rec.set_tag is None:
            continue
        k, n = rec.set_tag
        if k != expected or (total is not None and n != total):
            raise ValueError(
                f"{rec.where} is record {k} of {n} written by pyibs, but record "
                f"{expected}{'' if total is None else f' of {total}'} was expected: "
                "records are missing (a truncated or spliced file)"
            )
        total, last = n, rec
        expected = 1 if k == n else k + 1
        total = None if k == n else total
    if expected != 1:
        raise ValueError(
            f"{str(p)!r} ends after record {expected - 1} of the {last.set_tag[1]} pyibs "
            f"wrote ({last.name}): the file is truncated between data sets"
        )


def check_channels(p: Path, groups) -> None:
    """Impacts of one force DOF with different but overlapping response DOFs: a channel
    is missing from some impacts (disjoint sets are separate series, a moved sensor)."""
    seen: dict[str, list[tuple[int, frozenset, object]]] = {}
    for k, (frc, resp) in enumerate(groups):
        labels = frozenset(r.label for r in resp)
        for j, other, first in seen.get(frc.label, ()):
            if other != labels and other & labels:
                raise ValueError(
                    f"{str(p)!r}: impact {k + 1} (force data set #{frc.index + 1}) has "
                    f"response DOFs {sorted(labels)}, impact {j + 1} (data set "
                    f"#{first.index + 1}) has {sorted(other)} at the same force DOF "
                    f"{frc.label!r}: impacts of a series must record the same channels "
                    "(a channel is missing, or the file is truncated)"
                )
        seen.setdefault(frc.label, []).append((k, labels, frc))
