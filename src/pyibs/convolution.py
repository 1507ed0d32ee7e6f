"""Discrete Duhamel convolution in the index convention named by ``delay``.

delay 1 (the paper's Cauchy product, Eq. 2):  ``y[k] = Σ_{i=0}^{k-1} h[k-1-i] f[i] dt``
delay 0 (instantaneous form):                 ``y[k] = Σ_{i=0}^{k}   h[k-i]   f[i] dt``

Both are the full linear convolution ``c = h * f`` read as ``y[k] = dt c[k - delay]``.
The kernel :func:`convolve_arrays` works on stacked arrays (several outputs, inputs and
load cases at once) and picks direct or FFT evaluation by size; the two paths agree to
round-off.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import fft as sfft

from . import _validation as v
from .signals import ImpulseResponse

__all__ = ["BackConvolution", "back_convolution", "convolve", "convolve_arrays"]

#: Below this product of IRF and force lengths the direct sum is cheaper than FFTs.
#: Measured for one IRF entry and one force (``convolve_arrays``, 1 thread, the 2-core
#: development machine, Dec 2026): direct 34 µs against FFT 60 µs at 2¹⁷, 51 against 63 µs
#: at 2¹⁸, FFT ahead at 2¹⁹ (92 against 71 µs); 2¹⁷ stays on the safe side of the crossover.
DIRECT_MAX_WORK = 2**17


def convolve_arrays(
    h: np.ndarray,
    f: np.ndarray,
    n_steps: int,
    *,
    dt: float = 1.0,
    delay: int = 1,
    method: Literal["auto", "direct", "fft"] = "auto",
) -> np.ndarray:
    """Stacked discrete convolution, the kernel under :func:`convolve`.

    Parameters
    ----------
    h : ndarray, shape (n_out, n_in, n_h)
        IRF samples.
    f : ndarray, shape (n_in, n_cases, n_f)
        Force samples of ``n_cases`` independent load cases.
    n_steps : int
        Number of response samples to return.
    dt : float
        Step in s (multiplies the sum).
    delay : {0, 1}
        Index convention.
    method : {"auto", "direct", "fft"}
        Evaluation path.

    Returns
    -------
    ndarray, shape (n_out, n_cases, n_steps)
        ``y[k]`` for ``k = 0 .. n_steps-1``; terms that would need ``h`` or ``f`` beyond
        their stored length are zero.
    """
    n_out, n_in, _n_h = h.shape
    n_cases = f.shape[1]
    # only samples that can reach y[n_steps-1] matter
    n_need = max(n_steps - delay, 0)
    h = h[:, :, :n_need]
    f = f[:, :, :n_need]
    out = np.zeros((n_out, n_cases, n_steps))
    if n_need == 0 or h.shape[2] == 0 or f.shape[2] == 0:
        return out
    lh, lf = h.shape[2], f.shape[2]
    if method == "auto":
        method = "direct" if lh * lf <= DIRECT_MAX_WORK else "fft"
    if method == "direct":
        c = np.zeros((n_out, n_cases, lh + lf - 1))
        for o in range(n_out):
            for i in range(n_in):
                if not h[o, i].any():
                    continue
                for j in range(n_cases):
                    c[o, j] += np.convolve(h[o, i], f[i, j])
    elif method == "fft":
        n_fft = sfft.next_fast_len(lh + lf - 1, real=True)
        hf = sfft.rfft(h, n_fft, axis=-1)
        ff = sfft.rfft(f, n_fft, axis=-1)
        c = sfft.irfft(np.einsum("oiw,icw->ocw", hf, ff), n_fft, axis=-1)
    else:
        raise ValueError(f"method={method!r} must be one of ('auto', 'direct', 'fft')")
    n_copy = min(n_steps - delay, c.shape[2])
    out[:, :, delay : delay + n_copy] = c[:, :, :n_copy] * dt
    return out


def convolve(
    irf: ImpulseResponse,
    forces: Mapping[str, np.ndarray],
    n_steps: int | None = None,
    *,
    method: Literal["auto", "direct", "fft"] = "auto",
) -> dict[str, np.ndarray]:
    """Response of a structure to forces, in the IRF's own index convention.

    Parameters
    ----------
    irf : ImpulseResponse
        IRF matrix (any number of outputs and inputs).
    forces : dict[str, array_like]
        Force samples ``f[0..]`` in N per input label; inputs not named carry no force.
        Forces shorter than ``n_steps`` are zero-padded, longer ones are cut.
    n_steps : int, optional
        Response samples to return; default ``irf.n_samples``. At most
        ``irf.n_samples + irf.delay`` (the last sample the stored IRF fully determines).
    method : {"auto", "direct", "fft"}
        Evaluation path; "auto" picks by size.

    Returns
    -------
    dict[str, ndarray]
        ``{output label: y[0 .. n_steps-1]}`` in the IRF's quantity.
    """
    limit = irf.n_samples + irf.delay
    n = irf.n_samples if n_steps is None else v.positive_int("n_steps", n_steps)
    if n > limit:
        raise ValueError(
            f"n_steps={n} exceeds what the IRF of {irf.n_samples} samples determines "
            f"({limit} with delay={irf.delay})"
        )
    f = force_matrix(forces, irf.inputs, n)
    y = convolve_arrays(irf.data, f[:, None, :], n, dt=irf.dt, delay=irf.delay, method=method)
    return {lab: y[k, 0] for k, lab in enumerate(irf.outputs)}


def force_matrix(forces: Mapping[str, np.ndarray], labels, n: int) -> np.ndarray:
    """Stack a ``{label: samples}`` mapping into ``(len(labels), n)``, zero-padded or cut."""
    if not isinstance(forces, Mapping):
        raise ValueError(f"forces must be a mapping {{label: samples}}, got {type(forces)}")
    pos = {lab: k for k, lab in enumerate(labels)}
    out = np.zeros((len(labels), n))
    for lab, samples in forces.items():
        if lab not in pos:
            raise ValueError(f"forces names DOF {lab!r}, which is not one of {tuple(labels)}")
        arr = v.finite_array(f"forces[{lab!r}]", samples, ndim=1)
        m = min(arr.size, n)
        out[pos[lab], :m] = arr[:m]
    return out


# -- back-convolution (METHOD.md §3) ------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BackConvolution:
    """Identified IRF convolved with the measured forces, against the measured responses.

    Attributes
    ----------
    predicted : ndarray, shape (n_impacts, n_outputs, n_steps)
        ``y_bc[k]``: the IRF column of the test's input convolved with each force.
    measured : ndarray, shape (n_impacts, n_outputs, n_steps)
        The measured responses in the same window.
    error : ndarray, shape (n_impacts, n_outputs, n_steps)
        ``(y_bc − y) / max_k |y|``: the error normalised to the highest magnitude of the
        measured response within the window (the paper's relative error).
    outputs : tuple of str
    dt : float
        Step in s.
    """

    predicted: np.ndarray
    measured: np.ndarray
    error: np.ndarray
    outputs: tuple[str, ...]
    dt: float

    def __post_init__(self):
        for name in ("predicted", "measured", "error"):
            object.__setattr__(self, name, v.readonly(np.asarray(getattr(self, name), float)))

    @property
    def n_steps(self) -> int:
        return self.error.shape[2]

    @property
    def time(self) -> np.ndarray:
        return np.arange(self.n_steps) * self.dt

    @property
    def peak_error(self) -> np.ndarray:
        """``max_k |error|`` per impact and output, shape (n_impacts, n_outputs)."""
        return np.abs(self.error).max(axis=2)

    @property
    def summary(self) -> dict[str, float]:
        """The summary figure per output: mean over impacts of :attr:`peak_error`."""
        return dict(zip(self.outputs, self.peak_error.mean(axis=0).tolist(), strict=True))


def back_convolution(irf: ImpulseResponse, test, *, n_steps: int | None = None) -> BackConvolution:
    """Convolve an identified IRF with each measured force and compare with the response.

    Parameters
    ----------
    irf : ImpulseResponse
        Must contain the test's outputs and its input (e.g. from
        :func:`pyibs.estimate_irf` on the same test).
    test : ImpactTest
        Aligned, force-windowed records.
    n_steps : int, optional
        Window length in samples; default ``min(test.n_samples, irf.n_samples +
        irf.delay)``, the part of the records that the stored IRF fully determines.

    Returns
    -------
    BackConvolution
    """
    limit = min(test.n_samples, irf.n_samples + irf.delay)
    n = limit if n_steps is None else v.positive_int("n_steps", n_steps)
    if n > limit:
        raise ValueError(
            f"n_steps={n} exceeds min(record length {test.n_samples}, IRF length "
            f"{irf.n_samples} + delay {irf.delay}) = {limit}"
        )
    if irf.dt != test.dt:
        raise ValueError(f"irf has dt={irf.dt!r} but the test dt={test.dt!r}")
    h = irf.select(outputs=test.outputs, inputs=(test.input,)).data
    y_bc = convolve_arrays(h, test.forces[None, :, :], n, dt=irf.dt, delay=irf.delay)
    y_bc = np.moveaxis(y_bc, 1, 0)  # (n_impacts, n_outputs, n)
    meas = test.responses[:, :, :n]
    scale = np.abs(meas).max(axis=2, keepdims=True)
    if np.any(scale == 0):
        raise ValueError("a measured response is zero throughout the window")
    return BackConvolution(y_bc, meas, (y_bc - meas) / scale, test.outputs, irf.dt)
