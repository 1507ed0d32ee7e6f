"""No digest of floating-point data in the suite or the benchmarks (issue 25).

A digest compares the last bit of every number, so it holds only on the machine, the
SIMD kernels and the BLAS build it was recorded with: results made on another machine
are compared within the round-off policy (``tests/tolerance.py``) instead. This guard
reads every ``.py`` under ``tests/`` and ``benchmarks/`` and fails on any call of
``hashlib.*``, ``zlib.crc32`` / ``zlib.adler32`` or the builtin ``hash`` outside the
functions on :data:`ALLOWED`, each of which hashes file bytes or text.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCANNED = ("tests", "benchmarks")

#: (file, enclosing function) → what it hashes. Only file bytes or text belong here.
ALLOWED = {
    # the manifest's entry of each written output file against the file's bytes
    (
        "tests/test_outputs.py",
        "test_rerun_removes_stale_outputs_and_keeps_the_users_files",
    ): "file bytes",
    # the prediction bands' source code (uncertainty.py, _spread.py): a stale calibration
    ("benchmarks/bench_uncertainty.py", "method_hash"): "source-file bytes",
    # a cache file name from a scenario's configuration text (its repr), local to a run
    ("benchmarks/bench_recipes.py", "experiment_path"): "text (a scenario's repr)",
}

_ZLIB = {"crc32", "adler32"}


def _dotted(node: ast.AST) -> str | None:
    """``a.b.c`` of a Name/Attribute chain, else None."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if isinstance(node, ast.Name):
        parts.append(node.id)
        return ".".join(reversed(parts))
    return None


class _Finder(ast.NodeVisitor):
    """Hashing calls with their enclosing function's name (``<module>`` at top level)."""

    def __init__(self) -> None:
        self.stack: list[str] = []
        self.aliases: dict[str, str] = {}  # local name → "hashlib" / "hashlib.sha256" / …
        self.found: list[tuple[int, str, str]] = []

    def visit_Import(self, node: ast.Import) -> None:
        for a in node.names:
            if a.name in ("hashlib", "zlib"):
                self.aliases[a.asname or a.name] = a.name

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.module in ("hashlib", "zlib"):
            for a in node.names:
                self.aliases[a.asname or a.name] = f"{node.module}.{a.name}"

    def _function(self, node) -> None:
        self.stack.append(node.name)
        self.generic_visit(node)
        self.stack.pop()

    visit_FunctionDef = visit_AsyncFunctionDef = _function

    def visit_Call(self, node: ast.Call) -> None:
        name = _dotted(node.func)
        if name is not None:
            head, _, rest = name.partition(".")
            full = self.aliases.get(head, head) + (f".{rest}" if rest else "")
            module, _, attr = full.partition(".")
            hit = (
                (module == "hashlib" and attr)
                or (module == "zlib" and attr in _ZLIB)
                or (full == "hash" and "hash" not in self.aliases)
            )
            if hit:
                where = self.stack[-1] if self.stack else "<module>"
                self.found.append((node.lineno, full, where))
        self.generic_visit(node)


def hashing_calls(path: Path, rel: str) -> list[str]:
    """The calls in ``path`` (named ``rel``) that are not on :data:`ALLOWED`."""
    finder = _Finder()
    finder.visit(ast.parse(path.read_text(encoding="utf-8"), filename=str(path)))
    return [
        f"{rel}:{line}: {call}() in {where}"
        for line, call, where in finder.found
        if (rel, where) not in ALLOWED
    ]


def scan(root: Path = ROOT, folders=SCANNED) -> list[str]:
    out = []
    for folder in folders:
        for path in sorted((root / folder).rglob("*.py")):
            out += hashing_calls(path, path.relative_to(root).as_posix())
    return out


def test_no_digest_outside_the_allow_list():
    found = scan()
    assert not found, (
        "hashing outside the allow-list (a digest of float data holds on one machine "
        "only; compare within tests/tolerance.py's bounds, or add a function that "
        "hashes file bytes or text to ALLOWED with a comment):\n" + "\n".join(found)
    )


def test_every_allowed_site_still_hashes():
    """An allow-list entry whose call is gone is removed with it."""
    for rel, function in ALLOWED:
        finder = _Finder()
        finder.visit(ast.parse((ROOT / rel).read_text(encoding="utf-8")))
        assert any(where == function for _, _, where in finder.found), (rel, function)


def test_the_guard_fails_on_a_planted_float_digest(tmp_path):
    planted = tmp_path / "tests" / "test_planted.py"
    planted.parent.mkdir()
    planted.write_text(
        "import numpy as np\n"
        "from hashlib import sha256 as digest\n"
        "import zlib, hashlib as h\n\n"
        "def test_irf():\n"
        "    irf = np.exp(-np.arange(8.0))\n"
        "    assert digest(irf.tobytes()).hexdigest() == 'abc'\n"
        "    assert h.blake2b(irf.tobytes()).hexdigest()\n"
        "    assert zlib.crc32(irf.tobytes()) and hash(irf.tobytes())\n",
        encoding="utf-8",
    )
    (tmp_path / "benchmarks").mkdir()
    found = scan(tmp_path)
    assert [f.split(": ", 1)[1] for f in found] == [
        "hashlib.sha256() in test_irf",
        "hashlib.blake2b() in test_irf",
        "zlib.crc32() in test_irf",
        "hash() in test_irf",
    ]
    assert found[0].startswith("tests/test_planted.py:7:")
