"""The house: public module paths, the one-release shims, and the layering rules.

The layering rules are read from the source (AST), deferred imports included:

- no import cycle between the modules of ``src/pyibs``;
- the library (every module outside ``study/``, ``job/`` and ``cli/``) imports none of
  the applications (the shims of :data:`pyibs._deprecation.MOVED` import by name at
  attribute access, not by an import statement);
- no module imports an underscore name of another module, or takes one as an
  attribute of a module it imported (importing a private module such as
  ``_validation`` is fine).
"""

import ast
import functools
import importlib
import importlib.util
import warnings
from pathlib import Path

import pytest

import pyibs
from pyibs._deprecation import MOVED

SRC = Path(pyibs.__file__).parent
APPLICATIONS = ("pyibs.study", "pyibs.job", "pyibs.cli")

#: The public module paths and (some of) the names each one keeps.
PUBLIC = {
    "pyibs": ("couple", "estimate_irf", "ImpactTest", "ImpulseResponse", "Coupled"),
    "pyibs.pipeline": ("Settings", "identify_part", "process_series", "crop_records"),
    "pyibs.study": ("Case", "StudyConfig", "run_study", "run_paper_study", "VARIANTS"),
    "pyibs.study.cases": ("Case", "StudyConfig", "CaseResult", "StudyResult"),
    "pyibs.study.runner": ("Runner",),
    "pyibs.study.sweep": ("run_study", "run_paper_study"),
    "pyibs.study.variants": ("GROWTH_LIMIT",),
    "pyibs.study.report": ("write_report", "tables", "report_markdown"),
    "pyibs.study.tables": ("full_bandwidth_table", "HINDSIGHT"),
    "pyibs.study.variant_tables": ("variants_table", "acceptance"),
    "pyibs.study.figures": ("MAKERS",),
    "pyibs.study.contact": ("run_contact_case", "write_contact_section"),
    "pyibs.job": ("load_job", "run_job", "Job", "JobResult", "EXAMPLE"),
    "pyibs.job.config": ("parse_job", "load_job", "Preprocess", "choices_of"),
    "pyibs.job.example": ("EXAMPLE",),
    "pyibs.job.steps": ("read_records", "identify"),
    "pyibs.job.run": ("run_job", "read_force"),
    "pyibs.job.report": ("write_outputs",),
    "pyibs.job.bootstrap": ("bootstrap", "BootstrapResult"),
    "pyibs.job.bootstrap_report": ("write_bootstrap", "peak_table"),
    "pyibs.cli": ("main", "build_parser"),
    "pyibs.cli.commands": ("add_commands",),
}


@pytest.mark.parametrize("module", sorted(PUBLIC))
def test_public_module_paths(module):
    mod = importlib.import_module(module)
    for name in PUBLIC[module]:
        assert hasattr(mod, name), f"{module}.{name}"


@pytest.mark.parametrize("old", sorted(MOVED))
def test_moved_modules_warn_and_forward(old):
    new = importlib.import_module(MOVED[old])
    shim = importlib.import_module(old)
    name = new.__all__[0]
    with pytest.warns(DeprecationWarning, match=MOVED[old]):
        value = getattr(shim, name)
    assert value is getattr(new, name)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert name in dir(shim)  # listing warns nothing


# ------------------------------------------------------------------------ layering
def _modules() -> dict[str, Path]:
    out = {}
    for path in SRC.rglob("*.py"):
        parts = ["pyibs", *path.relative_to(SRC).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


@functools.cache
def _nodes(name: str) -> tuple[ast.AST, ...]:
    """Every node of module ``name``'s syntax tree, parsed once for all the checks."""
    return tuple(ast.walk(ast.parse(MODULES[name].read_text(encoding="utf-8"))))


def _is_package(name: str) -> bool:
    return MODULES[name].name == "__init__.py"


def _imports(name: str):
    """``(target module, imported name or None, line)`` of every import in ``name``."""
    package = name if _is_package(name) else name.rpartition(".")[0]
    for node in _nodes(name):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name, None, node.lineno
        elif _dynamic_import(node):  # importlib.import_module("pyibs.x"): an import too
            yield node.args[0].value, None, node.lineno
        elif isinstance(node, ast.ImportFrom) and node.module != "__future__":
            base = (
                importlib.util.resolve_name("." * node.level + (node.module or ""), package)
                if node.level
                else node.module
            )
            for alias in node.names:
                yield base, alias.name, node.lineno


def _dynamic_import(node) -> bool:
    """``import_module("…")`` / ``importlib.import_module("…")`` with a literal name."""
    if not (isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant)):
        return False
    func = node.func
    name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
    return name == "import_module" and isinstance(node.args[0].value, str)


def _edges() -> dict[str, set[str]]:
    edges: dict[str, set[str]] = {m: set() for m in MODULES}
    for name in MODULES:
        for base, attr, _ in _imports(name):
            if attr is not None and f"{base}.{attr}" in MODULES:
                edges[name].add(f"{base}.{attr}")  # from package import module
            elif base in MODULES:
                edges[name].add(base)
    return edges


def test_no_import_cycles():
    edges = _edges()
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles = []

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            group = []
            while True:
                w = stack.pop()
                group.append(w)
                if w == v:
                    break
            if len(group) > 1 or v in edges[v]:
                cycles.append(sorted(group))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    assert cycles == []


def _application(name: str) -> bool:
    return any(name == a or name.startswith(a + ".") for a in APPLICATIONS)


def test_the_library_imports_no_application():
    bad = []
    for name in MODULES:
        if _application(name):
            continue
        for base, attr, line in _imports(name):
            target = f"{base}.{attr}" if attr else base
            if _application(base) or _application(target):
                bad.append(f"{name}:{line} imports {target}")
    assert bad == []


def test_no_private_names_imported_across_modules():
    bad = []
    for name in MODULES:
        for base, attr, line in _imports(name):
            if attr is None or not attr.startswith("_") or attr.startswith("__"):
                continue
            if f"{base}.{attr}" in MODULES:  # a private module: fine
                continue
            bad.append(f"{name}:{line} imports {base}.{attr}")
    assert bad == []


@functools.cache
def _module_aliases(name: str) -> dict[str, str]:
    """Names bound to pyibs modules by the imports of ``name``: alias → module."""
    package = name if _is_package(name) else name.rpartition(".")[0]
    out = {}
    for node in _nodes(name):
        if isinstance(node, ast.ImportFrom) and node.module != "__future__":
            base = (
                importlib.util.resolve_name("." * node.level + (node.module or ""), package)
                if node.level
                else node.module
            )
            for alias in node.names:
                if f"{base}.{alias.name}" in MODULES:
                    out[alias.asname or alias.name] = f"{base}.{alias.name}"
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name in MODULES:  # `import pyibs.x as y` binds y; plain, the dots
                    out[alias.asname or alias.name] = alias.name
    return out


def _dotted(node) -> str | None:
    """``a.b.c`` of a chain of attribute accesses on a name, or None."""
    parts = []
    while isinstance(node, ast.Attribute):
        parts.append(node.attr)
        node = node.value
    if not isinstance(node, ast.Name):
        return None
    return ".".join([node.id, *reversed(parts)])


def test_no_private_attributes_of_other_modules():
    bad = []
    for name in MODULES:
        aliases = _module_aliases(name)
        for node in _nodes(name):
            if not (
                isinstance(node, ast.Attribute)
                and node.attr.startswith("_")
                and not node.attr.startswith("__")
            ):
                continue
            owner = aliases.get(_dotted(node.value) or "")
            if owner is not None and f"{owner}.{node.attr}" not in MODULES:
                bad.append(f"{name}:{node.lineno} takes {owner}.{node.attr}")
    assert bad == []


def test_no_module_over_600_lines():
    long = {n: len(p.read_text().splitlines()) for n, p in MODULES.items()}
    assert {n: k for n, k in long.items() if k > 600} == {}
