"""The suite's one tolerance policy for results that must agree to round-off.

The rule
--------
A round-off bound is never a number read off one machine. It is

    bound = c · λ √n · u · κ

- ``u`` is the unit round-off of the arithmetic (2⁻⁵³ for float64; for a decimal file
  format of d digits its representation unit, :func:`decimal_unit`);
- ``n`` is the growth the computation states: the length of its longest recurrence or
  sum (the steps of a coupling or a Newmark run, the samples behind a normal matrix,
  the depth log₂ N of an FFT, the roundings of a closed formula);
- ``κ`` is a condition number computed from the test's own inputs by a first-order
  rounding analysis of the computation: every operation's rounding is a local error of
  relative size u times the size of its terms, carried to the compared output by the
  computation's own linear response, so κ = (size of the carried local terms) /
  (size of the output). One function per kind of computation:
  :func:`coupling_condition` (IBS: the right-hand side, the history sums, the responses;
  FFT convolutions and the fast solver's block updates err normwise, term-by-term sums
  componentwise), :func:`volterra_condition` and :func:`residual_condition` (the
  Volterra kernels), :func:`newmark_condition` (an average-acceleration run, carried by
  the model's response to unit forces), :func:`normal_condition` and
  :func:`spectral_condition` (the time- and frequency-domain estimators),
  :func:`convolution_condition`, :func:`zero_phase_condition`, :func:`formula_bound`
  (closed formulas, κ = 1); :func:`linearized` and :func:`nonlinear_bounds` judge
  couplings with interface laws on their stiffest tangent;
- ``c`` counts the computations compared: two float64 computations of one answer both
  err (``computations=2``); against an extended-precision reference only one does.

Why λ√n and not n. The worst-case bound of a length-n recurrence is γₙ = nu/(1 − nu)
(Higham, *Accuracy and Stability of Numerical Algorithms*, 2nd ed., §3); it assumes every
rounding has the worst sign. Roundings of independent operations behave as zero-mean
random variables (Higham & Mary, SIAM J. Sci. Comput. 41, 2019): for one rounding the
deviation exceeds λ standard deviations with probability 2 exp(−λ²/2) ≈ 3·10⁻⁸ at
λ = 6 (:data:`LAMBDA`); their theorem for a length-n sum multiplies that by n, and a
test checks many sums, so this is a design basis, not a guarantee — the measured
headroom at every site (below) is the evidence. For the same reason roundings of
different steps, carried by a linear response, add in quadrature (the ``rss`` of the
condition functions), while errors that may keep their sign from step to step — an
input's own error, an iteration's tolerance — are carried without cancellation
(``rss=False``) and without the √n.

Extended precision. Where no formula describes the reference, it is computed in
``np.longdouble`` (x87 on Linux x86-64, u = 2⁻⁶⁴; where the platform's longdouble is
float64 the bounds count the reference as a second computation, :data:`REFERENCE`):
the Newmark runs of the assembled models and the
parts' IRFs (:func:`newmark_irf_ld`, :func:`newmark_response_ld`,
:func:`free_response_ld`), the state-space parts of ``test_delay``. Their error is then
three orders below the float64 one, and the bound is the computation under test's alone.
An input that carries float64 error of its own (the library's Newmark IRFs, estimated
IRFs) enters with its error measured against such a reference.

Tightness. A loose bound passes everything, so each kind of bound also fails, at least
once in the suite, for the same computation at float32 precision
(:meth:`Roundoff.fails_in_float32`). Where the library computes in float64 whatever it
is given, the check rounds the computation's inputs to float32 (:func:`to_float32`), or
its normal equations (:func:`normal_solve_float32`), or runs the same recursion in
float32 (``newmark_run_ld(dtype=np.float32)``). This catches a bound that is looser than
float32 rounding, not every loose bound: a bound 10³ times above float64's error still
passes it; the headroom report shows where bounds are loose.

Headroom. Every checked site records measured error ÷ bound (:class:`Roundoff`); the
suite prints the five tightest sites at the end of a run and writes them all to
``.pytest_cache/headroom.json`` (``python tests/tolerance.py FILE`` prints them again,
as CI does). Another OpenBLAS kernel on the same versions moved the old tests' errors by
up to ~4× (measured when this policy was commissioned), so every site keeps ≥ 10×
headroom on the development machine; CI prints it, it does not enforce it (a machine
is not the judge of a bound).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.signal as ss
from scipy import fft as sfft

from pyibs import (
    ImpulseResponse,
    InstabilityWarning,
    InterfaceLaw,
    Joint,
    boolean_matrices,
    couple,
)
from pyibs._volterra import DivergenceGuard, solve_stepping
from pyibs.convolution import DIRECT_MAX_WORK, convolve_arrays
from pyibs.estimation import normal_equations

U = float(np.finfo(np.float64).eps) / 2  # unit round-off of float64, 2⁻⁵³
QUANTITIES = ("displacement", "velocity", "acceleration")
LAMBDA = 6.0  # Higham & Mary's λ: the bound fails with probability < 1e-7


def roundoff_bound(kappa: float, n: int, *, computations: int = 1, u: float = U) -> float:
    """``computations · λ √n · u · κ``: the policy's bound on a relative error."""
    if not (math.isfinite(kappa) and kappa > 0 and n >= 1):
        raise ValueError(f"need a finite positive condition number and n ≥ 1, got {kappa=}, {n=}")
    return computations * LAMBDA * math.sqrt(n) * u * kappa


def decimal_unit(digits: int) -> float:
    """Unit round-off of a decimal format with ``digits`` significant digits: ½·10^(1−d).

    The representation error of a value written so (ASCII UFF 58 writes 12): the ``u`` of
    the policy for a file's values.
    """
    return 0.5 * 10.0 ** (1 - digits)


def formula_bound(n_ops: int, *, computations: int = 1) -> float:
    """The bound for a closed formula of ``n_ops`` roundings and condition 1 (products,
    quotients, sums of terms of one sign): ``computations · λ √n · u``."""
    return roundoff_bound(1.0, n_ops, computations=computations)


def db_bound(relative: float) -> float:
    """A relative error of a gain, ``relative``, as an error in dB: 20 log₁₀(1 + r)."""
    return 20 * math.log10(1 + relative)


def zero_phase_condition(factor: int, design: str, x: np.ndarray) -> float:
    """κ of ``pyibs.filtering.lowpass_array(x, factor, design=design)`` (1-D ``x``).

    Recursive designs (forward-backward second-order sections, ``sosfiltfilt``): each
    section's update rounds at the size of its terms, ``|b| * |x_s| + |a| * |y_s|``
    (its input and output); that local error is carried to the output by the section's
    own recursion 1/A_s, the sections after it, and — for the forward pass — the whole
    backward pass (at most its ℓ2 norm); errors of different steps add in quadrature,
    those of different sections are summed. A low corner makes 1/A_s ring long: the
    noise gains, not the filter's impulse response, carry the rounding.

    The FIR design (``oaconvolve``) sums through FFT blocks: its error is normwise,
    ``‖taps‖₂ ‖x‖₂`` (Higham, §24.1), plus the direct terms ``|taps| * |x|``.
    """
    from pyibs.filtering import filter_design, lowpass_array

    x = np.asarray(x, dtype=float)
    y = lowpass_array(x, factor, design=design)
    coef = filter_design(factor, design)
    if design == "fir":
        direct = np.convolve(np.abs(coef), np.abs(x)).max()
        return float((direct + np.linalg.norm(coef) * np.linalg.norm(x)) / np.abs(y).max())
    impulse = np.zeros(x.size)
    impulse[0] = 1.0
    whole = np.linalg.norm(ss.sosfilt(coef, impulse))  # ℓ2 norm of one pass
    total = 0.0
    signal_in = x
    for backward in (False, True):
        for k, sec in enumerate(coef):
            signal_out = ss.sosfilt(sec[None], signal_in)
            local = np.convolve(np.abs(sec[:3]), np.abs(signal_in))[: x.size]
            local += np.convolve(np.abs(sec[3:]), np.abs(signal_out))[: x.size]
            noise = np.vstack([[1.0, 0.0, 0.0, *sec[3:]], coef[k + 1 :]])
            gain = ss.sosfilt(noise, impulse)
            spread = np.sqrt(np.convolve(gain**2, local**2)[: x.size]).max()
            total += spread * (1.0 if backward else whole)
            signal_in = signal_out
        signal_in = signal_in[::-1]
    return float(total / np.abs(y).max())


def to_float32(x):
    """``x`` rounded to float32 precision (kept as float64 for the float64 code paths)."""
    if isinstance(x, ImpulseResponse):
        return x.replace(data=to_float32(x.data))
    if isinstance(x, Mapping):
        return {k: to_float32(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return type(x)(to_float32(v) for v in x)
    return np.asarray(x, dtype=np.float64).astype(np.float32).astype(np.float64)


def rel_err(a, b) -> float:
    """``max |a − b| / max |b|``: the relative error every exactness test compares."""
    a, b = np.asarray(a), np.asarray(b)
    return float(np.abs(a - b).max() / np.abs(b).max())


# ---------------------------------------------------------------- condition numbers
def _abs_conv(a: np.ndarray, b: np.ndarray, n: int, rss: bool = False) -> np.ndarray:
    """``|a| * |b|`` for stacked sequences: a (P, Q, K), b (Q, K) -> (P, n).

    With ``rss`` the root of ``a² * b²``: the spread of ``a * e`` when the entries of
    ``e`` are independent with spreads ``b``.
    """
    if rss:
        return np.sqrt(_abs_conv(np.square(a), np.square(b), n))
    out = convolve_arrays(np.abs(a), np.abs(b)[:, None, :], n, delay=0)[:, 0, :]
    return np.maximum(out, 0.0)  # an FFT of non-negative data may leave -1e-30


def _inverse_first_column(y: np.ndarray) -> np.ndarray:
    """First block column Z of T⁻¹ for the block lower-triangular Toeplitz T of ``y``.

    T⁻¹ is itself block lower-triangular Toeplitz, so Z (K, p, p) describes all of it:
    ``Σ_{i≤m} Y[m-i] Z[i] = δ_{m0} I`` — solved by the library's stepping loop with the
    identity as right-hand side (a condition estimate needs no more accuracy than that).
    """
    k, p, _ = y.shape
    if p == 1:
        impulse = np.zeros(k)
        impulse[0] = 1.0
        return ss.lfilter([1.0], y[:, 0, 0], impulse)[:, None, None]
    rhs = np.zeros((k, p, p))
    rhs[0] = np.eye(p)
    return solve_stepping(np.ascontiguousarray(y), rhs, _NO_GUARD).x


_NO_GUARD = DivergenceGuard(floor=1.0, growth=np.inf, hard_limit=np.inf)


def coupling_condition(
    parts: Sequence[ImpulseResponse],
    interface,
    forces,
    result,
    free_responses=None,
    *,
    rss: bool = True,
) -> dict:
    """κ per DOF of a linear IBS coupling: rounding errors amplified into each response.

    Rounding analysis of the coupling (``pyibs.assembly``): the right-hand side
    ``r = B H * f`` and the products ``Y * λ`` of forward substitution are sums whose
    rounding errors are at most ``γ |B H| * |f|`` and ``γ |Y| * |λ|`` (``*`` a
    convolution, γ the policy's λ√n·u); an error ``δr`` at step i reaches the responses
    through ``dt H Bᵀ T⁻¹`` (T the block-Toeplitz system), and the responses
    ``y = dt H * (f + Bᵀ λ)`` add their own ``γ dt (|H| * |f| + |H Bᵀ| * |λ|)``. Errors
    of different steps are independent, so they add in quadrature along ``H Bᵀ T⁻¹``:

        |δy| ≤ γ dt [ rss(H Bᵀ T⁻¹, |B H| * |f| + |Y| * |λ|) + |H| * |f| + |H Bᵀ| * |λ| ],

    with ``rss(a, b)[k] = (Σ_i a[k−i]² b[i]²)^½``. κ is the bracket's maximum over the
    coupled steps divided by ``max |y|`` of the DOF, from the parts, the interface
    (joints included), the loads and the multipliers of ``result`` (a
    :class:`pyibs.Coupled`); ``free_responses`` (label -> samples) join the gap's and
    the responses' terms as they join the coupling. Using ``H Bᵀ T⁻¹`` rather than
    ``|H Bᵀ| |T⁻¹|`` matters: the multipliers of free-free displacement kernels are
    ill-conditioned, the responses are not, and κ says so.

    ``rss=False`` replaces ``rss`` by ``|H Bᵀ T⁻¹| * (…)``: the bound for local errors
    that are not independent from step to step — an input IRF's own error, an
    iteration's tolerance — which may add with one sign.
    """
    parts = _as_coupled(list(parts), result.shifted)
    booleans = boolean_matrices(parts, [tuple(p[:2]) for p in interface])
    dt = parts[0].dt
    n = min(result.n_valid, parts[0].n_samples)
    y = kernel_of(parts, interface)[:n]
    z = _inverse_first_column(y)
    lam = np.abs(np.asarray(result.interface_forces)[:, :n])
    horizon = result.interface_forces.shape[1]  # the steps the coupling convolved over
    gaps, terms = [], []
    for part, b in zip(parts, booleans, strict=True):
        f_all = np.zeros((part.n_inputs, max(horizon, n)))
        for k, lab in enumerate(part.inputs):
            load = np.asarray(forces.get(lab, ()), dtype=float)[: f_all.shape[1]]
            f_all[k, : load.size] = load
        f = f_all[:, :n]
        h = part.data[:, :, :n]
        hb = np.einsum("abj,pb->apj", h, b)  # H Bᵀ, (n_dofs, p, K)
        free = np.zeros((part.n_outputs, n))
        for k, lab in enumerate(part.outputs):
            if free_responses is not None and lab in free_responses:
                free[k] = np.abs(np.asarray(free_responses[lab], dtype=float)[:n])
        bh = np.einsum("pa,abj->pbj", b, part.data)
        load = f_all.copy()  # the part's whole load, as the coupling convolves it
        load[:, :n] += b.T @ lam
        gaps.append(_abs_conv(bh, f, n) + np.abs(b) @ free + _fft_terms(bh, f_all, horizon))
        direct = _abs_conv(h, f, n) + _abs_conv(hb, lam, n) + free
        direct += _fft_terms(part.data, load, horizon)
        terms.append((part, _conv_blocks(hb, z, n), direct))
    local = sum(gaps) + _abs_conv(y.transpose(1, 2, 0), lam, n)  # (p, K)
    if result.method == "fast":
        # its history sums go through FFTs of blocks: errors normwise over each block
        norm_y = np.sqrt(np.square(y).sum(axis=(0, 2)))[:, None]
        local = local + norm_y * np.sqrt(np.cumsum(lam**2, axis=1)).max(axis=0)
    kappa = {}
    for part, m, direct in terms:
        total = dt * (_abs_conv(m, local, n, rss=rss) + direct)
        for k, lab in enumerate(part.outputs):
            kappa[lab] = float(total[k].max() / np.abs(result.responses[lab][:n]).max())
    return kappa


def volterra_condition(y: np.ndarray, r: np.ndarray, x: np.ndarray, *, rss=True) -> float:
    """κ of the solution ``x`` (K, p, c) of ``Σ_{i≤m} Y[m−i] x[i] = r[m]`` (``pyibs._volterra``).

    Forward substitution, stepped or divided, has a backward error of the form
    ``γ (|Y| * |x| + |r|)`` per step (the history sums); an error at step i reaches
    ``x`` through T⁻¹, whose first block column Z describes it all, and errors of
    different steps add in quadrature: ``|δx| ≤ γ rss(Z, |Y| * |x| + |r|)``. κ is that
    over ``max |x|``.
    """
    k, p, c = x.shape
    z = _inverse_first_column(y[:k])
    yt = y[:k].transpose(1, 2, 0)
    local = np.stack([_abs_conv(yt, x[:, :, j].T, k) for j in range(c)], axis=1)
    local += np.abs(r[:k]).transpose(1, 2, 0)  # (p, c, K)
    spread = np.zeros((p, c, k))
    for j in range(c):
        spread[:, j] = _abs_conv(z.transpose(1, 2, 0), local[:, j], k, rss=rss)
    return float(spread.max() / np.abs(x).max())


def residual_condition(y: np.ndarray, r: np.ndarray, x: np.ndarray, scale=None) -> float:
    """κ of ``r[m] − Σ_{i<m} Y[m−i] x[i]`` and of ``Σ_{i≤m} Y[m−i] x[i]``: the size of
    their terms, ``max(|Y| * |x| + |r|)``, over ``max |scale|`` (default ``r``)."""
    k, _p, c = x.shape
    yt = y[:k].transpose(1, 2, 0)
    terms = np.stack([_abs_conv(yt, x[:, :, j].T, k) for j in range(c)], axis=1)
    scale = r[:k] if scale is None else scale
    return float((terms + np.abs(r[:k]).transpose(1, 2, 0)).max() / np.abs(scale).max())


def _as_coupled(parts, shifted: bool):
    """The parts as the coupling uses them: shifted back one sample by the shift rule."""
    if not shifted:
        return parts
    return [p.shifted(1) if p.delay == 1 else p.shifted(1).replace(delay=1) for p in parts]


def kernel_of(parts, interface, shifted: bool = False) -> np.ndarray:
    """The Volterra kernel ``Y`` (K, p, p) of a linear coupling, joints included."""
    parts = _as_coupled(parts, shifted)
    booleans = boolean_matrices(parts, [tuple(p[:2]) for p in interface])
    n = max(p.n_samples for p in parts)  # a shorter part's IRF is zero beyond its end
    y = sum(
        np.einsum("pa,abj,qb->jpq", b, np.pad(p.data, ((0, 0), (0, 0), (0, n - p.n_samples))), b)
        for p, b in zip(parts, booleans, strict=True)
    )
    for r, pair in enumerate(interface):
        if len(pair) > 2 and isinstance(pair[2], Joint):
            y[:, r, r] += pair[2].kernel(parts[0].quantity, parts[0].dt, y.shape[0])
    return y


def _fft_terms(h: np.ndarray, f: np.ndarray, horizon: int) -> np.ndarray:
    """Normwise terms ``Σ_i ‖h[o, i]‖₂ ‖f[i]‖₂`` per output, where ``convolve_arrays``
    would convolve ``h`` (o, i, K) with ``f`` (i, n) over ``horizon`` steps by FFT: its
    rounding spreads over every output sample (Higham, §24.1). Zero where it sums
    directly."""
    k = min(h.shape[2], horizon)
    if k * min(f.shape[1], horizon) <= DIRECT_MAX_WORK:
        return np.zeros((h.shape[0], 1))
    hn = np.sqrt(np.square(h[:, :, :k]).sum(axis=2))
    fn = np.sqrt(np.square(f[:, :horizon]).sum(axis=1))
    return (hn @ fn)[:, None]


def _conv_blocks(hb: np.ndarray, z: np.ndarray, n: int) -> np.ndarray:
    """``H Bᵀ * Z``, signs kept: (n_dofs, p, K) with (K, p, p) -> (n_dofs, p, n)."""
    p = z.shape[1]
    out = np.zeros((hb.shape[0], p, n))
    for q in range(p):
        for r in range(p):
            zr = np.ascontiguousarray(z[:, q, r])[None, None, :]
            out[:, r, :] += convolve_arrays(hb[:, q : q + 1, :], zr, n, delay=0)[:, 0, :]
    return out


def convolution_condition(h: np.ndarray, f: np.ndarray, n_steps: int, *, method="direct"):
    """κ and growth n of ``convolve_arrays(h, f, n_steps)`` (h (o, i, K), f (i, c, L)).

    Direct sums err term by term: ``|δy| ≤ γ |h| * |f|`` with γ over the ``min(K, L)``
    terms of a sum, so κ = ``max(|h| * |f|) / max |y|``. An FFT errs normwise,
    ``‖δy‖∞ ≤ γ ‖h‖₂ ‖f‖₂`` per output and case with γ over its depth ``log₂ N``
    (Higham, §24.1), so κ = that over ``max |y|``.
    """
    h, f = np.asarray(h, dtype=np.float64), np.asarray(f, dtype=np.float64)
    y = np.abs(convolve_arrays(h, f, n_steps, delay=0, method="direct")).max()
    if method == "direct":
        terms = convolve_arrays(np.abs(h), np.abs(f), n_steps, delay=0, method="direct")
        return float(terms.max() / y), min(h.shape[2], f.shape[2])
    norms = np.linalg.norm(h, axis=2) @ np.linalg.norm(f, axis=2)  # (o, c)
    n_fft = sfft.next_fast_len(h.shape[2] + f.shape[2] - 1, real=True)
    return float(norms.max() / y), max(1, math.ceil(math.log2(n_fft)))


def normal_condition(forces: np.ndarray, q: int, *, form="full", delay=1) -> tuple[float, int]:
    """κ₂ of the time-domain estimator's normal matrix ``R = Σ Fᵢᵀ Fᵢ``, and its sum length.

    ``pyibs.estimation`` solves the normal equations by banded Cholesky, so its forward
    error is ``γ κ(R)`` = ``γ κ(F)²`` whatever the residual (Higham, §20.4); the sums
    forming R and ``Fᵀ y`` run over every recorded sample, the returned ``n``.
    """
    forces = np.asarray(forces, dtype=np.float64)
    zeros = np.zeros((forces.shape[0], 1, forces.shape[1]))
    ab, _ = normal_equations(forces, zeros, q, form=form, delay=delay)
    m = ab.shape[0]
    r = np.zeros((q, q))
    for d in range(m):  # upper banded storage: ab[m − 1 − d, j] = R[j − d, j]
        j = np.arange(d, q)
        r[j - d, j] = r[j, j - d] = ab[m - 1 - d, j]
    return float(np.linalg.cond(r)), int(forces.size)


def normal_solve_float32(forces, responses, q, *, form="full", delay=1, dt=1.0) -> np.ndarray:
    """The time-domain estimate with its normal equations rounded to float32.

    The library solves ``R h dt = b`` by banded Cholesky in float64; rounding R and b to
    float32 before the same solve (:func:`scipy.linalg.solveh_banded`) is what a float32
    computation errs by at least. Rounding only the records would not do: the solution's
    sensitivity to its data is κ(F), while the solve amplifies its own rounding by κ(F)².
    """
    ab, rhs = normal_equations(
        np.asarray(forces), np.asarray(responses), q, form=form, delay=delay
    )
    return sla.solveh_banded(to_float32(ab), to_float32(rhs).T).T / dt


def spectral_condition(forces: np.ndarray, n_fft: int) -> tuple[float, int]:
    """κ of the frequency-domain (H1) estimator over ``n_fft`` bins, and its FFT depth.

    H1 divides by the force auto-spectrum ``S_ff = Σ |Fᵢ(ω)|²``: a relative error of
    the spectra at the bins where ``S_ff`` is smallest is amplified by
    ``max S_ff / min S_ff`` in the IRF (normwise, through the inverse FFT). The FFT's
    own rounding grows with its depth ``log₂ n_fft``, the returned ``n``.
    """
    s_ff = np.square(np.abs(sfft.rfft(np.asarray(forces, dtype=np.float64), n_fft))).sum(axis=0)
    return float(s_ff.max() / s_ff.min()), max(1, math.ceil(math.log2(n_fft)))


def newmark_condition(
    model, loads: np.ndarray, dt: float, quantity, *, v0=None, rss: bool = True
) -> dict:
    """κ per labelled DOF of an average-acceleration Newmark run (``pyibs.models``).

    Each step solves ``K_eff a = p − C v_p − K d_p`` and updates ``d, v``; its rounding
    errors are at most ``γ`` times the sizes of those terms,
    ``|p| + |C| |v| + |K| (|d| + dt |v|) + |K_eff| |a|``, and act as a force error at that
    step. The model's response to a unit force at each coordinate, G, carries them to
    the outputs; errors of different steps and coordinates add in quadrature:
    ``|δy| ≤ γ rss(G, local)``. κ is that over ``max |y|`` per DOF.

    ``loads`` are the run's Newmark loads at the labelled DOFs (n_labels, n_steps);
    ``v0`` an initial velocity of every coordinate (m/s), as
    :func:`pyibs.models.newmark_free_response` takes it. ``quantity`` may be a tuple:
    then a dict per quantity is returned. ``rss=False`` adds the carried errors without
    cancellation: the bound for local errors that may share their sign from step to step
    (an iteration's tolerance), where rounding's are independent.
    """
    from pyibs.models import FEModel
    from pyibs.models.newmark import newmark_run

    n_q, n = model.n_coords, loads.shape[1]
    coords = FEModel(model.M, model.C, model.K, tuple(f"q{i}" for i in range(n_q)))
    # coordinate histories of the run itself
    p = (np.asarray(model.observe).T @ np.asarray(loads, dtype=float))[:, None, :]
    if v0 is None:
        run = newmark_run(coords, p, dt)
    else:
        run = {q: y.astype(np.float64) for q, y in newmark_run_ld(coords, p, dt, v0=v0).items()}
    d, v, a = (np.abs(run[q][:, 0, -n:]) for q in QUANTITIES)
    keff = model.M + 0.5 * dt * model.C + 0.25 * dt**2 * model.K
    mag = np.abs
    local = mag(p[:, 0, -n:]) + mag(model.C) @ v + mag(model.K) @ (d + dt * v) + mag(keff) @ a
    unit = np.zeros((n_q, n_q, n + 1))
    unit[np.arange(n_q), np.arange(n_q), 1] = 1.0
    green = newmark_run(coords, unit, dt)
    obs = np.asarray(model.observe)
    out = {}
    for q in (quantity,) if isinstance(quantity, str) else quantity:
        g_out = np.einsum("lq,qjn->ljn", obs, green[q][:, :, 1:])
        spread = _abs_conv(g_out, local, n, rss=rss)  # (labels, n)
        y = obs @ run[q][:, 0, -n:]
        out[q] = {
            lab: float(spread[k].max() / np.abs(y[k]).max()) for k, lab in enumerate(model.labels)
        }
    return out[quantity] if isinstance(quantity, str) else out


def linearized(interface, displacement, velocity):
    """``interface`` with every non-linear law replaced by its stiffest tangent.

    The tangent ``(|∂λ/∂d|, |∂λ/∂v|)`` is taken at its largest over the gap history of a
    run (``displacement``, ``velocity``: label -> samples) and becomes a
    :class:`pyibs.joints.Joint`: the linear system whose condition numbers bound the
    rounding of the non-linear one to first order. A law that never engages gets a
    stiffness of u N/m: a compliance so large that the pair transmits no force.
    """
    out = []
    for pair in interface:
        if len(pair) < 3 or not isinstance(pair[2], InterfaceLaw):
            out.append(pair)
            continue
        a, b, law = pair
        gd = np.asarray(displacement[a], dtype=float) - (0.0 if b is None else displacement[b])
        gv = np.asarray(velocity[a], dtype=float) - (0.0 if b is None else velocity[b])
        tangents = np.array(
            [law.evaluate(float(d), float(v))[1:] for d, v in zip(gd, gv, strict=True)]
        )
        k, c = np.abs(tangents).max(axis=0)
        out.append((a, b, Joint(stiffness=k if k > 0 else U, damping=c if c > 0 else None)))
    return out


def nonlinear_bounds(
    models,
    parts,
    interface,
    forces,
    result,
    reference,
    quantity,
    *,
    free_responses=None,
    v0=None,
    law_tolerance,
    newton_tolerance,
):
    """Bounds per DOF (and ``"λ"`` per pair) for IBS with laws against Newmark with laws.

    Both sides are judged on the linearised system (:func:`linearized`): the coupling by
    :func:`coupling_condition`, the Newmark reference by :func:`newmark_condition` of the
    assembled linearised model. Each adds its rounding, λ√n·u κ, and its iteration
    tolerance (Newton stops at a residual of ``tolerance`` relative to the step's forces:
    a local error of that size, which may keep its sign from step to step, so carried
    without cancellation, ``rss=False``). ``v0``: the reference's initial coordinate
    velocities, ``free_responses`` the coupling's (see :func:`coupling_condition`).
    """
    from pyibs.models import primal_assembly

    lin = linearized(interface, reference.displacement, reference.velocity)
    n = result.n_valid
    gamma = LAMBDA * math.sqrt(n)
    kappa_c = coupling_condition(parts, lin, forces, result, free_responses)
    sign_c = coupling_condition(parts, lin, forces, result, free_responses, rss=False)
    model = primal_assembly(models, lin)
    loads = np.zeros((len(model.labels), n))
    for lab, f in forces.items():
        f = np.asarray(f, dtype=float)[: n - 1]
        loads[model.labels.index(lab), 1 : 1 + f.size] = f
    kappa_n = newmark_condition(model, loads, result.dt, QUANTITIES, v0=v0)
    sign_n = newmark_condition(model, loads, result.dt, QUANTITIES, v0=v0, rss=False)
    g_u = gamma * U
    bounds = {
        lab: g_u * (kappa_c[lab] + kappa_n[quantity][lab])
        + law_tolerance * sign_c[lab]
        + newton_tolerance * sign_n[quantity][lab]
        for lab in kappa_c
        if lab in kappa_n[quantity]
    }
    # multipliers: the coupling's through T⁻¹, the reference's through its gap, λ = law(gap)
    y = kernel_of(parts, lin, result.shifted)[:n]
    lam = np.ascontiguousarray(result.interface_forces[:, :n].T)[:, :, None]
    r = np.einsum("ipq,iqc->ipc", y, lam)
    lam_ibs = g_u * volterra_condition(y, r, lam)
    lam_ibs += law_tolerance * volterra_condition(y, r, lam, rss=False)
    bounds["λ"] = []
    for k, pair in enumerate(interface):
        bound = lam_ibs
        if len(pair) == 3 and isinstance(pair[2], InterfaceLaw):
            tangent = lin[k][2]
            scale = np.abs(result.interface_forces[k, :n]).max()
            for q, coef in (("displacement", tangent.stiffness), ("velocity", tangent.damping)):
                for lab in pair[:2]:
                    if lab is not None and coef:
                        size = coef * np.abs(reference.response(q)[lab]).max() / scale
                        bound += size * (g_u * kappa_n[q][lab] + newton_tolerance * sign_n[q][lab])
        bounds["λ"].append(bound)
    return bounds


# ------------------------------------------------------- extended-precision references
LD = np.longdouble
#: x87 extended precision (u = 2⁻⁶⁴) where the platform has it; where ``longdouble`` is
#: plain float64 (Windows, macOS on arm64) the "reference" errs like the computation
#: under test, and the bounds count it as a second computation
EXTENDED = float(np.finfo(LD).eps) < 1e-18
REFERENCE = 1 if EXTENDED else 2


def inverse_ld(a: np.ndarray, dtype=LD) -> np.ndarray:
    """Gauss–Jordan inverse with partial pivoting in extended precision (or ``dtype``)."""
    n = a.shape[0]
    m = np.concatenate([np.asarray(a).astype(dtype), np.eye(n, dtype=dtype)], axis=1)
    for c in range(n):
        p = c + int(np.argmax(np.abs(m[c:, c])))
        m[[c, p]] = m[[p, c]]
        m[c] /= m[c, c]
        col = m[:, c].copy()
        col[c] = 0
        m -= col[:, None] * m[c][None, :]
    return m[:, n:]


def newmark_run_ld(
    model, loads: np.ndarray, dt: float, *, v0=None, dtype=LD, quantities=None, rows=None
) -> dict[str, np.ndarray]:
    """:func:`pyibs.models.newmark.newmark_run` in extended precision (``np.longdouble``).

    The same average-acceleration recursion from rest (or from the coordinate velocities
    ``v0``, with ``M a₀ = −C v0`` as :func:`pyibs.models.newmark_free_response` starts);
    the model's float64 matrices are taken as exact, every operation is rounded to the
    64-bit significand of x87 extended precision (u = 2⁻⁶⁴), so the result is the exact
    answer of the float64 model to ~10⁻¹⁹ κ — a reference against which float64 errors
    of 10⁻¹⁶ κ can be measured. With ``dtype=np.float32`` it is the same computation in
    float32, for the tightness checks of Newmark bounds. ``quantities`` (default all
    three) and ``rows`` (observed DOFs, default all) say what is projected at the end:
    the recursion is the same, the extended-precision projection of what is not used
    is left out.
    """
    beta, gamma = dtype(0.25), dtype(0.5)
    dt = dtype(dt)
    mass, damp, stiff = (np.asarray(x).astype(dtype) for x in (model.M, model.C, model.K))
    obs = np.asarray(model.observe).astype(dtype)
    want = QUANTITIES if quantities is None else tuple(quantities)
    inv = inverse_ld(mass + gamma * dt * damp + beta * dt**2 * stiff, dtype)
    p = np.tensordot(obs, np.asarray(loads).astype(dtype), axes=(0, 0)).transpose(2, 0, 1)
    n_steps = loads.shape[2]
    d = np.zeros((n_steps, model.n_coords, loads.shape[1]), dtype=dtype)
    vel, acc = np.zeros_like(d), np.zeros_like(d)
    if v0 is not None:
        vel[0] = np.broadcast_to(np.asarray(v0).astype(dtype), model.n_coords)[:, None]
        acc[0] = inverse_ld(mass, dtype) @ (p[0] - damp @ vel[0])
    for n in range(n_steps - 1):
        d_pred = d[n] + dt * vel[n] + (dtype(0.5) - beta) * dt**2 * acc[n]
        v_pred = vel[n] + (1 - gamma) * dt * acc[n]
        acc[n + 1] = inv @ (p[n + 1] - damp @ v_pred - stiff @ d_pred)
        d[n + 1] = d_pred + beta * dt**2 * acc[n + 1]
        vel[n + 1] = v_pred + gamma * dt * acc[n + 1]
    seen = obs if rows is None else obs[np.asarray(rows)]
    return {
        q: np.tensordot(seen, arr, axes=(1, 1)).transpose(0, 2, 1)
        for q, arr in (("displacement", d), ("velocity", vel), ("acceleration", acc))
        if q in want
    }


def free_response_ld(model, dt: float, n: int, quantity: str, *, v0: float, dtype=LD) -> dict:
    """:func:`pyibs.models.newmark_free_response` (uniform ``v0``) in extended precision
    (or in ``dtype``)."""
    loads = np.zeros((len(model.labels), 1, n))
    y = newmark_run_ld(model, loads, dt, v0=v0, dtype=dtype, quantities=(quantity,))[quantity]
    return {lab: y[k, 0].astype(np.float64) for k, lab in enumerate(model.labels)}


_IRF_CACHE: dict = {}


def newmark_irf_ld(model, dt: float, n: int, quantity: str, dofs=None) -> ImpulseResponse:
    """:func:`pyibs.models.newmark_irf` computed in extended precision, then rounded.

    Rounded to float64, these are the exact IRFs to within u: the coupling's inputs carry
    no error of their own, so what an exactness test measures is the coupling's.
    Cached per model object (the suite's models live as long as the session).
    """
    key = (id(model), dt, n, quantity, None if dofs is None else tuple(dofs))
    if key not in _IRF_CACHE:
        _IRF_CACHE[key] = (model, _newmark_irf_ld(model, dt, n, quantity, dofs))
    return _IRF_CACHE[key][1]


def _newmark_irf_ld(model, dt: float, n: int, quantity: str, dofs=None) -> ImpulseResponse:
    dofs = (
        tuple(dofs)
        if dofs is not None
        else tuple(lab for lab in model.labels if lab.endswith((":1", ":2")))
    )
    idx = model.index(dofs)
    loads = np.zeros((len(model.labels), len(dofs), n + 1))
    loads[idx, np.arange(len(dofs)), 1] = 1.0 / dt
    y = newmark_run_ld(model, loads, dt, quantities=(quantity,), rows=idx)[quantity][:, :, 1:]
    return ImpulseResponse(y.astype(np.float64), dt, dofs, dofs, quantity, delay=1)


def newmark_response_ld(model, forces, dt: float, n: int, quantity: str) -> dict:
    """:func:`pyibs.models.newmark_response` in extended precision (kept extended)."""
    loads = np.zeros((len(model.labels), 1, n))
    for lab, f in forces.items():
        (k,) = model.index([lab])
        f = np.asarray(f, dtype=np.float64)[: n - 1]
        loads[k, 0, 1 : 1 + f.size] = f
    y = newmark_run_ld(model, loads, dt, quantities=(quantity,))[quantity]
    return {lab: y[k, 0] for k, lab in enumerate(model.labels)}


# ------------------------------------------------------------------------ headroom
#: (site, what, measured error, bound) of every check this run, for the headroom report
RECORDS: list[tuple[str, str, float, float]] = []


# ---------------------------------------------------------- decisions from floats
# A count or a decision computed from floats (a peak count, a chosen factor, a stability
# verdict) is exact only while every quantity it compares lies farther from its
# threshold than the round-off of the inputs: otherwise another machine's kernels may
# flip it. Each margin below is the smallest perturbation of the inputs, as a fraction
# of their largest magnitude, that could flip one comparison (to first order; a
# comparison a ± δ·y_max perturbation moves by at most c·δ·y_max has margin gap / c). A
# test that asserts such a count checks ``margin > bound`` with the inputs' round-off
# bound (:meth:`Roundoff.margin`).


def _prominence_margins(y: np.ndarray, threshold: float, scale: float) -> np.ndarray:
    """Margins of every local extremum's prominence against ``threshold``: a sample
    perturbation of δ·scale moves a prominence by at most 2δ·scale."""
    from scipy import signal as ss

    out = []
    for sign in (1.0, -1.0):
        idx, _ = ss.find_peaks(sign * y)
        if idx.size:
            prom = ss.peak_prominences(sign * y, idx)[0]
            out.append(np.abs(prom - threshold) / (2.0 * scale))
    return np.concatenate(out) if out else np.array([np.inf])


def score_margin(reference, prediction, dt, *, time_tol, quantity="acceleration",
                 interface_force=None, applied_force=None, uncoupled=None,
                 rigid_body=None) -> float:  # fmt: skip
    """The smallest margin of :func:`pyibs.metrics.score`'s float comparisons.

    Covered: the reference peaks' prominence (``PEAK_PROMINENCE`` of the range) and
    level (``PEAK_LEVEL`` of the maximum), the prediction extrema's prominence
    (``PREDICTION_PROMINENCE``), each matched peak's amplitude error against the 10 %,
    15 % and (first peak) 25 % tolerances, the divergence factor, and the coupling
    rules (force ratio, unassembled-response match). Not covered: which sample of a
    flat top is the extremum (an index, moved only where two samples tie).
    """
    from pyibs import metrics as m

    ref = np.asarray(reference, dtype=float)
    pred = np.asarray(prediction, dtype=float)
    score = m.score(ref, pred, dt, time_tol=time_tol, quantity=quantity,
                    interface_force=interface_force, applied_force=applied_force,
                    uncoupled=uncoupled, rigid_body=rigid_body)  # fmt: skip
    # as the score sees the prediction: zero after its divergence
    stop = ref.size if score.diverged_at is None else round(score.diverged_at / dt)
    safe = np.where(np.isfinite(pred), pred, 0.0)
    safe[stop:] = 0.0
    scale = float(np.abs(ref).max())
    trend = m._feature_frame(ref, rigid_body, quantity)
    base = ref - trend
    ref_range = float(np.ptp(base))
    margins = [_prominence_margins(base, m.PEAK_PROMINENCE * ref_range, scale)]
    margins.append(_prominence_margins(safe - trend, m.PREDICTION_PROMINENCE * ref_range, scale))
    ref_x = m.find_extrema(base, m.PEAK_PROMINENCE * ref_range)
    level = np.abs(ref[ref_x.indices])
    margins.append(np.abs(level - m.PEAK_LEVEL * scale) / ((1 + m.PEAK_LEVEL) * scale))
    big = level >= m.PEAK_LEVEL * scale
    values = np.abs(ref[ref_x.indices[big]])
    if values.size:
        errors = _matched_errors(ref, safe, trend, ref_x, big, time_tol / dt, stop, m)
        matched = np.isfinite(errors)
        e, v = errors[matched], values[matched]
        for tol in (m.AMPLITUDE_TOLERANCE, m.AMPLITUDE_TOLERANCE_WIDE):
            margins.append(np.abs(e - tol) * v / ((2 + tol) * scale))
        if np.isfinite(errors[0]):
            tol = m.INITIAL_PEAK_TOLERANCE
            margins.append(np.array([abs(errors[0] - tol) * values[0] / ((2 + tol) * scale)]))
    if score.diverged_at is None:  # the prediction stayed below the divergence factor
        finite = pred[np.isfinite(pred)]
        top = float(np.abs(finite).max(initial=0.0))
        margins.append(np.array([abs(m.DIVERGENCE_FACTOR * scale - top) / (2 * scale)]))
    if np.isfinite(score.force_ratio):
        r = score.force_ratio
        margins.append(np.array([abs(r - m.COUPLING_FORCE_RATIO) / (1 + r)]))
    if uncoupled is not None:
        unc = np.asarray(uncoupled, dtype=float)[: ref.size]
        e_unc, e_ref = m.rms_error(pred, unc), m.rms_error(pred, ref)
        margins.append(np.array([abs(e_unc - m.UNCOUPLED_MATCH) / (1 + e_unc) / 2,
                                 abs(e_unc - e_ref) / (2 + e_unc + e_ref)]))  # fmt: skip
    return float(min(np.min(x) for x in margins if np.size(x)))


def _matched_errors(ref, safe, trend, ref_x, big, tol_samples, stop, m):
    """Per scored reference peak, the amplitude error :func:`pyibs.metrics.score` uses
    (``safe``: the prediction as the score sees it, zero from ``stop``)."""
    ref_range = float(np.ptp(ref - trend))
    pred_x = m.find_extrema(safe - trend, m.PREDICTION_PROMINENCE * ref_range)
    kept = m.Extrema(ref_x.indices[big], ref_x.kinds[big], ref_x.values[big])
    return m._match(kept, ref, pred_x, safe, tol_samples, stop)


def comparison_margin(result, comparison) -> float:
    """:func:`score_margin` of one :class:`pyibs.job.Comparison` of a job's ``result``:
    the same inputs its score had (the uncoupled response at the load, the multipliers)."""
    from pyibs.quantities import uncoupled_response

    res = result.couplings[comparison.coupling] if result.couplings else result.coupled
    uncoupled = None
    if comparison.dof == result.job.load.dof:
        part = next(h for h in result.irfs.values() if comparison.dof in h.inputs)
        uncoupled = uncoupled_response(
            part, comparison.dof, result.forces[comparison.coupling], res.n_steps,
            offset=res.offset, integrated=result.job.irf.integrate,
        )  # fmt: skip
    return score_margin(
        comparison.reference, comparison.prediction, res.dt,
        time_tol=comparison.time_tolerance, quantity=result.job.quantity,
        interface_force=res.interface_forces, applied_force=result.forces[comparison.coupling],
        uncoupled=uncoupled,
    )  # fmt: skip


@dataclass
class Roundoff:
    """The checker a test gets from the ``roundoff`` fixture: asserts and records."""

    site: str

    def check(self, err: float, bound: float, what: str = "") -> None:
        """Assert ``err <= bound`` and record the ratio for the headroom report."""
        RECORDS.append((self.site, what, float(err), float(bound)))
        assert np.isfinite(err) and err <= bound, (
            f"{what}: error {err:.3g} exceeds the round-off bound {bound:.3g}"
        )

    def close(self, actual, desired, bound: float, what: str = "") -> None:
        """Elementwise relative agreement, ``max |a − d| / |d| ≤ bound``, recorded."""
        actual, desired = np.asarray(actual), np.asarray(desired)
        diff = np.abs(actual - desired)
        scale = np.abs(desired)
        err = np.divide(diff, scale, out=np.where(diff == 0, 0.0, np.inf), where=scale > 0)
        self.check(float(err.max()), bound, what)

    def margin(self, margin: float, bound: float, what: str = "") -> None:
        """Assert a decision's ``margin`` (:func:`score_margin`) exceeds the inputs'
        round-off ``bound``: the count or decision then holds on any machine. Recorded
        as ``bound`` against ``margin`` (headroom = margin ÷ bound)."""
        RECORDS.append((self.site, f"margin {what}".strip(), float(bound), float(margin)))
        assert np.isfinite(bound) and bound < margin, (
            f"{what}: the decision's margin {margin:.3g} is within the round-off bound "
            f"{bound:.3g}: it may flip on another machine"
        )

    def fails_in_float32(self, err32: float, bound: float, what: str = "") -> None:
        """Assert the bound is tight: the computation at float32 precision fails it."""
        assert err32 > bound, (
            f"{what}: the bound {bound:.3g} is loose — the computation at float32 precision "
            f"passes it (error {err32:.3g})"
        )

    def compatible(self, parts, forces, result, a: str, b: str) -> None:
        """The pair ``(a, b)`` of a coupling moves together, within both responses' bounds.

        ``result`` is the :class:`pyibs.Coupled` of ``parts`` under ``forces``; the gap is
        compared with ``max |y_a|``.
        """
        kappa = coupling_condition(parts, result.interface, forces, result)
        ya, yb = result.responses[a], result.responses[b]
        scale = np.abs(ya).max()
        n = result.n_valid
        bound = (
            roundoff_bound(kappa[a], n) + roundoff_bound(kappa[b], n) * np.abs(yb).max() / scale
        )
        self.check(float(np.abs(ya - yb).max() / scale), bound, f"{a} = {b}")

    def coupling(self, parts, interface, forces, truth, labels, *, n=None, lam=None, **kw):
        """Couple ``parts`` and check every label against ``truth`` (float32 check too).

        ``truth`` maps labels to reference responses of extended precision (or exact);
        ``lam``, if given, is the true multiplier history (n_pairs, n), checked with
        :func:`volterra_condition`. Returns the float64 :class:`pyibs.Coupled`.
        """
        result = couple(parts, interface, forces, n, **kw)
        with warnings.catch_warnings():
            # at float32 precision a marginal coupling may diverge: that fails the bound
            warnings.simplefilter("ignore", InstabilityWarning)
            low = couple(to_float32(parts), interface, to_float32(forces), n, **kw)
        kappa = coupling_condition(parts, interface, forces, result)
        steps = result.n_valid
        worst32 = 0.0
        for lab in labels:
            bound = roundoff_bound(kappa[lab], steps, computations=REFERENCE)
            ref = np.asarray(truth[lab][:steps], dtype=np.float64)
            self.check(rel_err(result.responses[lab][:steps], ref), bound, lab)
            worst32 = max(worst32, rel_err(low.responses[lab][:steps], ref) / bound)
        self.fails_in_float32(worst32, 1.0, "responses")
        if lam is not None:
            x = np.ascontiguousarray(result.interface_forces[:, :steps].T)[:, :, None]
            y = kernel_of(parts, interface, result.shifted)[:steps]
            r = np.einsum(
                "pqm->mpq",
                convolve_arrays(y.transpose(1, 2, 0), x.transpose(1, 2, 0), steps, delay=0),
            )
            bound = roundoff_bound(volterra_condition(y, r, x), steps, computations=REFERENCE)
            ref = np.asarray(lam[:, :steps], dtype=np.float64)
            self.check(rel_err(result.interface_forces[:, :steps], ref), bound, "λ")
        return result


def headroom_report(records=None, top: int = 5) -> str:
    """The ``top`` tightest sites (error ÷ bound, largest first) as text lines."""
    records = RECORDS if records is None else records
    worst: dict[str, tuple[float, str]] = {}
    for site, what, err, bound in records:
        ratio = err / bound if bound > 0 else (0.0 if err == 0 else math.inf)
        if ratio >= worst.get(site, (-1.0, ""))[0]:
            worst[site] = (ratio, what)
    rows = sorted(worst.items(), key=lambda kv: -kv[1][0])[:top]
    lines = [f"round-off headroom: {len(worst)} sites, the {len(rows)} tightest (bound ÷ error)"]
    for site, (ratio, what) in rows:
        room = "∞" if ratio == 0 else f"{1 / ratio:.3g}×"
        lines.append(f"  {room:>10}  {site}{f' [{what}]' if what else ''}")
    return "\n".join(lines)


if __name__ == "__main__":  # the CI step: python tests/tolerance.py FILE
    import json
    import sys
    from pathlib import Path

    print(headroom_report(json.loads(Path(sys.argv[1]).read_text())))
