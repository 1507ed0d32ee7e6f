"""Shared fixtures: the paper's rods as finite-element parts with Newmark IRFs, and the
suite's one quick demo."""

from __future__ import annotations

import contextlib
import io
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from pyibs.models import EN_AW_7075, Rod, bar

import tolerance
import warm_cli

DT = 1.0 / 102_400  # the paper's sampling interval, s


def hertz_pulse(n_total: int, n_pulse: int, peak: float = 100.0, start: int = 0) -> np.ndarray:
    """A smooth impact-like force: sin^1.5 half wave of ``n_pulse`` samples, N."""
    f = np.zeros(n_total)
    k = np.arange(n_pulse)
    f[start : start + n_pulse] = peak * np.sin(np.pi * (k + 0.5) / n_pulse) ** 1.5
    return f


@pytest.fixture(scope="session")
def rods():
    """The paper's S1 (300 mm) and S2 (600 mm) aluminium rods, lightly damped FE bars."""
    damping = (2.0, 2e-8)
    s1 = bar("S1", Rod(EN_AW_7075, 0.3), 12, rayleigh=damping)
    s2 = bar("S2", Rod(EN_AW_7075, 0.6), 24, rayleigh=damping)
    return s1, s2


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


# -------------------------------------------------------------------- the quick demo
#: The one run of ``pyibs demo --quick`` per pytest run (issue 25), with its figures:
#: ``tests/test_cli.py`` checks what it printed and wrote, ``tests/test_docs.py`` gives
#: its folder to the README's ``pyibs demo`` block, and ``tests/test_study.py`` reads
#: the quick study it ran (``StudyConfig.quick()``, ``LabConfig(duration=0.1)``). Seed
#: 3 is the study tests' former seed; test_cli ran seed 2 and the docs test seed 0
#: before, and none of their assertions depends on the seed (they check the report's
#: sections, the files and the records' consistency, not values).
QUICK_DEMO_SEED = 3
#: No ``--workers``: the quick demo's default, one process, as a user runs it (the pool's
#: records equal one process's: tests/test_execution.py; two workers cost ~6 s more CPU).
QUICK_DEMO_ARGS = ("demo", "--quick", "--seed", str(QUICK_DEMO_SEED))


@dataclass(frozen=True)
class QuickDemo:
    """What the shared quick demo made: exit status, stdout, output folder, the study."""

    status: int
    printed: str
    out: Path
    study: object


@pytest.fixture(scope="session")
def quick_demo(tmp_path_factory) -> QuickDemo:
    """``pyibs demo --quick --seed 3`` run once, in-process (slow: ~12 s)."""
    from pyibs.cli.main import invoke

    out = tmp_path_factory.mktemp("quick-demo") / "pyibs-demo"
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        run = invoke([*QUICK_DEMO_ARGS, "--out", str(out)])
    return QuickDemo(run.status, printed.getvalue(), out, run.study)


# ------------------------------------------------------------------ tolerance policy
# The one round-off policy of the suite lives in tests/tolerance.py; these hooks give
# every test its checker and print the headroom of the tightest sites after a run.
HEADROOM_FILE = Path(__file__).resolve().parent.parent / ".pytest_cache" / "headroom.json"


@pytest.fixture
def roundoff(request):
    """A :class:`tolerance.Roundoff` checker named after the test."""
    return tolerance.Roundoff(request.node.nodeid)


def pytest_terminal_summary(terminalreporter):
    if not tolerance.RECORDS:
        return
    HEADROOM_FILE.parent.mkdir(exist_ok=True)
    HEADROOM_FILE.write_text(json.dumps(tolerance.RECORDS))
    terminalreporter.write_line(tolerance.headroom_report())


def pytest_collection_modifyitems(config, items):
    """Every check judged by the round-off policy (the ``roundoff`` fixture) is
    round-off-sensitive; tests that assert exact counts or decisions from floats carry
    the marker themselves (``@pytest.mark.roundoff``). Tests on the shared quick demo
    are slow; others over 5 s carry ``@pytest.mark.slow`` themselves."""
    for item in items:
        names = getattr(item, "fixturenames", ())
        if "roundoff" in names:
            item.add_marker(pytest.mark.roundoff)
        if "quick_demo" in names:  # the shared quick demo runs for ~25 s first
            item.add_marker(pytest.mark.slow)


# ------------------------------------------------------------- the warm command line
@pytest.fixture(scope="session")
def warm_pyibs(tmp_path_factory):
    """``(server, socket path)`` of the suite's one warm command line (tests/warm_cli.py):
    the documentation test runs its ``pyibs`` commands through it, tests/test_warm_cli.py
    checks how it runs and ends them."""
    server, path = warm_cli.start(tmp_path_factory.mktemp("warm"))
    yield server, path
    warm_cli.stop(server)
    assert server.returncode == 0, f"the warm command line ended with {server.returncode}"
