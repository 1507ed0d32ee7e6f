"""One thread for BLAS and OpenMP, where threadpoolctl is installed.

Two reasons, both measured here: on a loaded 2-core machine multithreaded OpenBLAS made
the small banded and triangular solves of estimation and coupling 2–35× slower
(``benchmarks/bench_estimation.py``, ``bench_couple.py``), and sweeps are bit-identical
across executors only when every process reduces in the same order
(``tests/test_execution.py``). threadpoolctl is optional (extras ``test`` and
``distributed``); without it the work runs as the environment configures it.
"""

from __future__ import annotations

import contextlib
from typing import Literal


def one_thread(user_api: Literal["blas", "openmp"] | None = "blas"):
    """A context limiting ``user_api`` (None: every pool) to one thread."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - depends on the environment
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api=user_api)
