"""Every public function that takes ``**kwargs`` refuses a keyword it does not use
(issue 26, item 3), with a TypeError that names the function and the keyword.

The walk imports every public module of pyibs and finds every public function, class
and method with a ``**kwargs`` parameter, wherever it is defined. :data:`CALLS` holds
one call with valid arguments for each: a new ``**kwargs`` function fails
:func:`test_every_kwargs_function_has_a_call` until its call is added here
(python-control's ``kwargs_test.py`` keeps the same kind of table).
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
from types import SimpleNamespace

import numpy as np
import pytest

import pyibs
import study_records
from pyibs import io as pio
from pyibs import plotting
from pyibs import uncertainty as u
from pyibs.io import read_headers
from pyibs.study import StudyConfig, StudyResult
from pyibs.study.tables import first, pick
from recipe_files import series

#: The keyword no function takes.
BOGUS = "not_a_keyword"
SYM = {n: {f"{n}:1": f"{n}:2", f"{n}:2": f"{n}:1"} for n in ("S1", "S2")}
PAIRS = [("S1:2", "S2:1")]


# ----------------------------------------------------------------------------- walk
def _public_modules():
    yield pyibs
    for info in pkgutil.walk_packages(pyibs.__path__, "pyibs."):
        parts = info.name.split(".")
        if any(p.startswith("_") for p in parts):
            continue
        yield importlib.import_module(info.name)


def _ours(obj) -> bool:
    module = getattr(obj, "__module__", None) or ""
    return module == "pyibs" or module.startswith("pyibs.")


def _takes_kwargs(fn) -> bool:
    params = inspect.signature(fn).parameters.values()
    return any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params)


def _methods(cls):
    """The public methods (and constructor) of ``cls`` and of its pyibs bases."""
    for klass in cls.__mro__:
        if not _ours(klass):
            continue
        for name, raw in vars(klass).items():
            if name.startswith("_") and name not in ("__init__", "__new__", "__call__"):
                continue
            fn = raw.__func__ if isinstance(raw, (classmethod, staticmethod)) else raw
            if inspect.isfunction(fn):
                yield fn


def kwargs_functions() -> dict[str, object]:
    """``"module:qualname"`` → every public pyibs function or method with ``**kwargs``."""
    found = {}
    for module in _public_modules():
        for name in dir(module):
            if name.startswith("_"):
                continue
            obj = getattr(module, name)
            if not _ours(obj):
                continue
            if inspect.isclass(obj):
                candidates = list(_methods(obj))
            elif inspect.isfunction(obj):
                candidates = [obj]
            else:
                continue
            for fn in candidates:
                if "<locals>" not in fn.__qualname__ and _takes_kwargs(fn):
                    found[f"{fn.__module__}:{fn.__qualname__}"] = fn
    return found


# ---------------------------------------------------------------------------- calls
@pytest.fixture(scope="module")
def t(tmp_path_factory):
    """Small valid arguments: a series, an IRF, files, a prediction, study records."""
    folder = tmp_path_factory.mktemp("kwargs")
    parts = {}
    for seed, (name, period) in enumerate((("S1", 20), ("S2", 40), ("S0", 60))):
        f, y = series(name, period, seed)
        parts[name] = pyibs.ImpactTest(
            f, y, 20480.0, (f"{name}:1", f"{name}:2"), f"{name}:1", "velocity"
        )
    tests = {p: parts[p] for p in ("S1", "S2")}
    load = {"S1:1": parts["S0"]}
    pred = pyibs.predict(tests, PAIRS, load, recipe="paper", symmetry=SYM, duration=0.002)
    irf = pyibs.ImpulseResponse(np.zeros((1, 1, 4)), 1e-4, ("A:1",), ("A:1",), "velocity")
    csv = pio.write(parts["S1"], folder / "s1.csv")
    record = study_records.record(material="pom", tip="steel", quantity="velocity", delay=1)
    return SimpleNamespace(
        folder=folder,
        test=parts["S1"],
        tests=tests,
        load=load,
        pred=pred,
        irf=irf,
        csv=csv,
        study=StudyResult(StudyConfig(), (), {}, {}),
        records=[record],
        spread=dict(symmetry=SYM, duration=0.002),
    )


#: ``"module:qualname"`` → a call with valid arguments (and a keyword the function
#: takes, where it takes some), ``**kw`` added.
CALLS = {
    "pyibs.io:read": lambda t, **kw: pio.read(t.csv, quantity="velocity", **kw),
    "pyibs.io:write": lambda t, **kw: pio.write(t.test, t.folder / "w.uff", binary=True, **kw),
    "pyibs.io.headers:read_headers": lambda t, **kw: read_headers(t.csv, force="S1:1 force", **kw),
    "pyibs.plotting:grid": lambda t, **kw: plotting.grid(1, 2, sharey=True, **kw),
    "pyibs.signals:ImpulseResponse.replace": lambda t, **kw: t.irf.replace(delay=0, **kw),
    "pyibs.signals:ImpactTest.replace": lambda t, **kw: t.test.replace(fs=10240.0, **kw),
    "pyibs.study.cases:StudyResult.find": lambda t, **kw: t.study.find(material="pom", **kw),
    "pyibs.study.tables:pick": lambda t, **kw: pick(t.records, material="pom", **kw),
    "pyibs.study.tables:first": lambda t, **kw: first(t.records, tip="steel", **kw),
    "pyibs.uncertainty:band": lambda t, **kw: u.band(
        t.pred, t.tests, PAIRS, t.load, method="choices", **t.spread, **kw
    ),
    "pyibs.uncertainty:choices_band": lambda t, **kw: u.choices_band(
        t.pred, t.tests, PAIRS, t.load, "S1:1", **t.spread, **kw
    ),
    "pyibs._spread:admissible_settings": lambda t, **kw: u.admissible_settings(
        t.pred, t.tests, PAIRS, **t.spread, **kw
    ),
    "pyibs._spread:choice_curves": lambda t, **kw: u.choice_curves(
        t.pred, t.tests, PAIRS, t.load, "S1:1", **t.spread, **kw
    ),
}
#: Calls that predict again (the choices, the resamples): made with the bogus keyword
#: only, which is refused before any work; tests/test_uncertainty.py makes them whole.
PREDICTING = {name for name in CALLS if "uncertainty" in name or "_spread" in name}


def test_every_kwargs_function_has_a_call():
    assert sorted(kwargs_functions()) == sorted(CALLS)


@pytest.mark.parametrize("name", sorted(CALLS))
def test_an_unknown_keyword_is_refused_by_name(name, t):
    function = name.partition(":")[2]
    message = rf"^{re.escape(function)}\(\) got an unexpected keyword argument '{BOGUS}' \("
    with pytest.raises(TypeError, match=message):
        CALLS[name](t, **{BOGUS: 1})


@pytest.mark.parametrize("name", sorted(set(CALLS) - PREDICTING))
def test_the_calls_are_valid(name, t):
    CALLS[name](t)


def test_the_message_lists_what_is_taken(t):
    with pytest.raises(TypeError, match=r"'duraton' \(it takes symmetry, duration, n_steps\)"):
        u.band(t.pred, t.tests, PAIRS, t.load, method="bootstrap", duraton=0.004)
    with pytest.raises(TypeError, match=r"arguments 'a', 'b' \(read_csv takes force, quantity\)"):
        pio.read(t.csv, a=1, b=2)
    with pytest.raises(TypeError, match=r"'squeeze' \(it takes sharex, sharey, width_ratios"):
        plotting.grid(1, 1, squeeze=True)
