"""Result tables as plain data and their Markdown: the study's and the jobs' reports."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Table", "to_markdown"]


@dataclass(frozen=True)
class Table:
    """A result table: ``header`` names the columns, each row starts with its label."""

    title: str
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    notes: tuple[str, ...] = field(default=())


def to_markdown(table: Table) -> str:
    """The table as GitHub Markdown, title in bold above, notes below."""
    lines = [f"**{table.title}**", ""]
    lines.append("| " + " | ".join(table.header) + " |")
    lines.append("|" + "|".join(["---"] * len(table.header)) + "|")
    lines += ["| " + " | ".join(r) + " |" for r in table.rows]
    if table.notes:
        lines.append("")
        lines += [f"{n}  " for n in table.notes]
    return "\n".join(lines) + "\n"
