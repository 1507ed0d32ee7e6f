"""MATLAB files (pyibs.io.mat): round trips, files written by scipy.io directly, v7.3."""

import sys

import numpy as np
import pytest
import scipy.io

from pyibs import Coupled, ImpactTest, ImpulseResponse, io

from tolerance import formula_bound

FS = 51_200.0


def series(n_impacts=2, n_outputs=2, n=30, seed=9):
    rng = np.random.default_rng(seed)
    outs = tuple(f"S1:{k + 1}" for k in range(n_outputs))
    return ImpactTest(
        rng.uniform(0, 80, (n_impacts, n)),
        rng.normal(0, 1e-3, (n_impacts, n_outputs, n)),
        FS,
        outs,
        "S1:1",
        "displacement",
        {"force": "kN", "response": "mm"},
    )


def samples():
    rng = np.random.default_rng(10)
    n = 20
    c = Coupled(
        {lab: rng.normal(size=n) for lab in ("S1:1", "S1:2", "S2:1")},
        rng.normal(size=(2, n)),
        rng.normal(size=(2, n)),
        1 / FS,
        "velocity",
        0,
        (("S1:2", "S2:1"), ("S2:1", None)),
        False,
        True,
        n,
        "fast",
        0,
    )
    h = ImpulseResponse(rng.normal(size=(3, 1, n)), 1 / FS, ("a", "b", "c"), ("a",), "velocity")
    return {
        "test": series(),
        "one_impact_one_output": series(n_impacts=1, n_outputs=1),
        "irf_column": h,
        "coupled": c,
    }


@pytest.mark.parametrize("name", list(samples()))
def test_mat_round_trip_is_bit_exact(tmp_path, name):
    obj = samples()[name]
    back = io.read(io.write(obj, tmp_path / f"{name}.mat"))
    assert type(back) is type(obj)
    if isinstance(obj, ImpactTest):
        assert np.array_equal(back.forces, obj.forces)
        assert np.array_equal(back.responses, obj.responses)
        assert (back.fs, back.outputs, back.input, back.quantity, back.units) == (
            obj.fs,
            obj.outputs,
            obj.input,
            obj.quantity,
            obj.units,
        )
    elif isinstance(obj, ImpulseResponse):
        assert np.array_equal(back.data, obj.data) and back.dt == obj.dt
        assert (back.outputs, back.inputs, back.delay) == (obj.outputs, obj.inputs, obj.delay)
    else:
        assert back.interface == obj.interface and back.labels == obj.labels
        assert (back.delay, back.shifted, back.stable, back.n_valid, back.method) == (
            0,
            False,
            True,
            20,
            "fast",
        )
        assert all(np.array_equal(back.responses[k], obj.responses[k]) for k in obj.labels)
        assert np.array_equal(back.gaps, obj.gaps)


def test_layout_is_plain_matlab_variables(tmp_path):
    path = io.write(series(), tmp_path / "t.mat")
    m = scipy.io.loadmat(path)
    assert m["pyibs_kind"][0] == "ImpactTest" and m["forces"].shape == (2, 30)
    assert m["responses"].shape == (2, 2, 30) and m["fs"][0, 0] == FS
    assert [c[0] for c in m["outputs"][0]] == ["S1:1", "S1:2"]


def test_reads_an_export_written_by_scipy_with_channels_in_columns(tmp_path):
    rng = np.random.default_rng(12)
    n, n_imp = 64, 3
    force = rng.uniform(0, 10, (n, n_imp))
    acc = rng.normal(size=(n, 2, n_imp))
    path = tmp_path / "export.mat"
    scipy.io.savemat(
        path,
        {
            "F": force,
            "A": acc,
            "t": np.arange(n) / 25_600.0,
            "names": np.array(["P2", "P3"], dtype=object),
        },
    )
    test = io.read(
        path,
        variables={"forces": "F", "responses": "A", "time": "t", "outputs": "names"},
        input="P1",
        quantity="acceleration",
        time_axis="first",
    )
    assert test.n_impacts == 3 and test.outputs == ("P2", "P3") and test.input == "P1"
    # fs from the time vector's mean spacing: one rounding per sample
    assert test.fs == pytest.approx(25_600.0, rel=formula_bound(n, computations=2))
    assert np.array_equal(test.forces, force.T)
    assert np.array_equal(test.responses[2, 1], acc[:, 1, 2])


def test_foreign_file_errors_name_what_is_missing(tmp_path):
    path = tmp_path / "raw.mat"
    scipy.io.savemat(path, {"force": np.ones(8), "x": np.ones((2, 8))})
    with pytest.raises(ValueError, match=r"raw\.mat.*no variable 'forces'.*\['force', 'x'\]"):
        io.read(path)
    names = {"forces": "force", "responses": "x"}
    with pytest.raises(ValueError, match="neither fs nor time; pass fs="):
        io.read(path, variables=names)
    with pytest.raises(ValueError, match="no variable 'outputs'; pass outputs="):
        io.read(path, variables=names, fs=100.0)
    with pytest.raises(ValueError, match="unknown role"):
        io.read(path, variables={"force": "force"})
    test = io.read(
        path, variables=names, fs=100.0, outputs=["a", "b"], input="f", quantity="velocity"
    )
    assert test.responses.shape == (1, 2, 8)


def test_not_a_mat_file(tmp_path):
    path = tmp_path / "fake.mat"
    path.write_bytes(b"\x00" * 200)
    with pytest.raises(ValueError, match=r"fake\.mat.*not a MATLAB \.mat file"):
        io.read(path)


def write_v73(path, variables):
    """A MATLAB v7.3 file as MATLAB lays it out: HDF5 behind a 512-byte MAT header,
    arrays transposed, char as uint16, cell arrays as object references."""
    h5py = pytest.importorskip("h5py")
    with h5py.File(path, "w", userblock_size=512) as f:
        refs = f.create_group("#refs#")
        for name, value in variables.items():
            if isinstance(value, str):
                ds = f.create_dataset(name, data=np.array([[ord(c)] for c in value], np.uint16))
                ds.attrs["MATLAB_class"] = np.bytes_("char")
            elif isinstance(value, list):
                items = []
                for k, s in enumerate(value):
                    item = refs.create_dataset(
                        f"{name}{k}", data=np.array([[ord(c)] for c in s], np.uint16)
                    )
                    item.attrs["MATLAB_class"] = np.bytes_("char")
                    items.append(item.ref)
                ds = f.create_dataset(
                    name, data=np.array(items, dtype=h5py.ref_dtype).reshape(-1, 1)
                )
                ds.attrs["MATLAB_class"] = np.bytes_("cell")
            else:
                ds = f.create_dataset(name, data=np.asarray(value, float).T)
                ds.attrs["MATLAB_class"] = np.bytes_("double")
    text = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: test HDF5 schema 1.00 ."
    with open(path, "r+b") as fh:
        fh.write(text.ljust(116, b" ") + b"\x00" * 8 + b"\x00\x02IM")


def test_v73_file_is_read_through_h5py(tmp_path):
    test = series()
    path = tmp_path / "v73.mat"
    write_v73(
        path,
        {
            "pyibs_kind": "ImpactTest",
            "forces": test.forces,
            "responses": test.responses,
            "fs": np.array([[FS]]),
            "outputs": list(test.outputs),
            "input": "S1:1",
            "quantity": "displacement",
            "units_force": "kN",
            "units_response": "mm",
        },
    )
    assert scipy.io.matlab.matfile_version(str(path)) == (2, 0)
    back = io.read(path)
    assert np.array_equal(back.responses, test.responses) and back.outputs == test.outputs
    assert back.units == test.units


def test_v73_without_h5py_explains_the_extra(tmp_path, monkeypatch):
    path = tmp_path / "v73.mat"
    write_v73(path, {"forces": np.ones((1, 4))})
    monkeypatch.setitem(sys.modules, "h5py", None)
    with pytest.raises(ImportError, match=r'pip install "pyibs\[hdf5\]"'):
        io.read(path)


@pytest.mark.parametrize("fraction", [0.5, 0.95])
def test_truncated_mat_file_is_refused(tmp_path, fraction):
    full = io.write(series(n=200), tmp_path / "full.mat")
    data = full.read_bytes()
    cut = tmp_path / "cut.mat"
    cut.write_bytes(data[: int(len(data) * fraction)])
    with pytest.raises(ValueError, match=r"cut\.mat'?: scipy.io.loadmat .*damaged or truncat"):
        io.read(cut)
