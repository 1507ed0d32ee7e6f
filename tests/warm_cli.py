"""A warm ``pyibs`` for the documentation test: the command line imported once, each
command run in a fork of that process.

A ``pyibs`` command in its own process spends most of its CPU time importing: about
1.5 s for ``pyibs.cli.main``, ``scipy.signal`` (which ``find_peaks`` and the filters
need) and matplotlib, against 0.1–1 s of work for the small exports the documents use;
the documents hold 12 such commands. Here one server process imports those modules once
(:data:`PRELOAD`) and, for each command, forks

- a *supervisor*, which forks the command's process, tells the client its process id,
  waits for it, and reports how it ended (an exit status, or the signal that killed it);
  when the client goes away (a block killed at its timeout), it ends the command too;
- the *command's process*, which takes the client's standard input, output and error
  (the file descriptors themselves, passed over a Unix socket: redirections, pipes and
  ``2>&1`` work as in a terminal; a descriptor the client has closed is closed), its
  working directory, environment and arguments, returns from :func:`serve` and runs
  ``sys.exit(main())`` as the console script does, so that the interpreter ends it as
  it ends any process (``atexit``, threads joined, streams flushed).

The client exits with the command's status, or kills itself with the command's signal.
Each command starts from the server's state, in which no command ever ran, so one cannot
leak into the next. What differs from a cold start: the preloaded modules were imported
with the server's environment (the test's, which the blocks also get, with ``PATH``,
``MPLBACKEND`` and the socket's variable set) and working directory, and the console
script's own start-up is not run here: ``tests/test_package.py`` runs the installed
script, and checks that ``pyibs.cli.main`` imports neither ``scipy.signal`` nor
matplotlib.

``tests/conftest.py`` starts one server for the session (:func:`start`, :func:`stop`:
fixture ``warm_pyibs``); ``tests/test_docs.py`` runs its blocks' ``pyibs`` through
:data:`CLIENT`; ``tests/test_warm_cli.py`` checks it. Run as a script it is the server:
``python tests/warm_cli.py SOCKET`` (it ends when its standard input closes, and takes
every process it started with it).
"""

from __future__ import annotations

import contextlib
import gc
import json
import os
import select
import shutil
import signal
import socket
import struct
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: What the server imports before it forks: what a command spends its start on.
PRELOAD = (
    "pyibs.cli.main",
    "scipy.signal",
    "matplotlib.figure",
    "matplotlib.backends.backend_agg",
)
#: The environment variable naming the server's socket, for the client.
SOCKET_VARIABLE = "PYIBS_TEST_WARM_CLI"
#: The request's length, ahead of the request (JSON: argv, cwd, env, the fds passed).
HEADER = struct.Struct("!I")
#: The command's process id, then how it ended: ``-n`` for signal ``n``, else its status.
STATUS = struct.Struct("!i")
#: Seconds between the supervisor's looks at the command and the client; the seconds
#: after SIGTERM before SIGKILL when the client has gone.
POLL, GRACE = 0.02, 5.0


def _read_exactly(conn: socket.socket, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = conn.recv(n - len(data))
        if not chunk:
            raise EOFError(f"the client closed the connection after {len(data)} of {n} bytes")
        data += chunk
    return data


def _receive(conn: socket.socket) -> tuple[dict, list[int]]:
    header, fds, _, _ = socket.recv_fds(conn, HEADER.size, 3)
    if len(header) < HEADER.size:
        for fd in fds:
            os.close(fd)
        raise EOFError(f"a request header of {len(header)} bytes")
    try:
        return json.loads(_read_exactly(conn, HEADER.unpack(header)[0])), fds
    except BaseException:
        for fd in fds:
            os.close(fd)
        raise


def _become(request: dict, fds: list[int]) -> None:
    """In the command's process: the client's descriptors, directory, environment, argv."""
    passed = dict(zip(request["fds"], fds, strict=True))
    for target in (0, 1, 2):
        if target in passed:
            os.dup2(passed[target], target)
        else:
            with contextlib.suppress(OSError):
                os.close(target)
    for fd in fds:
        if fd not in (0, 1, 2):
            os.close(fd)
    os.chdir(request["cwd"])
    os.environ.clear()
    os.environ.update(request["env"])
    time.tzset()
    sys.argv = ["pyibs", *request["argv"]]


def _supervise(conn: socket.socket, child: int) -> None:
    """In the supervisor: report ``child``'s id and end; end it if the client goes (its
    connection closed or broken: any error on it counts as gone)."""
    status = None
    try:
        conn.sendall(STATUS.pack(child))
        gone = None  # when the client went away
        while status is None:
            pid, waited = os.waitpid(child, os.WNOHANG)
            if pid:
                status = waited
            elif gone is None:
                ready, _, _ = select.select([conn], [], [], POLL)
                if ready and not conn.recv(1):
                    gone = time.monotonic()
                    os.kill(child, signal.SIGTERM)
            else:
                time.sleep(POLL)
                if time.monotonic() - gone > GRACE:
                    os.kill(child, signal.SIGKILL)
        conn.sendall(STATUS.pack(os.waitstatus_to_exitcode(status)))
    except OSError:  # the client is gone
        pass
    finally:
        if status is None:  # not reaped yet: the command ends with its supervisor
            with contextlib.suppress(OSError):
                os.kill(child, signal.SIGTERM)
                deadline = time.monotonic() + GRACE
                while not os.waitpid(child, os.WNOHANG)[0]:
                    if time.monotonic() > deadline:
                        os.kill(child, signal.SIGKILL)
                        os.waitpid(child, 0)
                        break
                    time.sleep(POLL)
        os._exit(0)


def _reap(supervisors: set[int], *, block: bool = False) -> None:
    for pid in list(supervisors):
        done, _ = os.waitpid(pid, 0 if block else os.WNOHANG)
        if done:
            supervisors.discard(pid)


def serve(path: str) -> None:
    """Import :data:`PRELOAD`, listen on ``path``, fork a supervisor per command.

    Returns only in a command's process (which then runs the command); the server itself
    exits when its standard input closes, after ending the processes it started."""
    import importlib

    for name in PRELOAD:
        importlib.import_module(name)
    # the preloaded objects out of the collector's sight: a child's collections and its
    # interpreter's end then touch (and copy) few of the pages it shares with the server
    # (0.1 s of CPU at a command's end, against 0.4 s without)
    gc.freeze()
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(path)
    server.listen(16)
    print("ready", flush=True)
    supervisors: set[int] = set()
    while True:
        ready, _, _ = select.select([server, sys.stdin], [], [], 1.0)
        _reap(supervisors)
        if sys.stdin in ready and not os.read(sys.stdin.fileno(), 1024):
            break
        if server not in ready:
            continue
        conn, _ = server.accept()
        conn.settimeout(10.0)  # a client that connects and stalls does not hold the server
        try:
            request, fds = _receive(conn)
        except Exception as exc:  # a client that failed: the next command still runs
            print(f"warm_cli: request refused: {exc!r}", file=sys.stderr, flush=True)
            conn.close()
            continue
        conn.settimeout(None)
        supervisor = os.fork()
        if supervisor == 0:
            server.close()
            child = os.fork()
            if child == 0:
                conn.close()
                _become(request, fds)
                return
            for fd in fds:
                os.close(fd)
            _supervise(conn, child)
        supervisors.add(supervisor)
        conn.close()
        for fd in fds:
            os.close(fd)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    os.killpg(0, signal.SIGTERM)  # the server's own group: every process it started
    _reap(supervisors, block=True)
    sys.exit(0)


def start(folder: Path) -> tuple[subprocess.Popen, Path]:
    """Start a server in its own session (it and every process it starts in one process
    group) and wait until it listens; returns it and its socket's path."""
    path = folder / "pyibs.sock"
    if len(os.fsencode(path)) > 100:  # a Unix socket's path holds at most 107 bytes
        path = Path(tempfile.mkdtemp(prefix="pyibs-warm-", dir="/tmp")) / "pyibs.sock"
    path.unlink(missing_ok=True)  # a socket left by a server that was killed
    log = folder / "warm_cli.log"
    with open(log, "w", encoding="utf-8") as err:
        proc = subprocess.Popen(
            [sys.executable, __file__, str(path)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=err,
            text=True,
            start_new_session=True,
        )
    proc.socket_path = path
    line = proc.stdout.readline()
    if line.strip() != "ready":
        stop(proc)
        raise RuntimeError(
            f"the warm pyibs server did not start: {log.read_text(encoding='utf-8')[-2000:]}"
        )
    return proc, path


def stop(proc: subprocess.Popen) -> None:
    """End the server (closing its standard input), and with it what it still runs."""
    proc.stdin.close()
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    proc.stdout.close()
    folder = proc.socket_path.parent
    if folder.name.startswith("pyibs-warm-"):
        shutil.rmtree(folder, ignore_errors=True)


#: The client, run as ``python -S`` (the standard library only: it starts in
#: milliseconds). Signals that arrive before the command's id are delivered after it.
CLIENT = f'''
import json, os, signal, socket, struct, sys
path = os.environ["{SOCKET_VARIABLE}"]
pending = []
for number in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
    signal.signal(number, lambda n, frame: pending.append(n))
fds = []
for fd in (0, 1, 2):
    try:
        os.fstat(fd)
        fds.append(fd)
    except OSError:
        pass
request = {{"argv": sys.argv[1:], "cwd": os.getcwd(), "env": dict(os.environ), "fds": fds}}
payload = json.dumps(request).encode()
conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
try:
    conn.connect(path)
except OSError as exc:
    sys.exit(f"pyibs (the docs test's warm command line): no server at {{path}}: {{exc}}")
socket.send_fds(conn, [struct.pack("{HEADER.format}", len(payload))], fds)
conn.sendall(payload)

def received():
    data = b""
    while len(data) < {STATUS.size}:
        chunk = conn.recv({STATUS.size} - len(data))
        if not chunk:
            sys.exit("pyibs (the docs test's warm command line): the command's supervisor "
                     "ended without its status")
        data += chunk
    return struct.unpack("{STATUS.format}", data)[0]

child = received()
for number in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
    signal.signal(number, lambda n, frame: os.kill(child, n))
for number in pending:
    os.kill(child, number)
status = received()
if status < 0:  # killed by a signal: so is this process
    try:
        signal.signal(-status, signal.SIG_DFL)
    except OSError:  # SIGKILL, SIGSTOP: no handler to reset
        pass
    os.kill(os.getpid(), -status)
sys.exit(status)
'''


if __name__ == "__main__":
    here = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != here]  # not tests/
    serve(sys.argv[1])
    from pyibs.cli import main

    sys.exit(main())
