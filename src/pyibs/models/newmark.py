"""Newmark (average acceleration) responses and IRFs of finite-element models.

The IRF uses the shifted-force Dirac: the Newmark run is driven by ``f_N[1] = 1/dt``
(zero elsewhere, so the initial acceleration is zero) and ``h[j] = y_N[j+1]``. A load
``f[k]`` is then reproduced exactly by the paper's convolution (delay 1) when the Newmark
reference is driven with ``f_N[k] = f[k-1]``: both are the same linear recursion. With this
convention even displacement IRFs have ``h[0] > 0``.

The same samples are the delay-0 IRF (``delay=0``): its convolution
``y[k] = Σ_{i≤k} h[k-i] f[i] dt`` is the Newmark run driven by ``f_N[k+1] = f[k]`` read
one step later, ``y[k] = y_N[k+1]`` (:func:`newmark_response` with ``delay=0``), and
``h[0]`` is the trapezoidal rule's direct term.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import scipy.linalg as sla

from .. import _validation as v
from ..signals import ImpulseResponse, Quantity
from .fe import FEModel

__all__ = ["newmark_run"]

BETA, GAMMA = 0.25, 0.5  # average acceleration: unconditionally stable, no numerical damping


def newmark_run(model: FEModel, loads: np.ndarray, dt: float) -> dict[str, np.ndarray]:
    """Integrate ``M a + C v + K d = Pᵀ f_N`` from rest with average acceleration.

    Parameters
    ----------
    model : FEModel
    loads : ndarray, shape (n_labels, n_cases, n_steps)
        Newmark load samples ``f_N[n]`` at the model's labelled DOFs, several cases at
        once; ``f_N[0]`` must be zero (the run starts at rest with zero acceleration).
    dt : float
        Step in s.

    Returns
    -------
    dict with "displacement", "velocity", "acceleration" of shape
    (n_labels, n_cases, n_steps), observed at the labelled DOFs.
    """
    _n_lab, n_cases, n_steps = loads.shape
    if np.any(loads[:, :, 0] != 0):
        raise ValueError("loads at step 0 must be zero: the run starts at rest")
    M, C, K, P = model.M, model.C, model.K, model.observe
    lu, piv = sla.lu_factor(M + GAMMA * dt * C + BETA * dt**2 * K)
    p = _generalized(P, loads)  # generalized loads, time first
    # LAPACK's getrs, the routine sla.lu_solve calls, without the 80 µs of checks and
    # batching scipy wraps around each of these thousands of small solves
    (getrs,) = sla.get_lapack_funcs(("getrs",), (lu, p))
    n_q = model.n_coords
    d = np.zeros((n_steps, n_q, n_cases))
    vel = np.zeros_like(d)
    acc = np.zeros_like(d)
    for n in range(n_steps - 1):
        d_pred = d[n] + dt * vel[n] + (0.5 - BETA) * dt**2 * acc[n]
        v_pred = vel[n] + (1 - GAMMA) * dt * acc[n]
        acc[n + 1], info = getrs(lu, piv, p[n + 1] - C @ v_pred - K @ d_pred)
        if info:  # pragma: no cover - only for an illegal argument
            raise ValueError(f"LAPACK getrs: illegal value in argument {-info}")
        d[n + 1] = d_pred + BETA * dt**2 * acc[n + 1]
        vel[n + 1] = v_pred + GAMMA * dt * acc[n + 1]
    return {
        q: _observed(P, arr)
        for q, arr in (("displacement", d), ("velocity", vel), ("acceleration", acc))
    }


def _generalized(P: np.ndarray, loads: np.ndarray) -> np.ndarray:
    """``p[n, q, c] = Σ_l P[l, q] loads[l, c, n]`` as one matrix product (BLAS).

    ``np.einsum`` without ``optimize`` runs these two contractions as its own loops, 10×
    slower at 20 000 steps; the product sums in another order (round-off only, and
    nothing at all for the 0/1 observation matrices of the rods).
    """
    return np.ascontiguousarray(np.tensordot(P, loads, axes=(0, 0)).transpose(2, 0, 1))


def _observed(P: np.ndarray, coords: np.ndarray) -> np.ndarray:
    """``y[l, c, n] = Σ_q P[l, q] coords[n, q, c]``, the labelled DOFs' histories."""
    return np.ascontiguousarray(np.tensordot(P, coords, axes=(1, 1)).transpose(0, 2, 1))


def newmark_irf(
    model: FEModel,
    dt: float,
    n_samples: int,
    quantity: Quantity,
    dofs: Sequence[str] | None = None,
    *,
    delay: int = 1,
) -> ImpulseResponse:
    """IRF matrix of an FE model at the given DOFs by Newmark integration.

    Parameters
    ----------
    model : FEModel
    dt : float
        Step in s.
    n_samples : int
        IRF length.
    quantity : {"displacement", "velocity", "acceleration"}
    dofs : sequence of str, optional
        Labelled DOFs for inputs and outputs (square matrix); default: every label
        ending in ":1" or ":2" (the rod ends).
    delay : {0, 1}
        Index convention of the result (module docstring): the same samples either way.

    Returns
    -------
    ImpulseResponse
        Square over ``dofs``, ``n_samples`` long.

    Examples
    --------
    The accelerance of the README's rod S1 at its two ends, the paper's sampling:

    >>> from pyibs.models import EN_AW_7075, Rod, bar, newmark_irf
    >>> h = newmark_irf(bar("S1", Rod(EN_AW_7075, 0.3), 20), 1 / 102_400, 2048, "acceleration")
    >>> h
    ImpulseResponse(2×2×2048, dt=9.76563e-06, acceleration, delay=1, outputs=['S1:1', 'S1:2'],
                    inputs=['S1:1', 'S1:2'])
    >>> bool(h.entry("S1:1", "S1:1")[0] > 0)  # the driving point moves first
    True
    >>> h.with_delay(0).n_samples  # the instantaneous form: a zero sample in front
    2049
    """
    dt = v.positive("dt", dt)
    v.choice("delay", delay, (0, 1))
    n = v.positive_int("n_samples", n_samples)
    v.choice("quantity", quantity, v.QUANTITIES)
    dofs = tuple(dofs) if dofs is not None else _ports(model)
    idx = model.index(dofs)
    loads = np.zeros((len(model.labels), len(dofs), n + 1))
    loads[idx, np.arange(len(dofs)), 1] = 1.0 / dt
    y = newmark_run(model, loads, dt)[quantity]
    return ImpulseResponse(y[idx][:, :, 1:], dt, dofs, dofs, quantity, delay=delay)


def newmark_response(
    model: FEModel,
    forces: Mapping[str, np.ndarray],
    dt: float,
    n_steps: int,
    quantity: Quantity,
    *,
    delay: int = 1,
) -> dict[str, np.ndarray]:
    """Newmark response to ``f[k]``, aligned with the convolution of ``delay``.

    The run is driven with ``f_N[k] = f[k-1]``; delay 1 returns ``y[k] = y_N[k]``, delay 0
    ``y[k] = y_N[k+1]`` (the response of :func:`newmark_irf` parts of that convention).
    Returns ``{label: y[0 .. n_steps-1]}`` for every labelled DOF of the model.
    """
    dt = v.positive("dt", dt)
    n = v.positive_int("n_steps", n_steps)
    v.choice("quantity", quantity, v.QUANTITIES)
    v.choice("delay", delay, (0, 1))
    skip = 1 - delay
    n += skip
    loads = np.zeros((len(model.labels), 1, n))
    for lab, f in forces.items():
        (k,) = model.index([lab])
        arr = v.finite_array(f"forces[{lab!r}]", f, ndim=1)[: n - 1]
        loads[k, 0, 1 : 1 + arr.size] = arr
    y = newmark_run(model, loads, dt)[quantity]
    return {lab: y[k, 0, skip:] for k, lab in enumerate(model.labels)}


def _ports(model: FEModel) -> tuple[str, ...]:
    ports = tuple(lab for lab in model.labels if lab.endswith((":1", ":2")))
    if not ports:
        raise ValueError("the model has no end DOFs ':1'/':2'; pass dofs explicitly")
    return ports
