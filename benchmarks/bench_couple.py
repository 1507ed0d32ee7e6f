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

``--frame`` (issue 19) runs instead the 3-D benchmark assembly
(:func:`pyibs.models.frame_and_beam`: an L-frame and a beam bolted at two points, 12
interface pairs, 54 and 48 coordinates, IRFs at the 13 interface and port DOFs of each
part) at 2^15 … 2^17 steps, and the 12-pair bars at 2^17: ``couple`` before issue 19
(:mod:`bench_couple_before`, the same solver) and after, with every response and with
``outputs=`` two, side by side in one process (about 6 minutes, most of it the
Newmark IRFs of the frame).
"""

from __future__ import annotations

import argparse
import time
import tracemalloc
from pathlib import Path

import numpy as np
import scipy.linalg as sla

import pyibs._volterra
from bench_couple_before import couple_before
from pyibs import ImpulseResponse, boolean_matrices, couple
from pyibs.models import EN_AW_7075, Rod, bar, frame_and_beam, newmark_irf
from pyibs.models.newmark import newmark_run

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


#: CPU seconds of the same (this process's; on a machine shared with other jobs the wall
#: time waits for the cores, the CPU time much less)
SOLVER_CPU: list[float] = []


def _timed_solve_fast(y, r, guard, _inner=pyibs._volterra.solve_fast):
    t0, c0 = time.perf_counter(), time.process_time()
    out = _inner(y, r, guard)
    SOLVER_TIMES.append(time.perf_counter() - t0)
    SOLVER_CPU.append(time.process_time() - c0)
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


# ------------------------------------------------------------- the 3-D assembly (issue 19)
#: the load and the response DOFs of the 3-D benchmark beside the 12 interface DOFs
FRAME_PORTS = {"A": ("A:2+Z",), "B": ("B:7+Z",)}
#: the responses a user asks for with ``outputs=``
FRAME_OUTPUTS = ("A:2+Z", "B:7+Z")


def frame_setup(n_samples: int):
    """Parts, interface and forces of the 3-D benchmark: :func:`pyibs.models.frame_and_beam`
    (54 and 48 coordinates), velocity Newmark IRFs at the 12 interface DOFs of each part
    plus its port (13 × 13 per part), a Hann force of 20 samples at the frame's corner.

    The IRF columns are integrated seven at a time: the Newmark run of all 13 at 2^17
    steps would hold 4.5 GB of coordinate histories, one per column take 13 loops."""
    asm = frame_and_beam()
    parts = []
    for model, name in zip(asm.models, "AB", strict=True):
        side = 0 if name == "A" else 1
        dofs = (*(pair[side] for pair in asm.interface), *FRAME_PORTS[name])
        idx = model.index(dofs)
        data = np.empty((len(dofs), len(dofs), n_samples))
        for c0 in range(0, len(dofs), 7):
            cols = idx[c0 : c0 + 7]
            loads = np.zeros((len(model.labels), len(cols), n_samples + 1))
            loads[cols, np.arange(len(cols)), 1] = 1.0 / DT
            run_ = newmark_run(model, loads, DT)["velocity"]
            data[:, c0 : c0 + len(cols)] = run_[idx][:, :, 1:]
        parts.append(ImpulseResponse(data, DT, dofs, dofs, "velocity"))
    return parts, list(asm.interface), {"A:2+Z": 100.0 * np.hanning(20)}


def side_by_side(title, parts, interface, forces, outputs, exponents, repeat, budget=40.0):
    """Before (the full-matrix convolutions, :mod:`bench_couple_before`) and after, side
    by side in this process, best of ``repeat`` round-robin runs (fewer once ``budget``
    s are spent on a row): whole ``couple`` call with every response, with ``outputs``,
    the solver inside each, peak traced memory of each, and their agreement."""
    print(f"\n{title}\n")
    print(
        "| K | pairs | before s | before solver s | after s | after solver s "
        f"| outputs={len(outputs)} s | after / solver | outputs / solver | before MiB "
        "| after MiB | outputs MiB | max rel. Δ responses | max rel. Δ λ |"
    )
    print("|---" * 14 + "|")
    cpu_rows = []
    for e in exponents:
        k = 2**e
        sub = [p.truncated(k) for p in parts]
        calls = {
            "before": lambda sub=sub: couple_before(sub, interface, forces, method="fast"),
            "after": lambda sub=sub: couple(sub, interface, forces, method="fast"),
            "outputs": lambda sub=sub: couple(
                sub, interface, forces, method="fast", outputs=outputs
            ),
        }
        best = {key: (np.inf, np.inf) for key in calls}
        cpu = {key: (np.inf, np.inf) for key in calls}
        spent, results = 0.0, {}
        for r in range(repeat):
            for key, fn in calls.items():  # round-robin: a burst of load spoils one round
                SOLVER_TIMES.clear()
                c0 = time.process_time()
                t, results[key] = timed(fn)
                c = time.process_time() - c0
                spent += t
                best[key] = (min(best[key][0], t), min(best[key][1], SOLVER_TIMES[-1]))
                cpu[key] = (min(cpu[key][0], c), min(cpu[key][1], SOLVER_CPU[-1]))
            if spent > budget and r >= 2:
                break
        mem = {key: peak_memory(fn) for key, fn in calls.items()}
        before, after, some = results["before"], results["after"], results["outputs"]
        d_resp = max(rel(after.responses[lab], before.responses[lab]) for lab in before.labels)
        d_some = max(rel(some.responses[lab], after.responses[lab]) for lab in outputs)
        d_lam = rel(after.interface_forces, before.interface_forces)
        solver = best["after"][1]
        print(
            f"| 2^{e} | {len(interface)} | {best['before'][0]:.3f} | {best['before'][1]:.3f} "
            f"| {best['after'][0]:.3f} | {solver:.3f} | {best['outputs'][0]:.3f} "
            f"| {best['after'][0] / solver:.2f} | {best['outputs'][0] / solver:.2f} "
            f"| {mem['before']:.0f} | {mem['after']:.0f} | {mem['outputs']:.0f} "
            f"| {max(d_resp, d_some):.1e} | {d_lam:.1e} |",
            flush=True,
        )
        cpu_rows.append(
            f"| 2^{e} | {cpu['before'][0]:.3f} | {cpu['before'][1]:.3f} | {cpu['after'][0]:.3f} "
            f"| {cpu['after'][1]:.3f} | {cpu['outputs'][0]:.3f} "
            f"| {cpu['after'][0] / cpu['after'][1]:.2f} "
            f"| {cpu['outputs'][0] / cpu['after'][1]:.2f} |"
        )
    print("\nCPU seconds of the same calls (best of the same runs):\n")
    print(
        "| K | before CPU s | before solver CPU s | after CPU s | after solver CPU s "
        "| outputs CPU s | after / solver | outputs / solver |"
    )
    print("|---" * 8 + "|")
    print("\n".join(cpu_rows), flush=True)


def frame_table(exponents, repeat: int, cache: str | None = None) -> None:
    """The 3-D benchmark (issue 19) and, at 2^17 steps, the 12-pair bars of the table
    above, each before and after. ``cache``: an .npz file keeping the frame's IRFs
    between runs (minutes of Newmark integration)."""
    t0 = time.perf_counter()
    n = 2 ** max(exponents)
    if cache and Path(cache).exists():
        interface, forces = list(frame_and_beam().interface), {"A:2+Z": 100.0 * np.hanning(20)}
        with np.load(cache) as z:
            parts = [
                ImpulseResponse(z[k], DT, tuple(z[f"{k}_dofs"]), tuple(z[f"{k}_dofs"]), "velocity")
                for k in "AB"
            ]
        if parts[0].n_samples < n:
            raise SystemExit(f"{cache} holds {parts[0].n_samples} samples, fewer than {n}")
    else:
        parts, interface, forces = frame_setup(n)
        if cache:
            np.savez(
                cache,
                **{k: p.data for k, p in zip("AB", parts, strict=True)},
                **{f"{k}_dofs": np.array(p.inputs) for k, p in zip("AB", parts, strict=True)},
            )
    print(
        f"3-D benchmark IRFs (2 x 13 x 13 x 2^{max(exponents)}): {time.perf_counter() - t0:.1f} s"
    )
    side_by_side(
        "frame_and_beam(), 2 x 13 IRF DOFs, 12 pairs, outputs = FRAME_OUTPUTS",
        parts,
        interface,
        forces,
        FRAME_OUTPUTS,
        exponents,
        repeat,
    )
    del parts
    bars, interface, forces = setup(12, 2 ** max(exponents))
    side_by_side(
        "two bars of 12 elements (13 DOFs each), 12 pairs, outputs = (A:1, B:2)",
        bars,
        interface,
        forces,
        ("A:1", "B:2"),
        [max(exponents)],
        repeat,
    )


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, nargs="+", default=[1, 3, 12])
    parser.add_argument("--max-exponent", type=int, default=max(EXPONENTS))
    parser.add_argument("--repeat", type=int, default=7, help="best of N for fast")
    parser.add_argument(
        "--frame", action="store_true", help="the 3-D benchmark assembly (issue 19) instead"
    )
    parser.add_argument("--frame-exponents", type=int, nargs="+", default=[15, 16, 17])
    parser.add_argument("--irf-cache", help="with --frame: .npz keeping the frame's IRFs")
    args = parser.parse_args(argv)
    exps = [e for e in EXPONENTS if e <= args.max_exponent]
    # times the solver inside ``couple`` (which picks it through choose_solver)
    pyibs._volterra.solve_fast = _timed_solve_fast
    try:
        if args.frame:
            frame_table(args.frame_exponents, args.repeat, args.irf_cache)
            return 0
        print(
            f"IBS coupling, 2 free-free bars, velocity IRFs, dt = 1/102400 s; plain loop up "
            f"to {PLAIN_MAX}, stepping up to {STEPPING_MAX} steps; fast best of "
            f"{args.repeat} (fewer beyond 3 s)"
        )
        print(HEADER)
        rows = run(args.pairs, exps, args.repeat)
    finally:
        pyibs._volterra.solve_fast = _timed_solve_fast.__defaults__[0]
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
