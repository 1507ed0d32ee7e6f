"""The committed calibration scenario set (issue 20): drawn like the development set,
disjoint from it and from the holdout set, and frozen (its hash)."""

from __future__ import annotations

import pytest

from pyibs.lab import generate, scenario_set, set_hash
from pyibs.lab.scenarios import MENUS

# set_hash("calibration") of the file as committed (src/pyibs/lab/calibration_set.toml)
CALIBRATION_HASH = "e81cd6ad762247eb"


def test_calibration_set_is_the_committed_draw_and_its_hash_is_stable():
    cal = scenario_set("calibration")
    assert len(cal) == 24
    assert cal == generate("calibration", 24, seed=3003)
    assert set_hash("calibration") == CALIBRATION_HASH


@pytest.mark.parametrize("other", ["development", "holdout"])
def test_calibration_set_is_disjoint(other):
    cal, them = scenario_set("calibration"), scenario_set(other)
    assert not {s.name for s in cal} & {s.name for s in them}
    assert not {s.seed for s in cal} & {s.seed for s in them}
    lo, hi = MENUS["calibration"]["seeds"]
    assert all(lo <= s.seed < hi for s in cal)


def test_calibration_set_is_drawn_like_the_development_set():
    dev, cal = MENUS["development"], MENUS["calibration"]
    assert {k: x for k, x in dev.items() if k != "seeds"} == {
        k: x for k, x in cal.items() if k != "seeds"
    }
    assert {s.material for s in scenario_set("calibration")} == set(dev["materials"])
