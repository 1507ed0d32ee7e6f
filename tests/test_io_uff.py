"""UFF 58 / 58b impact records (pyibs.io.uff), read and written through pyuff.

Files are written both by pyibs and directly by pyuff (as an analyser would), so the
reader is checked against records that pyibs's writer did not produce.
"""

import contextlib
import gc
import os
import re
import signal
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import pyuff

from pyibs import ImpactTest, io

from tolerance import decimal_unit, formula_bound

FS = 102_400.0  # the paper's sampling frequency, Hz
DT_6 = float(f"{1 / FS:.5e}")  # the increment as UFF stores it (6 significant digits)
#: one scaling (a unit conversion, 1 / increment) on each side of a comparison
CONVERSION = formula_bound(1, computations=2)


def twelve_digits(x):
    """``x`` as ASCII UFF 58 stores it: the nearest 12-significant-digit decimal (pyuff's
    writer, see pyibs.io.uff's docstring), read back as the nearest double."""
    return np.vectorize(lambda v: float(f"{v:.11e}"))(np.asarray(x, dtype=float))


def series(n_impacts=3, n=64, outputs=("S1:1", "S1:2"), input="S1:1", seed=3, **kw):
    rng = np.random.default_rng(seed)
    forces = rng.uniform(0.0, 100.0, (n_impacts, n))
    responses = rng.normal(0.0, 1e-3, (n_impacts, len(outputs), n))
    return ImpactTest(forces, responses, FS, outputs, input, kw.pop("quantity", "velocity"), **kw)


def pyuff_write(path, dsets):
    """Write data sets with pyuff directly, the way an analyser export would look."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ResourceWarning)  # pyuff leaves handles to the GC
        pyuff.UFF(str(path)).write_sets(dsets, mode="add")


def record(node, direction, data, *, spec, unit, binary=0, func_type=1, **extra):
    """One data set 58 as pyuff.prepare_58 builds it (Testlab-like: entity NONE)."""
    fields = dict(
        binary=binary,
        func_type=func_type,
        rsp_node=node,
        rsp_dir=direction,
        ref_node=1,
        ref_dir=3,
        data=np.asarray(data),
        x=np.arange(len(data)) / FS,
        abscissa_spacing=1,
        abscissa_spec_data_type=17,
        ordinate_spec_data_type=spec,
        orddenom_spec_data_type=0,
        ordinate_axis_units_lab=unit,
    )
    fields.update(extra)
    return pyuff.prepare_58(**fields)


def analyser_file(path, binary=0, n_impacts=3, n=50, seed=11, force_spec=13, force_unit="N"):
    """Force at node 1 +Z, velocities in mm/s at nodes 1 and 2 +Z; impacts in file order."""
    rng = np.random.default_rng(seed)
    truth_f = rng.uniform(0, 50, (n_impacts, n))
    truth_v = rng.normal(0, 2.0, (n_impacts, 2, n))  # mm/s
    dsets = []
    for i in range(n_impacts):
        dsets.append(
            record(1, 3, truth_f[i], spec=force_spec, unit=force_unit, binary=binary, id1="Hammer")
        )
        for k, node in enumerate((1, 2)):
            dsets.append(record(node, 3, truth_v[i, k], spec=11, unit="mm/s", binary=binary))
    pyuff_write(path, dsets)
    return truth_f, truth_v  # N, mm/s as written


def test_ascii_round_trip_to_twelve_digits(tmp_path, roundoff):
    test = series(units={"response": "mm/s"})
    path = io.write(test, tmp_path / "s1.uff")
    back = io.read(path)
    assert back.outputs == test.outputs and back.input == test.input
    assert back.quantity == "velocity" and back.units == {"force": "N", "response": "m/s"}
    assert back.fs == FS  # exact: the pyibs ID line 5 carries repr(fs)
    # each value is the nearest 12-significant-digit decimal, read back as the nearest
    # double; the mm/s → m/s conversion rounds once more
    # each value is its 12-digit decimal exactly (pyibs writes SI values)
    np.testing.assert_array_equal(back.forces, twelve_digits(test.forces))
    np.testing.assert_array_equal(back.responses, twelve_digits(test.responses))
    assert not np.array_equal(back.responses, test.responses)  # text, not bits


def test_binary_58b_round_trip_is_bit_exact(tmp_path):
    test = series(quantity="acceleration", outputs=("S2:1", "S2:2-RX"), input="S2:1")
    path = io.write(test, tmp_path / "s2.uff", binary=True)
    assert b"58b" in path.read_bytes()[:40]
    back = io.read(path)
    assert np.array_equal(back.forces, test.forces)
    assert np.array_equal(back.responses, test.responses)
    assert back.outputs == ("S2:1", "S2:2-RX") and back.quantity == "acceleration"


def test_records_carry_dof_units_and_grouping_as_documented(tmp_path):
    path = io.write(series(n_impacts=2), tmp_path / "s.uff")
    sets = pyuff.UFF(str(path)).read_sets()
    assert len(sets) == 2 * 3
    first = sets[0]
    assert (first["rsp_ent_name"], first["rsp_node"], first["rsp_dir"]) == ("S1", 1, 0)
    assert (first["ordinate_spec_data_type"], first["ordinate_axis_units_lab"]) == (13, "N")
    assert [s["load_case_id"] for s in sets] == [1, 1, 1, 2, 2, 2]
    assert [s["ordinate_spec_data_type"] for s in sets[:3]] == [13, 11, 11]
    assert all(s["func_type"] == 1 and s["ref_node"] == 1 for s in sets)
    assert sets[1]["abscissa_inc"] == DT_6


@pytest.mark.parametrize("binary", [0, 1], ids=["58", "58b"])
def test_reads_an_analyser_style_file_written_by_pyuff(tmp_path, binary, roundoff):
    path = tmp_path / "testlab.unv"
    truth_f, truth_v = analyser_file(path, binary=binary)
    test = io.read(path, rename={"1+Z": "S1:1", "2+Z": "S1:2"})
    assert test.input == "S1:1" and test.outputs == ("S1:1", "S1:2")
    assert test.n_impacts == 3 and test.quantity == "velocity"
    assert test.units == {"force": "N", "response": "mm/s"}  # display units of the file
    # the increment has 6 significant digits in the file; fs = 1 / increment
    assert test.fs == pytest.approx(FS, rel=decimal_unit(6) + CONVERSION) and test.fs != FS
    stored = (lambda x: x) if binary else twelve_digits  # 58b holds the doubles themselves
    np.testing.assert_array_equal(test.forces, stored(truth_f))
    # mm/s → m/s as the reader converts: the stored value times the unit's scale
    np.testing.assert_array_equal(test.responses, stored(truth_v) * 1e-3)
    assert io.read_uff(path, fs=FS).fs == FS
    # default labels: node and direction
    assert io.read(path).outputs == ("1+Z", "2+Z")


def test_force_selection_by_node_direction_name_or_callable(tmp_path, roundoff):
    path = tmp_path / "general.uff"
    # force record of general type, no unit: the file does not say it is a force
    truth_f, _ = analyser_file(path, force_spec=1, force_unit="NONE")
    with pytest.raises(ValueError, match="no record is a force with force=None"):
        io.read(path)
    for force in ((1, 3), "Hammer", lambda d: d["id1"] == "Hammer"):
        test = io.read_uff(path, force=force, impact_key="sequence")
        np.testing.assert_array_equal(test.forces, twelve_digits(truth_f))
        assert test.input == "1+Z" and test.n_impacts == 3


def test_series_with_two_force_dofs(tmp_path):
    a = series(input="S1:1", seed=1)
    b = series(input="S1:2", n_impacts=2, seed=2)
    path = io.write([a, b], tmp_path / "roving.uff", binary=True)
    tests = io.read_uff_series(path)
    assert [t.input for t in tests] == ["S1:1", "S1:2"] and tests[1].n_impacts == 2
    assert np.array_equal(tests[1].responses, b.responses)
    with pytest.raises(ValueError, match=r"holds 2 impact series .*'S1:1'.*'S1:2'.*input="):
        io.read(path)
    assert np.array_equal(io.read(path, input="S1:2").forces, b.forces)
    with pytest.raises(ValueError, match="input='S9:9' is not a force DOF"):
        io.read(path, input="S9:9")


def test_frf_record_is_refused_naming_the_data_set(tmp_path):
    path = tmp_path / "mixed.uff"
    analyser_file(path, n_impacts=1)
    frf = np.exp(1j * np.linspace(0, 3, 20))
    pyuff_write(
        path,
        [
            pyuff.prepare_58(
                func_type=4,
                rsp_node=2,
                rsp_dir=3,
                ref_node=1,
                ref_dir=3,
                data=frf,
                x=np.arange(20.0),
                id1="FRF 2/1",
                abscissa_spacing=1,
                abscissa_spec_data_type=18,
                ordinate_spec_data_type=12,
                orddenom_spec_data_type=13,
            )
        ],
    )
    with pytest.raises(ValueError, match=r"mixed\.uff.*data set #4 .*'FRF 2/1'.*function type 4"):
        io.read(path)


def test_uneven_abscissa_is_accepted_when_evenly_spaced(tmp_path, roundoff):
    path = tmp_path / "uneven.uff"
    n = 400
    x = np.arange(n) / FS
    f, v = np.hanning(n), np.sin(np.arange(n) / 9)
    pyuff_write(
        path,
        [
            record(1, 3, f, spec=13, unit="N", abscissa_spacing=0, x=x),
            record(2, 3, v, spec=8, unit="mm", abscissa_spacing=0, x=x),
        ],
    )
    test = io.read(path)
    assert test.quantity == "displacement"
    assert test.fs == pytest.approx(FS, rel=decimal_unit(6) + CONVERSION)
    np.testing.assert_array_equal(test.responses[0, 0], twelve_digits(v) * 1e-3)
    x_bad = x.copy()
    x_bad[200:] += 0.5 / FS
    pyuff_write(path, [record(3, 3, f, spec=13, unit="N", abscissa_spacing=0, x=x_bad)])
    with pytest.raises(ValueError, match=r"data set #3 .*not evenly spaced"):
        io.read(path)


@pytest.mark.parametrize(
    ("spec", "unit", "match"),
    [
        (11, "furlong/fortnight", "unknown ordinate unit 'furlong/fortnight'"),
        (12, "mm/s", "unit 'mm/s' is a velocity, the specific data type a acceleration"),
    ],
)
def test_unit_problems_name_the_data_set(tmp_path, spec, unit, match):
    path = tmp_path / "units.uff"
    pyuff_write(
        path,
        [
            record(1, 3, np.ones(8), spec=13, unit="N"),
            record(2, 3, np.ones(8), spec=spec, unit=unit),
        ],
    )
    with pytest.raises(ValueError, match=r"data set #2 .*" + match):
        io.read(path)


def test_quantity_from_keyword_when_the_file_does_not_say(tmp_path):
    path = tmp_path / "q.uff"
    pyuff_write(
        path,
        [
            record(1, 3, np.ones(8), spec=13, unit="N"),
            record(2, 3, np.ones(8), spec=1, unit="NONE"),
        ],
    )
    with pytest.raises(ValueError, match="does not say the response quantity; pass quantity="):
        io.read(path)
    assert io.read(path, quantity="acceleration").quantity == "acceleration"


def test_grouping_failures_are_explained(tmp_path):
    path = tmp_path / "g.uff"
    ones = np.ones(8)
    resp, frc = record(2, 3, ones, spec=11, unit="m/s"), record(1, 3, ones, spec=13, unit="N")
    pyuff_write(path, [resp, frc, frc])  # all load case 0 and version 0
    match = r"cannot group.*load_case: impact 0 has 2 force.*sequence: .*before any force"
    with pytest.raises(ValueError, match=match):
        io.read(path)
    with pytest.raises(ValueError, match="impact_key='run' must be one of"):
        io.read(path, impact_key="run")


def test_bad_files_and_labels(tmp_path):
    junk = tmp_path / "junk.uff"
    junk.write_text("this is not a universal file\n")
    with pytest.raises(ValueError, match=r"junk\.uff.*holds no UFF data set 58"):
        io.read(junk)
    with pytest.raises(ValueError, match="DOF label 'tip end' cannot be written to UFF"):
        io.write(series(outputs=("tip end", "S1:2")), tmp_path / "x.uff")
    with pytest.raises(ValueError, match="at least 2 samples"):
        io.write(series(n=1), tmp_path / "x.uff")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["junk.uff"]


def test_missing_pyuff_gives_an_install_hint(tmp_path, monkeypatch):
    path = io.write(series(), tmp_path / "s.uff")
    monkeypatch.setitem(sys.modules, "pyuff", None)
    with pytest.raises(ImportError, match=r'pip install "pyibs\[uff\]"'):
        io.read(path)


def test_series_of_one_input_split_by_outputs_and_quantity(tmp_path):
    # a laser sees one rod end per series: same hammer DOF, different outputs/quantity
    end1 = series(outputs=("S1:1",), seed=1)
    end2 = series(outputs=("S1:2",), n_impacts=2, seed=2, quantity="displacement")
    path = io.write([end1, end2], tmp_path / "laser.uff", binary=True)
    back = io.read_uff_series(path)
    assert [(t.outputs, t.quantity, t.n_impacts) for t in back] == [
        (("S1:1",), "velocity", 3),
        (("S1:2",), "displacement", 2),
    ]
    assert np.array_equal(back[1].responses, end2.responses)
    with pytest.raises(ValueError, match="holds 2 impact series"):
        io.read(path, input="S1:1")


# ------------------------------------------------------ files that cannot be half-read
def _delimiters(path):
    """Byte offsets just past each '    -1' line (the opening and closing of data sets)."""
    data = path.read_bytes()
    ends, k = [], data.find(b"    -1\n")
    while k >= 0:
        ends.append(k + 7)
        k = data.find(b"    -1\n", k + 1)
    return data, ends


def _write_both(path, who, binary):
    """4 impacts of a force and two responses: by pyibs, or by pyuff as an analyser."""
    if who == "pyibs":
        io.write(series(n_impacts=4), path, binary=binary)
    else:
        analyser_file(path, binary=int(binary), n_impacts=4)


@pytest.mark.parametrize("binary", [False, True])
@pytest.mark.parametrize("who", ["pyibs", "analyser"])
def test_truncated_file_is_refused_naming_the_cut(tmp_path, who, binary):
    """``head -c`` at every kind of place: inside a data set, inside the opening line of
    the next one, between two records of one impact, between two impacts. Data set k
    opens at delimiter 2k - 1 and closes at delimiter 2k; an impact is 3 data sets."""
    full = tmp_path / "full.uff"
    _write_both(full, who, binary)
    data, ends = _delimiters(full)
    assert len(ends) == 24 and io.read(full).n_impacts == 4
    cut = tmp_path / "cut.uff"
    inside = (ends[2 * 8 - 2] + ends[2 * 8 - 1]) // 2  # in the middle of data set #8
    cases = {
        inside: r"ends inside data set #8 \(it opens at line \d+ .*truncated; only the 7",
        ends[2 * 7 - 1] + 5: r"ends with text that is not a data set \(b'-'\) after data set #7",
        ends[2 * 8 - 1]: "ends after record 8 of the 12 pyibs wrote"  # force + 1 response
        if who == "pyibs"
        else r"impact 3 \(force data set #7\) has response DOFs \['1\+Z'\], impact 1 \(data "
        r"set #1\) has \['1\+Z', '2\+Z'\].*a channel is missing, or the file is truncated",
        ends[2 * 7 - 1]: "ends after record 7 of the 12 pyibs wrote"  # the force alone
        if who == "pyibs"
        else r"the last impact is incomplete \(a truncated file\?\).*impact 3 has a force "
        r"record and no response record \(it ends the file\)",
        ends[2 * 6 - 1]: "ends after record 6 of the 12 pyibs wrote" if who == "pyibs" else None,
    }
    for at, match in cases.items():
        cut.write_bytes(data[:at])
        if match is None:  # between impacts of a foreign file: the complete impacts
            assert io.read(cut).n_impacts == 2  # (listed per file in a job's results)
            continue
        with pytest.raises(ValueError, match=match) as err:
            io.read(cut)
        assert "cut.uff" in str(err.value)


def test_data_set_shorter_than_its_header_says(tmp_path):
    path = tmp_path / "short.uff"
    analyser_file(path, n=64)  # ASCII 58: 4 values a line, data from line 14 of a set
    lines = path.read_bytes().splitlines(keepends=True)
    del lines[13]  # the first data line of data set #1
    path.write_bytes(b"".join(lines))
    with pytest.raises(ValueError, match=r"data set #1 .* holds 60 samples, its header announc"):
        io.read(path)


def test_impact_missing_a_channel_is_an_error_not_a_series(tmp_path):
    """Impact 2 lacks node 2 (in the middle of the file): overlapping channel sets at one
    force DOF are an error; disjoint ones are separate series (a moved sensor)."""
    ones = np.ones(16)
    frc, r1 = record(1, 3, ones, spec=13, unit="N"), record(1, 3, ones, spec=11, unit="m/s")
    r2 = record(2, 3, ones, spec=11, unit="m/s")
    path = tmp_path / "gap.uff"
    pyuff_write(path, [frc, r1, r2, frc, r1, frc, r1, r2])
    with pytest.raises(ValueError, match=r"impact 2 \(force data set #4\) has response DOFs"):
        io.read_uff_series(path)


class _InterruptAt:
    """A trace function that sends SIGINT, as Ctrl-C does, at the ``at``-th line event in
    pyuff's code, or only counts (``at`` None).

    The point is chosen, not timed: the same read is interrupted at the same place on an
    idle and on a loaded machine. The signal goes through the process's SIGINT handler
    like a real Ctrl-C (held back where the reader defers interrupts).
    """

    def __init__(self, at: int | None = None):
        self.at, self.seen, self.where = at, 0, None
        self.first: dict[str, int] = {}  # each line pyuff ran → its first event

    def __call__(self, frame, event, arg):
        if not str(frame.f_globals.get("__name__", "")).startswith("pyuff"):
            return None
        return self._line

    def _line(self, frame, event, arg):
        if event == "line":
            self.seen += 1
            here = f"{frame.f_code.co_name}:{frame.f_lineno}"
            self.first.setdefault(here, self.seen)
            if self.seen == self.at:
                self.where = f"{frame.f_code.co_name}:{frame.f_lineno}"
                signal.raise_signal(signal.SIGINT)
        return self._line


def _open_handles(path) -> list[str]:
    fds = Path("/proc/self/fd")
    out = []
    for fd in fds.iterdir():
        with contextlib.suppress(OSError):
            if os.readlink(fd) == str(path):
                out.append(fd.name)
    return out


def _pyuff_lines_after_open() -> set[int]:
    """Source lines of pyuff right after each of its ``open(...)`` calls: the window
    where an interrupt used to leave the file open."""
    import inspect

    import pyuff.pyuff as module

    lines, start = inspect.getsourcelines(module)
    return {start + k + 1 for k, text in enumerate(lines) if re.search(r"fh = open\(", text)}


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="lists open files in /proc")
def test_ctrl_c_anywhere_in_pyuff_is_an_interrupt_and_leaves_no_file_open(tmp_path):
    """pyuff's bare ``except:`` turns a KeyboardInterrupt into ``Exception`` (and its scan
    of the data set types drops it: the data set would vanish), and an interrupt between
    its ``open`` and its ``try`` left the file to the garbage collector. Interrupted at
    every line pyuff runs for a small file (each at its first run, the line after each
    ``open`` included), the reader raises KeyboardInterrupt, never "cannot read", and no
    handle stays open."""
    path = tmp_path / "small.uff"
    analyser_file(path, n_impacts=1, n=16)
    count = _InterruptAt()
    sys.settrace(count)
    try:
        io.read(path)
    finally:
        sys.settrace(None)
    assert len(count.first) > 50  # pyuff ran; each line it ran is a chosen point
    places = set()
    old_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        for at in sorted(count.first.values()):
            tracer = _InterruptAt(at)
            sys.settrace(tracer)
            try:
                io.read(path)
            except KeyboardInterrupt:
                sys.settrace(None)
                left = _open_handles(path)
                assert not left, f"file left open after an interrupt at {tracer.where}"
            else:
                raise AssertionError(f"the interrupt at {tracer.where} was lost")
            finally:
                sys.settrace(None)
            places.add(tracer.where)
    finally:
        signal.signal(signal.SIGINT, old_int)
    gc.collect()  # a handle left to the collector would warn here (warnings are errors)
    hit = {int(w.rsplit(":", 1)[1]) for w in places if w.startswith("_read_set:")}
    assert hit & _pyuff_lines_after_open(), "the old leak's window was never interrupted"
