"""Short reprs of the result types: a result printed at a prompt or in a log is a line or
two (``JobResult`` was 55 KB, every sample of every trace), never its data.

:func:`compact_repr` is the ``__repr__`` of a dataclass: each field as a brief — an
array as its shape and dtype, a mapping or sequence as its length and first keys, a
nested result as its type and size, a scalar or short string as it is — and the whole
cut at :data:`LIMIT` characters ("+ k more fields"). The data stay in the attributes.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

import numpy as np

__all__ = ["LIMIT", "compact_repr"]

#: Most characters of a repr (then "+ k more fields"); each field's brief at most 80.
LIMIT = 600
_BRIEF = 80


def _brief(x, depth: int = 0) -> str:
    if isinstance(x, np.ndarray):
        return f"<array {'x'.join(map(str, x.shape)) or 'scalar'} {x.dtype}>"
    if isinstance(x, (bool, int, float, complex, np.generic)) or x is None:
        return repr(x.item() if isinstance(x, np.generic) else x)
    if isinstance(x, (str, Path)):
        text = repr(str(x))
        return text if len(text) <= _BRIEF else text[: _BRIEF - 4] + "...'"
    if isinstance(x, Mapping):
        keys = [str(k) for k in list(x)[:3]]
        if depth == 0 and len(x) <= 3:
            inner = ", ".join(f"{k!r}: {_brief(v, 1)}" for k, v in x.items())
            if len(inner) <= _BRIEF:
                return "{" + inner + "}"
        more = ", ..." if len(x) > 3 else ""
        return f"<{len(x)} {'entry' if len(x) == 1 else 'entries'}: {', '.join(keys)}{more}>"
    if isinstance(x, (tuple, list, set, frozenset)):
        items = list(x)
        inner = ", ".join(_brief(v, depth + 1) for v in items[:3])
        if len(items) <= 3 and len(inner) <= _BRIEF:
            if isinstance(x, tuple):
                return f"({inner}{',' if len(items) == 1 else ''})"
            return f"[{inner}]"
        kinds = sorted({type(v).__name__ for v in items})
        return f"<{len(items)} {'/'.join(kinds)}>"
    text = repr(x)
    if len(text) <= _BRIEF:
        return text
    return f"<{type(x).__name__}>"


def compact_repr(self) -> str:
    """The short repr of a dataclass instance (module docstring)."""
    name = type(self).__name__
    parts = [
        f"{f.name}={_brief(getattr(self, f.name))}" for f in dataclasses.fields(self) if f.repr
    ]
    out, used = [], len(name) + 2
    for k, part in enumerate(parts):
        if used + len(part) + 2 > LIMIT:
            out.append(f"+ {len(parts) - k} more fields")
            break
        out.append(part)
        used += len(part) + 2
    return f"{name}({', '.join(out)})"
