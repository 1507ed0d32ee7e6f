"""Discrete Duhamel convolution in the index convention named by ``delay``.

delay 1 (the paper's Cauchy product, Eq. 2):  ``y[k] = Σ_{i=0}^{k-1} h[k-1-i] f[i] dt``
delay 0 (instantaneous form):                 ``y[k] = Σ_{i=0}^{k}   h[k-i]   f[i] dt``

Both are the full linear convolution ``c = h * f`` read as ``y[k] = dt c[k - delay]``.
The kernel :func:`convolve_arrays` works on stacked arrays (several outputs, inputs and
load cases at once) and picks direct or FFT evaluation by size; the two paths agree to
round-off.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy import fft as sfft

from . import _validation as v
from .signals import ImpulseResponse

__all__ = ["convolve_arrays"]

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
    rows: Sequence[int] | None = None,
    cols: Sequence[int] | None = None,
) -> np.ndarray:
    """Stacked discrete convolution, the kernel under :func:`convolve`.

    Parameters
    ----------
    h : ndarray, shape (n_out, n_in, n_h)
        IRF samples.
    f : ndarray, shape (n_in, n_cases, n_f)
        Force samples of ``n_cases`` independent load cases (``len(cols)`` inputs when
        ``cols`` is given).
    n_steps : int
        Number of response samples to return.
    dt : float
        Step in s (multiplies the sum).
    delay : {0, 1}
        Index convention.
    method : {"auto", "direct", "fft"}
        Evaluation path.
    rows, cols : sequence of int, optional
        Convolve only the entries ``h[rows][:, cols]``, without copying more of ``h``
        than one block of rows at a time (the coupling's responses at a few DOFs).

    Returns
    -------
    ndarray, shape (len(rows) or n_out, n_cases, n_steps)
        ``y[k]`` for ``k = 0 .. n_steps-1``; terms that would need ``h`` or ``f`` beyond
        their stored length are zero.

    Inputs whose forces are zero throughout contribute nothing and are skipped, and so
    are the forces' trailing zeros (an impact is short, its record is not); "auto"
    chooses the path by the lengths that remain. The FFT path transforms
    :data:`FFT_BLOCK_BYTES` of spectra of ``h`` at a time, so its memory stays bounded
    whatever the number of outputs.
    """
    rows = np.arange(h.shape[0]) if rows is None else np.asarray(rows, dtype=int)
    cols = np.arange(h.shape[1]) if cols is None else np.asarray(cols, dtype=int)
    n_cases = f.shape[1]
    # only samples that can reach y[n_steps-1] matter
    n_need = max(n_steps - delay, 0)
    out = np.zeros((rows.size, n_cases, n_steps))
    f = f[:, :, :n_need]
    loaded = f.any(axis=(1, 2)) if f.size else np.zeros(f.shape[0], dtype=bool)
    if rows.size == 0 or not loaded.any() or h.shape[2] == 0:
        return out
    f, cols = f[loaded], cols[loaded]
    lf = int(np.flatnonzero(f.any(axis=(0, 1)))[-1]) + 1
    f = f[:, :, :lf]
    lh = min(h.shape[2], n_need)
    if method == "auto":
        method = "direct" if lh * lf <= DIRECT_MAX_WORK else "fft"
    n_copy = min(n_steps - delay, lh + lf - 1)
    target = out[:, :, delay : delay + n_copy]
    if method == "direct":
        c = np.zeros((rows.size, n_cases, lh + lf - 1))
        for o, row in enumerate(rows):
            for i, col in enumerate(cols):
                if not h[row, col, :lh].any():
                    continue
                for j in range(n_cases):
                    c[o, j] += np.convolve(h[row, col, :lh], f[i, j])
        np.multiply(c[:, :, :n_copy], dt, out=target)
    elif method == "fft":
        _fft_convolve(h, rows, cols, f, lh, target, dt)
    else:
        raise ValueError(f"method={method!r} must be one of ('auto', 'direct', 'fft')")
    return out


#: Bytes of IRF spectra the FFT path of :func:`convolve_arrays` holds at a time: large
#: enough for long blocks of BLAS-friendly work, small enough to stay far below the
#: size of the IRF matrix itself (12 × 12 entries of 2¹⁷ samples take 150 MB as data,
#: 300 MB as spectra).
FFT_BLOCK_BYTES = 2**25


def _fft_convolve(h, rows, cols, f, lh: int, target: np.ndarray, dt: float) -> None:
    """``target = dt · (h[rows][:, cols, :lh] * f)[..., :n]`` (linear convolutions, n the
    length of ``target``) by FFT, the rows of ``h`` in blocks."""
    lf, n = f.shape[2], target.shape[2]
    n_fft = sfft.next_fast_len(lh + lf - 1, real=True)
    n_w = n_fft // 2 + 1
    ff = sfft.rfft(f, n_fft, axis=-1)  # (n_in, c, w), once for every block of rows
    block = max(1, FFT_BLOCK_BYTES // (16 * n_w * cols.size))
    pad = np.zeros((min(block, rows.size), cols.size, n_fft))
    spec = np.empty((pad.shape[0], cols.size, n_w), dtype=complex)
    for o0 in range(0, rows.size, block):
        o1 = min(o0 + block, rows.size)
        for o, row in enumerate(rows[o0:o1]):
            for i, col in enumerate(cols):
                pad[o, i, :lh] = h[row, col, :lh]  # the tail stays zero
        hf = _rfft(pad[: o1 - o0], spec[: o1 - o0])
        c = sfft.irfft(np.einsum("oiw,icw->ocw", hf, ff), n_fft, axis=-1)
        np.multiply(c[:, :, :n], dt, out=target[o0:o1])


# numpy >= 2 writes FFTs into a given buffer: reusing it saves the page faults of a fresh
# output per block, a third of the transform's time at 2¹⁸ points
_FFT_OUT = np.lib.NumpyVersion(np.__version__) >= "2.0.0"


def _rfft(x: np.ndarray, out: np.ndarray) -> np.ndarray:
    if _FFT_OUT:
        return np.fft.rfft(x, axis=-1, out=out)
    return sfft.rfft(x, axis=-1)  # pragma: no cover - numpy < 2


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

    Examples
    --------
    The velocities of rod S1 under a hammer pulse at its end 1, by convolution of its
    Newmark IRFs; they are the Newmark integration's own response to the pulse.

    >>> import numpy as np
    >>> import pyibs
    >>> from pyibs.models import EN_AW_7075, Rod, bar, newmark_irf, newmark_response
    >>> dt = 1 / 102_400
    >>> model = bar("S1", Rod(EN_AW_7075, 0.3), 20)
    >>> irf = newmark_irf(model, dt, 512, "velocity")
    >>> force = {"S1:1": np.hanning(20) * 100.0}  # N
    >>> y = pyibs.convolve(irf, force)
    >>> sorted(y), y["S1:2"].shape
    (['S1:1', 'S1:2'], (512,))
    >>> exact = newmark_response(model, force, dt, 512, "velocity")["S1:2"]
    >>> bool(np.allclose(y["S1:2"], exact, rtol=0, atol=1e-9 * np.abs(exact).max()))
    True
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
