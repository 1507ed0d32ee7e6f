"""MATLAB ``.mat`` files through ``scipy.io``; v7.3 (HDF5) files through h5py.

Layout written by :func:`write_mat` (MAT v5, compressed, float64 exact)
-----------------------------------------------------------------------
Top-level variables; strings are char rows, label lists cell rows:

``pyibs_kind``, ``pyibs_version``
    ``'ImpactTest'`` / ``'ImpulseResponse'`` / ``'Coupled'`` and the layout version
    ``'1.0'``.
``ImpactTest``
    ``forces`` (n_impacts × n_samples, N), ``responses``
    (n_impacts × n_outputs × n_samples), ``fs`` (Hz), ``outputs`` (cell), ``input``,
    ``quantity``, ``units_force``, ``units_response``.
``ImpulseResponse``
    ``data`` (n_outputs × n_inputs × n_samples), ``dt`` (s), ``outputs``, ``inputs``
    (cells), ``quantity``, ``delay``.
``Coupled``
    ``responses`` (n_dofs × n_steps) with row labels ``labels`` (cell),
    ``interface_forces`` and ``gaps`` (n_pairs × n_steps), ``interface``
    (n_pairs × 2 cell, ``''`` for ground), ``dt``, ``quantity``, ``delay``, ``shifted``,
    ``stable``, ``n_valid``, ``method``, ``offset``.

Reading other MAT files
-----------------------
A file without ``pyibs_kind`` is read as an impact test: ``variables`` maps the roles
``forces``, ``responses``, ``fs``, ``time``, ``outputs``, ``input`` and ``quantity`` to
variable names in the file (defaults: the role names); values missing from the file
are passed as keywords (``fs=``, ``outputs=`` …). ``forces`` may be a vector (one
impact) and ``responses`` a matrix (one impact, n_outputs × n_samples); with
``time_axis="first"`` the arrays are stored transposed (samples first, as MATLAB
users often keep channels in columns). ``fs`` is taken from ``time`` when absent.

MAT v7.3 files (HDF5) are read with h5py (``pip install "pyibs[hdf5]"``) with the same
rules; writing is always v5, which MATLAB and Octave read.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Literal

import numpy as np

from ..signals import Coupled, ImpactTest, ImpulseResponse, Quantity
from ._common import KINDS, atomic_write, check_kind, even_spacing, optional_import, source_path

#: Published by :mod:`pyibs.io`, the one public home of this module's names.
__all__: list[str] = []

_VERSION = "1.0"


# -- writing ---------------------------------------------------------------------------
def write_mat(obj: ImpactTest | ImpulseResponse | Coupled, path) -> Path:
    """Write a container as a MAT v5 file (layout in the module docstring), atomically."""
    import scipy.io

    check_kind(obj, tuple(KINDS.values()), path=path, fmt="MAT")
    kind = type(obj).__name__
    variables = {"pyibs_kind": kind, "pyibs_version": _VERSION, **_VARS[kind](obj)}

    def writer(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            scipy.io.savemat(fh, variables, do_compression=True, oned_as="row")

    return atomic_write(path, writer)


def _cell(labels: Sequence[str]) -> np.ndarray:
    out = np.empty((1, len(labels)), dtype=object)
    for k, lab in enumerate(labels):
        out[0, k] = lab
    return out


def _vars_impact(t: ImpactTest) -> dict:
    return {
        "forces": t.forces,
        "responses": t.responses,
        "fs": t.fs,
        "outputs": _cell(t.outputs),
        "input": t.input,
        "quantity": t.quantity,
        "units_force": t.units["force"],
        "units_response": t.units["response"],
    }


def _vars_irf(h: ImpulseResponse) -> dict:
    return {
        "data": h.data,
        "dt": h.dt,
        "outputs": _cell(h.outputs),
        "inputs": _cell(h.inputs),
        "quantity": h.quantity,
        "delay": float(h.delay),
    }


def _vars_coupled(c: Coupled) -> dict:
    lengths = {lab: np.shape(y) for lab, y in c.responses.items()}
    if any(s != (c.n_steps,) for s in lengths.values()):
        raise ValueError(f"MAT needs responses of {c.n_steps} samples each, got {lengths}")
    pairs = np.empty((len(c.interface), 2), dtype=object)
    for k, (a, b) in enumerate(c.interface):
        pairs[k] = (a, "" if b is None else b)
    return {
        "responses": np.array(list(c.responses.values())).reshape(len(c.responses), -1),
        "labels": _cell(list(c.responses)),
        "interface_forces": c.interface_forces,
        "gaps": c.gaps,
        "interface": pairs,
        "dt": c.dt,
        "quantity": c.quantity,
        "delay": float(c.delay),
        "shifted": float(c.shifted),
        "stable": float(c.stable),
        "n_valid": float(c.n_valid),
        "method": c.method,
        "offset": float(c.offset),
    }


_VARS = {"ImpactTest": _vars_impact, "ImpulseResponse": _vars_irf, "Coupled": _vars_coupled}


# -- reading ---------------------------------------------------------------------------
class _Vars:
    """Uniform access to the variables of a v5 (scipy) or v7.3 (h5py) file."""

    def __init__(self, where: str, get, names):
        self.where, self._get, self.names = where, get, set(names)

    def has(self, name: str) -> bool:
        return name in self.names

    def _raw(self, name: str):
        if name not in self.names:
            raise ValueError(f"{self.where} has no variable {name!r}")
        return self._get(name)

    def array(self, name: str) -> np.ndarray:
        value = self._raw(name)
        if not isinstance(value, np.ndarray) or value.dtype.kind not in "fiub":
            raise ValueError(f"{self.where}: variable {name!r} is not a numeric array")
        return np.asarray(value, dtype=float)

    def scalar(self, name: str) -> float:
        a = self.array(name)
        if a.size != 1:
            raise ValueError(f"{self.where}: variable {name!r} must be a scalar, shape {a.shape}")
        return float(a.ravel()[0])

    def text(self, name: str) -> str:
        return _as_str(self._raw(name), f"{self.where} variable {name!r}")

    def cell(self, name: str) -> np.ndarray:
        value = self._raw(name)
        if isinstance(value, str):
            return np.array([[value]], dtype=object)
        if not isinstance(value, np.ndarray) or value.dtype != object:
            raise ValueError(f"{self.where}: variable {name!r} must be a cell array of strings")
        where = f"{self.where} variable {name!r}"
        out = np.empty(value.shape, dtype=object)
        for idx in np.ndindex(value.shape):
            out[idx] = _as_str(value[idx], where)
        return out

    def labels(self, name: str) -> tuple[str, ...]:
        return tuple(self.cell(name).ravel(order="F"))


def _as_str(value, where: str) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, np.ndarray) and value.dtype.kind == "U":
        return "".join(value.ravel().tolist())
    raise ValueError(f"{where} is not a string")


def _open(p: Path) -> _Vars:
    import scipy.io
    from scipy.io.matlab import matfile_version

    where = repr(str(p))
    try:
        major, _ = matfile_version(str(p), appendmat=False)
    except Exception as exc:
        raise ValueError(f"{where} is not a MATLAB .mat file: {exc}") from exc
    if major == 2:
        return _open_h5(p, where)
    try:
        content = scipy.io.loadmat(str(p), appendmat=False, chars_as_strings=True)
    except Exception as exc:
        raise ValueError(
            f"{where}: scipy.io.loadmat cannot read it ({exc}): a damaged or truncated file"
        ) from exc
    names = [k for k in content if not k.startswith("__")]
    return _Vars(where, content.__getitem__, names)


def _open_h5(p: Path, where: str) -> _Vars:
    h5py = optional_import("h5py", "hdf5")
    values = {}
    with h5py.File(p, "r") as f:
        for name, node in f.items():
            if name.startswith("#") or not isinstance(node, h5py.Dataset):
                continue
            values[name] = _h5_value(f, node)
    return _Vars(where, values.__getitem__, values)


def _h5_value(f, ds):
    """A v7.3 dataset as loadmat would give it (MATLAB arrays are stored transposed)."""
    cls = ds.attrs.get("MATLAB_class", b"double")
    cls = cls.decode() if isinstance(cls, bytes) else str(cls)
    data = ds[()]
    if ds.attrs.get("MATLAB_empty", 0):
        return "" if cls == "char" else np.zeros((0, 0))
    if cls == "char":
        return "".join(chr(c) for c in np.asarray(data).T.ravel())
    if cls == "cell":
        refs = np.asarray(data).T
        out = np.empty(refs.shape, dtype=object)
        for idx in np.ndindex(refs.shape):
            out[idx] = _h5_value(f, f[refs[idx]])
        return out
    return np.asarray(data).T


def read_mat(
    path,
    *,
    variables: Mapping[str, str] | None = None,
    fs: float | None = None,
    outputs: Sequence[str] | None = None,
    input: str | None = None,
    quantity: Quantity | None = None,
    time_axis: Literal["last", "first"] = "last",
) -> ImpactTest | ImpulseResponse | Coupled:
    """Read a MAT file written by :func:`write_mat`, or an impact test from another tool.

    Parameters
    ----------
    path : str or path-like
        MAT v4/v5/v7 file, or v7.3 (needs h5py).
    variables : mapping, optional
        ``{role: variable name}`` for files not written by pyibs (module docstring).
    fs, outputs, input, quantity : optional
        Metadata of a foreign impact test that the file does not hold (a value in the
        file takes precedence only where no keyword is given).
    time_axis : {"last", "first"}
        Where the samples are in the arrays of a foreign file.
    """
    p = source_path(path, what="MAT file")
    mat = _open(p)
    if mat.has("pyibs_kind"):
        kind = mat.text("pyibs_kind")
        version = mat.text("pyibs_version") if mat.has("pyibs_version") else "1.0"
        if int(version.split(".")[0]) > int(_VERSION.split(".")[0]):
            raise ValueError(f"{mat.where} uses pyibs MAT layout {version}; upgrade pyibs")
        if kind not in _READ:
            raise ValueError(f"{mat.where}: unknown pyibs_kind {kind!r}")
        try:
            return _READ[kind](mat)
        except ValueError as exc:
            if str(exc).startswith(mat.where):
                raise
            raise ValueError(f"{mat.where}: invalid {kind} content: {exc}") from exc
    if time_axis not in ("last", "first"):
        raise ValueError(f"time_axis={time_axis!r} must be 'last' or 'first'")
    return _read_foreign(mat, dict(variables or {}), fs, outputs, input, quantity, time_axis)


def _read_impact(m: _Vars) -> ImpactTest:
    return ImpactTest(
        forces=m.array("forces"),
        responses=m.array("responses").reshape(_shape3(m, "responses")),
        fs=m.scalar("fs"),
        outputs=m.labels("outputs"),
        input=m.text("input"),
        quantity=m.text("quantity"),
        units={"force": m.text("units_force"), "response": m.text("units_response")},
    )


def _shape3(m: _Vars, name: str) -> tuple[int, ...]:
    # MATLAB drops trailing singleton dimensions (a single sample); restore them
    shape = m.array(name).shape
    return shape + (1,) * (3 - len(shape))


def _read_irf(m: _Vars) -> ImpulseResponse:
    return ImpulseResponse(
        data=m.array("data").reshape(_shape3(m, "data")),
        dt=m.scalar("dt"),
        outputs=m.labels("outputs"),
        inputs=m.labels("inputs"),
        quantity=m.text("quantity"),
        delay=int(m.scalar("delay")),
    )


def _read_coupled(m: _Vars) -> Coupled:
    labels = m.labels("labels")
    forces = m.array("interface_forces")
    n_steps = forces.shape[-1] if forces.ndim == 2 else 0
    resp = m.array("responses").reshape(len(labels), n_steps)
    cell = m.cell("interface")
    pairs = cell.reshape(-1, 2) if cell.size else np.empty((0, 2), dtype=object)
    return Coupled(
        responses={lab: resp[k] for k, lab in enumerate(labels)},
        interface_forces=forces.reshape(len(pairs), n_steps),
        gaps=m.array("gaps").reshape(len(pairs), n_steps),
        dt=m.scalar("dt"),
        quantity=m.text("quantity"),
        delay=int(m.scalar("delay")),
        interface=tuple((a, b or None) for a, b in pairs),
        shifted=bool(m.scalar("shifted")),
        stable=bool(m.scalar("stable")),
        n_valid=int(m.scalar("n_valid")),
        method=m.text("method"),
        offset=int(m.scalar("offset")),
    )


_READ = {"ImpactTest": _read_impact, "ImpulseResponse": _read_irf, "Coupled": _read_coupled}


def _read_foreign(m: _Vars, names, fs, outputs, input, quantity, time_axis) -> ImpactTest:
    roles = ("forces", "responses", "fs", "time", "outputs", "input", "quantity")
    unknown = sorted(set(names) - set(roles))
    if unknown:
        raise ValueError(f"variables has unknown role(s) {unknown}; roles are {roles}")
    var = {r: names.get(r, r) for r in roles}
    for role in ("forces", "responses"):
        if not m.has(var[role]):
            raise ValueError(
                f"{m.where} has no variable {var[role]!r} ({role}); name it with "
                f"variables={{'{role}': ...}}; variables in the file: {sorted(m.names)}"
            )
    forces, responses = m.array(var["forces"]), m.array(var["responses"])
    if time_axis == "first":
        forces, responses = forces.T, responses.T
    forces = np.atleast_2d(forces.squeeze()) if min(forces.shape, default=0) == 1 else forces
    if responses.ndim == 2:
        responses = responses[None]
    if fs is None:
        if m.has(var["fs"]):
            fs = m.scalar(var["fs"])
        elif m.has(var["time"]):
            fs = 1.0 / even_spacing(m.array(var["time"]).ravel(), where=m.where)
        else:
            raise ValueError(f"{m.where} holds neither fs nor time; pass fs=")
    if outputs is None:
        if not m.has(var["outputs"]):
            raise ValueError(f"{m.where} has no variable {var['outputs']!r}; pass outputs=")
        outputs = m.labels(var["outputs"])
    input = input if input is not None else _text_or(m, var["input"], "input")
    quantity = quantity if quantity is not None else _text_or(m, var["quantity"], "quantity")
    try:
        return ImpactTest(forces, responses, fs, tuple(outputs), input, quantity)
    except ValueError as exc:
        raise ValueError(f"{m.where}: {exc}") from exc


def _text_or(m: _Vars, name: str, role: str) -> str:
    if not m.has(name):
        raise ValueError(f"{m.where} has no variable {name!r}; pass {role}=")
    return m.text(name)
