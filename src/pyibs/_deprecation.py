"""Thin shims for modules that moved (scipy's way): the old path keeps working for one
release and warns, on each attribute taken from it, where the name lives now."""

from __future__ import annotations

import importlib
import warnings

#: old public module → its new home; each shim stays one release (removed in 0.3).
MOVED = {
    "pyibs.report": "pyibs.study.report",
    "pyibs.report_tables": "pyibs.study.tables",
    "pyibs.report_variants": "pyibs.study.variant_tables",
    "pyibs.report_figures": "pyibs.study.figures",
    "pyibs.hybrid_demo": "pyibs.study.contact",
    "pyibs.bootstrap": "pyibs.job.bootstrap",
    "pyibs.cli_commands": "pyibs.cli.commands",
}


def shim(old: str):
    """``(__getattr__, __dir__)`` of the shim module ``old``."""
    new = MOVED[old]

    def __getattr__(name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        target = importlib.import_module(new)
        try:
            value = getattr(target, name)
        except AttributeError:
            raise AttributeError(f"module {old!r} has no attribute {name!r}") from None
        warnings.warn(
            f"{old}.{name} is deprecated: it moved to {new}.{name}; "
            f"the module {old} will be removed in pyibs 0.3",
            DeprecationWarning,
            stacklevel=2,
        )
        return value

    def __dir__():
        return sorted(getattr(importlib.import_module(new), "__all__", ()))

    return __getattr__, __dir__
