"""The documentation test's warm command line (``tests/warm_cli.py``) runs and ends
commands as a real process would: statuses, streams, signals, a client that goes away."""

from __future__ import annotations

import os
import shlex
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

import warm_cli


@dataclass(frozen=True)
class Warm:
    server: subprocess.Popen
    socket: Path
    folder: Path

    def command(self, args: str, *, prefix: str = "") -> list[str]:
        client = self.folder / "client.py"
        python, client = shlex.quote(sys.executable), shlex.quote(str(client))
        return ["bash", "-c", f"{prefix}exec {python} -S {client} {args}"]

    def run(self, args: str, *, prefix: str = "") -> subprocess.CompletedProcess:
        return subprocess.run(self.command(args, prefix=prefix), capture_output=True,
                              text=True, env=self.env, cwd=self.folder, timeout=60)  # fmt: skip

    @property
    def env(self) -> dict:
        return dict(os.environ, MPLBACKEND="Agg", **{warm_cli.SOCKET_VARIABLE: str(self.socket)})

    def running(self) -> list[int]:
        """Processes of the server's group other than the server."""
        pids = []
        for entry in Path("/proc").iterdir():
            if entry.name.isdigit() and int(entry.name) != self.server.pid:
                try:
                    stat = (entry / "stat").read_text().rsplit(")", 1)[1].split()
                except OSError:
                    continue
                if int(stat[2]) == self.server.pid and stat[0] != "Z":
                    pids.append(int(entry.name))
        return pids


@pytest.fixture(scope="module")
def warm(tmp_path_factory, warm_pyibs):
    folder = tmp_path_factory.mktemp("warm_test")
    (folder / "client.py").write_text(warm_cli.CLIENT, encoding="utf-8")
    return Warm(*warm_pyibs, folder)


def test_status_and_streams_are_the_commands(warm):
    done = warm.run("--version")
    assert (done.returncode, done.stderr) == (0, "") and done.stdout.startswith("pyibs ")
    done = warm.run("no-such-command")
    assert done.returncode == 2 and "invalid choice" in done.stderr and done.stdout == ""
    done = warm.run("config --check missing.toml 2>&1")  # stderr into the passed stdout
    assert done.returncode == 1 and "missing.toml" in done.stdout and done.stderr == ""


def test_a_closed_stdin_and_a_bad_request_leave_the_server_serving(warm):
    # a client started with stdin closed is served (this only shows it does not break:
    # --version reads no stdin, so a socket passed as fd 0 would pass as well)
    assert warm.run("--version", prefix="exec 0<&-; ").returncode == 0
    with socket.socket(socket.AF_UNIX) as s:  # a client that connects and sends nothing
        s.connect(str(warm.socket))
    assert warm.run("--version").returncode == 0


def _started(warm: Warm) -> subprocess.Popen:
    """A long command (the quick demo: one process, some seconds), once its process runs."""
    command = warm.command(f"demo --quick --out {warm.folder / 'demo'}")
    proc = subprocess.Popen(command, env=warm.env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)  # fmt: skip
    deadline = time.monotonic() + 30
    while len(warm.running()) < 2 and time.monotonic() < deadline:  # supervisor, command
        time.sleep(0.02)
    assert len(warm.running()) >= 2
    return proc


def _settled(warm: Warm) -> list[int]:
    deadline = time.monotonic() + warm_cli.GRACE + 10
    while warm.running() and time.monotonic() < deadline:
        time.sleep(0.05)
    return warm.running()


def test_a_signal_reaches_the_command_and_its_death_the_client(warm):
    proc = _started(warm)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == -signal.SIGTERM
    assert _settled(warm) == []


def test_a_client_killed_at_a_timeout_takes_its_command_with_it(warm):
    proc = _started(warm)
    proc.kill()  # as subprocess.run does at its timeout: the client cannot forward it
    proc.wait(timeout=30)
    assert _settled(warm) == []


def test_a_command_killed_outright_kills_its_client_alike(warm):
    proc = _started(warm)
    running = warm.running()
    supervisors = {p for p in running if _parent(p) == warm.server.pid}
    (command,) = [p for p in running if _parent(p) in supervisors]  # the supervisor's child
    os.kill(command, signal.SIGKILL)  # as the out-of-memory killer would
    assert proc.wait(timeout=30) == -signal.SIGKILL
    assert _settled(warm) == []


def test_a_client_gone_before_it_heard_the_commands_id_takes_it_with_it(warm):
    import json
    import struct

    argv = ["demo", "--quick", "--out", str(warm.folder / "demo2")]
    request = {"argv": argv, "cwd": str(warm.folder), "env": warm.env, "fds": [1, 2]}
    payload = json.dumps(request).encode()
    with open(os.devnull, "w") as sink, socket.socket(socket.AF_UNIX) as s:
        s.connect(str(warm.socket))
        socket.send_fds(s, [struct.pack(warm_cli.HEADER.format, len(payload))],
                        [sink.fileno(), sink.fileno()])  # fmt: skip
        s.sendall(payload)
        deadline = time.monotonic() + 30
        while len(warm.running()) < 2 and time.monotonic() < deadline:
            time.sleep(0.02)
    assert _settled(warm) == []  # closed with the id unread: the supervisor ends the command


def _parent(pid: int) -> int:
    return int((Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[1])
