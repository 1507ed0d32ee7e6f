"""``couple`` as it was before issue 19, for side-by-side timings in ``bench_couple.py``.

The linear path of ``pyibs.assembly._solve`` at commit 130e2ce: the interface kernel
``Σ B H Bᵀ`` as one ``einsum`` over each part's whole IRF matrix, the uncoupled gap as
the FFT convolution of the full ``B H`` (every input column, loaded or not) with the
forces, and every response as the FFT convolution of the full IRF matrix with the
part's whole load (forces plus ``Bᵀ λ``). It calls the same Volterra solver as
:func:`pyibs.couple` (``pyibs._volterra.choose_solver``), so the solver's time is the
same in both and only the convolutions and the kernel differ. Benchmark code only:
rigid interfaces, one load case, no shift handling beyond the library's ``build_system``.
"""

from __future__ import annotations

import numpy as np
from scipy import fft as sfft

import pyibs._volterra as volterra
from pyibs import Coupled
from pyibs._interface import build_system
from pyibs.convolution import force_matrix


def _convolve(h, f, n_steps, dt, delay):
    """The old FFT path of ``convolve_arrays``: every entry of ``h`` transformed at once."""
    n_out, n_cases = h.shape[0], f.shape[1]
    n_need = max(n_steps - delay, 0)
    h, f = h[:, :, :n_need], f[:, :, :n_need]
    out = np.zeros((n_out, n_cases, n_steps))
    lh, lf = h.shape[2], f.shape[2]
    n_fft = sfft.next_fast_len(lh + lf - 1, real=True)
    hf = sfft.rfft(h, n_fft, axis=-1)
    ff = sfft.rfft(f, n_fft, axis=-1)
    c = sfft.irfft(np.einsum("oiw,icw->ocw", hf, ff), n_fft, axis=-1)
    n_copy = min(n_steps - delay, c.shape[2])
    out[:, :, delay : delay + n_copy] = c[:, :, :n_copy] * dt
    return out


def couple_before(substructures, interface, forces, n_steps=None, *, method="auto") -> Coupled:
    system = build_system(substructures, interface, "auto")
    n = system.n_samples if n_steps is None else n_steps
    dt, d = system.dt, system.delay
    f = force_matrix(forces, system.labels, n + d)[:, None, :]
    name, solver = volterra.choose_solver(method, n, len(system.pairs))
    splits = np.cumsum([p.n_inputs for p in system.parts])[:-1]
    f_parts = np.split(f, splits, axis=0)
    g0 = sum(
        _convolve(np.einsum("pa,abn->pbn", b, p.data), fp, n + d, dt, d)
        for p, b, fp in zip(system.parts, system.booleans, f_parts, strict=True)
    )
    y = sum(
        np.einsum("pa,abj,qb->jpq", b, p.data[:, :, :n], b, optimize=True)
        for p, b in zip(system.parts, system.booleans, strict=True)
    )
    rhs = np.ascontiguousarray(-g0[:, :, d : d + n].transpose(2, 0, 1)) / dt
    sol = solver(y, rhs, volterra.DivergenceGuard(floor=float(np.abs(f).max())))
    lam = sol.x.transpose(1, 2, 0)
    responses = []
    for part, b, fp in zip(system.parts, system.booleans, f_parts, strict=True):
        load = np.zeros((part.n_inputs, 1, max(fp.shape[2], n)))
        load[:, :, : fp.shape[2]] = fp
        load[:, :, :n] += np.einsum("pa,pcn->acn", b, lam)
        responses.append(_convolve(part.data, load, n, dt, d))
    resp = np.concatenate(responses, axis=0)
    return Coupled(
        responses={lab: resp[k, 0] for k, lab in enumerate(system.labels)},
        interface_forces=sol.x[:, :, 0].T,
        gaps=-sol.residual[:, :, 0].T * dt,
        dt=dt,
        quantity=system.parts[0].quantity,
        delay=d,
        interface=system.pairs,
        shifted=system.shifted,
        stable=sol.stable,
        n_valid=sol.n_valid,
        method=name,
        offset=system.offset,
    )
