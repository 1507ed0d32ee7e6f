"""A warm ``pyibs`` for the documentation test: the command line imported once, each
command run in a fork of that process.

A ``pyibs`` command in its own process spends most of its CPU time importing: 1.4 s for
``pyibs.cli.main``, ``scipy.signal`` (which ``find_peaks`` and the filters need) and
matplotlib, against 0.1–1 s for the small exports the documents run. The documentation
test runs some fifteen such commands. Here one server process imports those modules once
and, for each command, forks a child that

- takes the caller's standard input, output and error (the file descriptors themselves,
  passed over a Unix socket: redirections, pipes and ``2>&1`` work as in a terminal),
- takes the caller's working directory and environment,
- runs :func:`pyibs.cli.main` with the caller's arguments, as the console script does
  (``sys.exit(main())``; an uncaught exception prints its traceback and exits 1),
- and reports its exit status, which the client exits with.

The child starts from the server's state, in which no command ever ran: the modules are
imported and nothing else happened (no cache filled, no option parsed), so one command
cannot leak into the next. What the fork does not test is the console script's own
start-up; ``tests/test_package.py`` runs that in a real process (and checks that it
imports none of the heavy modules the server preloads).

Used as a module by ``tests/test_docs.py`` (:func:`start` and :func:`client_script`);
run as a script it is the server: ``python tests/warm_cli.py SOCKET``.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import traceback
from pathlib import Path

#: The modules the server imports before it forks (what a command spends its start on).
PRELOAD = ("pyibs.cli.main", "pyibs.job", "pyibs.lab", "scipy.signal", "matplotlib.pyplot")
#: The environment variable naming the server's socket, for the client.
SOCKET_VARIABLE = "PYIBS_TEST_WARM_CLI"
_HEADER = struct.Struct("!I")
_STATUS = struct.Struct("!i")


def _read_exactly(conn: socket.socket, n: int) -> bytes:
    chunks = []
    while n:
        chunk = conn.recv(n)
        if not chunk:
            raise EOFError("the connection closed early")
        chunks.append(chunk)
        n -= len(chunk)
    return b"".join(chunks)


def _exit_status(code) -> int:
    """``sys.exit(code)``'s status, as the interpreter computes it."""
    if code is None:
        return 0
    if isinstance(code, int):
        return code
    print(code, file=sys.stderr)
    return 1


def _run_command(conn: socket.socket, request: dict, fds: list[int]) -> None:
    """The child: become the caller's process, run the command, report, exit."""
    signal.signal(signal.SIGCHLD, signal.SIG_DFL)  # the command's subprocesses are waited on
    for target, fd in zip((0, 1, 2), fds, strict=True):
        os.dup2(fd, target)
        os.close(fd)
    os.chdir(request["cwd"])
    os.environ.clear()
    os.environ.update(request["env"])
    conn.sendall(_STATUS.pack(os.getpid()))
    sys.argv = ["pyibs", *request["argv"]]
    from pyibs.cli import main

    try:
        status = _exit_status(main())
    except SystemExit as stop:
        status = _exit_status(stop.code)
    except BaseException:  # as the interpreter does with an uncaught exception
        traceback.print_exc()
        status = 1
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    conn.sendall(_STATUS.pack(status))
    os._exit(status & 0xFF)


def serve(path: str) -> None:
    """Import :data:`PRELOAD`, listen on ``path`` and fork one child per command."""
    import importlib

    for name in PRELOAD:
        importlib.import_module(name)
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # finished children are reaped by the kernel
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    server.bind(path)
    server.listen(16)
    print("ready", flush=True)
    while True:
        conn, _ = server.accept()
        header, fds, _, _ = socket.recv_fds(conn, _HEADER.size, 3)
        request = json.loads(_read_exactly(conn, _HEADER.unpack(header)[0]))
        if os.fork() == 0:
            server.close()
            _run_command(conn, request, fds)
        conn.close()
        for fd in fds:
            os.close(fd)


def start(folder: Path) -> tuple[subprocess.Popen, Path]:
    """Start a server in its own session (so that it and every child it forked can be ended
    together: ``os.killpg``) and wait until it listens; returns it and its socket."""
    path = folder / "pyibs.sock"
    if len(os.fsencode(path)) > 100:  # a Unix socket's path holds at most 107 bytes
        import tempfile

        path = Path(tempfile.mkdtemp(prefix="pyibs-warm-")) / "pyibs.sock"
    proc = subprocess.Popen(
        [sys.executable, __file__, str(path)],
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    line = proc.stdout.readline()
    if line.strip() != "ready":
        proc.kill()
        raise RuntimeError(f"the warm pyibs server did not start (it printed {line!r})")
    return proc, path


def stop(proc: subprocess.Popen) -> None:
    """End the server and any command it still runs (its own process group only)."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGTERM)
    proc.wait(timeout=30)
    proc.stdout.close()


#: The client, run as ``python -S`` (standard library only: it starts in milliseconds).
CLIENT = f'''
import json, os, signal, socket, struct, sys
conn = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
conn.connect(os.environ["{SOCKET_VARIABLE}"])
request = json.dumps({{"argv": sys.argv[1:], "cwd": os.getcwd(), "env": dict(os.environ)}})
payload = request.encode()
socket.send_fds(conn, [struct.pack("!I", len(payload))], [0, 1, 2])
conn.sendall(payload)

def read_status():
    data = b""
    while len(data) < 4:
        chunk = conn.recv(4 - len(data))
        if not chunk:
            print("pyibs (the test's warm server): the command ended without an exit status",
                  file=sys.stderr)
            sys.exit(1)
        data += chunk
    return struct.unpack("!i", data)[0]

child = read_status()
for number in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
    signal.signal(number, lambda n, frame: os.kill(child, n))
sys.exit(read_status())
'''


def client_script() -> str:
    """The text of the client (``tests/test_docs.py`` writes it beside its ``pyibs`` shim)."""
    return CLIENT


if __name__ == "__main__":
    serve(sys.argv[1])
