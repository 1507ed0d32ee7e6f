"""Both index conventions against exactly coupled discrete state-space parts.

A part ``x[k+1] = A x[k] + B u[k]``, ``y[k] = C x[k] + D u[k]`` has the delay-0 IRF
``h[0] = D/dt``, ``h[j] = C A^{j-1} B/dt``; with ``D = 0`` its delay-1 IRF is
``h[j] = C A^j B/dt``. Coupling the state-space parts algebraically — the multiplier
chosen each step so the constraint holds exactly — is the truth for ``couple``. Both the
IRFs and the truth are computed in extended precision (``np.longdouble``), so the IRFs are
exact to u and what is measured is the coupling's own round-off (``tests/tolerance.py``).
"""

import numpy as np
import pytest

from pyibs import ImpulseResponse, assemble_irf, boolean_matrices, couple

from tolerance import (
    LD,
    REFERENCE,
    coupling_condition,
    inverse_ld,
    rel_err,
    roundoff_bound,
    to_float32,
)

DT = 1e-3
N = 400


def random_part(rng, name, n_states, n_ports, direct):
    q, _ = np.linalg.qr(rng.standard_normal((n_states, n_states)))
    a = 0.97 * q @ np.diag(rng.uniform(0.5, 1.0, n_states))
    b = rng.standard_normal((n_states, n_ports)) * 0.3
    # a collocated output (C ≈ Bᵀ) keeps the lead term C B of a strictly proper part positive
    c = b.T + 0.05 * rng.standard_normal((n_ports, n_states))
    g = rng.standard_normal((n_ports, n_ports)) * 0.3
    d = (g @ g.T + np.eye(n_ports)) if direct else np.zeros((n_ports, n_ports))
    labels = tuple(f"{name}:{k + 1}" for k in range(n_ports))
    return dict(A=a, B=b, C=c, D=d, labels=labels)


def irf_of(part, delay):
    """The part's IRF, computed in extended precision and rounded to float64."""
    a, b, c, d = (np.asarray(part[k], dtype=LD) for k in "ABCD")
    blocks, power = [], np.eye(a.shape[0], dtype=LD)
    if delay == 0:
        blocks.append(d)
    for _ in range(N + 1 - len(blocks)):
        blocks.append(c @ power @ b)
        power = power @ a
    data = (np.stack(blocks, axis=-1) / DT).astype(np.float64)
    return ImpulseResponse(data, DT, part["labels"], part["labels"], "velocity", delay=delay)


def coupled_state_space(parts, interface, forces, delay):
    """Step the parts with the exact multiplier: y and λ of the discrete assembly.

    In extended precision throughout (returned as ``np.longdouble``).
    """
    irfs = [irf_of(p, delay) for p in parts]
    bools = [b.astype(LD) for b in boolean_matrices(irfs, interface)]
    parts = [
        {k: np.asarray(p[k], dtype=LD) for k in "ABCD"} | {"labels": p["labels"]} for p in parts
    ]
    x = [np.zeros(p["A"].shape[0], dtype=LD) for p in parts]
    f = [
        np.array([forces.get(lab, np.zeros(N))[:N] for lab in p["labels"]], dtype=LD).reshape(
            -1, N
        )
        for p in parts
    ]
    ys = [np.zeros((len(p["labels"]), N), dtype=LD) for p in parts]
    lam = np.zeros((len(interface), N), dtype=LD)
    for k in range(N):
        if delay == 0:
            # Σ B (C x + D (f + Bᵀλ)) = 0 at step k
            lead = sum(b @ p["D"] @ b.T for p, b in zip(parts, bools, strict=True))
            gap = sum(
                b @ (p["C"] @ xs + p["D"] @ fs[:, k])
                for p, b, xs, fs in zip(parts, bools, x, f, strict=True)
            )
        else:
            # Σ B C (A x + B (f + Bᵀλ)) = 0 at step k+1
            lead = sum(b @ p["C"] @ p["B"] @ b.T for p, b in zip(parts, bools, strict=True))
            gap = sum(
                b @ p["C"] @ (p["A"] @ xs + p["B"] @ fs[:, k])
                for p, b, xs, fs in zip(parts, bools, x, f, strict=True)
            )
        lam[:, k] = -inverse_ld(lead) @ gap
        for s, (p, b) in enumerate(zip(parts, bools, strict=True)):
            u = f[s][:, k] + b.T @ lam[:, k]
            ys[s][:, k] = p["C"] @ x[s] + p["D"] @ u
            x[s] = p["A"] @ x[s] + p["B"] @ u
    return np.concatenate(ys), lam


@pytest.mark.parametrize("delay", [0, 1])
@pytest.mark.parametrize("method", ["stepping", "fast"])
def test_state_space_parts_couple_exactly(delay, method, roundoff):
    rng = np.random.default_rng(7 + delay)
    direct = delay == 0
    parts = [
        random_part(rng, "P", 6, 2, direct),
        random_part(rng, "Q", 5, 3, direct),
        random_part(rng, "R", 4, 1, direct),
    ]
    interface = [("P:2", "Q:1"), ("Q:3", "R:1"), ("P:1", None)]
    forces = {"Q:2": rng.standard_normal(N), "R:1": np.r_[np.hanning(30), np.zeros(N - 30)]}
    y_true, lam_true = coupled_state_space(parts, interface, forces, delay)
    irfs = [irf_of(p, delay) for p in parts]
    labels = [lab for p in parts for lab in p["labels"]]
    truth = dict(zip(labels, y_true, strict=True))
    grounded = {"P:1"}  # at rest: only round-off, no relative error to speak of
    result = roundoff.coupling(
        irfs,
        interface,
        forces,
        truth,
        [lab for lab in labels if lab not in grounded],
        n=N,
        lam=lam_true,
        method=method,
    )
    assert result.delay == delay and not result.shifted and result.stable
    # the grounded DOF stays at rest: what it shows is no more than the rounding its terms
    # carry there (κ relative to its own maximum: the spread is γ κ max |y|)
    kappa = coupling_condition(irfs, interface, forces, result)
    scale = max(np.abs(result.responses[lab]).max() for lab in labels)
    rest = np.abs(result.responses["P:1"]).max() / scale
    roundoff.check(rest, roundoff_bound(kappa["P:1"], N) * rest, "P:1 at rest")


def test_delay_zero_assembled_irf_matches_state_space(roundoff):
    rng = np.random.default_rng(3)
    parts = [random_part(rng, "P", 4, 2, True), random_part(rng, "Q", 3, 2, True)]
    interface = [("P:2", "Q:1")]
    irfs = [irf_of(p, 0) for p in parts]
    assembled = assemble_irf(irfs, interface, 100)
    impulse = np.zeros(N)
    impulse[0] = 1.0 / DT
    y_true, _ = coupled_state_space(parts, interface, {"Q:2": impulse}, 0)
    column = assembled.data[:, assembled.inputs.index("Q:2")]
    assert assembled.delay == 0
    coupled = couple(irfs, interface, {"Q:2": impulse[:100]}, 100)
    kappa = coupling_condition(irfs, interface, {"Q:2": impulse[:100]}, coupled)
    low = assemble_irf(to_float32(irfs), interface, 100).data[:, assembled.inputs.index("Q:2")]
    worst32 = 0.0
    for i, lab in enumerate(assembled.outputs):
        bound = roundoff_bound(kappa[lab], 100, computations=REFERENCE)
        roundoff.check(rel_err(column[i], y_true[i, :100].astype(float)), bound, lab)
        worst32 = max(worst32, rel_err(low[i], y_true[i, :100].astype(float)) / bound)
    roundoff.fails_in_float32(worst32, 1.0)


def test_delay_zero_with_zero_direct_term_is_shifted_to_delay_one(roundoff):
    rng = np.random.default_rng(5)
    parts = [random_part(rng, "P", 4, 2, False), random_part(rng, "Q", 3, 2, False)]
    interface = [("P:2", "Q:1")]
    forces = {"P:1": rng.standard_normal(N)}
    zero_delay = [irf_of(p, 1).with_delay(0) for p in parts]  # h[0] = 0 exactly
    y_true, _ = coupled_state_space(parts, interface, forces, 1)
    labels = ("P:1", "P:2", "Q:1", "Q:2")
    truth = dict(zip(labels, y_true, strict=True))
    result = roundoff.coupling(zero_delay, interface, forces, truth, labels, n=N - 1)
    assert result.shifted and result.delay == 1 and result.offset == 0
