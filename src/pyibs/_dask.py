"""The Dask executor of :mod:`pyibs.execution` (private): a sweep's tasks on a cluster,
watched, so that a lost worker never leaves a run waiting without a word.

Dask itself reschedules the tasks of a worker that leaves on the workers that remain.
A task whose inputs were lost with the last worker that held them (the inputs are
scattered once, to every worker) is cancelled by the scheduler: the sweep then scatters
the inputs again and submits the cases not finished again, as soon as a worker is there.
What neither can recover from is waited for at most ``timeout`` s (:data:`DASK_TIMEOUT`
unless given), looking at the cluster every :data:`POLL` s while no task finishes:

- **no worker**: the cluster has had no worker for ``timeout`` s;
- **a stall**: no task finished for ``timeout`` s, and every worker that holds the
  pending tasks has been silent as long (no heartbeat reached the scheduler: an orphaned
  worker whose nanny was killed, still listed but not computing), or, the workers idle,
  none holds them;
- **no scheduler**: it did not answer for ``timeout`` s.

Each stops the sweep with :class:`TimeoutError`, one line naming the scheduler, the
workers that left or went silent, the tasks pending, and that a rerun with the same
store computes only those. A worker that leaves, joins or goes silent is reported as it
happens (``note``: :attr:`pyibs.execution.SweepProgress.note`).

Dask is the optional extra ``pyibs[distributed]``, imported only when used.
"""

from __future__ import annotations

import asyncio
import contextlib
import queue
import time as _time
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

INSTALL_HINT = (
    "the Dask executor needs the optional extra: pip install 'pyibs[distributed]' "
    "(or pip install 'dask[distributed]')"
)

#: s a sweep on a Dask cluster waits for a worker (none left), for the workers holding
#: its pending tasks to answer (none finishing), or for the scheduler, before it stops:
#: ``run_tasks(dask_timeout=)``, ``pyibs run --dask-timeout``. A worker heartbeats to
#: the scheduler every 0.5 s on clusters of up to 10 workers and every few seconds on a
#: thousand (distributed's ``heartbeat_interval``), and a worker restarted by its nanny,
#: or one that reconnects, registers within distributed's 30 s connect timeout
#: (``distributed.comm.timeouts.connect``): 120 s is four such timeouts and hundreds of
#: missed heartbeats, still under the 300 s after which the scheduler itself drops a
#: silent worker (``distributed.scheduler.worker-ttl``). Give more where workers start
#: slowly (a batch queue); a task may run longer than this as long as its worker answers.
DASK_TIMEOUT = 120.0
#: s between two looks at the cluster while no task finishes.
POLL = 1.0

Note = Callable[[str], None]


# --------------------------------------------------------------------- the watchdog
@dataclass
class Watch:
    """What the sweep knows of its cluster, and the decision to go on or stop.

    ``look`` takes one snapshot (the workers listed, each with the scheduler's time of
    its last heartbeat; per worker, how many of the sweep's pending tasks it holds and
    whether it runs anything) and returns the notes to report and, to stop, the reason.
    It compares only values the scheduler reported with earlier ones, never its clock
    with this one (they may differ).
    """

    timeout: float
    now: float
    seen: dict[str, float] = field(default_factory=dict)  # worker -> last_seen listed
    heard: dict[str, float] = field(default_factory=dict)  # worker -> when it last changed
    left: list[str] = field(default_factory=list)
    silent: set[str] = field(default_factory=set)
    last_done: float = 0.0
    alone_since: float | None = None
    scheduler_heard: float = 0.0
    looked: bool = False

    def __post_init__(self) -> None:
        self.last_done = self.scheduler_heard = self.now

    def done(self, now: float) -> None:
        """A task finished at ``now``."""
        self.last_done = now

    def look(
        self,
        now,
        workers: Mapping[str, float] | None,
        holders: Mapping[str, int],
        busy: set,
        pending: int,
    ) -> tuple[list[str], str | None]:
        """``(notes, reason to stop or None)``; ``workers`` None: the scheduler did not
        answer."""
        t = self.timeout
        if workers is None:
            if now - self.scheduler_heard >= t:
                return [], f"the scheduler did not answer for {t:g} s"
            return [], None
        self.scheduler_heard = now
        notes = self._changes(now, workers, pending)
        if not workers:
            self.alone_since = now if self.alone_since is None else self.alone_since
            if now - self.alone_since >= t:
                return notes, f"no worker for {t:g} s"
            return notes, None
        self.alone_since = None
        silent = {w for w in workers if now - self.heard[w] >= t}
        notes += [f"worker {w} has not answered for {t:g} s" for w in sorted(silent - self.silent)]
        self.silent = silent
        if now - self.last_done < t:
            return notes, None
        held = sorted(w for w, n in holders.items() if n)
        if held and set(held) <= self.silent:
            return notes, f"no task finished for {t:g} s and the workers holding them are silent"
        if not held and not busy:
            return notes, f"no task finished for {t:g} s and no worker holds them (all idle)"
        return notes, None

    def _changes(self, now, workers: Mapping[str, float], pending: int) -> list[str]:
        """Notes of the workers that left or joined since the last look."""
        notes = []
        gone = sorted(self.seen.keys() - workers.keys())
        for w in gone:
            self.left.append(w)
            self.heard.pop(w, None)
        if gone:
            where = (
                f"Dask reschedules them on the {len(workers)} remaining worker(s)"
                if workers
                else f"none remains: waiting up to {self.timeout:g} s for one"
            )
            notes.append(f"{_names(gone)} left ({pending} tasks pending): {where}")
        if self.looked:
            notes += [f"worker {w} joined" for w in sorted(workers.keys() - self.seen.keys())]
        self.looked = True
        for w, last in workers.items():
            if self.seen.get(w) != last:
                self.heard[w] = now
        self.seen = dict(workers)
        return notes


def _names(workers) -> str:
    return ("worker " if len(workers) == 1 else "workers ") + ", ".join(workers)


def stop_message(address: str, watch: Watch, reason: str, pending: int, total: int, store) -> str:
    """The one line a stopped sweep raises: what was lost, and how to resume."""
    lost = [f"{_names(watch.left)} left"] if watch.left else []
    lost += [f"{_names(sorted(watch.silent))} silent"] if watch.silent else []
    keep = (
        f"the {total - pending} finished are in the store {store}: run again with the "
        f"same store (pyibs run: the same job and output folder) to compute only the "
        f"{pending} missing"
        if store is not None
        else "no store keeps the finished ones (store=)"
    )
    return (
        f"Dask cluster {address}: {reason}"
        + (f" ({'; '.join(lost)})" if lost else "")
        + f"; {pending} of {total} tasks pending; {keep} (timeout {watch.timeout:g} s: "
        f"dask_timeout=, pyibs run --dask-timeout)"
    )


# ----------------------------------------------------------------------- the sweep
def run_dask(
    call,
    fn,
    inputs,
    todo,
    finish,
    client,
    *,
    timeout: float = DASK_TIMEOUT,
    note: Note | None = None,
    store=None,
) -> int:
    """Run ``todo`` on the cluster of ``client``: ``call`` (the worker-side task runner,
    returning ``(ok, value, s, cpu s)``) per case, ``finish(i, that)`` as each comes
    back; watched (the module's rules), ``note(text)`` told of the cluster's changes,
    ``store`` named in the message of a stop."""
    try:
        import distributed  # noqa: F401 - the extra is there
    except ImportError as exc:  # pragma: no cover - guarded by open_client
        raise ImportError(INSTALL_HINT) from exc

    left = {i: (params, seed) for i, params, seed in todo}
    watch = Watch(float(timeout), _time.monotonic())
    run = _Run(client, watch, note or (lambda text: None), len(left), store)
    run.look("")  # the workers there at the start
    n_round = 0
    while left:
        shared = run.scatter(inputs)
        tag = f"pyibs-{uuid.uuid4().hex[:8]}-{n_round}-"
        futures = {}
        try:
            for i, (params, seed) in left.items():
                fut = client.submit(call, fn, shared, params, seed, key=f"{tag}{i}", pure=False)
                futures[fut] = i
            lost = run.collect(futures, tag, lambda i, got: (left.pop(i), finish(i, got)))
        finally:
            client.cancel([*futures, shared])
        if lost and _time.monotonic() - watch.last_done >= watch.timeout:
            run.stop(f"no task finished for {watch.timeout:g} s, {lost} cancelled again")
        if lost:
            run.say(
                f"the inputs were lost with the workers that held them ({lost} tasks "
                f"cancelled): the {len(left)} not finished are submitted again"
            )
        n_round += 1
    return len(client.nthreads()) or 1


@dataclass
class _Run:
    """One watched sweep: the client, its watch, where notes go, what a stop names."""

    client: object
    watch: Watch
    say: Note
    total: int
    store: object
    finished: int = 0
    last_look: float = 0.0

    def collect(self, futures: dict, tag: str, finished) -> int:
        """Wait for ``futures`` (``finished(i, outcome)`` for each that finishes or errs),
        looking at the cluster while none does; the number lost (cancelled with their
        inputs: the round ends there, the others are submitted again)."""
        ready: queue.SimpleQueue = queue.SimpleQueue()
        for fut in futures:  # called in a thread of distributed's as each is done
            fut.add_done_callback(ready.put)
        pending, stale, lost = set(futures), set(), 0
        while pending:
            batch = _drain(ready, POLL) + [f for f in stale if f.status in _DONE]
            for fut in batch:
                stale.discard(fut)
                if fut not in pending:
                    continue
                if fut.status not in _DONE:  # lost after it finished: recomputed
                    stale.add(fut)
                    continue
                pending.discard(fut)
                got = _take(fut, self.watch.timeout)
                if got is None:
                    lost += 1
                else:
                    finished(futures[fut], got)
                    self.finished += 1
                    self.watch.done(_time.monotonic())
            if _time.monotonic() - self.last_look >= POLL:
                self.look(tag)
            if lost:
                return lost
        return 0

    def look(self, tag: str) -> None:
        """One look at the cluster (``tag``: the keys of this round): notes said, a stop
        raised."""
        self.last_look, pending = _time.monotonic(), self.total - self.finished
        try:
            info, processing = self.client.scheduler_info(), self.client.processing()
            workers = {w: float(d.get("last_seen", 0.0)) for w, d in info["workers"].items()}
        except OSError:
            workers, processing = None, {}
        holders = {w: sum(str(k).startswith(tag) for k in ks) for w, ks in processing.items()}
        busy = {w for w, ks in processing.items() if ks}
        notes, reason = self.watch.look(_time.monotonic(), workers, holders, busy, pending)
        for text in notes:
            self.say(text)
        if reason is not None:
            self.stop(reason)

    def stop(self, reason: str):
        """Raise the :class:`TimeoutError` of a stop."""
        pending = self.total - self.finished
        address = getattr(self.client.scheduler, "address", "?")
        raise TimeoutError(
            stop_message(address, self.watch, reason, pending, self.total, self.store)
        )

    def scatter(self, inputs):
        """The inputs on every worker, waiting for one to be there (the watch's rules)."""
        while True:
            if self.client.scheduler_info()["workers"]:
                try:
                    [shared] = self.client.scatter(
                        [inputs], broadcast=True, hash=False, timeout=self.watch.timeout
                    )
                    return shared
                except (TimeoutError, asyncio.TimeoutError, OSError):
                    pass  # the workers left meanwhile: look again
            self.look("")
            _time.sleep(POLL)


_DONE = ("finished", "error", "cancelled")


def _drain(ready: queue.SimpleQueue, wait: float) -> list:
    """What ``ready`` holds: the first within ``wait`` s, then all there now."""
    try:
        out = [ready.get(timeout=wait)]
    except queue.Empty:
        return []
    with contextlib.suppress(queue.Empty):
        while True:
            out.append(ready.get_nowait())
    return out


def _take(fut, timeout: float):
    """A done future's ``(ok, value, s, cpu s)``; None where it was lost (cancelled with
    its inputs, or its result not fetched in ``timeout`` s: submitted again). An error of
    the future itself (a worker killed by the task, :class:`distributed.KilledWorker`) is
    a failure of its case."""
    if fut.status == "cancelled":
        return None
    try:
        return fut.result(timeout=timeout)
    except (TimeoutError, asyncio.TimeoutError, asyncio.CancelledError):
        return None
    except Exception as exc:
        return False, f"{type(exc).__name__}: {exc}", 0.0, 0.0


def open_client(scheduler: str):
    try:
        from distributed import Client
    except ImportError as exc:
        raise ImportError(INSTALL_HINT) from exc
    return Client(scheduler)


def is_client(obj) -> bool:
    return type(obj).__module__.split(".")[0] == "distributed" and hasattr(obj, "scatter")
