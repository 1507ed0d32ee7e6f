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
        import threadpoolctl
    except ImportError:  # pragma: no cover - depends on the environment
        return contextlib.nullcontext()
    return _controller(threadpoolctl).limit(limits=1, user_api=user_api)


_CONTROLLER: list = []  # [(len(sys.modules) when made, ThreadpoolController)]


def _controller(threadpoolctl):
    """The process's ``ThreadpoolController``, made again only when a module was imported.

    Making one scans every loaded shared library: 1.7 ms a ``threadpool_limits`` call
    on the 2-core machine against 0.1 ms with the controller kept, and one pytest run
    makes 2 747 of them. threadpoolctl's own ``get_cached_controller`` (a lock, and a
    new scan when FlexiBLAS switches backend) is used where the installed release has
    it; older 3.x releases get the same rule here: a BLAS or OpenMP library arrives with
    the import of the module that links it, so a change in the number of imported
    modules is the signal to scan again.
    """
    cached = getattr(threadpoolctl, "get_cached_controller", None)
    if cached is not None:
        return cached()
    import sys

    n = len(sys.modules)
    if not _CONTROLLER or _CONTROLLER[0][0] != n:
        _CONTROLLER[:] = [(n, threadpoolctl.ThreadpoolController())]
    return _CONTROLLER[0][1]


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
