"""The documentation runs: every fenced block of README.md and docs/tutorial.md, as written.

Each documented file is a script: its blocks run in order, in one temporary working
directory per file (so the tutorial's ``data/`` export is there for its later blocks),
one test per block, named ``FILE:LINE`` (the line of the opening fence).

- ``bash`` blocks run with ``bash -e -o pipefail -c BLOCK``, and ``>``, ``&&``, ``\\``
  continuations work as in a terminal. ``pyibs`` there is a warm command line
  (``tests/warm_cli.py``): each command runs ``sys.exit(main())`` with its arguments,
  standard streams, working directory and environment in a fork of one process that
  imported the command line once (1.5 s of imports avoided per command, 12 commands; the
  file's CPU 40.3 → 33.5 s, its quick demo included);
  the installed console script's own start-up is run by ``tests/test_package.py``.
- ``python`` blocks run with this interpreter, ``python -W error -c BLOCK``.
- ``toml`` blocks are parsed; the tutorial's job must agree with the ``job.toml`` its
  export wrote (every key it shows, with the value shown; floats as rounded there).
- ``text`` blocks (diagrams) are not code. Any other language fails: every block is
  classified on purpose.

**The marker.** A ``bash`` block whose first line is the comment
``# not run by the docs test: REASON[, REASON...]`` is not run — the comment is part of
the block, so a reader of the rendered page sees it. REASON is one of ``install``,
``test``, ``format``, ``benchmark``, and every command of a marked block must be one of
those (``pip install``, ``pytest`` / ``.ci/run``, ``ruff``, ``python benchmarks/...``):
the marker cannot hide any other command.

**Substitutions** (:data:`SUBSTITUTIONS`), the only changes made to a block before it
runs: a bare ``pyibs demo`` gets the output folder of the suite's one quick demo
(``tests/conftest.py``: ``pyibs demo --quick --seed 3``, run once per pytest
run, in-process, and checked by ``tests/test_cli.py``; the full study takes 53 s on an
idle 2-core machine, minutes under load); the README's ``pyibs run ... --bootstrap 200``
runs 5 resamples, and its warning that 5 are too few for a 90 % band is checked.
Everything else, export sizes included, runs as written: the documents use small
exports.

**Checks** (:data:`CHECKS`) after some blocks look at what the block wrote; the
tutorial's ``identify`` / ``couple`` block must reproduce the job's ``irf_S1.npz``,
``irf_S2.npz`` and ``coupled.npz`` bit for bit: the commands and the job call the same
functions (:mod:`pyibs.job`: ``read_records``, ``preprocess_test``, ``identify``;
:func:`pyibs.couple`) on the same files with the same settings, so any difference at
all is a real difference of settings, not round-off.
"""

from __future__ import annotations

import os
import re
import shlex
import signal
import stat
import subprocess
import sys
import traceback
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

from pyibs import io as pio

import warm_cli

ROOT = Path(__file__).resolve().parents[1]
DOCUMENTS = ("README.md", "docs/tutorial.md")
LANGUAGES = ("bash", "python", "toml", "text")
TIMEOUT = 300  # s per block

MARKER = re.compile(r"^# not run by the docs test: (?P<reasons>.+)$")
#: What a marked block may hold, by reason: each command (``&&``-separated) must match.
SKIPPABLE = {
    "install": re.compile(r"^(python -m )?pip install\b"),
    "test": re.compile(r"^(python -m pytest|pytest|bash \.ci/run)\b"),
    "format": re.compile(r"^ruff (format|check)\b"),
    "benchmark": re.compile(r"^python benchmarks/\w+\.py\b"),
}
#: The environment variable naming the folder of the suite's one quick demo.
SHARED_DEMO = "PYIBS_TEST_QUICK_DEMO"
#: (pattern, replacement, why): the only edits made to a block before it runs.
SUBSTITUTIONS = (
    (
        re.compile(r"^(\s*)pyibs demo(?=\s*(#|$))", re.MULTILINE),
        rf'\1mkdir -p pyibs-demo && cp -R "${SHARED_DEMO}"/. pyibs-demo/',
        "the full demo is the paper's whole study (53 s idle: benchmarks/RESULTS.md); the "
        "block gets the output of the suite's one quick demo (tests/conftest.py: pyibs demo "
        "--quick --seed 3, the same code on a reduced grid, run once per pytest "
        "run and checked by tests/test_cli.py)",
    ),
    (
        re.compile(r"^(pyibs run \S+ --bootstrap) 200\b", re.MULTILINE),
        r"\1 5 2>> bootstrap-stderr.txt",
        "200 resamples (the count a 90 % band needs) take minutes; 5 run the same code, and "
        "the warning that they are too few is checked",
    ),
)


@dataclass
class Block:
    document: str
    line: int  # of the opening fence, 1-based
    language: str
    code: str

    @property
    def id(self) -> str:
        return f"{self.document}:{self.line}"

    @property
    def skip_reasons(self) -> tuple[str, ...]:
        first = self.code.splitlines()[0] if self.code.strip() else ""
        m = MARKER.match(first.strip())
        return tuple(r.strip() for r in m["reasons"].split(",")) if m else ()


def blocks(document: str) -> list[Block]:
    """The fenced blocks of ``document`` (relative to the repository root)."""
    lines = (ROOT / document).read_text(encoding="utf-8").splitlines()
    found, k = [], 0
    while k < len(lines):
        m = re.match(r"^```(\S*)", lines[k])
        if not m:
            k += 1
            continue
        start, body = k, []
        k += 1
        while k < len(lines) and not lines[k].startswith("```"):
            body.append(lines[k])
            k += 1
        if k == len(lines):
            raise ValueError(f"{document}:{start + 1}: fence never closed")
        found.append(Block(document, start + 1, m[1], "\n".join(body) + "\n"))
        k += 1
    return found


ALL = [b for d in DOCUMENTS for b in blocks(d)]


def substituted(code: str) -> str:
    for pattern, replacement, _ in SUBSTITUTIONS:
        code = pattern.sub(replacement, code)
    return code


# --------------------------------------------------------------------------- checks
def _irf_equal(ours: Path, job: Path) -> None:
    a, b = pio.read(ours), pio.read(job)
    assert (a.outputs, a.inputs, a.quantity, a.delay) == (b.outputs, b.inputs, b.quantity, b.delay)
    assert a.dt == b.dt
    np.testing.assert_array_equal(a.data, b.data)


def _halves_match_the_job(cwd: Path) -> None:
    res = cwd / "data" / "results-velocity"
    for rod in ("S1", "S2"):
        _irf_equal(cwd / f"irf_{rod}.npz", res / f"irf_{rod}.npz")
    a, b = pio.read(cwd / "coupled.npz"), pio.read(res / "coupled.npz")
    assert a.labels == b.labels and a.dt == b.dt
    assert (a.stable, a.shifted, a.n_steps) == (b.stable, b.shifted, b.n_steps)
    for dof in b.labels:
        np.testing.assert_array_equal(a.response(dof), b.response(dof), err_msg=dof)
    np.testing.assert_array_equal(a.interface_forces, b.interface_forces)


def _warned_of_few_resamples(cwd: Path) -> None:
    _exists("job.toml", "quickstart/results-velocity/report.md")(cwd)
    err = (cwd / "bootstrap-stderr.txt").read_text(encoding="utf-8")
    assert "--bootstrap 5 gives 5 resamples: too few for a 90% percentile band" in err, err


def _exists(*names: str):
    def check(cwd: Path) -> None:
        for name in names:
            assert (cwd / name).exists(), f"{name} was not written"

    return check


#: (document, pattern a block of it matches, check on the working directory afterwards);
#: each pattern matches exactly one block (test_every_check_and_substitution_has_its_block).
CHECKS = (
    ("README.md", r"^pyibs demo", _exists("pyibs-demo/report.md", "pyibs-demo/results.json")),
    ("README.md", r"^pyibs run quickstart/job.toml --bootstrap", _warned_of_few_resamples),
    ("docs/tutorial.md", r"^pyibs lab export", _exists("data/job.toml", "data/S1_velocity_2.uff")),
    ("docs/tutorial.md", r"^pyibs plot data/results-velocity/coupled.npz",
     _exists("data/results-velocity/coupled.png")),
    ("docs/tutorial.md", r"^pyibs identify data/S1", _halves_match_the_job),
)  # fmt: skip


def _checks_for(block: Block):
    return [
        c for d, p, c in CHECKS if d == block.document and re.search(p, block.code, re.MULTILINE)
    ]


# ----------------------------------------------------------------------- the runner
def _toml_agrees(shown, actual, where: str) -> None:
    """Every key of ``shown`` is in ``actual`` with the value shown (floats rounded)."""
    if isinstance(shown, dict):
        assert isinstance(actual, dict), where
        where = f"{where}." if where else ""
        for key, value in shown.items():
            assert key in actual, f"{where}{key}: not in the exported job.toml"
            _toml_agrees(value, actual[key], f"{where}{key}")
    elif isinstance(shown, list) and shown and isinstance(shown[0], dict):
        assert isinstance(actual, list) and len(actual) == len(shown), where
        for k, (s, a) in enumerate(zip(shown, actual, strict=True)):
            _toml_agrees(s, a, f"{where}[{k}]")
    elif isinstance(shown, float):
        digits = len(repr(shown).lower().split("e")[0].replace(".", "").lstrip("0-"))
        assert shown == float(f"{actual:.{digits}g}"), f"{where}: {shown} ≠ {actual}"
    else:
        assert shown == actual, f"{where}: {shown!r} ≠ {actual!r}"


@dataclass
class Session:
    """One document's blocks, run in order in ``cwd``; results kept by block index."""

    document: str
    cwd: Path
    env: dict
    shared_demo: Callable[[], Path]  # the quick demo's folder (run when first asked)
    done: dict = field(default_factory=dict)  # index -> None (ok) or failure text

    def run_until(self, index: int) -> None:
        for k, block in enumerate(blocks(self.document)[: index + 1]):
            if k not in self.done:
                try:
                    self.done[k] = self._run(block)
                except Exception:  # a check or the TOML comparison: reported by the block
                    self.done[k] = traceback.format_exc(limit=-3)

    def _run(self, block: Block) -> str | None:
        if block.language == "text" or block.skip_reasons:
            return None
        code = substituted(block.code)
        env = self.env
        if SHARED_DEMO in code:
            env = {**env, SHARED_DEMO: str(self.shared_demo())}
        if block.language == "toml":
            shown = tomllib.loads(code)
            exported = self.cwd / "data" / "job.toml"
            if exported.exists():
                actual = tomllib.loads(exported.read_text(encoding="utf-8"))
                _toml_agrees(shown, actual, "")  # AssertionError names the key
            return None
        if block.language == "bash":
            cmd = ["bash", "-e", "-o", "pipefail", "-c", code]
        else:
            cmd = [sys.executable, "-W", "error", "-c", code]
        # in a process group of its own: at the timeout every command of the block ends
        # (a warm pyibs's client among them, and with it the command it runs)
        pipe = subprocess.PIPE
        proc = subprocess.Popen(cmd, cwd=self.cwd, env=env, stdout=pipe, stderr=pipe,
                                text=True, start_new_session=True)  # fmt: skip
        try:
            out, err = proc.communicate(timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, err = proc.communicate()
            return f"timed out after {TIMEOUT} s\n--- block (as run) ---\n{code}"
        if proc.returncode != 0:
            return (
                f"exit status {proc.returncode}\n--- block (as run) ---\n{code}"
                f"--- stdout ---\n{out[-3000:]}\n--- stderr ---\n{err[-3000:]}"
            )
        for check in _checks_for(block):
            check(self.cwd)
        return None


def _bin_folder(tmp: Path) -> Path:
    """A folder holding ``pyibs`` (the warm command line's client) and ``python`` (this
    interpreter)."""
    client = tmp / "warm_cli_client.py"
    client.write_text(warm_cli.CLIENT, encoding="utf-8")
    scripts = {"pyibs": f"-S {shlex.quote(str(client))} ", "python": ""}
    for name, args in scripts.items():
        shim = tmp / name
        shim.write_text(
            f'#!/bin/sh\nexec {shlex.quote(sys.executable)} {args}"$@"\n', encoding="utf-8"
        )
        shim.chmod(shim.stat().st_mode | stat.S_IXUSR)
    return tmp


@pytest.fixture(scope="module")
def sessions(tmp_path_factory, request, warm_pyibs):
    bin_dir = _bin_folder(tmp_path_factory.mktemp("bin"))
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PATH"] = f"{bin_dir}{os.pathsep}{env.get('PATH', '')}"
    env[warm_cli.SOCKET_VARIABLE] = str(warm_pyibs[1])

    def shared_demo() -> Path:
        demo = request.getfixturevalue("quick_demo")
        assert demo.status == 0, "the suite's quick demo failed (tests/test_cli.py says how)"
        return demo.out

    return {
        d: Session(d, tmp_path_factory.mktemp(Path(d).stem), env, shared_demo) for d in DOCUMENTS
    }


@pytest.mark.slow  # the documents' blocks run as scripts, in order (several over 5 s)
@pytest.mark.parametrize("block", ALL, ids=[b.id for b in ALL])
def test_block_runs_as_written(block, sessions):
    session = sessions[block.document]
    index = next(k for k, b in enumerate(blocks(block.document)) if b.line == block.line)
    session.run_until(index)
    failure = session.done[index]
    if failure is not None:
        earlier = [blocks(block.document)[k].id for k in range(index) if session.done[k]]
        cause = f" (earlier blocks failed too: {', '.join(earlier)})" if earlier else ""
        pytest.fail(f"{block.id}{cause}: {failure}", pytrace=False)
    if block.skip_reasons:
        pytest.skip(f"{block.id}: marked 'not run by the docs test: "
                    f"{', '.join(block.skip_reasons)}'")  # fmt: skip


# --------------------------------------------------------------- the rules themselves
@pytest.mark.parametrize("block", ALL, ids=[b.id for b in ALL])
def test_block_is_classified(block):
    assert block.language in LANGUAGES, f"{block.id}: fence language {block.language!r}"
    reasons = block.skip_reasons
    if not reasons:
        assert "not run by the docs test" not in block.code, f"{block.id}: marker not first"
        return
    assert block.language == "bash", f"{block.id}: only shell blocks may be marked"
    assert set(reasons) <= set(SKIPPABLE), f"{block.id}: reasons {reasons}"
    for line in block.code.splitlines()[1:]:
        command = line.split("#", 1)[0].strip()
        for part in filter(None, (p.strip() for p in command.split("&&"))):
            assert any(SKIPPABLE[r].match(part) for r in reasons), (
                f"{block.id}: {part!r} is not an {'/'.join(reasons)} command"
            )


def test_every_check_and_substitution_has_its_block():
    for document, pattern, _ in CHECKS:
        hits = [b.id for b in blocks(document) if re.search(pattern, b.code, re.MULTILINE)]
        assert len(hits) == 1, f"check {pattern!r} matches {hits}"
    for pattern, _, _ in SUBSTITUTIONS:
        assert any(pattern.search(b.code) for b in ALL if not b.skip_reasons), pattern.pattern
