"""One thread for BLAS and OpenMP, where threadpoolctl is installed; the context of the
worker processes.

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


#: What the worker processes' server imports once (``forkserver``): each worker then
#: starts as a fork of it instead of importing numpy, scipy and pyibs again (pyibs about
#: 1.1 s, scipy.signal, which the laboratory and the filters import on first use, about
#: 1.7 s of CPU a worker on the 2-core machine; measured with ``python -X importtime``).
WORKER_PRELOAD = ("pyibs", "scipy.signal")


def worker_context():
    """The multiprocessing context of pyibs's process pools.

    ``forkserver`` where the platform has it (Linux, macOS), with :data:`WORKER_PRELOAD`
    imported once in its server, else ``spawn``. Both start workers from a clean
    interpreter state, not from a fork of the caller (no inherited threads or locks);
    every worker pins its BLAS to one thread (threadpoolctl) before it computes.
    """
    import multiprocessing as mp

    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(list(WORKER_PRELOAD))
        return ctx
    return mp.get_context("spawn")
