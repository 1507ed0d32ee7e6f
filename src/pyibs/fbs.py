"""Frequency-based substructuring (LM-FBS) and its cross-check against IBS.

LM-FBS couples frequency response matrices with the interface of :func:`pyibs.couple`
(DOF labels and pairs ``(a, b)`` meaning ``y_a − y_b = 0``, ``(a, None)`` grounding a):
per frequency line, with ``Y`` the block-diagonal FRF matrix of the parts and ``B`` the
signed Boolean matrix of the pairs (:func:`pyibs.boolean_matrices`),

    Y_c = Y − Y Bᵀ (B Y Bᵀ)⁻¹ B Y.

The discrete system behind an IRF
---------------------------------
An IRF of ``delay`` d answers ``y[k] = dt Σ_i h[k − d − i] f[i]``: in z-transforms
``Y(z) = G(z) F(z)`` with ``G(z) = dt z⁻ᵈ H(z)``. IBS enforces ``B y[k] = 0`` at every
step, which is ``B G (F + Bᵀ Λ) = 0`` for the z-transforms: the coupled system is
``G_c = G − G Bᵀ (B G Bᵀ)⁻¹ B G``, LM-FBS on ``G``. So IBS and LM-FBS on the same
IRFs describe the same discrete system; what separates them in practice is the DFT.

The cross-check and its error bound
-----------------------------------
:func:`cross_check` evaluates ``G`` on ``N`` points of the circle ``|z| = e^{α}``
(``α = decay · dt``, an exponential window ``e^{−α k}`` on IRFs and force), couples
there, multiplies by the force's DFT, transforms back and removes the window. Sampling a
z-transform at N points periodises its sequence, and the window commutes with every
convolution (``(h w) * (f w) = (h * f) w`` for ``w[k] = e^{−α k}``), so for the coupled
response ``ỹ`` of the *stored* (truncated) IRFs

    y_FBS[k] = Σ_{p ≥ 0} e^{−α p N} ỹ[k + p N],       0 ≤ k < N.

IBS computes ``ỹ[k]`` exactly for ``k`` below the IRF length (a coupled response at step
k needs IRF samples up to k only), so for the compared steps

    |y_FBS[k] − y_IBS[k]| ≤ Σ_{p ≥ 1} e^{−α p N} |ỹ[k + p N]|
                          ≤ ε_wrap · sup_{m ≥ N} |ỹ[m]|,   ε_wrap = e^{−αN} / (1 − e^{−αN}),

plus round-off, which the removal of the window amplifies by up to ``e^{α (K − 1)}``
for K steps. Without a window (``decay = 0``) the wrap-around is not damped at all, and
free-free displacement or velocity FRFs make ``B G Bᵀ`` singular at DC; with one the
DC line sits off the circle. The default balances the two errors:
``α (N + K) = ln(1/u)`` (u the unit round-off) with ``N ≥ 4 K``, both near
``u^{N/(N+K)}`` relative.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import fft as sfft

from . import _validation as v
from ._interface import boolean_matrices
from ._repr import compact_repr
from .assembly import SINGULAR_CONDITION, couple
from .convolution import force_matrix
from .signals import Coupled, ImpulseResponse, Quantity

__all__ = [
    "CrossCheck",
    "FrequencyResponse",
    "couple_frf",
    "cross_check",
    "discrete_frf",
    "frf_response",
]

#: Unit round-off of float64: the error the default window balances against.
_U = float(np.finfo(np.float64).eps) / 2


@dataclass(frozen=True, eq=False)
class FrequencyResponse:
    """A frequency response matrix with DOF labels.

    Parameters
    ----------
    data : array_like, complex, shape (n_outputs, n_inputs, n_freqs)
        Response units per N (m/N for displacement …) at each line.
    frequencies : array_like, shape (n_freqs,)
        The lines in Hz.
    outputs, inputs : sequence of str
        DOF labels of the rows and columns.
    quantity : {"displacement", "velocity", "acceleration"}
    """

    data: np.ndarray
    frequencies: np.ndarray
    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    quantity: Quantity

    def __post_init__(self):
        set_ = object.__setattr__
        data = v.finite_array("data", self.data, ndim=3, dtype=complex)
        freqs = v.finite_array("frequencies", self.frequencies, ndim=1)
        if freqs.size != data.shape[2]:
            raise ValueError(
                f"frequencies has {freqs.size} lines, data {data.shape[2]} (shape {data.shape})"
            )
        set_(self, "data", v.readonly(data))
        set_(self, "frequencies", v.readonly(freqs))
        set_(self, "outputs", v.labels("outputs", self.outputs, data.shape[0]))
        set_(self, "inputs", v.labels("inputs", self.inputs, data.shape[1]))
        v.choice("quantity", self.quantity, v.QUANTITIES)

    @property
    def n_inputs(self) -> int:
        return self.data.shape[1]

    @property
    def n_outputs(self) -> int:
        return self.data.shape[0]

    def select(self, outputs=None, inputs=None) -> FrequencyResponse:
        """The sub-matrix for the given labels (in that order)."""
        outs = self.outputs if outputs is None else tuple(outputs)
        ins = self.inputs if inputs is None else tuple(inputs)
        for name, want, have in (("outputs", outs, self.outputs), ("inputs", ins, self.inputs)):
            missing = [lab for lab in want if lab not in have]
            if missing:
                raise ValueError(f"{name} {missing} are not in the FRF's {name} {have}")
        ro = [self.outputs.index(lab) for lab in outs]
        ci = [self.inputs.index(lab) for lab in ins]
        return FrequencyResponse(
            self.data[np.ix_(ro, ci)], self.frequencies, outs, ins, self.quantity
        )


# ------------------------------------------------------------------------ kernels
def couple_arrays(y: np.ndarray, b: np.ndarray) -> np.ndarray:
    """LM-FBS kernel: ``Y − Y Bᵀ (B Y Bᵀ)⁻¹ B Y`` per line.

    ``y`` (n, n, n_freqs) block-diagonal FRFs, ``b`` (p, n). Raises ValueError naming
    the first line whose interface matrix ``B Y Bᵀ`` is singular.
    """
    yl = np.moveaxis(y, 2, 0)  # (F, n, n)
    yb = yl @ b.T  # (F, n, p)
    by = b @ yl  # (F, p, n)
    z = b @ yb  # (F, p, p)
    cond = np.linalg.cond(z)
    bad = ~np.isfinite(cond) | (cond > SINGULAR_CONDITION)
    if np.any(bad):
        k = int(np.argmax(bad))
        raise ValueError(
            f"the interface matrix B Y Bᵀ is singular at line {k} (condition number "
            f"{cond[k]:.3g}); free-free FRFs are singular at DC: use a window (decay) "
            "or supported parts"
        )
    return np.moveaxis(yl - yb @ np.linalg.solve(z, by), 0, 2)


def _block_diagonal(parts: Sequence[FrequencyResponse]) -> np.ndarray:
    n = sum(p.n_inputs for p in parts)
    out = np.zeros((n, n, parts[0].data.shape[2]), dtype=complex)
    k = 0
    for p in parts:
        m = p.n_inputs
        out[k : k + m, k : k + m] = p.data
        k += m
    return out


def _check_parts(parts: Sequence[FrequencyResponse]) -> list[FrequencyResponse]:
    parts = list(parts)
    if not parts:
        raise ValueError("substructures must hold at least one FrequencyResponse")
    first = parts[0]
    for s, p in enumerate(parts):
        if not isinstance(p, FrequencyResponse):
            raise ValueError(
                f"substructures[{s}] is a {type(p).__name__}, not a FrequencyResponse"
            )
        if p.outputs != p.inputs:
            raise ValueError(
                f"substructures[{s}] must be square with identical output and input labels, "
                f"got outputs {p.outputs} and inputs {p.inputs}"
            )
        if p.quantity != first.quantity:
            raise ValueError(
                f"substructures[{s}] is {p.quantity}, substructures[0] {first.quantity}"
            )
        if p.frequencies.shape != first.frequencies.shape or np.any(
            p.frequencies != first.frequencies
        ):
            raise ValueError(f"substructures[{s}] has other frequency lines than substructures[0]")
    return parts


def _rigid(interface) -> list[tuple[str, str | None]]:
    pairs = []
    for k, pair in enumerate(interface):
        pair = tuple(pair)
        if len(pair) != 2:
            raise ValueError(
                f"interface[{k}] = {pair!r}: LM-FBS here couples rigid pairs (a, b) or "
                "(a, None) only"
            )
        pairs.append(pair)
    return pairs


def couple_frf(
    substructures: Sequence[FrequencyResponse], interface: Sequence[tuple]
) -> FrequencyResponse:
    """LM-FBS: the coupled FRF matrix of the parts at every DOF of every part.

    Parameters
    ----------
    substructures : sequence of FrequencyResponse
        Square FRF matrices on the same lines, one quantity, labels unique across parts.
    interface : sequence of (str, str | None)
        Rigid pairs as for :func:`pyibs.couple` (compatibility in the FRFs' quantity).

    Returns
    -------
    FrequencyResponse
        ``Y − Y Bᵀ (B Y Bᵀ)⁻¹ B Y`` with the labels of all parts in order (interface
        DOFs appear once per side).
    """
    parts = _check_parts(substructures)
    b = np.concatenate(boolean_matrices(parts, _rigid(interface)), axis=1)
    labels = tuple(lab for p in parts for lab in p.inputs)
    data = couple_arrays(_block_diagonal(parts), b)
    return FrequencyResponse(data, parts[0].frequencies, labels, labels, parts[0].quantity)


# ------------------------------------------------------------ discrete FRFs of IRFs
def _window_rate(decay: float, dt: float) -> float:
    return float(decay) * dt


def discrete_frf(irf: ImpulseResponse, n_fft: int, *, decay: float = 0.0) -> FrequencyResponse:
    """``G = dt z⁻ᵈ H(z)`` on ``n_fft`` points of ``|z| = e^{decay·dt}`` (``rfft`` lines).

    The IRF ``h[j]`` acts at ``(j + delay) dt``; windowed by ``e^{−decay t}`` there, it
    is the sequence whose DFT, times the DFT of a force windowed the same way, gives the
    windowed response (module docstring). ``decay`` in 1/s (0: no window).
    """
    n = v.positive_int("n_fft", n_fft)
    if not (math.isfinite(decay) and decay >= 0):
        raise ValueError(f"decay={decay!r} must be a finite number >= 0 (1/s)")
    d, dt = irf.delay, irf.dt
    seq = np.zeros((*irf.data.shape[:2], irf.n_samples + d))
    seq[:, :, d:] = irf.data * dt
    seq *= np.exp(-_window_rate(decay, dt) * np.arange(seq.shape[2]))
    if seq.shape[2] > n:  # a DFT of N points periodises: fold the tail onto the period
        pad = -seq.shape[2] % n
        seq = np.pad(seq, ((0, 0), (0, 0), (0, pad))).reshape(*seq.shape[:2], -1, n).sum(axis=2)
    spec = sfft.rfft(seq, n, axis=-1)
    freqs = sfft.rfftfreq(n, dt)
    return FrequencyResponse(spec, freqs, irf.outputs, irf.inputs, irf.quantity)


def frf_response(
    frf: FrequencyResponse,
    forces: Mapping[str, np.ndarray],
    n_steps: int,
    *,
    dt: float,
    decay: float = 0.0,
) -> dict[str, np.ndarray]:
    """Responses ``y[0..n_steps-1]`` of a discrete FRF (:func:`discrete_frf`) to forces.

    ``y = e^{decay·t} · IDFT(G · DFT(e^{−decay·t} f))`` with the FFT length of the FRF
    (``2 (n_freqs − 1)``); forces longer than it are refused (they would wrap).
    """
    n_fft = 2 * (frf.data.shape[2] - 1)
    n = v.positive_int("n_steps", n_steps)
    if n > n_fft:
        raise ValueError(f"n_steps={n} exceeds the FFT length {n_fft} of the FRF")
    dt = v.positive("dt", dt)
    alpha = _window_rate(decay, dt)
    lengths = [np.asarray(f).size for f in forces.values()]
    f = force_matrix(forces, frf.inputs, max([n, *lengths]))
    if f.shape[1] > n_fft:
        raise ValueError(f"forces of {f.shape[1]} samples exceed the FFT length {n_fft}")
    f = f * np.exp(-alpha * np.arange(f.shape[1]))
    spec = np.einsum("oiw,iw->ow", frf.data, sfft.rfft(f, n_fft, axis=-1))
    y = sfft.irfft(spec, n_fft, axis=-1)[:, :n] * np.exp(alpha * np.arange(n))
    return {lab: y[k] for k, lab in enumerate(frf.outputs)}


# ------------------------------------------------------------------- the cross-check
@dataclass(frozen=True, eq=False)
class CrossCheck:
    """IBS and LM-FBS on the same IRFs and force (see the module docstring).

    Attributes
    ----------
    ibs : Coupled
        :func:`pyibs.couple`'s result.
    fbs : dict[str, ndarray]
        LM-FBS responses at the same DOFs and steps.
    difference : dict[str, float]
        ``max |y_FBS − y_IBS| / max |y_IBS|`` per DOF over the compared steps.
    n_fft, decay : int, float
        FFT length and window rate (1/s).
    wrap_factor : float or None
        ``ε_wrap = e^{−αN} / (1 − e^{−αN})``: the wrap-around bound per unit of
        ``sup_{m≥N} |ỹ[m]|`` (module docstring); None without a window (no bound).
    amplification : float
        ``e^{α (K−1)}``: how much removing the window amplifies round-off.
    """

    __repr__ = compact_repr  # a line, not the data (pyibs._repr)

    ibs: Coupled
    fbs: dict
    difference: dict
    n_fft: int
    decay: float
    wrap_factor: float | None
    amplification: float

    @property
    def worst(self) -> float:
        """The largest relative difference over the DOFs."""
        return max(self.difference.values())

    def summary(self) -> dict:
        """JSON-ready figures of the check."""
        return {
            "n_steps": self.ibs.n_steps,
            "n_fft": self.n_fft,
            "decay_per_s": self.decay,
            "wrap_factor": self.wrap_factor,
            "amplification": self.amplification,
            "stable": self.ibs.stable,
            "worst_relative_difference": self.worst,
            "relative_difference": dict(self.difference),
        }


def default_window(n_steps: int, n_samples: int, dt: float) -> tuple[int, float]:
    """FFT length ``N ≥ 4 max(K, L)`` and the decay (1/s) with ``α (N + K) = ln(1/u)``."""
    n_fft = sfft.next_fast_len(4 * max(n_steps, n_samples), real=True)
    return n_fft, math.log(1 / _U) / ((n_fft + n_steps) * dt)


def cross_check(
    substructures: Sequence[ImpulseResponse],
    interface: Sequence[tuple],
    forces: Mapping[str, np.ndarray],
    n_steps: int | None = None,
    *,
    n_fft: int | None = None,
    decay: float | None = None,
    method: str = "auto",
) -> CrossCheck:
    """Compare IBS with LM-FBS on the same IRFs and forces.

    Parameters
    ----------
    substructures, interface, forces, n_steps, method
        As for :func:`pyibs.couple` (rigid pairs only). When the shift rule applies,
        LM-FBS couples the same shifted IRFs.
    n_fft : int, optional
        DFT length N (default ``≥ 4 max(K, L)``, see :func:`default_window`).
    decay : float, optional
        Exponential window rate in 1/s (default: balanced against round-off, module
        docstring; 0 for none).

    Returns
    -------
    CrossCheck
    """
    parts = list(substructures)
    pairs = _rigid(interface)
    ibs = couple(parts, pairs, forces, n_steps, method=method)
    if ibs.shifted:  # the coupling used the shifted IRFs: so does LM-FBS
        parts = [p.shifted(1) for p in parts]
    k, dt = ibs.n_steps, ibs.dt
    n_def, d_def = default_window(k, min(p.n_samples for p in parts), dt)
    n = n_def if n_fft is None else v.positive_int("n_fft", n_fft)
    decay = (
        (d_def if n_fft is None else math.log(1 / _U) / ((n + k) * dt)) if decay is None else decay
    )
    frfs = [discrete_frf(p, n, decay=decay) for p in parts]
    coupled = couple_frf(frfs, pairs)
    fbs = frf_response(coupled, forces, k, dt=dt, decay=decay)
    diff = {}
    for lab, y in fbs.items():
        ref = ibs.responses[lab][: ibs.n_valid]
        scale = float(np.abs(ref).max()) if ref.size else 0.0
        err = float(np.abs(y[: ibs.n_valid] - ref).max()) if ref.size else 0.0
        diff[lab] = err / scale if scale > 0 else err
    q = math.exp(-_window_rate(decay, dt) * n)
    return CrossCheck(
        ibs=ibs,
        fbs=fbs,
        difference=diff,
        n_fft=n,
        decay=float(decay),
        wrap_factor=q / (1 - q) if q < 1 else None,
        amplification=math.exp(_window_rate(decay, dt) * (k - 1)),
    )
