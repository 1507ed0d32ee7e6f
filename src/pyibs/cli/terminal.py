"""What the commands write to a terminal, a pipe or a log: progress and tables.

Progress is a rich bar on a terminal and plain lines elsewhere (a pipe, a CI log), so
that a long command is never silent. Tables are plain text that keeps every cell
whole: a table wider than the console is wrapped into column groups, each repeating
the first column, and a table whose first column and one more do not fit is stacked
(one block of ``header: value`` lines per row). Nothing is squeezed.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from contextlib import contextmanager

__all__ = ["PLAIN_INTERVAL", "format_table", "progress_bar", "progress_lines"]

#: Seconds between two plain progress lines (a pipe or a log file, not a terminal).
PLAIN_INTERVAL = 5.0


def progress_bar(console):
    """The commands' rich progress bar (description, bar, done/total, time) on ``console``."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )

    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
    )
    return Progress(*columns, console=console, transient=True)


@contextmanager
def progress_lines(console, title: str, *, width: int = 60, quiet_start: bool = True):
    """A ``progress(done, total, label)`` callback: a rich bar on a terminal, plain lines
    ("title: 3/12 label (8 s)") on a pipe or file, one per :data:`PLAIN_INTERVAL` s (none
    for work done within it) and the last step; ``quiet_start=False`` also says when it
    starts (for work whose first step takes long)."""
    if console.is_terminal:
        with progress_bar(console) as bar:
            task = bar.add_task(title, total=None)

            def progress(done, total, label):
                text = f"{title}: {label}"[:width]
                bar.update(task, completed=done, total=total, description=text)

            yield progress
        return
    t0 = time.perf_counter()
    last = [0.0]  # a step done within the first interval prints nothing
    if not quiet_start:
        print(f"{title}: started", file=console.file, flush=True)

    def plain(done, total, label):
        now = time.perf_counter() - t0
        finished = last[0] > 0 and total is not None and done >= total
        if now - last[0] >= PLAIN_INTERVAL or finished:
            last[0] = now
            of = f"/{total}" if total else ""
            print(f"{title}: {done}{of} {label} ({now:.0f} s)", file=console.file, flush=True)

    yield plain


def format_table(
    title: str,
    header: Sequence[str],
    rows: Sequence[Sequence[str]],
    *,
    width: int = 80,
) -> str:
    """``title`` and an aligned text table at most ``width`` characters wide (module
    docstring: wrapped into column groups, or stacked)."""
    header = [str(h) for h in header]
    rows = [[str(c) for c in r] for r in rows]
    widths = [max([len(h), *(len(r[k]) for r in rows)]) for k, h in enumerate(header)]
    groups, group = [], [0]
    for k in range(1, len(header)):
        if _width(widths, [*group, k]) > width and len(group) > 1:
            groups.append(group)
            group = [0]
        group.append(k)
    groups.append(group)
    if any(_width(widths, g) > width for g in groups):
        return _stacked(title, header, rows)
    parts = [title]
    for n, g in enumerate(groups):
        if len(groups) > 1:
            parts.append(f"(columns {n + 1} of {len(groups)})")
        parts.append(_line([header[k] for k in g], [widths[k] for k in g]))
        parts.append("  ".join("-" * widths[k] for k in g))
        parts += [_line([r[k] for k in g], [widths[k] for k in g]) for r in rows]
        parts.append("")
    return "\n".join(parts)


def _width(widths, group) -> int:
    return sum(widths[k] for k in group) + 2 * (len(group) - 1)


def _line(cells, widths) -> str:
    return "  ".join(c.ljust(w) for c, w in zip(cells, widths, strict=True)).rstrip()


def _stacked(title, header, rows) -> str:
    key = max(len(h) for h in header[1:]) if len(header) > 1 else 0
    parts = [title]
    for r in rows:
        parts.append(f"{header[0]}: {r[0]}")
        parts += [f"  {h.ljust(key)}  {c}" for h, c in zip(header[1:], r[1:], strict=True)]
    parts.append("")
    return "\n".join(parts)
