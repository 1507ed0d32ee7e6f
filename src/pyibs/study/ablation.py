"""The committed ablation of the laboratory, as a section of the demo report.

``benchmarks/bench_ablation.py`` computes the paper's full-bandwidth cells with every
effect of :data:`pyibs.lab.EFFECTS` on and each switched off alone, over several seeds,
and writes :data:`ABLATION_FILE` next to this module (package data: the report works
from an installed package). Its first line is a comment holding its date, commit and the
all-on cells of every seed; the rest is Markdown. The report embeds it as committed and
never reruns it.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from importlib import resources

from .records import StudyRecord
from .tables import paper_comparison

__all__ = ["ABLATION_FILE", "ablation_section", "committed_ablation"]

#: The committed ablation, package data of :mod:`pyibs.study`.
ABLATION_FILE = "ablation.md"


def committed_ablation() -> tuple[dict, str] | None:
    """``(metadata, Markdown body)`` of the committed ablation, or None if not installed.

    The metadata: ``date``, ``commit``, ``seeds`` and ``all_on`` (seed → cell name →
    symbol with every effect on; cell names as :func:`paper_comparison` rows give them,
    ``f"{case} {quantity.lower()}"``).
    """
    return committed_package_file(ABLATION_FILE, "ablation")


def committed_package_file(name: str, tag: str) -> tuple[dict, str] | None:
    """``(metadata, Markdown body)`` of a committed package-data table of this package
    (its first line ``<!-- pyibs-TAG {json} -->``), or None if it is not installed."""
    try:
        text = resources.files(__package__).joinpath(name).read_text(encoding="utf-8")
    except FileNotFoundError:
        return None
    found = re.match(rf"<!-- pyibs-{tag} (\{{.*\}}) -->\n", text)
    if found is None:
        return {}, text.strip()
    return json.loads(found.group(1)), text[found.end() :].strip()


def ablation_section(records: Sequence[StudyRecord]) -> list[str]:
    """The report's lines on which effects of the laboratory move which cells.

    The committed table with its date and commit, then this run's paper-comparison
    cells (``records``: the study's case records) against its all-on cells of every seed:
    a full demo of the laboratory the ablation ran equals the cells of its seed.
    """
    head = ["### Which effects of the laboratory move these cells (ablation)", ""]
    committed = committed_ablation()
    if committed is None:
        return [*head, f"No ablation table is installed with this package ({ABLATION_FILE}).", ""]
    meta, body = committed
    parts = [
        *head,
        f"`benchmarks/bench_ablation.py` of {meta.get('date', '–')} (commit "
        f"`{meta.get('commit', '–')}`), embedded as committed with the package "
        f"(`pyibs/study/{ABLATION_FILE}`); the demo does not rerun it.",
        "",
        body,
        "",
    ]
    table, _ = paper_comparison(records)
    ours = {f"{case} {q.lower()}": sym for case, q, _, sym in table.rows}
    same = []
    for seed, cells in meta.get("all_on", {}).items():
        shared = [c for c in ours if c in cells]
        equal = sum(ours[c] == cells[c] for c in shared)
        same.append(f"{equal} of {len(shared)} for seed {seed}")
    if ours and same:
        parts += [
            f"This run's {len(ours)} cells against the ablation's all-on cells of the same "
            f"names: equal in {', '.join(same)}. A full `pyibs demo` of the laboratory the "
            "ablation ran equals the all-on cells of its seed; a difference means that the "
            "laboratory, the study or their settings (the quick demo's short records, for "
            "one) are not the ablation's.",
            "",
        ]
    return parts
