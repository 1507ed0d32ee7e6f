"""``method="fast"`` (relaxed divide-and-conquer) equals the stepping loop.

Truth by construction: both solve the same lower-triangular block-Toeplitz system, one by
forward substitution step by step, the other by divide-and-conquer with FFT updates and
triangular-solve leaves; every result of the fast solver must equal the loop's to
round-off, including the shift rule and the divergence guard.

The comparison is ``max|a − b| / max|b|`` per signal (one DOF's response, one pair's
interface force), bounded by the suite's round-off policy (``tests/tolerance.py``) for
two computations of the same system.
"""

from __future__ import annotations

import numpy as np
import pytest

from pyibs import ImpulseResponse, InstabilityWarning, assemble_irf, couple
from pyibs._volterra import (
    STEP_BLOCK,
    DivergenceGuard,
    LinearLeaf,
    Stepper,
    SteppingLeaf,
    linear_leaf,
    solve_fast,
    solve_stepping,
    stepping_leaf,
)
from pyibs.assembly import FAST_MIN_STEPS
from pyibs.convolution import convolve_arrays
from pyibs.models import EN_AW_7075, Rod, bar, newmark_irf

from tolerance import (
    coupling_condition,
    kernel_of,
    residual_condition,
    roundoff_bound,
    to_float32,
    volterra_condition,
)

DT = 1e-5  # s, about the paper's 102.4 kHz
QUANTITIES = ("displacement", "velocity", "acceleration")


def rel(a, b) -> float:
    """``max|a − b| / max|b|`` (0 when both vanish)."""
    a, b = np.asarray(a), np.asarray(b)
    scale = np.max(np.abs(b))
    return float(np.max(np.abs(a - b)) / scale) if scale > 0 else float(np.max(np.abs(a)))


def assert_same(roundoff, fast, step, parts, interface, forces, *, forces_too=True):
    """Both couplings agree per signal within the policy's bound for two computations.

    Responses per DOF (grounded DOFs, which hold only round-off, are left out), and with
    ``forces_too`` the interface forces and the gaps they close.
    """
    assert fast.method == "fast"
    assert step.method == "stepping"
    assert (fast.stable, fast.n_valid, fast.shifted) == (step.stable, step.n_valid, step.shifted)
    k = step.n_valid
    kappa = coupling_condition(parts, interface, forces, step)
    grounded = {pair[0] for pair in interface if len(pair) == 2 and pair[1] is None}
    for lab in step.labels:
        if lab not in grounded:
            bound = roundoff_bound(kappa[lab], k, computations=2)
            roundoff.check(rel(fast.responses[lab][:k], step.responses[lab][:k]), bound, lab)
    if not forces_too:
        return
    y = kernel_of(parts, interface, step.shifted)
    lam = np.ascontiguousarray(step.interface_forces[:, :k].T)[:, :, None]  # (K, p, 1)
    # the right-hand side the multipliers solve, T λ, for the size of its terms
    r = np.einsum(
        "pqm->mpq", convolve_arrays(y[:k].transpose(1, 2, 0), lam.transpose(1, 2, 0), k, delay=0)
    )
    bound = roundoff_bound(volterra_condition(y, r, lam), k, computations=2)
    roundoff.check(rel(fast.interface_forces[:, :k], step.interface_forces[:, :k]), bound, "λ")
    gaps = step.gaps[:, :k].T[:, :, None]
    bound = roundoff_bound(residual_condition(y, r, lam, gaps), k, computations=2)
    roundoff.check(rel(fast.gaps[:, :k], step.gaps[:, :k]), bound, "gaps")


# ------------------------------------------------------------------------------ kernel
def stable_kernel(rng, n, p, decay=30.0):
    """Diagonally dominant, decaying kernel: a well-conditioned Volterra system."""
    y = rng.standard_normal((n, p, p)) * np.exp(-np.arange(n) / decay)[:, None, None]
    y *= 0.5 / (p * decay)
    y[0] += np.eye(p) + 0.1 * rng.standard_normal((p, p))
    return y


GUARD = DivergenceGuard(floor=1.0)


@pytest.mark.parametrize(
    ("n", "p", "c", "leaf_size", "direct_max_rows"),
    [
        (1000, 3, 7, None, 256),  # default leaves, non-power-of-two K, many columns
        (1000, 3, 7, 8, 0),  # every split by FFT
        (777, 1, 1, 16, 0),  # scalar, odd K
        (333, 5, 2, 32, 10**6),  # every split by dense products
        (5, 3, 4, None, 256),  # K shorter than one leaf
        (1, 2, 1, None, 256),  # a single step
        (129, 2, 3, 64, 0),  # one step past a power of two of leaves
    ],
)
def test_kernel_fast_equals_stepping(n, p, c, leaf_size, direct_max_rows, roundoff):
    rng = np.random.default_rng(n * 100 + p * 10 + c)
    y = stable_kernel(rng, n, p)
    r = rng.standard_normal((n, p, c))
    ref = solve_stepping(y, r, GUARD)
    leaf = None if leaf_size is None else linear_leaf(y, leaf_size)
    sol = solve_fast(y, r, GUARD, leaf=leaf, direct_max_rows=direct_max_rows)
    assert ref.stable and sol.stable and sol.n_valid == n
    bound = roundoff_bound(volterra_condition(y, r, ref.x), n, computations=2)
    roundoff.check(rel(sol.x, ref.x), bound, "x")
    low = solve_stepping(to_float32(y), to_float32(r), GUARD)
    roundoff.fails_in_float32(rel(low.x, ref.x), bound, "x")
    res_bound = roundoff_bound(residual_condition(y, r, ref.x, ref.residual), n, computations=2)
    roundoff.check(rel(sol.residual, ref.residual), res_bound, "residual")
    # the residual is what each step closes: Y[0] x[m] = residual[m]
    lead = np.einsum("pq,mqc->mpc", y[0], sol.x)
    roundoff.check(rel(lead, sol.residual), res_bound, "Y[0] x = residual")


def test_kernel_solution_solves_the_system(roundoff):
    """Truth from the equations: Σ_{i≤m} Y[m-i] x[i] = r[m] (direct sum)."""
    rng = np.random.default_rng(7)
    n, p, c = 300, 2, 3
    y = stable_kernel(rng, n, p)
    r = rng.standard_normal((n, p, c))
    x = solve_fast(y, r, GUARD, leaf=linear_leaf(y, 8), direct_max_rows=0).x
    lhs = np.array([np.einsum("ipq,iqc->pc", y[m::-1], x[: m + 1]) for m in range(n)])
    bound = roundoff_bound(residual_condition(y, r, x), n, computations=2)
    roundoff.check(rel(lhs, r), bound)
    low = solve_fast(to_float32(y), to_float32(r), GUARD, leaf=linear_leaf(y, 8)).x
    low_lhs = np.array([np.einsum("ipq,iqc->pc", y[m::-1], low[: m + 1]) for m in range(n)])
    roundoff.fails_in_float32(rel(low_lhs, r), bound)


def test_blocked_stepping_solves_the_system(roundoff):
    """A kernel too large for the cache is stepped in blocks with chunked history sums."""
    rng = np.random.default_rng(5)
    n, p, c = 1200, 8, 2  # yrow of 600 KiB: blocks of STEP_BLOCK, two history chunks
    y = stable_kernel(rng, n, p, decay=300.0)
    stepper = Stepper(y)
    assert stepper.block == STEP_BLOCK and stepper.chunk < n
    r = rng.standard_normal((n, p, c))
    ref = solve_stepping(y, r, GUARD)
    lhs = np.array([np.einsum("ipq,iqc->pc", y[m::-1], ref.x[: m + 1]) for m in range(n)])
    roundoff.check(rel(lhs, r), roundoff_bound(residual_condition(y, r, ref.x), n, computations=2))
    bound = roundoff_bound(volterra_condition(y, r, ref.x), n, computations=2)
    roundoff.check(rel(solve_fast(y, r, GUARD).x, ref.x), bound)


def test_stepping_leaf_is_an_interchangeable_hook(roundoff):
    rng = np.random.default_rng(11)
    y = stable_kernel(rng, 500, 3)
    r = rng.standard_normal((500, 3, 2))
    a = solve_fast(y, r, GUARD, leaf=stepping_leaf(y, 16), direct_max_rows=0)
    b = solve_fast(y, r, GUARD, leaf=linear_leaf(y, 16), direct_max_rows=0)
    assert isinstance(stepping_leaf(y, 16), SteppingLeaf)
    assert isinstance(linear_leaf(y, 16), LinearLeaf)
    roundoff.check(
        rel(a.x, b.x), roundoff_bound(volterra_condition(y, r, b.x), 500, computations=2)
    )
    bound = roundoff_bound(residual_condition(y, r, b.x, b.residual), 500, computations=2)
    roundoff.check(rel(a.residual, b.residual), bound)


@pytest.mark.parametrize(("leaf_size", "direct_max_rows"), [(8, 0), (16, 10**6), (None, 256)])
def test_kernel_divergence_stops_at_the_same_step(leaf_size, direct_max_rows, roundoff):
    """x[m] = 1.3 x[m-1] + r[m]: the guard trips in a later leaf, mid-leaf."""
    rng = np.random.default_rng(3)
    n, p, c = 400, 2, 3
    y = np.zeros((n, p, p))
    y[0] = np.eye(p)
    y[1] = -1.3 * np.eye(p)
    r = rng.standard_normal((n, p, c))
    ref = solve_stepping(y, r, GUARD)
    leaf = None if leaf_size is None else linear_leaf(y, leaf_size)
    sol = solve_fast(y, r, GUARD, leaf=leaf, direct_max_rows=direct_max_rows)
    assert not ref.stable
    assert 40 < ref.n_valid < n and ref.n_valid % 8 != 0
    assert sol.n_valid == ref.n_valid
    k = ref.n_valid
    bound = roundoff_bound(volterra_condition(y, r, ref.x[:k]), k, computations=2)
    roundoff.check(rel(sol.x[:k], ref.x[:k]), bound, "x")
    bound = roundoff_bound(
        residual_condition(y, r, ref.x[:k], ref.residual[:k]), k, computations=2
    )
    roundoff.check(rel(sol.residual[:k], ref.residual[:k]), bound, "residual")
    assert not sol.x[k:].any() and not sol.residual[k:].any()
    assert np.isfinite(sol.x).all() and np.isfinite(sol.residual).all()


def test_kernel_divergence_at_the_first_step():
    y = np.ones((50, 1, 1))
    r = np.full((50, 1, 1), 1e200)
    ref, sol = solve_stepping(y, r, GUARD), solve_fast(y, r, GUARD)
    assert ref.n_valid == sol.n_valid == 0
    assert not sol.x.any()


# ---------------------------------------------------------------------------- coupling
def bars(quantity, n_samples, lengths=(0.3, 0.6, 0.45), n_elements=3):
    parts = []
    for s, length in enumerate(lengths, start=1):
        model = bar(f"S{s}", Rod(EN_AW_7075, length), n_elements)
        parts.append(newmark_irf(model, DT, n_samples, quantity, dofs=model.labels))
    return parts


#: three bars in a chain, a two-DOF interface between S1 and S2, S3's free end grounded
CHAIN = [("S1:2", "S2:1"), ("S1:n2", "S2:n1"), ("S2:2", "S3:1"), ("S3:2", None)]
FORCES = {"S1:1": 100.0 * np.hanning(40), "S3:n1": -50.0 * np.hanning(25)}


@pytest.mark.parametrize("quantity", ["velocity", "acceleration"])
def test_couple_fast_equals_stepping(quantity, roundoff):
    parts = bars(quantity, 1500)  # 4 pairs: leaves of 32 steps, FFT splits above 64
    fast = couple(parts, CHAIN, FORCES, method="fast")
    step = couple(parts, CHAIN, FORCES, method="stepping")
    assert step.stable and not step.shifted
    assert_same(roundoff, fast, step, parts, CHAIN, FORCES)
    low = couple(to_float32(parts), CHAIN, to_float32(FORCES), method="fast")
    kappa = coupling_condition(parts, CHAIN, FORCES, step)
    bound = roundoff_bound(kappa["S3:n1"], 1500, computations=2)
    roundoff.fails_in_float32(rel(low.responses["S3:n1"], step.responses["S3:n1"]), bound)


def test_couple_fast_equals_stepping_displacement(roundoff):
    """Displacement IRFs of free-free parts (kernel growing linearly).

    Their multipliers are ill-conditioned in any arithmetic: the average-acceleration
    displacement kernel carries Newmark's double zero at z = −1, so round-off in the
    history sums grows with the square of the step count (measured: the loop itself is
    1e-8 off an 80-bit extended-precision solution of the same system after 250 steps,
    3e-4 after 6000; the responses, which filter that mode out, stay at 1e-12). The
    interface forces are therefore compared over 64 steps (two leaves and a dense
    update), where both are within 1.2e-10 of the extended-precision solution; the
    responses over 1500 steps, through the FFT levels.
    """
    long_ = bars("displacement", 1500)
    fast = couple(long_, CHAIN, FORCES, method="fast")
    step = couple(long_, CHAIN, FORCES, method="stepping")
    assert_same(roundoff, fast, step, long_, CHAIN, FORCES, forces_too=False)
    short = bars("displacement", 64)
    fast = couple(short, CHAIN, FORCES, method="fast")
    step = couple(short, CHAIN, FORCES, method="stepping")
    assert_same(roundoff, fast, step, short, CHAIN, FORCES)


def test_couple_auto_picks_by_size():
    long_ = bars("velocity", FAST_MIN_STEPS)
    assert couple(long_, CHAIN, FORCES, method="auto").method == "fast"
    short = [p.truncated(FAST_MIN_STEPS - 1) for p in long_]
    assert couple(short, CHAIN, FORCES, method="auto").method == "stepping"


def state_space_irf(name, n_dofs, n_states, n_samples, seed):
    """Delay-0 IRF of a stable, symmetric discrete system with a direct term.

    ``h[0] = D`` (positive definite), ``h[j] = Bᵀ A^{j-1} B`` with A symmetric, spectral
    radius 0.95.
    """
    rng = np.random.default_rng(seed)
    q, _ = np.linalg.qr(rng.standard_normal((n_states, n_states)))
    a = q @ np.diag(rng.uniform(-0.6, 0.95, n_states)) @ q.T
    b = 0.3 * rng.standard_normal((n_states, n_dofs))
    h = np.empty((n_samples, n_dofs, n_dofs))
    h[0] = np.eye(n_dofs) + 0.1 * np.diag(rng.uniform(size=n_dofs))
    ab = b
    for j in range(1, n_samples):
        h[j] = b.T @ ab
        ab = a @ ab
    labels = [f"{name}:{k}" for k in range(1, n_dofs + 1)]
    return ImpulseResponse(h.transpose(1, 2, 0), 1e-4, labels, labels, "velocity", delay=0)


def test_couple_delay0_fast_equals_stepping(roundoff):
    parts = [state_space_irf(f"P{s}", 3, 8, 1200, seed=s) for s in range(1, 4)]
    interface = [("P1:3", "P2:1"), ("P1:2", "P2:2"), ("P2:3", "P3:1"), ("P3:2", None)]
    forces = {"P1:1": np.hanning(30), "P3:3": np.ones(200)}
    fast = couple(parts, interface, forces, method="fast")
    step = couple(parts, interface, forces, method="stepping")
    assert step.delay == 0 and step.stable and not step.shifted
    assert_same(roundoff, fast, step, parts, interface, forces)


@pytest.mark.parametrize("case", ["delay1", "delay0"])
def test_shift_rule_same_in_both(case, roundoff):
    """IRFs sampled from h(0) = 0 (H[0] = 0 at every DOF): both shift, both agree."""
    parts = bars("velocity", 1200)
    if case == "delay1":
        parts = [
            ImpulseResponse(
                np.concatenate([np.zeros((p.n_outputs, p.n_inputs, 1)), p.data], axis=2),
                DT,
                p.outputs,
                p.inputs,
                "velocity",
            )
            for p in parts
        ]
    else:
        parts = [p.with_delay(0) for p in parts]  # delay 0 without a direct term
    fast = couple(parts, CHAIN, FORCES, method="fast")
    step = couple(parts, CHAIN, FORCES, method="stepping")
    assert fast.shifted and step.shifted and step.stable
    assert_same(roundoff, fast, step, parts, CHAIN, FORCES)


def test_divergence_same_in_both(roundoff):
    """A driving-point H[0] at the interface perturbed to −½ of its partner's value."""
    parts = bars("velocity", 1500, lengths=(0.3, 0.6))
    data = parts[1].data.copy()
    k = parts[1].inputs.index("S2:1")
    data[k, k, 0] = -0.5 * parts[0].entry("S1:2", "S1:2")[0]
    parts[1] = ImpulseResponse(data, DT, parts[1].outputs, parts[1].inputs, "velocity")
    interface = [("S1:2", "S2:1")]
    forces = {"S1:1": 100.0 * np.hanning(40)}
    with pytest.warns(InstabilityWarning, match="diverged"):
        fast = couple(parts, interface, forces, method="fast", shift=False)
    with pytest.warns(InstabilityWarning, match="diverged"):
        step = couple(parts, interface, forces, method="stepping", shift=False)
    assert not step.stable and 0 < step.n_valid < 1500
    k = step.n_valid
    for res in (fast, step):
        assert np.isfinite(res.interface_forces).all() and np.isfinite(res.gaps).all()
        assert all(np.isfinite(r).all() and not r[k:].any() for r in res.responses.values())
        assert not res.interface_forces[:, k:].any()
    assert_same(roundoff, fast, step, parts, interface, forces)


def test_assemble_irf_fast_equals_stepping(roundoff):
    parts = bars("acceleration", 700, lengths=(0.3, 0.6))
    interface = [("S1:2", "S2:1"), ("S1:n2", "S2:n1")]
    fast = assemble_irf(parts, interface, 700, method="fast")
    step = assemble_irf(parts, interface, 700, method="stepping")
    assert fast.outputs == step.outputs
    for j, lab in enumerate(step.inputs):
        impulse = {lab: np.r_[1.0 / DT, np.zeros(699)]}
        kappa = coupling_condition(parts, interface, impulse, couple(parts, interface, impulse))
        for i, out in enumerate(step.outputs):
            bound = roundoff_bound(kappa[out], 700, computations=2)
            roundoff.check(rel(fast.data[i, j], step.data[i, j]), bound, f"{out}/{lab}")
