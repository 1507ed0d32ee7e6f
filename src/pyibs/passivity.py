"""Is each part's interface kernel passive? A certificate for the IBS recursion.

Why passivity
-------------
Linear IBS solves the Volterra recursion ``Σ_{i≤m} Y[m-i] λ[i] = r[m]`` (:mod:`pyibs.assembly`)
with ``Y = Σ_s B^(s) H^(s) B^(s)ᵀ``. Over K steps it is ``T_K λ = r`` with ``T_K`` the block
lower-triangular Toeplitz matrix of ``Y[0..K-1]``. When ``T_K + T_Kᵀ ⪰ 2ε I`` the
multipliers are bounded by the data, ``‖λ‖ ≤ ‖r‖ / ε`` (``λᵀ T_K λ ≥ ε ‖λ‖²``): the
kernel is *passive* over the horizon — for a velocity kernel, the interface absorbs the
energy it is given. The condition is modular: each part's collocated interface kernel
``H^(s)`` at its interface DOFs passive makes ``Y`` passive, since ``B ⋅ Bᵀ`` keeps the
sign. It is sufficient, not necessary: a kernel that fails it may still couple stably
(:func:`pyibs.check_stability` decides that); one that passes with a positive margin
cannot diverge, and at a zero margin (lossless parts, to round-off) the interface still
never gives back more energy than it took.

The form it certifies
---------------------
The recursion's kernel as it is evaluated: ``Y(z) = Σ_j Y[j] z^{−j}`` of the samples the
solver uses (after the shift rule, if it applied). Delay 0 and delay 1 recursions invert
the same samples (they differ only in which gap sample a step closes), so this is the
form of both; for Newmark (average-acceleration) samples it is the bilinear (Tustin)
image of the continuous mobility, which is positive-real. The paper's delay-1 *mobility*
``z^{−1} Y(z)`` is not what the recursion inverts and is not the certified form.
Displacement and acceleration kernels are judged through the bilinear relation that
Newmark's average-acceleration scheme is, exactly: their velocity kernel, from rest,
``v[j] = 2 (d[j] − d[j−1]) / dt − v[j−1]`` or ``v[j] = v[j−1] + dt (a[j−1] + a[j]) / 2``, is
certified (``Y_d = c Y_v``, ``Y_v = c Y_a`` with ``c(z) = (dt/2)(1 + z^{−1})/(1 − z^{−1})``:
the displacement and acceleration recursions are the velocity one with the marginal root
of ``c`` at z = −1 or z = 1 — the polynomial drift the divergence guard tolerates).
Linear joints (:mod:`pyibs.joints`) add their compliance to ``Y`` outside the parts and
are not judged here.

How it is evaluated
-------------------
Per part, two figures of ``Herm(S(ω))`` over ``ω ∈ [0, π]``, normalised by the largest
eigenvalue ``ρ`` of the grid (``ratio``):

- a **lower bound** (certifies): ``T_K``'s quadratic form only sees lags below K, so any
  continuation ``C`` of the samples beyond the record bounds it from below,
  ``λ_min(Herm T_K) ≥ min_ω λ_min(Herm C(ω))``. For velocity kernels the continuation is
  the constant ``r`` of the record's last tenth (the rigid-body line, projected onto
  ``r ⪰ 0``; ``r = 0`` when that fits the end no better), whose part ``r/(1 − z^{−1})``
  adds ``r/2 ⪰ 0`` on the circle. The first :data:`HEAD` samples are evaluated on a grid
  of ``oversample × HEAD`` points (zero-padded FFT); between grid points a trigonometric
  polynomial of degree n on a grid of spacing Δ deviates from the linear interpolation
  of its grid values by at most ``Δ² n² ρ / 8`` (Bernstein's inequality twice, applied to
  ``uᴴ Herm S(ω) u`` for every unit u), i.e. ``(π²/2) ρ / oversample²`` — 0.5 % of ρ at the
  default 32; the samples beyond the head count by their norms, ``Σ_{j≥HEAD} ‖Y[j] − r‖_F``
  (Weyl). ``lower`` is the grid minimum less both, over ρ.
- an **upper bound** (rejects): the Fejér mean ``F_K(ω) = (1/K) E_ωᴴ Herm(T_K) E_ω``
  (``E_ω`` the sinusoid at ω) is a compression of ``Herm T_K``, so
  ``λ_min(Herm T_K) ≤ λ_min(F_K(ω))`` at every ω: a negative Fejér mean proves the
  kernel is not passive over K steps (``upper``).

A part is ``"passive"`` when ``lower ≥ −tolerance``, ``"not passive"`` when ``upper <
−tolerance``, else ``"not certified"`` (the bound cannot decide: typically a kernel that
has not decayed within its record, whose truncation ripple the continuation does not
remove). Small horizons (``K × q ≤`` :data:`TOEPLITZ_ROWS`) are decided exactly instead, by
the eigenvalues of ``Herm T_K`` itself. ``tolerance`` (default :data:`TOLERANCE`) admits the
round-off of the samples, a stated range: the suite's exact Newmark parts reach ratios of
−1e-10 at worst (round-off), the laboratory's estimated kernels fail by 0.07–0.85
(``benchmarks/RESULTS.md``); 1e-6 sits four decades from the one and five from the other.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from . import _validation as v
from ._interface import System, build_system
from .laws import InterfaceLaw
from .signals import ImpulseResponse

#: Published by :mod:`pyibs`, the one public home of this module's names.
__all__: list[str] = []

#: Samples of a kernel evaluated on the grid; later ones count by their norms (module doc).
HEAD = 1024
#: Grid points per sample of the head (the between-grid bound is (π²/2)/OVERSAMPLE² of ρ).
OVERSAMPLE = 32
#: Grid points per sample of the first, coarse pass (a negative minimum there ends it).
COARSE = 4
#: Local minima of the coarse grid evaluated at the fine grid's resolution.
REFINE = 4
#: Horizons of at most this many rows (steps × interface DOFs) are decided exactly.
TOEPLITZ_ROWS = 600
#: Relative round-off admitted below zero (module docstring).
TOLERANCE = 1e-6


@dataclass(frozen=True)
class PartPassivity:
    """The certificate of one part's collocated interface kernel.

    Attributes
    ----------
    part : str
        The part's name (its labels' common prefix, else ``"part k"``).
    dofs : tuple of str
        Its interface DOFs, the kernel's rows and columns.
    status : {"passive", "not passive", "not certified"}
    ratio : float
        Smallest eigenvalue of the Hermitian part over the grid over the largest.
    lower, upper : float
        The certified lower bound and the Fejér upper bound of ``λ_min`` over ``ρ``
        (module docstring); exact horizons give the same number twice.
    worst_hz : float
        Frequency in Hz of the smallest eigenvalue.
    band_hz : (float, float) or None
        The band around ``worst_hz`` where the smallest eigenvalue is below half its
        minimum (None when it is nowhere negative).
    negative_share : float
        The share of the grid (0 … fs/2) where the smallest eigenvalue is negative.
    worst_dofs : tuple of str
        The DOFs carrying most of the eigenvector there (the pair that fails).
    method : {"grid", "toeplitz"}
    reason : str
    """

    part: str
    dofs: tuple[str, ...]
    status: str
    ratio: float
    lower: float
    upper: float
    worst_hz: float
    band_hz: tuple[float, float] | None
    negative_share: float
    worst_dofs: tuple[str, ...]
    method: str
    reason: str

    @property
    def passive(self) -> bool:
        return self.status == "passive"

    @property
    def short(self) -> str:
        """``"A not passive (-0.657 at 12.78 kHz, A:1 / A:2)"``."""
        return (
            f"{self.part} {self.status} ({self.ratio:.3g} at {self.worst_hz / 1e3:.4g} kHz, "
            f"{' / '.join(self.worst_dofs)})"
        )

    def as_dict(self) -> dict:
        out = dict(self.__dict__)
        out["dofs"], out["worst_dofs"] = list(self.dofs), list(self.worst_dofs)
        out["band_hz"] = None if self.band_hz is None else list(self.band_hz)
        return out


@dataclass(frozen=True)
class PassivityCertificate:
    """Outcome of :func:`certify_passivity`: per part, and the verdict.

    Attributes
    ----------
    parts : tuple of PartPassivity
    n_steps : int
        The horizon certified.
    form : str
        The recursion's form the certificate applies to.
    """

    parts: tuple[PartPassivity, ...]
    n_steps: int
    form: str

    @property
    def certified(self) -> bool:
        return all(p.passive for p in self.parts)

    @property
    def verdict(self) -> str:
        """``"certified passive"`` or ``"not certified"`` (never "diverges": a kernel that
        fails may still couple stably)."""
        return "certified passive" if self.certified else "not certified"

    @property
    def reason(self) -> str:
        bad = [p for p in self.parts if not p.passive]
        return "; ".join(p.reason for p in bad) if bad else "every part's kernel is passive"

    @property
    def summary(self) -> str:
        """One line: the verdict and, per part that fails, where and by how much."""
        bad = [p for p in self.parts if not p.passive]
        if not bad:
            return f"certified passive over {self.n_steps} steps"
        return "not certified: " + ", ".join(p.short for p in bad)

    def __str__(self) -> str:
        return f"{self.verdict} over {self.n_steps} steps ({self.reason})"

    def as_dict(self) -> dict:
        return {
            "verdict": self.verdict,
            "n_steps": self.n_steps,
            "form": self.form,
            "reason": self.reason,
            "parts": [p.as_dict() for p in self.parts],
        }


def certify_passivity(
    substructures: Sequence[ImpulseResponse],
    interface: Sequence[tuple],
    n_steps: int | None = None,
    *,
    shift: Literal["auto"] | bool = "auto",
    oversample: int = OVERSAMPLE,
    tolerance: float = TOLERANCE,
) -> PassivityCertificate:
    """Certify that each part's interface kernel is passive over ``n_steps``.

    Parameters
    ----------
    substructures, interface, shift
        As for :func:`pyibs.couple`.
    n_steps : int, optional
        Horizon; default and maximum the IRF length.
    oversample : int
        Grid points per kernel sample (the between-grid bound is ``(π²/2)/oversample²``
        of the largest eigenvalue).
    tolerance : float
        Relative round-off admitted below zero.

    Returns
    -------
    PassivityCertificate

    Examples
    --------
    The README's two rods, exact Newmark velocity IRFs: certified.

    >>> import pyibs
    >>> from pyibs.models import EN_AW_7075, Rod, bar, newmark_irf
    >>> parts = [
    ...     newmark_irf(bar(name, Rod(EN_AW_7075, length), 10), 1 / 102_400, 64, "velocity")
    ...     for name, length in (("S1", 0.3), ("S2", 0.6))
    ... ]
    >>> cert = pyibs.certify_passivity(parts, [("S1:2", "S2:1")])
    >>> cert.verdict, [p.status for p in cert.parts]
    ('certified passive', ['passive', 'passive'])
    """
    system = build_system(substructures, interface, shift)
    n = system.n_samples if n_steps is None else v.positive_int("n_steps", n_steps)
    if n > system.n_samples:
        raise ValueError(f"n_steps={n} is longer than the IRFs ({system.n_samples} samples)")
    oversample = v.positive_int("oversample", oversample)
    tolerance = v.positive("tolerance", tolerance)
    return certificate_of(system, n, oversample, tolerance)


def certificate_of(
    system: System, n: int, oversample: int = OVERSAMPLE, tolerance: float = TOLERANCE
) -> PassivityCertificate:
    """The certificate for an already validated system (see :func:`certify_passivity`)."""
    parts = []
    for s, (part, b) in enumerate(zip(system.parts, system.booleans, strict=True)):
        # the part's DOFs in the pairs, in pair order (both, for a pair within the part)
        cols = list(dict.fromkeys(int(c) for row in b for c in np.flatnonzero(row)))
        if not cols:
            continue
        dofs = tuple(part.inputs[c] for c in cols)
        kernel = part.data[np.ix_(cols, cols)]  # (q, q, N): lag last, as the IRF
        name = _part_name(part, s)
        parts.append(_judge(name, dofs, kernel, n, part, oversample, tolerance))
    d = system.delay
    form = (
        f"recursion kernel Y(z) = Σ Y[j] z^-j of the {system.parts[0].quantity} IRFs "
        f"(delay {d}{', shifted one sample' if system.shifted else ''}; the same for "
        "either delay, the bilinear image of the mobility for Newmark samples)"
    )
    return PassivityCertificate(tuple(parts), n, form)


def _part_name(part: ImpulseResponse, s: int) -> str:
    heads = {lab.split(":", 1)[0] for lab in part.inputs if ":" in lab}
    return heads.pop() if len(heads) == 1 else f"part {s + 1}"


def _judge(name, dofs, kernel, n, part, oversample, tolerance) -> PartPassivity:
    """Figures and status of one part's kernel (q, q, N) over the horizon n."""
    kernel = velocity_kernel(kernel, part.quantity, part.dt)
    q = kernel.shape[0]
    if n * q <= TOEPLITZ_ROWS:
        grid = _grid(kernel, oversample)
        exact, vec = _toeplitz(kernel[..., :n])
        rho = max(grid.rho, exact[1])
        lower = upper = exact[0] / rho
        if lower < -tolerance:  # the failing direction's band and DOFs
            spec = np.abs(np.fft.rfft(vec.reshape(n, q), 8 * n, axis=0)) ** 2
            worst = float(np.argmax(spec.sum(axis=1)) / (8 * n))
            grid = dataclasses.replace(grid, worst=worst, vec=spec.sum(0))
        return _record(name, dofs, grid, rho, lower, upper, "toeplitz", n, part, tolerance)
    # a coarse grid first: a negative minimum there already rules out a certificate
    grid = _grid(kernel, COARSE)
    if grid.min >= -tolerance * grid.rho and oversample > COARSE:
        grid = _grid(kernel, oversample)
    rho = grid.rho
    lower = (grid.min - grid.slack - grid.tail) / rho
    upper = np.inf
    if lower < -tolerance:
        upper = _fejer(kernel[..., :n], COARSE, rho) / rho
    return _record(name, dofs, grid, rho, lower, upper, "grid", n, part, tolerance)


def _record(name, dofs, grid, rho, lower, upper, method, n, part, tol) -> PartPassivity:
    """The :class:`PartPassivity` of one part's figures, with its status and reason."""
    fs = 1.0 / part.dt
    ratio = grid.min / rho
    worst_hz = float(grid.worst * fs)
    band = _band(grid, fs)
    w = np.abs(grid.vec)
    worst_dofs = tuple(dofs[k] for k in np.argsort(w)[::-1][: min(2, len(dofs))])
    at = " / ".join(worst_dofs)
    if lower >= -tol:
        status, why = "passive", f"{name}: passive (lower bound {lower:.3g} of the largest)"
    elif upper < -tol:
        status = "not passive"
        where = f"{band[0]:.4g}–{band[1]:.4g} Hz" if band else f"{worst_hz:.4g} Hz"
        why = (
            f"{name}: not passive at {where}, smallest eigenvalue {ratio:.3g} of the "
            f"largest ({at}; proved over {n} steps: Fejér mean {upper:.3g})"
        )
    else:
        status = "not certified"
        cause = (
            "the kernel has not decayed within its record (truncation ripple)"
            if grid.min < -tol * rho or grid.tail > grid.slack
            else "the margin is below the grid's resolution"
        )
        why = (
            f"{name}: not certified, lower bound {lower:.3g} of the largest (grid minimum "
            f"{ratio:.3g} at {worst_hz:.4g} Hz, {at}; between grid points "
            f"{grid.slack / rho:.2g}, beyond the first {HEAD} samples "
            f"{grid.tail / rho:.2g}), not proved otherwise (Fejér mean {upper:.3g}): "
            f"{cause}"
        )
    return PartPassivity(
        part=name, dofs=dofs, status=status, ratio=float(ratio), lower=float(lower),
        upper=float(upper), worst_hz=worst_hz, band_hz=band,
        negative_share=float(np.mean(grid.lo < -tol * rho)), worst_dofs=worst_dofs,
        method=method, reason=why,
    )  # fmt: skip


def velocity_kernel(kernel: np.ndarray, quantity: str, dt: float) -> np.ndarray:
    """The velocity kernel (q, q, N) of a kernel of ``quantity`` (lag last), through the
    bilinear relation from rest (module docstring)."""
    from scipy.signal import lfilter  # scipy.signal costs 0.5 s at import: only here

    if quantity == "velocity":
        return kernel
    if quantity == "displacement":
        return lfilter([2.0 / dt, -2.0 / dt], [1.0, 1.0], kernel, axis=-1)
    return lfilter([0.5 * dt, 0.5 * dt], [1.0, -1.0], kernel, axis=-1)


def _norms(x: np.ndarray) -> np.ndarray:
    """Frobenius norm of each lag of a (q, q, n) kernel (≥ its spectral norm)."""
    return np.sqrt(np.einsum("abj,abj->j", x, x))


def _hermitian_part(coef: np.ndarray, n_grid: int, extra=None) -> np.ndarray:
    """``Herm(Σ_j coef[:, :, j] e^{−iωj}) + extra`` on ``ω = 2π k / n_grid``, k ≤ n_grid/2,
    shape (n_grid/2 + 1, q, q)."""
    spec = np.fft.rfft(coef, n_grid, axis=-1).transpose(2, 0, 1)
    herm = 0.5 * (spec + np.conj(spec.transpose(0, 2, 1)))
    if extra is not None:
        herm += extra
    return herm


def _rigid_line(kernel: np.ndarray) -> np.ndarray:
    """The continuation's constant ``r ⪰ 0``, or zero (module docstring)."""
    n = kernel.shape[-1]
    zero = np.zeros(kernel.shape[:2])
    if n < 20:
        return zero
    mean = kernel[..., -max(2, n // 10) :].mean(axis=-1)
    w, vec = np.linalg.eigh(0.5 * (mean + mean.T))
    r = (vec * np.clip(w, 0.0, None)) @ vec.T
    # which continuation fits the end better: judged on at most ~1024 lags of the late
    # half (either is a valid continuation; this only picks the tighter bound)
    late = kernel[..., n // 2 :: max(1, n // 2048)]
    fits = _norms(late - r[..., None]).sum() < _norms(late).sum()
    return r if fits else zero


@dataclass
class _Scan:
    """The symbol's scan on a grid: the smallest eigenvalue (``min``) at ``worst``
    (cycles per sample) with its eigenvector, the largest magnitude ``rho``, the
    between-point ``slack`` and the ``tail`` bound, the smallest eigenvalue per grid
    point ``lo`` over ``n_grid`` points (refined in place by :func:`_refine`)."""

    min: float
    rho: float
    slack: float
    tail: float
    worst: float
    vec: np.ndarray
    lo: np.ndarray
    n_grid: int


def _grid(kernel: np.ndarray, oversample: int) -> _Scan:
    """The continuation's symbol on the grid: its extremes, slack and the tail bound."""
    r = _rigid_line(kernel)
    n = kernel.shape[-1]
    head = min(n, HEAD)
    n_grid = oversample * head
    coef = kernel[..., :head] - r[..., None]
    rest = kernel[..., head:] - r[..., None] if r.any() else kernel[..., head:]
    tail = float(_norms(rest).sum()) if n > head else 0.0
    herm = _hermitian_part(coef, n_grid, 0.5 * r if r.any() else None)
    w = np.linalg.eigvalsh(herm)
    lo = w[:, 0]
    rho_grid = float(np.abs(w).max())
    # Bernstein twice: a degree-d polynomial leaves its grid interpolation by Δ² d² ρ / 8
    shrink = (np.pi * (head - 1) / n_grid) ** 2 / 2
    rho = rho_grid / (1 - shrink) if shrink < 1 else np.inf
    k = int(np.argmin(lo))
    out = _Scan(
        min=float(lo[k]),
        rho=rho_grid if rho_grid > 0 else 1.0,  # what the ratios are relative to
        slack=shrink * rho,
        tail=tail,
        worst=k / n_grid,  # cycles per sample
        vec=np.linalg.eigh(herm[k])[1][:, 0],
        lo=lo,
        n_grid=n_grid,
    )
    if oversample < OVERSAMPLE and lo[k] < 0:
        _refine(out, coef, 0.5 * r, OVERSAMPLE // oversample)
    return out


def _refine(grid: _Scan, coef: np.ndarray, extra: np.ndarray, factor: int) -> None:
    """The coarse grid's worst figure at the fine grid's resolution, evaluated directly
    around its :data:`REFINE` lowest local minima (in place: min, worst, vec)."""
    lo, n_grid = grid.lo, grid.n_grid
    inner = (lo[1:-1] <= lo[:-2]) & (lo[1:-1] <= lo[2:])
    minima = np.r_[[0] if lo[0] <= lo[1] else [], 1 + np.flatnonzero(inner), [lo.size - 1]]
    minima = minima[np.argsort(lo[minima.astype(int)])][:REFINE].astype(int)
    steps = np.arange(-factor, factor + 1) / factor
    f = np.clip((minima[:, None] + steps[None, :]).ravel(), 0, n_grid / 2) / n_grid
    q, _, h = coef.shape
    phase = np.exp(-2j * np.pi * f[:, None] * np.arange(h)[None, :])
    spec = (phase @ coef.reshape(q * q, h).T).reshape(f.size, q, q)
    w, vec = np.linalg.eigh(0.5 * (spec + np.conj(spec.transpose(0, 2, 1))) + extra)
    k = int(np.argmin(w[:, 0]))
    if w[k, 0] < grid.min:
        grid.min, grid.worst, grid.vec = float(w[k, 0]), float(f[k]), vec[k, :, 0]


def _band(grid: _Scan, fs: float) -> tuple[float, float] | None:
    """The contiguous band around the worst point where the smallest eigenvalue is below
    half its minimum (the core of the failure; None when nothing is negative)."""
    lo, n_grid = grid.lo, grid.n_grid
    k = round(grid.worst * n_grid)
    if k >= lo.size or lo[k] >= 0:
        return None
    below = lo < 0.5 * lo[k]
    a = k
    while a > 0 and below[a - 1]:
        a -= 1
    b = k
    while b < lo.size - 1 and below[b + 1]:
        b += 1
    return (float(a / n_grid * fs), float(b / n_grid * fs))


def _fejer(kernel: np.ndarray, oversample: int, rho: float) -> float:
    """Upper bound of ``λ_min(Herm T_K)``: the Fejér mean's minimum over the grid, the
    samples beyond :data:`HEAD` added by their norms (not evaluated, +inf, when they
    alone exceed ``rho``: no proof can come out)."""
    n = kernel.shape[-1]
    weights = 1.0 - np.arange(n) / n
    head = min(n, HEAD)
    tail = float((_norms(kernel[..., head:]) * weights[head:]).sum()) if n > head else 0.0
    if tail >= rho:
        return np.inf
    coef = kernel[..., :head] * weights[:head]
    w = np.linalg.eigvalsh(_hermitian_part(coef, oversample * head))
    return float(w[:, 0].min()) + tail


def _toeplitz(kernel: np.ndarray):
    """``(λ_min, λ_max)`` of ``Herm T_K`` of a velocity kernel and the eigenvector of
    ``λ_min`` (the kernel (q, q, n), lag last)."""
    kernel = kernel.transpose(2, 0, 1)
    n, q, _ = kernel.shape
    lag = np.arange(n)[:, None] - np.arange(n)[None, :]
    blocks = np.where((lag >= 0)[:, :, None, None], kernel[np.clip(lag, 0, n - 1)], 0.0)
    t = blocks.transpose(0, 2, 1, 3).reshape(n * q, n * q)
    herm = 0.5 * (t + t.T)
    w, vec = np.linalg.eigh(herm)
    return (float(w[0]), float(w[-1])), vec[:, 0]


def certify_coupling(substructures, interface, n_steps: int, *, shift="auto"):
    """:func:`certify_passivity` of a coupling's parts over ``n_steps`` (at least 1);
    None where the interface holds a law (a joint's force is no rigid pair's multiplier)."""
    laws = any(len(p) == 3 and isinstance(p[2], InterfaceLaw) for p in interface)
    return (
        None if laws else certify_passivity(substructures, interface, max(n_steps, 1), shift=shift)
    )
