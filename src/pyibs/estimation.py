"""IRF identification from impact records, in the time and the frequency domain.

Time domain (the paper's estimator, ``METHOD.md`` §3). For impact i with a windowed
force of ``M_i`` samples (index of its last non-zero sample + 1), the least-squares
problem ``ȳ_i = F_i h̄ dt`` is averaged over impacts: ``R = Σ F_iᵀF_i``,
``b = Σ F_iᵀ ȳ_i``, ``h = R⁻¹ b / dt``. ``F_i`` is never formed:

- ``R`` is symmetric and banded with half-bandwidth ``max M_i − 1``. In the *full* form
  (rows ``y[delay] … y[delay + Q + M_i − 2]``, every product of the force with the IRF
  is observed) its entry ``R[j, j+d]`` is the force autocorrelation at lag d, so R is
  Toeplitz. In the *truncated* (square) form (rows ``y[delay] … y[delay + Q − 1]``,
  OpenIRF's form for delay 0) ``R[j, j+d] = Σ_{n ≤ Q−1−j−d} f[n] f[n+d]`` loses the
  products that fall beyond the last row, which cumulative sums give in O(Q·M).
- ``b[j] = Σ_n f[n] ỹ[n + j]`` is a cross-correlation with ``ỹ[m] = y[delay + m]``
  (zero beyond the last row), evaluated by FFT for long records.
- ``R`` is factored once by banded Cholesky (``scipy.linalg.cholesky_banded``) and all
  outputs are solved together: O(Q·M²) work, O(Q·M) memory.

Frequency domain (the paper's comparison): records of length L are zero-padded to
the linear-convolution length ``2L − 1``, rounded up to the next fast FFT length
(:func:`scipy.fft.next_fast_len`; any length ≥ 2L − 1 is free of wrap-around),
``S_FF = Σ F̄F``, ``S_FY = Σ F̄Y``, ``H1 = S_FY / S_FF``,
``g = IFFT(H1)``; delay 1 returns ``h[j] = g[j+1] / dt``, delay 0 ``h[j] = g[j] / dt``.
``index="paper"`` returns ``h[j] = g[j] / dt`` labelled delay 1, the paper's literal
reading (one sample early).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import scipy.linalg as sla
from scipy import fft as sfft

from . import _validation as v
from ._normal_equations import banded_normal, cross_correlation
from ._threads import one_thread
from ._tls import noise_columns, tls_solve
from .regularization import RegularizationChoice, Rule, choose_alpha, residual_norms
from .signals import ImpactTest, ImpulseResponse

__all__ = [
    "deconvolve_arrays",
    "force_lengths",
    "h1_deconvolve_arrays",
    "normal_equations",
    "tls_deconvolve_arrays",
]

Method = Literal["time", "frequency"]
Form = Literal["full", "truncated"]
Index = Literal["correct", "paper"]
Estimator = Literal["H1", "H2", "Hv"]
TimeEstimator = Literal["ls", "tls"]


def force_lengths(forces: np.ndarray) -> np.ndarray:
    """``M_i``: index of the last non-zero sample + 1 of each force (0 if all zero).

    Parameters
    ----------
    forces : ndarray, shape (n_impacts, n_samples)

    Returns
    -------
    ndarray of int, shape (n_impacts,)
    """
    nz = forces != 0
    n = forces.shape[1]
    return np.where(nz.any(axis=1), n - np.argmax(nz[:, ::-1], axis=1), 0)


def _check_time_records(m: np.ndarray, n_rec: int, q: int, form: str, delay: int) -> None:
    zero = np.flatnonzero(m == 0)
    if zero.size:
        raise ValueError(f"the force of impact(s) {zero.tolist()} is zero everywhere")
    long = np.flatnonzero(2 * m > n_rec)
    if long.size:
        i = int(long[0])
        raise ValueError(
            f"the force of impact {i} is non-zero up to sample {int(m[i]) - 1} of a "
            f"{n_rec}-sample record: it was not windowed; apply pyibs.force_window first"
        )
    need = q + int(m.max()) - 1 + delay if form == "full" else q + delay
    if n_rec < need:
        rows = (
            f"Q + M − 1 + delay = {q} + {int(m.max())} − 1 + {delay}"
            if form == "full"
            else f"Q + delay = {q} + {delay}"
        )
        raise ValueError(
            f"records of {n_rec} samples are too short for n_samples={q} with "
            f"form={form!r}, delay={delay}: the rows need {rows} = {need} samples"
        )


def normal_equations(
    forces: np.ndarray,
    responses: np.ndarray,
    n_samples: int,
    *,
    form: Form = "full",
    delay: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """Banded normal matrix and right-hand sides of the time-domain least squares.

    Parameters
    ----------
    forces : ndarray, shape (n_impacts, n_rec)
        Windowed forces in N.
    responses : ndarray, shape (n_impacts, n_outputs, n_rec)
    n_samples : int
        IRF length Q.
    form : {"full", "truncated"}
    delay : {0, 1}

    Returns
    -------
    ab : ndarray, shape (max M_i, Q)
        ``R = Σ F_iᵀF_i`` in upper banded storage (``scipy.linalg.cholesky_banded``).
    rhs : ndarray, shape (n_outputs, Q)
        ``b = Σ F_iᵀ ȳ_i`` per output.
    """
    q = v.positive_int("n_samples", n_samples)
    v.choice("form", form, ("full", "truncated"))
    if isinstance(delay, bool) or delay not in (0, 1):
        raise ValueError(f"delay={delay!r} must be 0 or 1")
    f = np.asarray(forces, dtype=float)
    y = np.asarray(responses, dtype=float)
    if f.ndim != 2 or y.ndim != 3 or y.shape[0] != f.shape[0] or y.shape[2] != f.shape[1]:
        raise ValueError(
            f"forces of shape {f.shape} and responses of shape {y.shape} must be "
            "(n_impacts, n_rec) and (n_impacts, n_outputs, n_rec)"
        )
    m = force_lengths(f)
    _check_time_records(m, f.shape[1], q, form, delay)
    return banded_normal(f, m, q, form), cross_correlation(f, y, m, q, form, delay)


def _solve_banded_spd(ab: np.ndarray, rhs: np.ndarray, alpha: float) -> np.ndarray:
    if alpha:
        ab = ab.copy()
        ab[-1] += alpha * ab[-1].mean()
    try:
        chol = sla.cholesky_banded(ab, lower=False, check_finite=False)
    except np.linalg.LinAlgError as exc:
        raise ValueError(
            "the normal matrix Σ FᵀF is not positive definite (a truncated form needs "
            "f[0] ≠ 0 in some impact, i.e. forces aligned without pre-trigger zeros); "
            "try regularization > 0"
        ) from exc
    return sla.cho_solve_banded((chol, False), rhs.T, check_finite=False).T


def deconvolve_arrays(
    forces: np.ndarray,
    responses: np.ndarray,
    n_samples: int,
    *,
    dt: float = 1.0,
    form: Form = "full",
    delay: int = 1,
    regularization: float | Rule = 0.0,
    seed: int | None = 0,
) -> np.ndarray:
    """Time-domain least-squares IRF, the kernel under :func:`estimate_irf`.

    Parameters
    ----------
    forces : ndarray, shape (n_impacts, n_rec)
        Windowed forces in N.
    responses : ndarray, shape (n_impacts, n_outputs, n_rec)
    n_samples : int
        IRF length Q.
    dt : float
        Sampling interval in s.
    form : {"full", "truncated"}
    delay : {0, 1}
    regularization : float or {"gcv", "lcurve"}
        Tikhonov weight α ≥ 0: ``α · mean(diag R)`` is added to the diagonal of R; or
        the rule that chooses α per output (:mod:`pyibs.regularization`).
    seed : int, optional
        Seed of the Hutchinson trace probes (GCV with Q > 2048 only).

    Returns
    -------
    ndarray, shape (n_outputs, Q)
        ``h[o, j]`` in response units per N per s.
    """
    if isinstance(regularization, str):
        return _tikhonov(forces, responses, n_samples, form, delay, regularization, seed)[0] / dt
    # One BLAS thread: the banded factorisation works on blocks about the band width, too
    # small to share; multithreaded OpenBLAS measured 5–35× slower on a 2-core machine
    # (the more so when other processes load it). The limit costs about 0.5 ms.
    with one_thread():
        ab, rhs = normal_equations(forces, responses, n_samples, form=form, delay=delay)
        return _solve_banded_spd(ab, rhs, regularization) / dt


def _tikhonov(forces, responses, n_samples, form, delay, rule, seed, alphas=None):
    v.choice("regularization", rule, ("gcv", "lcurve"))
    with one_thread():
        ab, rhs = normal_equations(forces, responses, n_samples, form=form, delay=delay)
        yy, n_rows = residual_norms(
            np.asarray(responses, float),
            force_lengths(np.asarray(forces)),
            ab.shape[1],
            form,
            delay,
        )
        return choose_alpha(ab, rhs, yy, n_rows, rule=rule, alphas=alphas, seed=seed)


def choose_regularization(
    test: ImpactTest,
    n_samples: int,
    *,
    rule: Rule = "gcv",
    form: Form = "full",
    delay: int = 1,
    alphas=None,
    seed: int | None = 0,
) -> RegularizationChoice:
    """The Tikhonov weight α per output that ``estimate_irf(regularization=rule)`` uses.

    Parameters
    ----------
    test : ImpactTest
        Aligned, force-windowed records.
    n_samples, form, delay
        As for :func:`estimate_irf`.
    rule : {"gcv", "lcurve"}
    alphas : array_like, optional
        Grid of α (default :data:`pyibs.regularization.ALPHAS`).
    seed : int, optional
        Seed of the Hutchinson trace probes (Q > 2048).

    Returns
    -------
    RegularizationChoice
    """
    return _tikhonov(test.forces, test.responses, n_samples, form, delay, rule, seed, alphas)[1]


def tls_deconvolve_arrays(
    forces: np.ndarray,
    responses: np.ndarray,
    n_samples: int,
    noise_ratio,
    *,
    dt: float = 1.0,
    form: Form = "full",
    delay: int = 1,
) -> np.ndarray:
    """Time-domain total least squares IRF: noise on the force and on the response.

    The time-domain counterpart of the Hv estimator. Least squares treats the force as
    exact; force noise of variance σ_f² then adds ``σ_f² D`` to ``E[R]`` (D diagonal,
    ``D_jj`` the windowed force samples in column j: ``Σ_i M_i`` in the full form) and
    shrinks the IRF where the force spectrum is weak. With the response noise
    ``σ_y = noise_ratio · σ_f`` the generalised TLS estimate is ``(R − μD) h dt = b``
    with μ (the estimate of σ_f²) the smallest root of the secular equation
    ``ȳᵀȳ − μ κ n − bᵀ(R − μD)⁻¹b = 0``, ``κ = noise_ratio²``, n rows; found by
    safeguarded Newton steps with one banded Cholesky each. Exact data give μ = 0:
    the least-squares estimate.

    Parameters
    ----------
    forces, responses, n_samples, dt, form, delay
        As for :func:`deconvolve_arrays`.
    noise_ratio : float or array_like, shape (n_outputs,)
        ``σ_y / σ_f`` per output in response units per N (e.g. from
        :func:`pyibs.bandwidth.pretrigger_noise`).

    Returns
    -------
    ndarray, shape (n_outputs, Q)
    """
    with one_thread():
        ab, rhs = normal_equations(forces, responses, n_samples, form=form, delay=delay)
        f = np.asarray(forces, float)
        m = force_lengths(f)
        yy, n_rows = residual_norms(np.asarray(responses, float), m, ab.shape[1], form, delay)
        ratio = np.broadcast_to(np.asarray(noise_ratio, dtype=float), yy.shape)
        if not np.all(np.isfinite(ratio)) or np.any(ratio <= 0):
            raise ValueError(f"noise_ratio={noise_ratio!r} must be positive (σ_y / σ_f)")
        d = noise_columns(
            np.minimum(m, ab.shape[1]) if form == "truncated" else m, ab.shape[1], form
        )
        h = np.empty_like(rhs)
        for o in range(rhs.shape[0]):
            h[o] = tls_solve(ab, rhs[o], d, yy[o], n_rows * ratio[o] ** 2)[0]
    return h / dt


def h1_deconvolve_arrays(
    forces: np.ndarray,
    responses: np.ndarray,
    n_samples: int,
    *,
    dt: float = 1.0,
    delay: int = 1,
    index: Index = "correct",
    regularization: float = 0.0,
) -> np.ndarray:
    """Frequency-domain IRF ``IFFT(H1)``, the kernel under :func:`estimate_irf`.

    Parameters
    ----------
    forces : ndarray, shape (n_impacts, L)
    responses : ndarray, shape (n_impacts, n_outputs, L)
    n_samples : int
        IRF length Q ≤ 2L − 1 − delay.
    dt : float
        Sampling interval in s.
    delay : {0, 1}
        With ``g = IFFT(H1)`` over ``next_fast_len(2L − 1)`` points:
        ``h[j] = g[j + delay] / dt``.
    index : {"correct", "paper"}
        "paper": ``h[j] = g[j] / dt`` whatever ``delay`` (to be labelled delay 1).
    regularization : float
        α ≥ 0: ``α · mean(S_FF)`` is added to ``S_FF`` (the analogue of the time-domain
        term, by Parseval).

    Returns
    -------
    ndarray, shape (n_outputs, Q)
    """
    n_rec = forces.shape[1]
    n_lin = 2 * n_rec - 1  # the linear-convolution length
    shift = 0 if index == "paper" else delay
    q = v.positive_int("n_samples", n_samples)
    if q + shift > n_lin:
        raise ValueError(
            f"n_samples={q} exceeds the {n_lin - shift} samples of IFFT(H1) from "
            f"{n_rec}-sample records"
        )
    # any length ≥ 2L − 1 leaves the linear convolution un-aliased; 2L − 1 itself is often
    # slow (prime for L = 122 880: Bluestein, 10× the time of the next 5-smooth length)
    n_fft = sfft.next_fast_len(n_lin, real=True)
    n_out = responses.shape[1]
    s_ff = np.zeros(n_fft // 2 + 1)
    s_fy = np.zeros((n_out, n_fft // 2 + 1), dtype=complex)
    for fi, yi in zip(forces, responses, strict=True):  # one impact at a time: O(L) memory
        spec_f = sfft.rfft(fi, n_fft)
        s_ff += spec_f.real**2 + spec_f.imag**2
        s_fy += np.conj(spec_f) * sfft.rfft(yi, n_fft, axis=-1)
    if regularization:
        s_ff = s_ff + regularization * s_ff.mean()
    if np.any(s_ff == 0):
        raise ValueError("S_FF is zero at some frequency: the forces do not excite it")
    g = sfft.irfft(s_fy / s_ff, n_fft, axis=-1)
    return g[:, shift : shift + q] / dt


def estimate_irf(
    test: ImpactTest,
    n_samples: int,
    *,
    method: Method = "time",
    form: Form = "full",
    delay: int = 1,
    index: Index = "correct",
    regularization: float | Rule | None = None,
    n_averages: int | None = None,
    estimator: TimeEstimator = "ls",
    noise_ratio=None,
    exponential_window: float | None = None,
    seed: int | None = 0,
) -> ImpulseResponse:
    """Identify the IRF column of the hammer DOF from impact records.

    Parameters
    ----------
    test : ImpactTest
        Aligned records; for ``method="time"`` with windowed forces (see
        :func:`pyibs.force_window`). Bandwidth limiting belongs before alignment.
    n_samples : int
        IRF length Q.
    method : {"time", "frequency"}
        Least-squares deconvolution averaged over impacts, or ``IFFT(H1)`` of
        zero-padded records (see the module docstring).
    form : {"full", "truncated"}
        Time domain only. "full" (the paper's): for impact i the rows
        ``y[delay] … y[delay + Q + M_i − 2]``, so the records need
        ``Q + M_i − 1 + delay`` samples. "truncated": the square form with rows
        ``y[delay] … y[delay + Q − 1]``; with ``delay=0`` it is OpenIRF 0.6's
        ``calculate_IRF`` estimator, with ``delay=1`` the same square form for the
        Cauchy product. The truncated form is exact on noise-free data whatever the
        true IRF length; the full form uses more rows but its last samples absorb the
        part of the IRF beyond Q (truncation bias at the IRF's end).
    delay : {0, 1}
        Index convention of the result (``DESIGN.md``); 1 is the paper's.
    index : {"correct", "paper"}
        Frequency domain only: "paper" returns ``IFFT(H1)[j] / dt`` labelled delay 1
        (requires ``delay=1``), the paper's literal reading.
    regularization : float or {"gcv", "lcurve"}, optional
        Dimensionless Tikhonov weight α ≥ 0, relative to the mean of the normal
        matrix's diagonal (time) or of ``S_FF`` (frequency). Time domain: "gcv" or
        "lcurve" choose α per output from the data (:mod:`pyibs.regularization`;
        :func:`choose_regularization` tells which). Default none.
    n_averages : int, optional
        Use only the first ``n_averages`` impacts (the paper's averaging study).
    estimator : {"ls", "tls"}
        Time domain: least squares (the paper's) or total least squares with noise on
        force and response (:func:`tls_deconvolve_arrays`; needs ``noise_ratio``).
    noise_ratio : float or array_like, optional
        ``σ_y / σ_f`` per output for ``estimator="tls"``, in response units per N.
    exponential_window : float, optional
        Time constant τ in s of ``w[n] = exp(−n dt / τ)`` applied to forces and
        responses from the first sample; the estimate of the windowed data,
        ``a^(j+delay) h[j]`` with ``a = exp(−dt/τ)``, is divided by that factor (for
        ``index="paper"`` by ``a^j``), which undoes the window exactly for the
        convolution model. It makes a record that has not decayed decay, so that the
        frequency domain's missing response tail leaks less; noise late in the IRF is
        amplified by ``exp(t/τ)``.
    seed : int, optional
        Seed of the Hutchinson trace probes of GCV (Q > 2048).

    Returns
    -------
    ImpulseResponse
        Shape ``(n_outputs, 1, Q)``, outputs ``test.outputs``, input ``test.input``,
        ``dt = 1 / fs``.

    Examples
    --------
    Three noise-free impacts of different strength on rod S1, its responses made by
    convolution with its Newmark IRFs; the square (truncated) form gives those back.

    >>> import numpy as np
    >>> import pyibs
    >>> from pyibs.models import EN_AW_7075, Rod, bar, newmark_irf
    >>> dt = 1 / 102_400
    >>> truth = newmark_irf(bar("S1", Rod(EN_AW_7075, 0.3), 20), dt, 600, "velocity")
    >>> pulse = np.sin(np.pi * (np.arange(20) + 0.5) / 20)  # a half sine
    >>> forces = np.zeros((3, 600))
    >>> forces[:, :20] = np.outer([80.0, 100.0, 120.0], pulse)  # N
    >>> responses = np.array([list(pyibs.convolve(truth, {"S1:1": f}).values()) for f in forces])
    >>> test = pyibs.ImpactTest(forces, responses, 1 / dt, truth.outputs, "S1:1", "velocity")
    >>> h = pyibs.estimate_irf(test, 256, form="truncated")
    >>> h.data.shape, h.outputs, h.inputs, h.delay
    ((2, 1, 256), ('S1:1', 'S1:2'), ('S1:1',), 1)
    >>> err = np.abs(h.data - truth.select(inputs=["S1:1"]).data[:, :, :256]).max()
    >>> bool(err < 1e-5 * np.abs(truth.data).max())
    True
    """
    q, alpha = _settings(
        n_samples, method, form, delay, index, regularization, estimator, noise_ratio
    )
    if n_averages is not None:
        test = test.first(n_averages)
    forces, responses, tau = _exponential_window(test, exponential_window)
    h = _DECONVOLVERS[method](
        test,
        forces,
        responses,
        q,
        form=form,
        delay=delay,
        index=index,
        alpha=alpha,
        estimator=estimator,
        noise_ratio=noise_ratio,
        seed=seed,
    )
    if exponential_window is not None:
        shift = 0 if index == "paper" else delay
        h = h * np.exp((np.arange(q) + shift) * test.dt / tau)
    return ImpulseResponse(
        h[:, None, :], test.dt, test.outputs, (test.input,), test.quantity, delay=delay
    )


def _settings(n_samples, method, form, delay, index, regularization, estimator, noise_ratio):
    """Validate :func:`estimate_irf`'s settings common to both methods: ``(Q, α)``."""
    q = v.positive_int("n_samples", n_samples)
    v.choice("method", method, ("time", "frequency"))
    v.choice("form", form, ("full", "truncated"))
    v.choice("index", index, ("correct", "paper"))
    v.choice("estimator", estimator, ("ls", "tls"))
    if isinstance(delay, bool) or delay not in (0, 1):
        raise ValueError(f"delay={delay!r} must be 0 or 1")
    alpha = _alpha(regularization, method)
    if estimator == "tls" and (method != "time" or alpha != 0.0 or noise_ratio is None):
        raise ValueError(
            f"estimator='tls' needs method='time', no regularization and a noise_ratio; "
            f"got method={method!r}, regularization={regularization!r}, "
            f"noise_ratio={noise_ratio!r}"
        )
    return q, alpha


def _exponential_window(test: ImpactTest, exponential_window: float | None):
    """The test's forces and responses, windowed by ``exp(−n dt / τ)`` when τ is given:
    ``(forces, responses, τ or None)``."""
    forces, responses = test.forces, test.responses
    if exponential_window is None:
        return forces, responses, None
    tau = v.positive("exponential_window", exponential_window)
    w = np.exp(-np.arange(test.n_samples) * test.dt / tau)
    return forces * w, responses * w, tau


def _time_domain(
    test, forces, responses, q, *, form, delay, index, alpha, estimator, noise_ratio, seed
):
    """``method="time"``: least squares, or total least squares for ``estimator="tls"``."""
    if index != "correct":
        raise ValueError(f"index={index!r} applies to method='frequency' only")
    if estimator == "tls":
        return tls_deconvolve_arrays(
            forces, responses, q, noise_ratio, dt=test.dt, form=form, delay=delay
        )
    return deconvolve_arrays(
        forces,
        responses,
        q,
        dt=test.dt,
        form=form,
        delay=delay,
        regularization=alpha,
        seed=seed,
    )


def _frequency_domain(test, forces, responses, q, *, form, delay, index, alpha, **_):
    """``method="frequency"``: ``IFFT(H1)`` of the zero-padded records."""
    if form != "full":
        raise ValueError(f"form={form!r} applies to method='time' only")
    if index == "paper" and delay != 1:
        raise ValueError(f"index='paper' labels the IRF delay 1, got delay={delay}")
    if not np.abs(test.forces).max(axis=1).all():
        raise ValueError("a force of the test is zero everywhere")
    return h1_deconvolve_arrays(
        forces,
        responses,
        q,
        dt=test.dt,
        delay=delay,
        index=index,
        regularization=alpha,
    )


_DECONVOLVERS = {"time": _time_domain, "frequency": _frequency_domain}


def _alpha(regularization, method: str):
    if isinstance(regularization, str):
        v.choice("regularization", regularization, ("gcv", "lcurve"))
        if method != "time":
            raise ValueError(f"regularization={regularization!r} applies to method='time' only")
        return regularization
    alpha = 0.0 if regularization is None else float(regularization)
    if not np.isfinite(alpha) or alpha < 0:
        raise ValueError(f"regularization={regularization!r} must be a number >= 0")
    return alpha


def estimate_frf(
    test: ImpactTest, *, estimator: Estimator = "H1", n_fft: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Frequency response functions of the hammer DOF, averaged over impacts (for plots).

    Parameters
    ----------
    test : ImpactTest
    estimator : {"H1", "H2", "Hv"}
        ``H1 = S_FY / S_FF`` (noise on the response), ``H2 = S_YY / S_YF`` (noise on the
        force), ``Hv = H1 · sqrt(|H2| / |H1|)`` (their geometric mean, phase of H1).
    n_fft : int, optional
        FFT length (records zero-padded or cut); default the record length.

    Returns
    -------
    freqs : ndarray, shape (n_freqs,)
        Frequencies in Hz, ``0 … fs/2``.
    frf : ndarray, complex, shape (n_outputs, n_freqs)
        In response units per N (e.g. m/N).
    """
    v.choice("estimator", estimator, ("H1", "H2", "Hv"))
    n = test.n_samples if n_fft is None else v.positive_int("n_fft", n_fft)
    spec_f = sfft.rfft(test.forces, n, axis=-1)[:, None, :]
    spec_y = sfft.rfft(test.responses, n, axis=-1)
    s_ff = (np.abs(spec_f) ** 2).sum(axis=0)
    s_fy = (np.conj(spec_f) * spec_y).sum(axis=0)
    s_yy = (np.abs(spec_y) ** 2).sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        h1 = s_fy / s_ff
        h2 = s_yy / np.conj(s_fy)
        frf = {"H1": h1, "H2": h2, "Hv": h1 * np.sqrt(np.abs(h2) / np.abs(h1))}[estimator]
    return sfft.rfftfreq(n, test.dt), frf
