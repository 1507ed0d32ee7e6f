"""One execution layer for every sweep: serial, a local process pool, or a Dask cluster.

A sweep is a task function and a list of cases. A task is a pure function
``fn(inputs, params, seed) -> value`` of the inputs every case shares (records, IRFs:
sent once per worker), the case's parameters and a seed derived from the sweep's seed
and the parameters — so a case gives the same value whatever runs it, in whatever
order, and whether it is computed now or read back from the store:

- **executors**: ``"serial"`` (this process), ``"processes"`` (a local pool of ``jobs``
  worker processes, :func:`worker_context`) or Dask (``executor=`` a
  :class:`dask.distributed.Client`, or ``scheduler="ADDRESS"``). Every executor runs
  the tasks with BLAS pinned to one thread (threadpoolctl), so that reductions, and
  therefore results, are bit-identical.
- **large inputs travel once per worker**: the pool's initializer receives them once
  per process; Dask gets them by ``client.scatter(..., broadcast=True)``.
- **nothing lost**: with ``store=FOLDER`` each finished case is written atomically as
  it completes, under a content address (a hash of the task's name, the parameters,
  the seed and the hash of the inputs); a later sweep reads what is stored and computes
  only the rest. A task that raises is recorded with its error and the sweep goes on.
- **progress**: ``progress(SweepProgress)`` after each case: done, failed, remaining.
- **no silent hang** on Dask: a worker that leaves is reported and its tasks rescheduled
  (tasks whose inputs it held are submitted again); no worker, or no task finishing
  while the workers holding them are silent, for ``dask_timeout`` s
  (:data:`DASK_TIMEOUT`) stops the sweep with a :class:`TimeoutError` naming what was
  lost (the finished cases stay in the store: a rerun computes only the rest).

Dask is the optional extra ``pyibs[distributed]``, imported only when used.

Stored cases are pickles: load a store only from a folder you trust.
"""

from __future__ import annotations

import contextlib
import dataclasses
import enum
import hashlib
import os
import pickle
import time as _time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path, PurePath
from typing import Any, Literal

import numpy as np

from . import _validation as v
from ._dask import DASK_TIMEOUT, is_client, open_client, run_dask
from ._threads import one_thread, worker_context
from ._version import __version__

__all__ = [
    "DASK_TIMEOUT",
    "CaseOutcome",
    "CaseStore",
    "Sweep",
    "SweepProgress",
    "case_seed",
    "content_hash",
    "run_tasks",
    "worker_context",
]

Task = Callable[[Any, Any, int], Any]
ExecutorName = Literal["serial", "processes"]
#: Thread-count variables of BLAS and OpenMP set to 1 for the worker processes.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


# ------------------------------------------------------------------------- hashing
def _feed(h, obj) -> None:
    """Feed a canonical byte form of ``obj`` into the hash ``h`` (type-tagged)."""
    if obj is None or isinstance(obj, (bool, int, float, complex, str)):
        h.update(f"{type(obj).__name__}:{obj!r};".encode())
    elif isinstance(obj, bytes):
        h.update(b"bytes:%d;" % len(obj) + obj)
    elif isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        if a.dtype.hasobject:
            h.update(b"object-array;")
            _feed(h, a.tolist())
        else:
            h.update(f"ndarray:{a.dtype.str}:{a.shape};".encode())
            h.update(a.data)
    elif isinstance(obj, np.generic):
        _feed(h, obj.item())
    elif isinstance(obj, PurePath):
        h.update(f"path:{obj};".encode())
    elif isinstance(obj, enum.Enum):
        h.update(f"enum:{type(obj).__qualname__}.{obj.name};".encode())
    elif isinstance(obj, Mapping):
        items = sorted(((content_hash(k), k, val) for k, val in obj.items()), key=lambda t: t[0])
        h.update(b"map:%d{" % len(items))
        for kh, _, val in items:
            h.update(kh.encode())
            _feed(h, val)
        h.update(b"}")
    elif isinstance(obj, (list, tuple)):
        h.update(f"{type(obj).__name__}:{len(obj)}[".encode())
        for item in obj:
            _feed(h, item)
        h.update(b"]")
    elif isinstance(obj, (set, frozenset)):
        _feed(h, sorted(content_hash(x) for x in obj))
    elif dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        h.update(f"dataclass:{type(obj).__module__}.{type(obj).__qualname__}(".encode())
        for f in dataclasses.fields(obj):
            h.update(f.name.encode() + b"=")
            _feed(h, getattr(obj, f.name))
        h.update(b")")
    elif callable(obj) and hasattr(obj, "__qualname__"):
        h.update(f"callable:{getattr(obj, '__module__', '')}.{obj.__qualname__};".encode())
    else:  # anything else by its pickle (stable for plain objects of one version)
        h.update(f"pickle:{type(obj).__qualname__};".encode())
        h.update(pickle.dumps(obj, protocol=5))


def content_hash(obj) -> str:
    """A SHA-256 hex digest of the content of ``obj``.

    Arrays hash by dtype, shape and bytes; mappings independently of their order;
    dataclasses by class and fields; paths by their text; functions by their qualified
    name. Equal content gives equal hashes across processes and runs.
    """
    h = hashlib.sha256()
    _feed(h, obj)
    return h.hexdigest()


def case_seed(seed: int, params) -> int:
    """The seed of one case: derived from the sweep's ``seed`` and the case's parameters
    (not from its position), so that it is the same whatever order or executor."""
    digest = hashlib.sha256(f"{int(seed)}:{content_hash(params)}".encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1  # a non-negative 63-bit integer


# --------------------------------------------------------------------------- store
class CaseStore:
    """Finished cases in a folder, one pickle per content address (``<key>.pkl``).

    Each record is written atomically (temporary file, then rename), so a sweep killed
    at any moment leaves only complete records.
    """

    def __init__(self, folder):
        self.folder = Path(folder)
        if self.folder.exists() and not self.folder.is_dir():
            raise ValueError(f"store {str(self.folder)!r} exists and is not a folder")
        self.folder.mkdir(parents=True, exist_ok=True)

    def _path(self, key: str) -> Path:
        return self.folder / f"{key}.pkl"

    def get(self, key: str) -> dict | None:
        """The stored record of ``key``, or None (also for an unreadable record)."""
        try:
            with open(self._path(key), "rb") as fh:
                record = pickle.load(fh)
        except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError):
            return None
        return record if isinstance(record, dict) and record.get("key") == key else None

    def put(self, record: dict) -> Path:
        from .io._common import atomic_write

        def write(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                pickle.dump(record, fh, protocol=5)

        return atomic_write(self._path(record["key"]), write)

    def keys(self) -> list[str]:
        return sorted(p.stem for p in self.folder.glob("*.pkl"))


# -------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class CaseOutcome:
    """One case of a sweep: its value, or the error it raised.

    Attributes
    ----------
    params : object
        The case's parameters as given.
    key : str
        Content address (hex).
    seed : int
        The seed the task received.
    value : object
        The task's return value (None when it failed).
    error : str or None
        The formatted traceback of a failed task.
    cached : bool
        Read from the store rather than computed by this sweep.
    seconds, cpu_seconds : float
        Wall and CPU time (of its process: BLAS is single-threaded) the task took where
        it ran, in s; CPU well below wall means the worker waited for a core.
    """

    params: Any
    key: str
    seed: int
    value: Any
    error: str | None
    cached: bool
    seconds: float
    cpu_seconds: float

    @property
    def ok(self) -> bool:
        return self.error is None


@dataclass(frozen=True, eq=False)
class Sweep:
    """The outcomes of :func:`run_tasks`, in the order of the cases.

    Attributes
    ----------
    outcomes : tuple of CaseOutcome
    executor : str
        ``"serial"``, ``"processes"`` or ``"dask"``.
    workers : int
    wall_time : float
        s, the whole sweep (set-up of the workers included).
    """

    outcomes: tuple[CaseOutcome, ...]
    executor: str
    workers: int
    wall_time: float

    @property
    def values(self) -> list:
        """The values in case order (None where a case failed)."""
        return [o.value for o in self.outcomes]

    @property
    def failed(self) -> tuple[CaseOutcome, ...]:
        return tuple(o for o in self.outcomes if not o.ok)

    @property
    def n_computed(self) -> int:
        return sum(not o.cached for o in self.outcomes)

    @property
    def n_cached(self) -> int:
        return sum(o.cached for o in self.outcomes)


@dataclass(frozen=True)
class SweepProgress:
    """State of a sweep, handed to the progress callback after each case.

    ``done`` counts finished cases (read from the store ones included, ``cached`` of
    them), ``failed`` the cases whose task raised, ``label`` names the last case;
    ``note`` is a message about the cluster (a worker left, joined, went silent; empty
    otherwise: then the call is for a case).
    """

    done: int
    failed: int
    total: int
    cached: int = 0
    label: str = ""
    note: str = ""

    @property
    def remaining(self) -> int:
        return self.total - self.done - self.failed


# ------------------------------------------------------------------- worker side
_WORKER: dict = {}  # per worker process: the task and the inputs, set once
_PINNED = [False]  # BLAS of this (worker) process pinned to one thread


def _pin_blas() -> None:
    """Pin BLAS/OpenMP of this process to one thread, once (worker processes only)."""
    if not _PINNED[0]:
        one_thread(None)  # not used as a context: the limit stays for the worker's life
        _PINNED[0] = True


def _call(fn: Task, inputs, params, seed: int) -> tuple[bool, Any, float, float]:
    """Run one task: ``(ok, value or traceback text, wall s, CPU s of the process)``."""
    t0, c0 = _time.perf_counter(), _time.process_time()
    try:
        value, ok = fn(inputs, params, seed), True
    except Exception:
        value, ok = traceback.format_exc(), False
    return ok, value, _time.perf_counter() - t0, _time.process_time() - c0


def _pool_init(payload: bytes) -> None:
    _pin_blas()
    fn, inputs = pickle.loads(payload)
    _WORKER["fn"], _WORKER["inputs"] = fn, inputs


def _pool_call(params, seed: int):
    return _call(_WORKER["fn"], _WORKER["inputs"], params, seed)


def _dask_call(fn: Task, inputs, params, seed: int):
    _pin_blas()
    return _call(fn, inputs, params, seed)


# ----------------------------------------------------------------------- executors
def _serial(fn, inputs, todo, finish) -> int:
    with one_thread(None):
        for i, params, seed in todo:
            finish(i, _call(fn, inputs, params, seed))
    return 1


def _processes(fn, inputs, todo, finish, jobs: int) -> int:
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    n = min(jobs, len(todo))
    payload = pickle.dumps((fn, inputs), protocol=5)
    pool = ProcessPoolExecutor(
        n, mp_context=worker_context(), initializer=_pool_init, initargs=(payload,)
    )
    try:
        with _thread_environment():  # the workers start (at submit) single-threaded
            futures = {pool.submit(_pool_call, params, seed): i for i, params, seed in todo}
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                finish(futures[fut], _result(fut))
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return n


@contextlib.contextmanager
def _thread_environment():
    """:data:`THREAD_VARIABLES` set to 1 while worker processes are spawned (inherited)."""
    saved = {k: os.environ.get(k) for k in THREAD_VARIABLES}
    os.environ.update(dict.fromkeys(THREAD_VARIABLES, "1"))
    try:
        yield
    finally:
        for k, val in saved.items():
            if val is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = val


def _result(fut) -> tuple[bool, Any, float, float]:
    """A future's ``_call`` triple; a lost worker becomes a failure of its case."""
    try:
        return fut.result()
    except Exception as exc:  # e.g. BrokenProcessPool
        return False, f"{type(exc).__name__}: {exc}", 0.0, 0.0


# ----------------------------------------------------------------------------- run
def run_tasks(
    fn: Task,
    cases: Sequence,
    *,
    inputs=None,
    seed: int = 0,
    jobs: int = 1,
    executor: ExecutorName | Any | None = None,
    scheduler: str | None = None,
    store=None,
    progress: Callable[[SweepProgress], None] | None = None,
    retry_failed: bool = True,
    name: str | None = None,
    label: Callable[[Any], str] = str,
    dask_timeout: float = DASK_TIMEOUT,
) -> Sweep:
    """Run ``fn(inputs, params, seed)`` for every case's ``params``.

    Parameters
    ----------
    fn : callable
        A module-level function (the process pool and Dask send it by reference) of the
        shared ``inputs``, one case's ``params`` and its seed; pure: same arguments,
        same value. It must not rely on BLAS threads (they are pinned to one).
    cases : sequence
        Parameters of each case (hashable by content: numbers, strings, tuples,
        mappings, dataclasses, arrays). Cases with the same content are computed once.
    inputs : object, optional
        What every case shares (records, IRFs): sent once per worker.
    seed : int
        The sweep's seed; each case gets :func:`case_seed` ``(seed, params)``.
    jobs : int
        Local worker processes when ``executor`` is None: 1 runs serially here.
    executor : {"serial", "processes"} or dask.distributed.Client, optional
        Where the tasks run; a Client sends them to its Dask cluster.
    scheduler : str, optional
        Address of a Dask scheduler (e.g. ``"tcp://10.0.0.5:8786"``): a client is
        opened for the sweep and closed after it.
    store : str or path-like, optional
        Folder of finished cases (:class:`CaseStore`): read first, written as each case
        completes (failures too, with their error).
    progress : callable, optional
        ``progress(SweepProgress)`` once for the cases read from the store and after
        each case computed.
    retry_failed : bool
        Compute again the cases stored as failed (otherwise their stored error stands).
    name : str, optional
        Namespace of the content addresses; default ``fn``'s module and qualified name.
        The pyibs version is part of every address.
    label : callable
        ``label(params)``: the text naming a case in the progress.
    dask_timeout : float
        s a Dask sweep waits, with no worker, or with no task finishing while the workers
        holding them are silent, before it stops (default :data:`DASK_TIMEOUT`, its
        reason there); changes of the cluster reach ``progress`` as notes.

    Returns
    -------
    Sweep
        Outcomes in the order of ``cases``.

    Raises
    ------
    KeyboardInterrupt
        Passed on (pending work cancelled); the cases finished so far are in the store.
    TimeoutError
        A Dask sweep stopped by ``dask_timeout``: the message names the workers lost and
        the cases pending; the finished ones are in the store.
    """
    t_start = _time.perf_counter()
    jobs = v.positive_int("jobs", jobs)
    dask_timeout = v.positive("dask_timeout", dask_timeout)
    seed = int(seed)
    _check_executor(executor, scheduler)
    cases = list(cases)
    namespace = name or f"{getattr(fn, '__module__', '')}.{getattr(fn, '__qualname__', fn)}"
    inputs_hash = content_hash(inputs)
    cs = None if store is None else CaseStore(store)

    seeds, keys = _seeds_and_keys(cases, seed, namespace, inputs_hash)
    records, cached = _stored(cs, keys, retry_failed)
    first = _first_of_each(keys)
    todo = [(i, cases[i], seeds[i]) for key, i in first.items() if key not in records]

    total = len(first)
    counts = {"done": sum(r["ok"] for r in records.values())}
    counts["failed"] = len(records) - counts["done"]

    def report(text: str, note: str = "") -> None:
        if progress is not None:
            state = counts["done"], counts["failed"], total, len(cached)
            progress(SweepProgress(*state, text, note))

    if records:
        report(f"{len(records)} read from the store")

    def finish(i: int, result: tuple[bool, Any, float, float]) -> None:
        rec = _record(keys[i], namespace, seeds[i], result)
        records[keys[i]] = rec
        if cs is not None:
            cs.put(rec)
        counts["done" if rec["ok"] else "failed"] += 1
        report(label(cases[i]))

    executor, kind = _executor_kind(executor, jobs, scheduler)
    watched = {"timeout": dask_timeout, "note": lambda t: report(t, t), "store": store}
    workers = _execute(kind, fn, inputs, todo, finish, jobs, scheduler, executor, watched)
    outcomes = tuple(
        _outcome(cases[i], key, seeds[i], records[key], key in cached)
        for i, key in enumerate(keys)
    )
    return Sweep(outcomes, kind, workers, _time.perf_counter() - t_start)


def _seeds_and_keys(cases: list, seed: int, namespace: str, inputs_hash: str):
    """Each case's seed and content address."""
    seeds, keys = [], []
    for params in cases:
        s = case_seed(seed, params)
        seeds.append(s)
        keys.append(content_hash((namespace, __version__, inputs_hash, s, params)))
    return seeds, keys


def _first_of_each(keys: list[str]) -> dict[str, int]:
    """Each distinct key's first case index, in the order of the cases."""
    first: dict[str, int] = {}
    for i, key in enumerate(keys):
        first.setdefault(key, i)
    return first


def _record(key: str, namespace: str, seed: int, result: tuple[bool, Any, float, float]):
    """The stored record of one computed case from its task's result."""
    ok, payload, seconds, cpu = result
    return {
        "key": key,
        "name": namespace,
        "ok": ok,
        "value": payload if ok else None,
        "error": None if ok else payload,
        "seconds": seconds,
        "cpu_seconds": cpu,
        "seed": seed,
    }


def _executor_kind(executor, jobs: int, scheduler: str | None):
    """The executor (a default from ``jobs``) and its kind: serial, processes or dask."""
    if executor is None:
        executor = "processes" if jobs > 1 and scheduler is None else "serial"
    kind = "dask" if scheduler is not None or not isinstance(executor, str) else executor
    return executor, kind


def _check_executor(executor, scheduler) -> None:
    if scheduler is not None and executor is not None:
        raise ValueError(f"scheduler={scheduler!r} and executor={executor!r} exclude each other")
    if isinstance(executor, str) and executor not in ("serial", "processes"):
        raise ValueError(f"executor={executor!r} must be 'serial', 'processes' or a Dask Client")
    if executor is not None and not isinstance(executor, str) and not is_client(executor):
        raise ValueError(f"executor={executor!r} is not a dask.distributed.Client")


def _stored(cs, keys, retry_failed: bool) -> tuple[dict[str, dict], set[str]]:
    """The records of ``keys`` already in the store (failed ones unless retried)."""
    records: dict[str, dict] = {}
    cached: set[str] = set()
    if cs is not None:
        for key in dict.fromkeys(keys):
            rec = cs.get(key)
            if rec is not None and (rec["ok"] or not retry_failed):
                records[key] = rec
                cached.add(key)
    return records, cached


def _execute(kind, fn, inputs, todo, finish, jobs, scheduler, executor, watched) -> int:
    """Run ``todo`` where ``kind`` says; the number of workers used (``watched``: the
    Dask watchdog's keywords)."""
    if not todo:
        return 0
    if kind == "serial":
        return _serial(fn, inputs, todo, finish)
    if kind == "processes":
        return _processes(fn, inputs, todo, finish, jobs)
    if scheduler is None:
        return run_dask(_dask_call, fn, inputs, todo, finish, executor, **watched)
    client = open_client(scheduler)
    try:
        return run_dask(_dask_call, fn, inputs, todo, finish, client, **watched)
    finally:
        client.close()


def _outcome(params, key: str, seed: int, rec: dict, cached: bool) -> CaseOutcome:
    return CaseOutcome(
        params=params,
        key=key,
        seed=seed,
        value=rec["value"],
        error=rec["error"],
        cached=cached,
        seconds=float(rec["seconds"]),
        cpu_seconds=float(rec.get("cpu_seconds", float("nan"))),
    )
