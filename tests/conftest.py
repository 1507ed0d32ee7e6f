"""Shared fixtures: the paper's rods as finite-element parts with Newmark IRFs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pyibs.models import EN_AW_7075, Rod, bar

import tolerance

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
