"""The Dask executor of :mod:`pyibs.execution` (private): a sweep's tasks on a cluster.

Dask is the optional extra ``pyibs[distributed]``, imported only when used.
"""

from __future__ import annotations

INSTALL_HINT = (
    "the Dask executor needs the optional extra: pip install 'pyibs[distributed]' "
    "(or pip install 'dask[distributed]')"
)


def run_dask(call, result, fn, inputs, todo, finish, client) -> int:
    """Run ``todo`` on the cluster of ``client``: ``call`` (the worker-side task runner)
    per case, ``result`` turns a future into its ``(ok, value, s, cpu s)``."""
    import uuid

    try:
        from distributed import as_completed
    except ImportError as exc:  # pragma: no cover - guarded by open_client
        raise ImportError(INSTALL_HINT) from exc

    [shared] = client.scatter([inputs], broadcast=True, hash=False)
    tag = uuid.uuid4().hex[:8]
    futures = {}
    try:
        for i, params, seed in todo:
            fut = client.submit(call, fn, shared, params, seed, key=f"pyibs-{tag}-{i}", pure=False)
            futures[fut] = i
        for fut in as_completed(list(futures)):
            finish(futures.pop(fut), result(fut))
    except BaseException:
        client.cancel(list(futures))
        raise
    finally:
        client.cancel([shared])
    return len(client.nthreads()) or 1


def open_client(scheduler: str):
    try:
        from distributed import Client
    except ImportError as exc:
        raise ImportError(INSTALL_HINT) from exc
    return Client(scheduler)


def is_client(obj) -> bool:
    return type(obj).__module__.split(".")[0] == "distributed" and hasattr(obj, "scatter")
