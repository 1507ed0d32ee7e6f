"""CSV files (pyibs.io.csvfile): the documented header convention, round trips, errors."""

import csv

import numpy as np
import pytest

from pyibs import Coupled, ImpactTest, ImpulseResponse, io

from tolerance import formula_bound

FS = 51_200.0


def series(n_impacts=2, n=40, seed=5):
    rng = np.random.default_rng(seed)
    return ImpactTest(
        rng.uniform(0, 80, (n_impacts, n)),
        rng.normal(0, 1e-3, (n_impacts, 2, n)),
        FS,
        ("S1:1", "S1:2"),
        "S1:1",
        "velocity",
    )


def irf(delay, seed=6):
    rng = np.random.default_rng(seed)
    data = rng.normal(size=(2, 3, 30))
    if delay == 0:
        data[:, :, 0] = 0.5
    return ImpulseResponse(
        data, 1 / FS, ("A:1", "A:2"), ("A:1", "A:2", "A:3"), "acceleration", delay
    )


def coupled(seed=8):
    rng = np.random.default_rng(seed)
    n = 25
    return Coupled(
        {lab: rng.normal(size=n) for lab in ("S1:1", "S1:2", "S2:1")},
        rng.normal(size=(2, n)),
        rng.normal(size=(2, n)),
        1 / FS,
        "displacement",
        1,
        (("S1:2", "S2:1"), ("S2:1", None)),
        True,
        False,
        17,
        "stepping",
        1,
    )


def test_impact_test_header_follows_the_convention_and_round_trips_exactly(tmp_path):
    test = series()
    path = io.write(test, tmp_path / "t.csv")
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# pyibs {")
    assert lines[1] == "impact,time [s],S1:1 force [N],S1:1 [m/s],S1:2 [m/s]"
    back = io.read(path)
    assert back.fs == test.fs and back.outputs == test.outputs and back.input == "S1:1"
    assert np.array_equal(back.forces, test.forces)
    assert np.array_equal(back.responses, test.responses)
    # an ordinary CSV reader sees the documented columns
    rows = list(csv.reader(lines[1:]))
    assert len(rows) == 1 + 2 * 40 and float(rows[41][0]) == 1.0 and float(rows[2][1]) == 1 / FS


@pytest.mark.parametrize("delay", [0, 1])
def test_irf_round_trip_is_exact(tmp_path, delay):
    h = irf(delay)
    back = io.read(io.write(h, tmp_path / "h.csv"))
    assert (back.outputs, back.inputs, back.delay, back.quantity) == (
        h.outputs,
        h.inputs,
        delay,
        "acceleration",
    )
    assert back.dt == h.dt and np.array_equal(back.data, h.data)
    header = (tmp_path / "h.csv").read_text().splitlines()[1]
    assert header.split(",")[1] == "A:1<-A:1 [(m/s^2)/(N*s)]"


def test_coupled_result_round_trips_with_its_metadata(tmp_path):
    c = coupled()
    path = io.write(c, tmp_path / "c.csv")
    header = path.read_text().splitlines()[1].split(",")
    assert header[0] == "time [s]" and header[4] == "lambda S1:2|S2:1 [N]"
    assert header[5] == "lambda S2:1|ground [N]" and header[-1] == "gap S2:1|ground [m]"
    back = io.read(path)
    assert back.interface == c.interface and back.labels == c.labels
    assert (back.shifted, back.stable, back.n_valid, back.method, back.offset) == (
        True,
        False,
        17,
        "stepping",
        1,
    )
    assert all(np.array_equal(back.responses[k], c.responses[k]) for k in c.labels)
    assert np.array_equal(back.interface_forces, c.interface_forces)
    assert np.array_equal(back.gaps, c.gaps)


def test_foreign_csv_with_units_and_no_metadata(tmp_path, roundoff):
    n = 20
    t = np.arange(n) / 1000.0
    f = np.hanning(n)  # kN
    v = np.sin(t * 50)  # mm/s
    path = tmp_path / "export.csv"
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time [s]", "P1 force [kN]", "P2 [mm/s]", "P3 [mm/s]"])
        for k in range(n):
            w.writerow([repr(float(x)) for x in (t[k], f[k], v[k], 2 * v[k])])
    test = io.read(path)
    assert test.input == "P1" and test.outputs == ("P2", "P3") and test.n_impacts == 1
    # repr() writes each double exactly; fs comes from the n time stamps (a mean spacing:
    # n roundings), the unit conversions round once on each side
    assert test.quantity == "velocity"
    assert test.fs == pytest.approx(1000.0, rel=formula_bound(n, computations=2))
    assert test.units == {"force": "kN", "response": "mm/s"}
    # the reader multiplies each exactly parsed value by its unit's scale: the same
    # operations here give the same doubles
    np.testing.assert_array_equal(test.forces[0], f * 1e3)
    np.testing.assert_array_equal(test.responses[0, 1], (2 * v) * 1e-3)


def write_rows(path, header, rows):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def test_force_column_by_unit_or_by_name(tmp_path):
    rows = [[k * 0.01, k, 2 * k, 3 * k] for k in range(5)]
    path = tmp_path / "a.csv"
    write_rows(path, ["time [s]", "hammer [N]", "S1:2 [m]", "S1:3 [m]"], rows)
    test = io.read(path)
    assert test.input == "hammer" and test.quantity == "displacement"
    write_rows(path, ["time [s]", "S1:1 [N]", "S1:2 [N]", "S1:3 [m]"], rows)
    with pytest.raises(ValueError, match=r"a\.csv'?: cannot tell the force column.*force="):
        io.read(path)
    with pytest.raises(ValueError, match="response columns must share one motion quantity"):
        io.read(path, force="S1:1")


@pytest.mark.parametrize(
    ("header", "rows", "match"),
    [
        (["t [s]", "F force [N]", "x [m]"], [[0, 1, 2], [1, 1, 2]], "exactly one 'time"),
        (["time [s]", "F force [N]", "x [m]"], [[0, 1, 2], [1, 1, 2], [3, 1, 2]], "not evenly"),
        (["time [s]", "F force [N]", "x [ft]"], [[0, 1, 2], [1, 1, 2]], "unknown unit 'ft'"),
        (["time [s]", "F force [N]", "x"], [[0, 1, 2], [1, 1, 2]], r"'x' has no \[unit\]"),
        (
            ["time [s]", "F force [N]", "x [m]"],
            [[0, 1, "oops"], [1, 1, 2]],
            r"line 2 \(data row 1\), column 'x \[m\]': 'oops' is not a number",
        ),
        (["time [h]", "F force [N]", "x [m]"], [[0, 1, 2], [1, 1, 2]], "time unit 'h'"),
        (["time [s]", "F force [m]", "x [m]"], [[0, 1, 2], [1, 1, 2]], "has a displacement"),
        (["time [s]", "F force [N]", "x [m]"], [[0, 1, 2]], "at least 2 rows"),
    ],
)
def test_bad_csv_content_names_the_file_and_problem(tmp_path, header, rows, match):
    path = tmp_path / "bad.csv"
    write_rows(path, header, rows)
    with pytest.raises(ValueError, match=match) as err:
        io.read(path)
    assert "bad.csv" in str(err.value)


def test_impact_column_must_form_equal_blocks(tmp_path):
    path = tmp_path / "imp.csv"
    rows = [[0, 0.0, 1, 2], [0, 0.1, 1, 2], [1, 0.0, 1, 2], [0, 0.2, 1, 2]]
    write_rows(path, ["impact", "time [s]", "F force [N]", "x [m]"], rows)
    with pytest.raises(ValueError, match="contiguous blocks"):
        io.read(path)
    rows = [[0, 0.0, 1, 2], [0, 0.1, 1, 2], [1, 0.0, 1, 2], [1, 0.2, 1, 2]]
    write_rows(path, ["impact", "time [s]", "F force [N]", "x [m]"], rows)
    with pytest.raises(ValueError, match="do not share one time column"):
        io.read(path)


def test_quantity_keyword_checks_the_units(tmp_path):
    path = io.write(series(), tmp_path / "t.csv")
    with pytest.raises(ValueError, match="quantity='displacement' but the units say velocity"):
        io.read(path, quantity="displacement")


def test_container_errors_name_the_file(tmp_path):
    path = tmp_path / "nan.csv"
    write_rows(path, ["time [s]", "F force [N]", "x [m]"], [[0, 1, 2], [1, "nan", 2]])
    with pytest.raises(
        ValueError, match=r"nan\.csv'? line 3 \(data row 2\), column 'F force \[N\]': 'nan' is no"
    ):
        io.read(path)


# ---------------------------------------------------------------- as analysers write it
def _analyser_rows(n=12, seed=5):
    """Seeded hammer force (N) and acceleration (g) samples at 1 kHz."""
    rng = np.random.default_rng(seed)
    return np.arange(n) / 1000.0, rng.uniform(0, 50, n), rng.normal(0, 2, n)


def _format(x: float, decimal: str) -> str:
    return repr(float(x)).replace(".", decimal)


@pytest.mark.parametrize(
    ("header", "sep", "decimal"),
    [
        ("Time (s),Force (N),Accel (g)", ",", "."),
        ("time[s];Force[N];Accel[g]", ";", ","),
        ("Time (s)\tForce (N)\tAccel (g)", "\t", ","),
        ("Time;Force;Accel\ns;N;g", ";", "."),  # a row of units under the names
        ("Time (s);Force (N);Accel (g);", ";", ","),  # a separator closing every row
    ],
)
def test_analyser_style_headers_separators_and_decimal_comma(tmp_path, header, sep, decimal):
    t, f, a = _analyser_rows()
    end = sep if header.endswith(sep) else ""
    lines = [header] + [
        sep.join(_format(x, decimal) for x in row) + end for row in zip(t, f, a, strict=True)
    ]
    path = tmp_path / "export.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    test = io.read(path)
    assert (test.input, test.outputs, test.quantity) == ("Force", ("Accel",), "acceleration")
    assert test.units == {"force": "N", "response": "g"}
    # each value is its repr (an exact decimal) with the decimal sign swapped: read back
    # exactly, then scaled once by the unit (g → m/s², the same operation here)
    np.testing.assert_array_equal(test.forces[0], f)
    np.testing.assert_array_equal(test.responses[0, 0], a * 9.80665)
    assert test.fs == pytest.approx(1000.0, rel=formula_bound(t.size, computations=2))


def test_force_option_chooses_the_column_in_every_style(tmp_path):
    """force= (the job's force, --force) names the column by its header text, its name,
    or its name in another case; a name that fits no column lists the columns."""
    t, f, a = _analyser_rows()
    path = tmp_path / "hammer.csv"
    rows = [";".join(_format(x, ",") for x in r) for r in zip(t, f, a, 2 * a, strict=True)]
    path.write_text("Time (s);Hammer (N);Accel 1 (g);Accel 2 (g)\n" + "\n".join(rows) + "\n")
    for choice in (None, "Hammer (N)", "Hammer", "hammer"):
        test = io.read(path, force=choice)
        assert (test.input, test.outputs) == ("Hammer", ("Accel 1", "Accel 2")), choice
        np.testing.assert_array_equal(test.forces[0], f)
    with pytest.raises(ValueError, match=r"force='Shaker' matches 0 columns of \['Hammer \(N\)'"):
        io.read(path, force="Shaker")


@pytest.mark.parametrize(
    ("row", "match"),
    [
        ("0.003,1.0", r"line 5 \(data row 4\) has 2 values, the header has 3 columns"),
        ("0.003,1.0,2.0,4.0", r"line 5 \(data row 4\) has 4 values.*a ragged row"),
        ("0.003,,2.0", r"line 5 \(data row 4\), column 'S1:1 \[m/s\]' is empty"),
        ("0.003,1.0,n/a", r"line 5 \(data row 4\), column 'S1:2 \[m/s\]': 'n/a' is not a num"),
        ("0.003,inf,2.0", r"line 5 \(data row 4\), column 'S1:1 \[m/s\]': 'inf' is not a fin"),
    ],
)
def test_ragged_or_broken_row_names_line_row_and_column(tmp_path, row, match):
    lines = ["time [s],S1:1 [m/s],S1:2 [m/s]", "0,1,2", "0.001,1,2", "0.002,1,2", row, "0.004,1,2"]
    path = tmp_path / "ragged.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(ValueError, match=match) as err:
        io.read(path, force="S1:1")
    assert "ragged.csv" in str(err.value) and "usecols" not in str(err.value)


def test_windows_1252_units_and_byte_order_mark(tmp_path):
    t, f, a = _analyser_rows()
    rows = "\n".join(";".join(_format(x, ",") for x in r) for r in zip(t, f, a, strict=True))
    text = "Zeit (s);Kraft (N);Beschl. (m/s²)\n".replace("Zeit", "Time") + rows + "\n"
    ansi, bom = tmp_path / "ansi.csv", tmp_path / "bom.csv"
    ansi.write_bytes(text.encode("cp1252"))
    bom.write_bytes(text.encode("utf-8-sig"))
    for path in (ansi, bom):
        test = io.read(path)
        assert test.input == "Kraft" and test.outputs == ("Beschl.",)
        np.testing.assert_array_equal(test.responses[0, 0], a)


def test_load_file_of_time_and_force_in_analyser_style(tmp_path):
    """A job's load file (read_force_csv): time and one force column, any style."""
    t, f, _ = _analyser_rows()
    path = tmp_path / "hammer.csv"
    rows = "\n".join(
        f"{_format(x, ',')};{_format(y / 1e3, ',')}" for x, y in zip(t, f, strict=True)
    )
    path.write_text("Time (s);Hammer (kN)\n" + rows + "\n", encoding="utf-8")
    force, fs, name = io.read_force_csv(path)
    assert name == "Hammer" and fs == pytest.approx(1000.0, rel=formula_bound(t.size))
    np.testing.assert_array_equal(force, (f / 1e3) * 1e3)  # parsed exactly, scaled once
    both = tmp_path / "both.csv"
    both.write_text("Time (s);Hammer (kN);Accel (g)\n0;1;2\n0,001;1;2\n", encoding="utf-8")
    assert io.read_force_csv(both) is None


def test_pyibs_identify_force_option_on_an_analyser_file(tmp_path):
    """``pyibs identify --force`` picks the force column of an analyser-style CSV (``;``,
    decimal comma, units in parentheses); ``--rename`` maps the names to DOF labels."""
    from pyibs.cli import main

    n, fs = 400, 10_000.0
    t = np.arange(n) / fs
    f = np.zeros(n)
    f[20:30] = 50 * np.sin(np.pi * (np.arange(10) + 0.5) / 10)  # a 1 ms half-sine, N
    h = np.exp(-300 * t) * np.sin(2 * np.pi * 700 * t)  # a damped mode, m/s² per N·s
    a = np.convolve(f, h)[:n] / fs / 9.80665  # in g
    rows = [";".join(_format(x, ",") for x in r) for r in zip(t, f, a, strict=True)]
    path = tmp_path / "hammer.csv"
    path.write_text("Time (s);Hammer (N);Accel (g)\n" + "\n".join(rows) + "\n", encoding="utf-8")
    out = tmp_path / "irf.npz"
    argv = ["identify", str(path), "--force", "Hammer (N)", "--out", str(out), "--quiet"]
    argv += ["--rename", "Hammer=S1:1", "--rename", "Accel=S1:1"]
    assert main(argv) == 0
    irf = io.read(out)
    assert irf.inputs == irf.outputs == ("S1:1",) and irf.quantity == "acceleration"
