"""Noise-free round trip of both conventions: simulate hammer tests on discrete
state-space parts, estimate their IRFs, couple, compare with the exact assembly.

The records come from the state-space recursion itself, never from pyibs's
convolution, so estimation and coupling are checked on data they did not generate.
"""

import numpy as np
import pytest

from pyibs import ImpactTest, ImpulseResponse, couple, estimate_irf

from test_delay import DT, N, coupled_state_space, irf_of, random_part
from tolerance import (
    LAMBDA,
    U,
    coupling_condition,
    kernel_of,
    rel_err,
    to_float32,
    volterra_condition,
)

N_RECORD = 1500
Q = 300
N_STEPS = 250
CASES = [
    ("time", "full", 0),
    ("time", "truncated", 0),
    ("frequency", "full", 0),
    ("time", "full", 1),
    ("frequency", "full", 1),
]


def simulate(part, port, forces):
    """Responses of all ports to impacts at ``port`` by the state-space recursion."""
    a, b, c, d = part["A"], part["B"], part["C"], part["D"]
    out = np.zeros((forces.shape[0], len(part["labels"]), N_RECORD))
    for i, f in enumerate(forces):
        x = np.zeros(a.shape[0])
        for k in range(N_RECORD):
            u = np.zeros(len(part["labels"]))
            u[port] = f[k]
            out[i, :, k] = c @ x + d @ u
            x = a @ x + b @ u
    return out


def hammer_forces(rng, n_impacts):
    forces = np.zeros((n_impacts, N_RECORD))
    for i in range(n_impacts):
        m = int(rng.integers(12, 25))
        forces[i, :m] = rng.uniform(50, 150) * np.sin(np.pi * (np.arange(m) + 0.5) / m) ** 1.5
        forces[i, :m] *= 1 + 0.2 * rng.standard_normal(m)  # rough pulses condition R well
    return forces


def identified(part, rng, method, form, delay):
    columns = []
    for port, label in enumerate(part["labels"]):
        forces = hammer_forces(rng, 3)
        test = ImpactTest(
            forces, simulate(part, port, forces), 1 / DT, part["labels"], label, "velocity"
        )
        columns.append(estimate_irf(test, Q, method=method, form=form, delay=delay))
    return ImpulseResponse.from_columns(columns)


@pytest.mark.parametrize(("method", "form", "delay"), CASES)
def test_estimated_parts_couple_like_the_exact_assembly(method, form, delay, roundoff):
    rng = np.random.default_rng(11)
    shrink = 0.9  # fast decay: the records hold the whole response
    parts = []
    for name, states, ports in (("P", 5, 2), ("Q", 4, 2)):
        part = random_part(rng, name, states, ports, direct=delay == 0)
        part["A"] = shrink * part["A"]
        parts.append(part)
    irfs = [identified(p, rng, method, form, delay) for p in parts]
    assert all(irf.delay == delay for irf in irfs)
    # the estimates' error against the exact IRFs (extended precision): what the coupling
    # is handed; the estimators' own bounds are tests/test_estimation.py's
    eps = max(
        rel_err(irf.data, irf_of(p, delay).data[:, :, :Q])
        for irf, p in zip(irfs, parts, strict=True)
    )
    interface = [("P:2", "Q:1")]
    load = np.zeros(N)  # the exact assembly runs N steps
    load[:30] = np.hanning(30) * 80.0
    forces = {"P:1": load}
    y_true, lam_true = coupled_state_space(parts, interface, forces, delay)
    result = couple(irfs, interface, forces, N_STEPS)
    assert result.stable and not result.shifted
    # the IRFs' relative error ε enters the coupling's terms as its own rounding γ does
    # (tolerance.coupling_condition), so the responses err by (γ + ε) κ at most
    kappa = coupling_condition(irfs, interface, forces, result)
    # the estimates' error is not independent from step to step: carried without
    # cancellation (rss=False), beside the coupling's own rounding
    carried = coupling_condition(irfs, interface, forces, result, rss=False)
    gamma = LAMBDA * np.sqrt(N_STEPS) * U
    low = couple(to_float32(irfs), interface, forces, N_STEPS)
    worst32 = 0.0
    for k, lab in enumerate(("P:1", "P:2", "Q:1", "Q:2")):
        truth = y_true[k, :N_STEPS].astype(float)
        bound = gamma * kappa[lab] + eps * carried[lab]
        roundoff.check(rel_err(result.responses[lab], truth), bound, lab)
        worst32 = max(worst32, rel_err(low.responses[lab], truth) / bound)
    roundoff.fails_in_float32(worst32, 1.0)
    y = kernel_of(irfs, interface)[:N_STEPS]
    lam = np.ascontiguousarray(result.interface_forces.T)[:, :, None]
    r = np.einsum("ipq,iqc->ipc", y, lam)  # the size of T λ's terms is what matters
    err = rel_err(result.interface_forces, lam_true[:, :N_STEPS].astype(float))
    bound = gamma * volterra_condition(y, r, lam) + eps * volterra_condition(y, r, lam, rss=False)
    roundoff.check(err, bound, "λ")
