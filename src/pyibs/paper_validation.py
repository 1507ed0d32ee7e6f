"""A prediction scored as the paper counts: one reference peak per wave return.

:func:`paper_validation` scores a :class:`pyibs.prediction.Prediction` against the
references it was validated with, by :func:`pyibs.metrics.paper_score`: the paper's
response peaks (about 6–7 per window, one per wave return) matched one to one. The raw
count of :func:`pyibs.metrics.score` takes every extremum of the reference, so two
recipes run at different bandwidths are counted against different peak sets (a
full-bandwidth acceleration has dozens of ringing extrema, a downsampled one a handful);
the wave returns are the same physical peaks at every bandwidth, so this count compares
recipes nearly on one set (each recipe's reference is still processed at its own
bandwidth: a low-passed return can fall under the rule's level and drop out).

Examples
--------
>>> import numpy as np
>>> from pyibs.models import EN_AW_7075, Rod, bar, newmark_irf
>>> from pyibs.prediction import predict_irfs
>>> dt = 1 / 102_400
>>> parts = [newmark_irf(bar(name, Rod(EN_AW_7075, length), 20), dt, 400, "velocity")
...          for name, length in (("S1", 0.3), ("S2", 0.6))]
>>> force = np.zeros(400)
>>> force[:20] = 300 * np.sin(np.pi * np.arange(20) / 20)
>>> exact = predict_irfs(parts, [("S1:2", "S2:1")], {"S1:1": force}, 300)
>>> import dataclasses  # the prediction as its own reference
>>> pred = dataclasses.replace(
...     exact, references={"S1:1": exact.coupled.response("S1:1")}, time_tolerance=2 * dt
... )
>>> t_return = 2 * 0.9 / EN_AW_7075.c
>>> s = paper_validation(pred, t_return=t_return)["S1:1"]
>>> s.peaks == s.n_reference_peaks > 0  # a prediction scored against itself
True
"""

from __future__ import annotations

import warnings

import numpy as np

from . import metrics

__all__ = ["paper_validation", "rigid_frame"]


def rigid_frame(coupled, force, mass: float | None):
    """The rigid-body motion of the reference under the load over the coupling's window
    (:func:`pyibs.metrics.rigid_body_motion` from the load's first sample, cut at the
    coupling's offset), the frame both scores remove from displacements and velocities;
    None for accelerations or without a ``mass``."""
    if mass is None or coupled.quantity == "acceleration":
        return None
    n, off = coupled.n_steps, coupled.offset
    return metrics.rigid_body_motion(force, mass, coupled.dt, off + n, coupled.quantity)[off:]


def paper_validation(prediction, *, t_return: float, mass: float | None = None) -> dict:
    """The paper-style score of every validated DOF of ``prediction``.

    Parameters
    ----------
    prediction : pyibs.prediction.Prediction
        With ``references`` (from :func:`pyibs.predict` or
        :func:`pyibs.prediction.predict_irfs` given a reference).
    t_return : float
        The reference rod's wave-return time ``2ℓ/c`` in s (the peaks' separation and,
        as for the raw score, the time tolerance's scale).
    mass : float, optional
        The reference's mass in kg: displacements and velocities are scored in the
        elastic frame (the rigid-body motion under the load removed), as the raw score.

    Returns
    -------
    dict[str, pyibs.metrics.PaperScore]
        Empty when the prediction has no references.
    """
    refs = prediction.references or {}
    if not refs:
        return {}
    res = prediction.coupled
    (force, *_) = prediction.force.values()
    rigid = rigid_frame(res, force, mass)
    dt = res.dt
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a diverged prediction
        for dof, y in refs.items():
            out[dof] = metrics.paper_score(
                np.asarray(y),
                np.array(res.response(dof)),
                dt,
                t_return=t_return,
                time_tol=prediction.time_tolerance,
                quantity=res.quantity,
                rigid_body=rigid,
                n_valid=res.n_valid,
            )
    return out
