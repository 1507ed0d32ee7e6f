"""The native pyibs file: lossless, self-describing, versioned (``.npz`` + JSON header).

Layout (format version 1.0)
---------------------------
A native file is a NumPy ``.npz`` archive (``numpy.savez_compressed``) that holds no
pickled object, so ``numpy.load(path)`` opens it without pyibs and without
``allow_pickle``. It contains

``header``
    a 0-d array of ``str``: UTF-8 JSON text with the keys

    - ``"format"``: always ``"pyibs-native"``;
    - ``"version"``: ``"MAJOR.MINOR"`` of this layout (``"1.0"``). A reader refuses a
      newer major version; a newer minor version only adds keys;
    - ``"kind"``: ``"ImpactTest"``, ``"ImpulseResponse"`` or ``"Coupled"``;
    - ``"pyibs_version"``: the version of pyibs that wrote the file (information);
    - ``"attrs"``: the scalar fields of the container (below);
    - ``"arrays"``: names of the other entries of the archive.

every other entry
    a ``float64`` array named in ``header["arrays"]``, time on the last axis, SI units.

Per kind (floats in the header are written with ``repr`` and so read back exactly):

``ImpactTest``
    attrs ``fs`` (Hz), ``outputs`` (list of DOF labels), ``input`` (DOF label),
    ``quantity``, ``units`` (``{"force": ..., "response": ...}``, display units);
    arrays ``forces`` (n_impacts, n_samples) in N and ``responses``
    (n_impacts, n_outputs, n_samples).
``ImpulseResponse``
    attrs ``dt`` (s), ``outputs``, ``inputs``, ``quantity``, ``delay`` (0 or 1);
    array ``data`` (n_outputs, n_inputs, n_samples).
``Coupled``
    attrs ``dt``, ``quantity``, ``delay``, ``interface`` (list of ``[a, b]`` with
    ``b`` null for a grounded DOF), ``shifted``, ``stable``, ``n_valid``, ``method``,
    ``offset`` and ``labels`` (DOF labels in the order of ``Coupled.responses``);
    arrays ``interface_forces`` and ``gaps`` (n_pairs, n_steps) and ``response_<k>``,
    the response at ``labels[k]``.

Reading one without pyibs::

    import json
    import numpy as np

    with np.load("rod1.npz") as f:
        header = json.loads(str(f["header"]))
        forces = f["forces"]  # for header["kind"] == "ImpactTest"
"""

from __future__ import annotations

import contextlib
import json
from pathlib import Path

import numpy as np

from .._version import __version__
from ..signals import Coupled, ImpactTest, ImpulseResponse
from ._common import KINDS, atomic_write, check_kind, source_path

#: Published by :mod:`pyibs.io`, the one public home of this module's names.
__all__: list[str] = []

#: Version of the layout written by :func:`write_native` (major, minor).
FORMAT_VERSION = (1, 0)
_FORMAT = "pyibs-native"


# -- encoding: container → (attrs, arrays) ---------------------------------------------
def _encode_impact(t: ImpactTest):
    attrs = {
        "fs": float(t.fs),
        "outputs": list(t.outputs),
        "input": t.input,
        "quantity": t.quantity,
        "units": dict(t.units),
    }
    return attrs, {"forces": t.forces, "responses": t.responses}


def _encode_irf(h: ImpulseResponse):
    attrs = {
        "dt": float(h.dt),
        "outputs": list(h.outputs),
        "inputs": list(h.inputs),
        "quantity": h.quantity,
        "delay": int(h.delay),
    }
    return attrs, {"data": h.data}


def _encode_coupled(c: Coupled):
    labels = list(c.responses)
    attrs = {
        "dt": float(c.dt),
        "quantity": c.quantity,
        "delay": int(c.delay),
        "interface": [[a, b] for a, b in c.interface],
        "shifted": bool(c.shifted),
        "stable": bool(c.stable),
        "n_valid": int(c.n_valid),
        "method": str(c.method),
        "offset": int(c.offset),
        "labels": labels,
    }
    arrays = {"interface_forces": c.interface_forces, "gaps": c.gaps}
    arrays.update({f"response_{k}": c.responses[lab] for k, lab in enumerate(labels)})
    return attrs, arrays


# -- decoding: (attrs, arrays) → container ---------------------------------------------
def _decode_impact(a, arr):
    return ImpactTest(
        forces=arr["forces"],
        responses=arr["responses"],
        fs=a["fs"],
        outputs=tuple(a["outputs"]),
        input=a["input"],
        quantity=a["quantity"],
        units=a["units"],
    )


def _decode_irf(a, arr):
    return ImpulseResponse(
        data=arr["data"],
        dt=a["dt"],
        outputs=tuple(a["outputs"]),
        inputs=tuple(a["inputs"]),
        quantity=a["quantity"],
        delay=a["delay"],
    )


def _decode_coupled(a, arr):
    return Coupled(
        responses={lab: arr[f"response_{k}"] for k, lab in enumerate(a["labels"])},
        interface_forces=arr["interface_forces"],
        gaps=arr["gaps"],
        dt=a["dt"],
        quantity=a["quantity"],
        delay=a["delay"],
        interface=tuple((p[0], p[1]) for p in a["interface"]),
        shifted=a["shifted"],
        stable=a["stable"],
        n_valid=a["n_valid"],
        method=a["method"],
        offset=a["offset"],
    )


_ENCODE = {
    "ImpactTest": _encode_impact,
    "ImpulseResponse": _encode_irf,
    "Coupled": _encode_coupled,
}
_DECODE = {
    "ImpactTest": _decode_impact,
    "ImpulseResponse": _decode_irf,
    "Coupled": _decode_coupled,
}


def write_native(obj: ImpactTest | ImpulseResponse | Coupled, path) -> Path:
    """Write a container to a native pyibs file (layout in the module docstring).

    Parameters
    ----------
    obj : ImpactTest, ImpulseResponse or Coupled
    path : str or path-like
        Destination, conventionally ``*.npz``; written atomically.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    check_kind(obj, tuple(KINDS.values()), path=path, fmt="native")
    kind = type(obj).__name__
    attrs, arrays = _ENCODE[kind](obj)
    header = {
        "format": _FORMAT,
        "version": f"{FORMAT_VERSION[0]}.{FORMAT_VERSION[1]}",
        "kind": kind,
        "pyibs_version": __version__,
        "attrs": attrs,
        "arrays": list(arrays),
    }
    text = json.dumps(header, ensure_ascii=False, allow_nan=False)
    payload = {name: np.asarray(a, dtype=np.float64) for name, a in arrays.items()}

    def writer(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, header=np.array(text), **payload)

    return atomic_write(path, writer)


def read_header(path) -> dict:
    """The JSON header of a native file (validated: format, version, kind)."""
    p = source_path(path)
    with _open(p) as f:
        return _header(p, f)


def read_native(path) -> ImpactTest | ImpulseResponse | Coupled:
    """Read a native pyibs file written by :func:`write_native`.

    Raises
    ------
    FileNotFoundError
        When ``path`` does not exist.
    ValueError
        When the file is not a native pyibs file, was written by a newer major version
        of the layout, or its content is inconsistent.
    """
    p = source_path(path)
    with _open(p) as f:
        head = _header(p, f)
        missing = [name for name in head["arrays"] if name not in f.files]
        if missing:
            raise ValueError(f"{str(p)!r}: native file lacks the array(s) {missing}")
        arrays = {name: _array(p, f, name) for name in head["arrays"]}
    try:
        return _DECODE[head["kind"]](head["attrs"], arrays)
    except KeyError as exc:
        raise ValueError(f"{str(p)!r}: native header lacks the attribute {exc.args[0]!r}") from exc
    except ValueError as exc:
        raise ValueError(f"{str(p)!r}: invalid {head['kind']} content: {exc}") from exc


def _array(p: Path, f, name: str) -> np.ndarray:
    try:
        return f[name]
    except Exception as exc:  # zipfile CRC / inflate errors, a short .npy member …
        raise ValueError(
            f"{str(p)!r}: array {name!r} cannot be read ({exc}): the file is damaged"
        ) from exc


@contextlib.contextmanager
def _open(p: Path):
    # the file is opened here, not by np.load: np.load leaves its own handle open when
    # the zip directory of a truncated archive cannot be read
    with open(p, "rb") as fh:
        try:
            f = np.load(fh, allow_pickle=False)
        except Exception as exc:  # zipfile, pickle refusal, truncated file …
            raise ValueError(
                f"{str(p)!r} is not a native pyibs file (.npz), or it is truncated: {exc}"
            ) from exc
        if not isinstance(f, np.lib.npyio.NpzFile):
            raise ValueError(f"{str(p)!r} is not a native pyibs file: a single .npy array")
        with f:
            yield f


def _header(p: Path, f) -> dict:
    if not hasattr(f, "files") or "header" not in f.files:
        raise ValueError(f"{str(p)!r} is not a native pyibs file: no 'header' entry")
    try:
        head = json.loads(str(f["header"][()]))
    except (ValueError, TypeError) as exc:
        raise ValueError(f"{str(p)!r}: the native header is not valid JSON: {exc}") from exc
    if not isinstance(head, dict) or head.get("format") != _FORMAT:
        raise ValueError(f"{str(p)!r} is not a native pyibs file (format key missing)")
    version = str(head.get("version", ""))
    try:
        major = int(version.split(".")[0])
    except ValueError as exc:
        raise ValueError(f"{str(p)!r}: native header has a bad version {version!r}") from exc
    if major > FORMAT_VERSION[0]:
        raise ValueError(
            f"{str(p)!r} uses native format version {version}, newer than the "
            f"{FORMAT_VERSION[0]}.x this pyibs {__version__} reads; upgrade pyibs"
        )
    if head.get("kind") not in _DECODE:
        raise ValueError(
            f"{str(p)!r}: unknown kind {head.get('kind')!r}; expected one of {tuple(_DECODE)}"
        )
    for key in ("attrs", "arrays"):
        if key not in head:
            raise ValueError(f"{str(p)!r}: native header lacks the key {key!r}")
    return head
