"""Benchmark of IBS coupling: plain numpy loop vs ``method="stepping"`` vs ``method="fast"``.

Setup (the targets of issue 5): two free-free aluminium FE bars of 3 elements (4 DOFs
each), velocity Newmark IRFs at dt = 1/102.4 kHz, coupled at 3 interface pairs; also 1
pair (the same bars) and 12 pairs (bars of 12 elements, 13 DOFs each). A Hann force of
20 samples on the first bar's free end. Every method solves the same coupling; the
table reports wall times of ``couple`` (uncoupled responses and final responses by FFT
convolution included), their ratios, the time spent inside the fast Volterra solver
alone ("solver s", best run), fitted time exponents of ``fast`` (whole call and solver)
between 2^15 and 2^17 steps, and peak traced memory (tracemalloc) of the fast call.

The plain loop is the paper's algorithm written directly in numpy: per step, the
history sum of every part is one ``einsum`` over the whole history of full-DOF IRF
matrices, then gap, multiplier (factored once) and corrector. It is O(K²) with a large
constant, so it runs only up to :data:`PLAIN_MAX` steps per case; stepping up to
:data:`STEPPING_MAX`. Run: ``python benchmarks/bench_couple.py`` (a few minutes).
"""

from __future__ import annotations

import argparse
import time
import tracemalloc

import numpy as np
import scipy.linalg as sla

import pyibs.assembly
from pyibs import couple
from pyibs.assembly import boolean_matrices
from pyibs.models import EN_AW_7075, Rod, bar, newmark_irf

DT = 1.0 / 102_400
EXPONENTS = range(10, 18)
STEPPING_MAX = 2**14
#: the plain loop's longest run per pair count (it is the slowest by far)
PLAIN_MAX = {1: 2**13, 3: 2**14, 12: 2**12}


def setup(n_pairs: int, n_samples: int):
    """Parts, interface and forces of one benchmark case."""
    n_el = 3 if n_pairs <= 3 else n_pairs
    parts = []
    for name, length in (("A", 0.3), ("B", 0.6)):
        model = bar(name, Rod(EN_AW_7075, length), n_el)
        parts.append(newmark_irf(model, DT, n_samples, "velocity", dofs=model.labels))
    a_labels, b_labels = parts[0].inputs, parts[1].inputs
    # the first pair joins A's end 2 to B's end 1, the others tie interior nodes
    interface = [(a_labels[-1], b_labels[0])]
    interface += [(a_labels[k], b_labels[k]) for k in range(1, n_pairs)]
    forces = {a_labels[0]: 100.0 * np.hanning(20)}
    return parts, interface, forces


def plain_loop(parts, interface, forces, n_steps: int) -> np.ndarray:
    """The paper's predictor / gap / multiplier / corrector loop in plain numpy.

    Returns λ as (n_pairs, n_steps), ``λ[k-1]`` closing the gap at step k (delay 1).
    """
    booleans = boolean_matrices(parts, interface)
    dt = parts[0].dt
    h = [np.ascontiguousarray(p.data.transpose(2, 0, 1)[:n_steps]) for p in parts]
    load = []
    for p in parts:
        f = np.zeros((n_steps + 1, p.n_inputs))
        for lab, samples in forces.items():
            if lab in p.inputs:
                m = min(len(samples), n_steps + 1)
                f[:m, p.inputs.index(lab)] = samples[:m]
        load.append(f)
    lu = sla.lu_factor(sum(b @ hs[0] @ b.T for b, hs in zip(booleans, h, strict=True)))
    lam = np.zeros((n_steps, len(interface)))
    y = [np.zeros((n_steps + 1, p.n_inputs)) for p in parts]
    for k in range(1, n_steps + 1):
        # predictor: the whole history, with λ[k-1] still unknown
        pred = [
            np.einsum("jab,jb->a", hs[k - 1 :: -1], ld[:k]) * dt
            for hs, ld in zip(h, load, strict=True)
        ]
        gap = sum(b @ yp for b, yp in zip(booleans, pred, strict=True))
        lam[k - 1] = sla.lu_solve(lu, -gap / dt)
        for s, (b, hs) in enumerate(zip(booleans, h, strict=True)):
            y[s][k] = pred[s] + hs[0] @ (b.T @ lam[k - 1]) * dt
            load[s][k - 1] += b.T @ lam[k - 1]
    return lam.T


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


#: seconds spent inside the fast solver by each call of ``couple`` (see :func:`main`)
SOLVER_TIMES: list[float] = []


def _timed_solve_fast(y, r, guard, _inner=pyibs.assembly.solve_fast):
    t0 = time.perf_counter()
    out = _inner(y, r, guard)
    SOLVER_TIMES.append(time.perf_counter() - t0)
    return out


def fast_once(go, row) -> object:
    """One timed ``fast`` call; keeps the best whole-call and solver times in ``row``."""
    SOLVER_TIMES.clear()
    t, out = timed(lambda: go("fast"))
    row["fast"] = min(row.get("fast", np.inf), t)
    row["solver"] = min(row.get("solver", np.inf), SOLVER_TIMES[-1])
    row["spent"] = row.get("spent", 0.0) + t
    return out


def peak_memory(fn) -> float:
    """Peak traced allocation of ``fn()`` in MiB."""
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()


def rel(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def run(pair_counts, exponents, repeat: int, budget: float = 3.0):
    """All rows. The fast runs are repeated round-robin over K (best of ``repeat``, fewer
    once ``budget`` s are spent on a row): the machine is shared, and a burst of load
    then spoils one round of every K rather than every round of one K."""
    rows = []
    for n_pairs in pair_counts:
        parts, interface, forces = setup(n_pairs, 2 ** max(exponents))
        block = []
        for e in exponents:
            k = 2**e
            sub = [p.truncated(k) for p in parts]

            def go(method, sub=sub, interface=interface, forces=forces):
                return couple(sub, interface, forces, method=method)

            row = {"K": k, "pairs": n_pairs, "plain": None, "stepping": None, "go": go}
            fast = fast_once(go, row)
            if k <= STEPPING_MAX:
                row["stepping"], step = timed(lambda go=go: go("stepping"))
                row["err"] = rel(fast.interface_forces, step.interface_forces)
            if k <= PLAIN_MAX[n_pairs]:
                row["plain"], lam = timed(
                    lambda sub=sub, interface=interface, forces=forces, k=k: plain_loop(
                        sub, interface, forces, k
                    )
                )
                row["err_plain"] = rel(lam, fast.interface_forces)
            row["mem"] = peak_memory(lambda go=go: go("fast"))
            block.append(row)
        for _ in range(repeat - 1):
            for row in block:
                if row["spent"] < budget:
                    fast_once(row["go"], row)
        for row in block:
            print_row(row, flush=True)
        rows += block
    return rows


HEADER = (
    f"{'K':>7} {'pairs':>5} {'plain s':>9} {'stepping s':>10} {'fast s':>8} {'solver s':>8} "
    f"{'plain/fast':>10} {'step/fast':>9} {'fast MiB':>8} {'|Δλ| fast-step':>14}"
)


def fmt(x, spec):
    return f"{x:{spec}}" if x is not None else f"{'—':>{len(format(0.0, spec))}}"


def print_row(row, flush=False):
    plain, step, fast = row["plain"], row["stepping"], row["fast"]
    print(
        f"{row['K']:>7} {row['pairs']:>5} {fmt(plain, '9.3f')} {fmt(step, '10.3f')} "
        f"{fast:8.3f} {row['solver']:8.3f} {fmt(plain and plain / fast, '10.1f')} "
        f"{fmt(step and step / fast, '9.1f')} {row['mem']:8.1f} "
        f"{fmt(row.get('err'), '14.1e')}",
        flush=flush,
    )


def exponent(rows, n_pairs, key="fast", lo=2**15, hi=2**17) -> float | None:
    pts = [(r["K"], r[key]) for r in rows if r["pairs"] == n_pairs and lo <= r["K"] <= hi]
    if len(pts) < 2:
        return None
    k, t = np.log(np.array(pts)).T
    return float(np.polyfit(k, t, 1)[0])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, nargs="+", default=[1, 3, 12])
    parser.add_argument("--max-exponent", type=int, default=max(EXPONENTS))
    parser.add_argument("--repeat", type=int, default=7, help="best of N for fast")
    args = parser.parse_args(argv)
    exps = [e for e in EXPONENTS if e <= args.max_exponent]
    print(
        f"IBS coupling, 2 free-free bars, velocity IRFs, dt = 1/102400 s; plain loop up to "
        f"{PLAIN_MAX}, stepping up to {STEPPING_MAX} steps; fast best of {args.repeat} "
        "(fewer beyond 3 s)"
    )
    print(HEADER)
    pyibs.assembly.solve_fast = _timed_solve_fast  # times the solver inside ``couple``
    try:
        rows = run(args.pairs, exps, args.repeat)
    finally:
        pyibs.assembly.solve_fast = _timed_solve_fast.__defaults__[0]
    for n_pairs in args.pairs:
        ex, ex_solver = exponent(rows, n_pairs), exponent(rows, n_pairs, "solver")
        if ex is not None:
            print(
                f"fitted time exponent of fast, 2^15..2^17 steps, {n_pairs} pairs: {ex:.2f} "
                f"(whole couple call), {ex_solver:.2f} (solver alone)"
            )
        errs = [r["err_plain"] for r in rows if r["pairs"] == n_pairs and "err_plain" in r]
        if errs:
            print(f"max |λ_plain − λ_fast| / max |λ|, {n_pairs} pairs: {max(errs):.1e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
