"""LM-FBS against the primal assembly, and the IBS / FBS cross-check with its bound.

Truth from construction: LM-FBS of the parts' FRFs must be the FRF of the primal
assembly of their models (both computed from ``K − ω² M + iω C`` in extended precision,
the coupling in float64); IBS and LM-FBS on the same IRFs describe one discrete system,
so their difference is the DFT's wrap-around ``Σ_{p≥1} e^{−αpN} ỹ[k+pN]``
(:mod:`pyibs.fbs`), which the test computes with IBS on zero-padded IRFs and bounds.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from pyibs import couple, fbs, vpt
from pyibs.models import newmark_irf, primal_assembly
from vp_parts import flange_part

import tolerance
from conftest import hertz_pulse
from tolerance import inverse_ld, roundoff_bound

DT = 1e-4  # s: 256 samples span the parts' decay (e^{-750 t})


@pytest.fixture(scope="module")
def parts():
    """Two supported, damped flange parts (three grounded point masses hold all six
    flange motions)."""
    kw = {"vp": (0.1, 0.0, 0.02), "n_masses": 3, "support": 2e5, "rayleigh": (1500.0, 2e-6)}
    return [
        flange_part(name, np.random.default_rng(seed), **kw)
        for name, seed in (("A", 21), ("B", 22))
    ]


def _frf_ld(model, labels, omegas) -> np.ndarray:
    """Receptance ``P Z(ω)⁻¹ Pᵀ`` at ``labels``, in extended precision, rounded."""
    idx = model.index(labels)
    obs = np.asarray(model.observe)[idx].astype(np.clongdouble)
    out = np.zeros((len(labels), len(labels), omegas.size), dtype=complex)
    for k, w in enumerate(omegas):
        z = model.K.astype(np.clongdouble) - np.clongdouble(w) ** 2 * model.M + 1j * w * model.C
        out[:, :, k] = (obs @ inverse_ld(z, np.clongdouble) @ obs.T).astype(complex)
    return out


def _fbs_terms(y: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Local rounding terms (multiples of u) of ``Y − Y Bᵀ Z⁻¹ B Y`` per entry and line.

    With ``X = Z⁻¹ B Y`` and ``Z = B Y Bᵀ``: the inputs' rounding u|Y| carried by
    ``(I − Y Bᵀ Z⁻¹ B)`` on the left and ``(I − Bᵀ X)`` on the right; the products
    ``|Y Bᵀ||X|``; the solve ``|Y Bᵀ||Z⁻¹| 2|B||Y||Bᵀ| |X|`` (LU backward error).
    """
    yl = np.moveaxis(y, 2, 0)
    yb, by = yl @ b.T, b @ yl
    zi = np.linalg.inv(b @ yb)
    x = zi @ by
    a = np.abs
    left = np.eye(y.shape[0]) + a(yb) @ a(zi) @ a(b)
    right = np.eye(y.shape[0]) + a(b.T) @ a(x)
    terms = left @ a(yl) @ right + a(yb) @ a(x)
    terms += 2 * a(yb) @ a(zi) @ a(b) @ a(yl) @ a(b.T) @ a(x)
    return np.moveaxis(terms, 0, 2)


def test_lm_fbs_equals_the_assembled_frf(parts, roundoff):
    omegas = 2 * np.pi * np.linspace(5.0, 2000.0, 40)
    frfs, labels = [], []
    for model, _, _, point, masses in parts:
        labs = (*point.labels, *masses[:3])
        frfs.append(
            fbs.FrequencyResponse(
                _frf_ld(model, labs, omegas), omegas / (2 * np.pi), labs, labs, "displacement"
            )
        )
        labels += labs
    interface = vpt.vp_pairs("A:VP1", "B:VP1")
    got = fbs.couple_frf(frfs, interface)
    assert got.outputs == tuple(labels)
    truth = _frf_ld(primal_assembly([p[0] for p in parts], interface), labels, omegas)
    from pyibs import boolean_matrices

    b = np.concatenate(boolean_matrices(frfs, interface), axis=1)
    y = np.zeros((len(labels), len(labels), omegas.size), dtype=complex)
    y[:9, :9], y[9:, 9:] = frfs[0].data, frfs[1].data
    terms = _fbs_terms(y, b)
    gamma = roundoff_bound(1.0, len(labels))
    ratio = np.abs(got.data - truth).max(axis=(0, 1)) / (gamma * terms.max(axis=(0, 1)))
    roundoff.check(float(ratio.max()), 1.0, "Y_c per line")
    low = fbs.couple_frf(
        [
            f.__class__(
                f.data.astype(np.complex64), f.frequencies, f.outputs, f.inputs, f.quantity
            )
            for f in frfs
        ],
        interface,
    )
    ratio32 = np.abs(low.data - truth).max(axis=(0, 1)) / (gamma * terms.max(axis=(0, 1)))
    roundoff.fails_in_float32(float(ratio32.max()), 1.0, "Y_c per line")


def _irfs(parts, quantity, n):
    return [newmark_irf(m, DT, n, quantity, (*pt.labels, *ms[:3])) for m, _, _, pt, ms in parts]


def _padded(irfs, n):
    return [h.replace(data=np.pad(h.data, ((0, 0), (0, 0), (0, n - h.n_samples)))) for h in irfs]


def _roundoff_term(check: fbs.CrossCheck, irfs, force, n_steps) -> float:
    """Round-off of the windowed FBS path, amplified by removing the window.

    Per line l: the FFTs of IRFs and force err normwise (λ√log₂N u times their ℓ1
    norms), the LM-FBS solve by ``(1 + 2 cond₂ Z_l)`` times ``‖G_l‖ ‖F_l‖``; the inverse
    FFT sums the lines' errors with weight 2/N; ``e^{α(K−1)}`` undoes the window.
    """
    n, alpha = check.n_fft, check.decay * DT
    g = [fbs.discrete_frf(h, n, decay=check.decay) for h in irfs]
    b = np.concatenate(tolerance.boolean_matrices(g, check.ibs.interface), axis=1)
    y = np.zeros((9 * len(g), 9 * len(g), g[0].data.shape[2]), dtype=complex)
    for k, part in enumerate(g):
        y[9 * k : 9 * k + 9, 9 * k : 9 * k + 9] = part.data
    z = np.moveaxis(b @ np.moveaxis(y, 2, 0) @ b.T, 0, 2)
    cond = np.linalg.cond(np.moveaxis(z, 2, 0))
    f = force * np.exp(-alpha * np.arange(force.size))
    spec_f = np.abs(np.fft.rfft(f, n))
    norm_g = np.linalg.norm(np.moveaxis(y, 2, 0), ord=2, axis=(1, 2))
    l1_g = max(np.abs(h.data).sum() * DT for h in irfs)
    per_line = (1 + 2 * cond) * norm_g * (spec_f + np.abs(f).sum()) + l1_g * spec_f
    gamma = roundoff_bound(1.0, math.ceil(math.log2(n)))
    return float(math.exp(alpha * (n_steps - 1)) * gamma * 2 * per_line.sum() / n)


@pytest.mark.parametrize(
    ("quantity", "n_fft_factor", "decay", "periods"),
    # (displacement: the truncated parts' coupled response diverges after ~3.6 N steps)
    [("displacement", 1, 400.0, 3), ("velocity", None, None, 5), ("acceleration", 2, 300.0, 5)],
)
def test_ibs_and_fbs_differ_by_the_stated_wrap_around(
    parts, quantity, n_fft_factor, decay, periods, roundoff
):
    n = 256
    irfs = _irfs(parts, quantity, n)
    force = hertz_pulse(40, 12)
    interface = vpt.vp_pairs("A:VP1", "B:VP1")
    kw = {} if n_fft_factor is None else {"n_fft": n_fft_factor * n, "decay": decay}
    check = fbs.cross_check(irfs, interface, {"A:1+Z": force}, **kw)
    assert check.ibs.stable and not check.ibs.shifted
    big_n, alpha = check.n_fft, check.decay * DT
    # ỹ: the coupled response of the stored (truncated) IRFs beyond the horizon
    tail = couple(_padded(irfs, periods * big_n), interface, {"A:1+Z": force}, periods * big_n)
    assert tail.stable
    q = math.exp(-alpha * big_n)
    rnd = _roundoff_term(check, irfs, np.pad(force, (0, n - force.size)), n)
    for lab in ("A:VP1+Z", "A:1+Z", "B:VP1+RY", "B:1+X"):
        yt = tail.responses[lab]
        ibs = check.ibs.responses[lab]
        wrap = sum(q**p * yt[p * big_n : p * big_n + n] for p in range(1, periods))
        # beyond the computed periods: the last block, grown at the largest ratio ρ of
        # consecutive blocks seen (truncated IRFs may make ỹ grow slowly: the window
        # must outpace it, ρ q < 1)
        blocks = [np.abs(yt[p * big_n : (p + 1) * big_n]).max() for p in range(1, periods)]
        rho = max(b / a for a, b in itertools.pairwise(blocks))
        assert rho * q < 1
        remainder = q**periods * blocks[-1] * rho / (1 - rho * q)
        scale = np.abs(ibs).max()
        err = np.abs(check.fbs[lab] - ibs)
        bound = np.abs(wrap) + remainder + rnd
        roundoff.check(float((err / bound).max()), 1.0, f"{lab} within the bound")
        # and the identity itself: what remains is the remainder and round-off
        resid = np.abs(check.fbs[lab] - ibs - wrap)
        roundoff.check(float((resid / (remainder + rnd)).max()), 1.0, f"{lab} identity")
        assert check.difference[lab] == pytest.approx(err.max() / scale)
    assert check.wrap_factor == pytest.approx(q / (1 - q))


def test_cross_check_follows_the_shift_rule(parts):
    irfs = [h.with_delay(0) for h in _irfs(parts, "velocity", 128)]  # h[0] = 0: shifted
    interface, force = vpt.vp_pairs("A:VP1", "B:VP1"), {"A:1+Z": hertz_pulse(30, 10)}
    check = fbs.cross_check(irfs, interface, force)
    assert check.ibs.shifted
    # LM-FBS coupled the same shifted IRFs as IBS
    frfs = [fbs.discrete_frf(h.shifted(1), check.n_fft, decay=check.decay) for h in irfs]
    by_hand = fbs.frf_response(
        fbs.couple_frf(frfs, interface), force, check.ibs.n_steps, dt=DT, decay=check.decay
    )
    np.testing.assert_array_equal(by_hand["B:1+X"], check.fbs["B:1+X"])
    assert check.summary()["n_fft"] == check.n_fft


def test_fbs_refuses_bad_input(parts):
    irfs = _irfs(parts, "velocity", 16)
    frf = fbs.discrete_frf(irfs[0], 32)
    with pytest.raises(ValueError, match="rigid pairs"):
        fbs.couple_frf([frf], [("A:VP1+X", None, 1.0)])
    with pytest.raises(ValueError, match="square"):
        fbs.couple_frf([frf.select(inputs=frf.inputs[:3])], [("A:VP1+X", None)])
    with pytest.raises(ValueError, match="frequencies has 3 lines"):
        fbs.FrequencyResponse(np.ones((1, 1, 2)), [1.0, 2.0, 3.0], ["a"], ["a"], "velocity")
    with pytest.raises(ValueError, match="decay=-1"):
        fbs.discrete_frf(irfs[0], 32, decay=-1.0)
    zero = fbs.FrequencyResponse(np.zeros((1, 1, 2)), [0.0, 1.0], ["a"], ["a"], "velocity")
    with pytest.raises(ValueError, match="singular at line 0"):
        fbs.couple_frf([zero], [("a", None)])
    with pytest.raises(ValueError, match="exceeds the FFT length"):
        fbs.frf_response(frf, {}, 64, dt=DT)
