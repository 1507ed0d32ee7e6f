"""SEP-005 channel dictionaries, the SDyPy time-series interchange (``sdypy-sep005``).

A SEP-005 time series is a list of channel dictionaries with the compulsory keys
``data`` (1-D array), ``name``, ``unit_str`` and ``fs`` (or ``time``), and the optional
``quantity`` (``"f"`` force, ``"d"``, ``"v"``, ``"a"`` …), ``unit_tex``, ``group``,
``start_timestamp`` / ``end_timestamp``; other keys are allowed. The
`sdypy-sep005 <https://github.com/OWI-Lab/sdypy-sep005-compliance>`_ package
(``Sep005Data.model_validate(channel)``) defines and checks them; pyibs needs it only
for validation in its tests.

Mapping of an :class:`~pyibs.signals.ImpactTest`
------------------------------------------------
:func:`to_sep005` gives, impact by impact, the force channel then one channel per
output DOF: ``name`` is the DOF label, ``quantity`` ``"f"`` for the force and
``"d"``/``"v"``/``"a"`` for the responses, ``unit_str`` the SI unit (``N``, ``m/s`` …;
the data are SI), ``fs`` in Hz and ``group`` ``"impact <k>"`` (k from 1).

:func:`from_sep005` groups the channels into impacts by ``group`` (in order of first
appearance; no group at all means one impact), takes as the force the channel with
``quantity == "f"`` (or the one named ``force=``), and converts values to SI using
``unit_str`` (``mm/s``, ``g``, ``kN`` … see ``pyibs.io._common.UNITS``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..signals import SI_UNITS, ImpactTest, Quantity
from ._common import even_spacing, unit_to_si

#: Published by :mod:`pyibs.io`, the one public home of this module's names.
__all__: list[str] = []

_LETTER = {"force": "f", "displacement": "d", "velocity": "v", "acceleration": "a"}
_FROM_LETTER = {v: k for k, v in _LETTER.items()}


def to_sep005(test: ImpactTest) -> list[dict]:
    """SEP-005 channel dictionaries of an impact test (mapping in the module docstring).

    Returns
    -------
    list of dict
        ``n_impacts * (1 + n_outputs)`` channels; ``data`` are float64 copies.
    """
    if not isinstance(test, ImpactTest):
        raise ValueError(f"test must be an ImpactTest, got {type(test).__name__}")
    unit = SI_UNITS[test.quantity]
    channels = []
    for i in range(test.n_impacts):
        group = f"impact {i + 1}"
        channels.append(_channel(test.forces[i], test.input, "N", "force", test.fs, group))
        for k, out in enumerate(test.outputs):
            data = test.responses[i, k]
            channels.append(_channel(data, out, unit, test.quantity, test.fs, group))
    return channels


def _channel(data, name, unit, dim, fs, group) -> dict:
    return {
        "data": np.array(data, dtype=np.float64),
        "name": name,
        "unit_str": unit,
        "fs": float(fs),
        "quantity": _LETTER[dim],
        "group": group,
    }


def from_sep005(
    channels: Sequence[Mapping],
    *,
    force: str | None = None,
    input: str | None = None,
    quantity: Quantity | None = None,
) -> ImpactTest:
    """Build an impact test from SEP-005 channel dictionaries.

    Parameters
    ----------
    channels : sequence of dict
        SEP-005 channels (``data``, ``name``, ``unit_str``, ``fs`` or ``time``).
    force : str, optional
        Name of the force channel; default: the channel whose ``quantity`` is ``"f"``.
    input : str, optional
        DOF label of the force; default: the force channel's name.
    quantity : {"displacement", "velocity", "acceleration"}, optional
        Expected response quantity; an error when the channels' units say otherwise.

    Returns
    -------
    ImpactTest
    """
    channels = list(channels)
    if not channels:
        raise ValueError("channels is empty; need a force and at least one response")
    chans = [_parse(k, ch, force, quantity) for k, ch in enumerate(channels)]
    groups: dict[object, list[dict]] = {}
    for ch in chans:
        groups.setdefault(ch["group"], []).append(ch)
    fs, forces, responses, outputs, qty = None, [], [], None, None
    for g, members in groups.items():
        frc = [c for c in members if c["is_force"]]
        if len(frc) != 1:
            raise ValueError(
                f"group {g!r} has {len(frc)} force channels {[c['name'] for c in frc]}; "
                "need exactly one (quantity 'f', or name it with force=)"
            )
        resp = [c for c in members if not c["is_force"]]
        names = [c["name"] for c in resp]
        if outputs is None:
            outputs, fs, label = names, frc[0]["fs"], frc[0]["name"]
        if names != outputs:
            raise ValueError(f"group {g!r} has responses {names}, expected {outputs}")
        for c in [*frc, *resp]:
            if not np.isclose(c["fs"], fs, rtol=1e-9, atol=0.0):
                raise ValueError(
                    f"channel {c['name']!r} of group {g!r} has fs={c['fs']}, not {fs}"
                )
        dims = {c["dim"] for c in resp}
        if len(dims) != 1 or not dims <= set(SI_UNITS):
            raise ValueError(f"group {g!r}: responses must share one motion quantity, got {dims}")
        dim = dims.pop()
        if qty is not None and dim != qty:
            raise ValueError(f"group {g!r} holds {dim} responses, the first group {qty}")
        qty = dim
        forces.append(frc[0]["data"])
        responses.append([c["data"] for c in resp])
    lengths = {len(f) for f in forces} | {len(r) for rs in responses for r in rs}
    if len(lengths) != 1:
        raise ValueError(f"channels have different lengths {sorted(lengths)}")
    return ImpactTest(
        forces=np.array(forces),
        responses=np.array(responses),
        fs=fs,
        outputs=tuple(outputs),
        input=label if input is None else input,
        quantity=qty,
    )


def _parse(k: int, ch: Mapping, force, quantity) -> dict:
    where = f"channels[{k}]"
    if not isinstance(ch, Mapping):
        raise ValueError(f"{where} must be a dict, got {type(ch).__name__}")
    missing = [key for key in ("data", "name", "unit_str") if key not in ch]
    if missing or (ch.get("fs") is None and ch.get("time") is None):
        raise ValueError(f"{where} lacks the SEP-005 key(s) {missing or ['fs or time']}")
    where = f"{where} ({ch['name']!r})"
    data = np.asarray(ch["data"], dtype=float)
    if data.ndim != 1:
        raise ValueError(f"{where}: data must be 1-D, got shape {data.shape}")
    fs = float(ch["fs"]) if ch.get("fs") is not None else None
    if fs is None:
        fs = 1.0 / even_spacing(np.asarray(ch["time"]), where=where)
    letter = ch.get("quantity")
    is_force = ch["name"] == force if force is not None else letter == "f"
    dim, scale = unit_to_si(str(ch["unit_str"]), where=where)
    named = _FROM_LETTER.get(letter) if letter else None
    if named is not None and named != dim and not is_force:
        raise ValueError(f"{where}: quantity {letter!r} does not match unit {ch['unit_str']!r}")
    if quantity is not None and dim in SI_UNITS and dim != quantity and not is_force:
        raise ValueError(f"{where}: quantity={quantity!r} but the unit says {dim}")
    return {
        "name": str(ch["name"]),
        "data": data * scale,
        "fs": fs,
        "group": ch.get("group"),
        "is_force": is_force,
        "dim": dim,
    }
