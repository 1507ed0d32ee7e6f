"""Sub-commands ``run``, ``identify``, ``couple``, ``plot``, ``config`` and ``lab export``.

Each handler parses nothing itself: it turns its arguments into library calls
(:mod:`pyibs.job`, :mod:`pyibs.io`, :mod:`pyibs.lab.export`), writes named outputs
and returns the exit status: 0 success, 1 bad input (one line on stderr), 2 usage
(argparse). Long steps show a progress bar on stderr unless ``--quiet``.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import sys
import warnings
from collections.abc import Callable
from contextlib import contextmanager
from pathlib import Path

__all__ = ["add_commands"]


from ..job.config import Bandwidth, CouplingSettings, IRFSettings, choices_of
from ..signals import QUANTITIES, SI_UNITS, Coupled, ImpulseResponse
from . import recipe_flags
from ._flags import dask_timeout_flag, moved_flag
from .lab import lab_parser
from .plot import plot_parser
from .terminal import progress_lines

_ERRORS = (ValueError, OSError, ImportError)


def _a(name: str) -> str:
    """``name`` with its indefinite article ("an ImpulseResponse", "a Coupled")."""
    return f"{'an' if name[:1] in 'AEIOU' else 'a'} {name}"


def _fail(message: str) -> int:
    print(f"pyibs: error: {message}", file=sys.stderr)
    return 1


def _guarded(handler: Callable) -> Callable:
    """Run a handler; bad input becomes exit status 1 with a one-line message."""

    def run(args) -> int:
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                status = handler(args)
        except _ERRORS as exc:
            text = str(exc).strip().splitlines()
            return _fail(text[0] if text else type(exc).__name__)
        if not args.quiet:
            for w in caught:
                print(f"pyibs: warning: {w.message}", file=sys.stderr)
        return status

    return run


def _say(args, text: str) -> None:
    if not args.quiet:
        print(text)


@contextmanager
def _progress(args, title: str):
    """A ``progress(done, total, label)`` callback on stderr (or nothing with --quiet)."""
    if args.quiet:
        yield None
        return
    from rich.console import Console

    with progress_lines(Console(stderr=True), title) as progress:
        yield progress


def _named(flag: str, given: str, dof: str, known) -> None:
    """A DOF that a flag names, refused by the flag's name where the files lack it."""
    if dof not in known:
        raise ValueError(
            f"{flag} {given!r}: {dof!r} is not a DOF of the files ({', '.join(known)})"
        )


def _out_file(out: str, cls) -> None:
    """``--out`` refused before any work where its suffix cannot hold a ``cls``, naming
    the suffixes that can (:func:`pyibs.io.write_suffixes`)."""
    if Path(out).suffix.lower() not in _suffixes(cls):
        raise ValueError(
            f"--out {out}: the suffix {Path(out).suffix!r} cannot hold {_a(cls.__name__)}; "
            f"give one of {', '.join(_suffixes(cls))}"
        )


def _suffixes(cls) -> tuple[str, ...]:
    from .. import io as pio

    return pio.write_suffixes(cls)


def _pairs(items, name: str) -> dict[str, str]:
    out = {}
    for item in items or ():
        if "=" not in item:
            raise ValueError(f"{name} {item!r} must be A=B")
        a, b = item.split("=", 1)
        out[a.strip()] = b.strip()
    return out


# ----------------------------------------------------------------------------- run
def _run(args) -> int:
    from .._resampling import too_few_resamples
    from ..job import load_job, run_job
    from ..job.gates import verdict_line
    from ..job.peaks import count_note
    from ..job.uncertainty_table import left_out, numbered_peaks

    if args.bootstrap < 0:  # refused before the job runs (it was found after)
        raise ValueError(
            f"--bootstrap {args.bootstrap} must be a number of resamples >= 1 "
            "(0, the default: no bootstrap)"
        )
    job = load_job(args.job)
    unc = job.uncertainty
    n_boot = args.bootstrap or (unc.resamples if unc.method == "bootstrap" else 0)
    what = f"--bootstrap {args.bootstrap}" if args.bootstrap else "uncertainty.resamples"
    few = too_few_resamples(n_boot, unc.level, what) if n_boot else None
    if few and not args.quiet:  # said first: the run and the resamples take a while
        print(f"pyibs: warning: {few}", file=sys.stderr)
    output = job.output
    if args.out is not None:
        output = dataclasses.replace(output, folder=Path(args.out).resolve())
    if args.no_figures:
        output = dataclasses.replace(output, figures=False)
    job = dataclasses.replace(job, output=output)
    _checked(args, job)  # the files' headers against the job: seconds, not minutes
    with _progress(args, job.name) as progress:
        result = run_job(job, progress=progress)
    res = result.coupled
    _say(args, verdict_line(result.gates) + "; report.md says what each gate judged")
    _say(
        args,
        f"{job.name}: {res.n_steps} steps of {res.dt:.6g} s, "
        f"{'stable' if res.stable else f'diverged at step {res.n_valid}'}"
        f"{', shifted' if res.shifted else ''}",
    )
    recipe_flags.say_job_decisions(args, result.recipe)
    for c in result.comparisons:
        s = c.score
        _say(
            args,
            f"  {c.dof} vs {c.reference_dof}: {s.symbol}  {s.peaks}/"
            f"{s.n_reference_peaks} peaks, rms error {s.error_rms:.3g}",
        )
        if note := count_note(c):
            _say(args, f"    ({note})")
    for name, p in numbered_peaks(result):
        _say(
            args,
            f"  {result.band.level:.0%} band ({result.band.method}) at {result.band.dof}, "
            f"{name} at {p.time * 1e3:.4g} ms: {p.value:.4g} "
            f"[{p.lower:.4g}, {p.upper:.4g}] {SI_UNITS[res.quantity]}",
        )
    if note := left_out(result):
        _say(args, f"  ({note})")
    _say(args, f"wrote {len(result.written)} files to {output.folder}")
    if n_boot:
        _bootstrap(args, job, result, n_boot, unc.level)  # the job's level, as its band
    if few and not args.quiet:  # and again last, under the band it qualifies
        print(f"pyibs: warning: {few}", file=sys.stderr)
    return 0


def _bootstrap(args, job, result, n: int, level: float = 0.9) -> dict[str, Path]:
    """``pyibs run --bootstrap N`` (or ``[uncertainty] method = "bootstrap"``): bootstrap
    the job just run, add its outputs.

    Finished resamples are kept in ``<output folder>/.bootstrap-cases`` (content
    addressed) while the run lasts: an interrupted run, or one with failed resamples,
    keeps it and resumes where it stopped; a run that finished every resample removes it.
    On a Dask cluster the cluster's changes (a worker left: its tasks rescheduled) are
    printed as they happen, and a run that lost its workers stops after
    ``--dask-timeout`` s, saying so.
    """
    from ..job.bootstrap import bootstrap
    from ..job.bootstrap_report import write_bootstrap

    store = Path(job.output.folder) / ".bootstrap-cases"
    with _progress(args, "bootstrap") as bar:

        def progress(p) -> None:
            if p.note and not args.quiet:
                print(f"pyibs: dask: {p.note}", file=sys.stderr, flush=True)
            if bar is not None:
                bar(p.done + p.failed, p.total, f"{p.failed} failed, {p.remaining} left")

        boot = bootstrap(
            job,
            n,
            args.seed,
            level=level,
            result=result,
            jobs=args.jobs,
            scheduler=args.scheduler,
            store=store,
            progress=progress,
            dask_timeout=args.dask_timeout,
        )
    written = write_bootstrap(boot, figures=job.output.figures)
    if boot.n_failed == 0:  # nothing left to resume: no hidden folder left behind
        shutil.rmtree(store, ignore_errors=True)
    _say(
        args,
        f"bootstrap: {boot.n_resamples} resamples, {boot.diverged_fraction:.1%} diverged, "
        f"{boot.n_failed} failed; {boot.level:.0%} band at {job.load.dof} "
        f"{boot.width():.3g} {SI_UNITS[job.quantity]} wide on average; wrote "
        f"{len(written)} more files",
    )
    for p in boot.peaks:  # the scored reference peaks (the bootstrap's intervals are there)
        at, lo, hi = (1e3 * x for x in (p.time, p.time_lower, p.time_upper))
        _say(args, f"  {p.dof} reference peak {p.number + 1} at {at:.4g} ms: reference "
             f"{p.reference:.4g}, estimate {p.estimate:.4g} [{p.lower:.4g}, {p.upper:.4g}] "
             f"at {lo:.4g}–{hi:.4g} ms")  # fmt: skip
    return written


# ------------------------------------------------------------------------ identify
def _identify(args) -> int:
    from .. import io as pio
    from ..job import Records, identify, preprocess_test, read_records
    from ..job.recipe_step import decide

    _out_file(args.out, ImpulseResponse)
    tables, stated = recipe_flags.identify_tables(args)
    files = tuple(Path(f) for f in args.files)
    records = Records(
        files,
        force=args.force,
        responses=tuple(args.responses) or None,
        dofs=_pairs(args.rename, "--rename"),
        quantity=args.quantity,
    )
    symmetry = _pairs(args.symmetry, "--symmetry")
    with _progress(args, "identify") as progress:
        tests = []
        series = read_records(records, what="input")
        raw = [r for _, r in series]
        _seconds_within(args, max(r.n_samples * r.dt for r in raw))
        known = sorted({lab for r in raw for lab in r.outputs})
        for a, b in symmetry.items():
            for dof in (a, b):
                _named("--symmetry", f"{a}={b}", dof, known)
        decided = decide(
            args.recipe,
            tables,
            stated,
            {"part": raw},
            (),
            quantity=raw[0].quantity,
            symmetry={"part": symmetry} if symmetry else None,
            duration=args.window,
        )
        t = decided.tables
        for k, (path, test) in enumerate(series):
            tests.append(
                preprocess_test(test, t.preprocess, t.bandwidth, integrate=t.irf.integrate)[0]
            )
            if progress:
                progress(k + 1, len(series) + 1, path.name)
        h = identify(tests, irf=t.irf, delay=t.delay, symmetry=symmetry)
    recipe_flags.say_decisions(args, decided)
    out = pio.write(h, args.out)
    integral = ": the accelerations' integral" if t.irf.integrate else ""
    _say(
        args,
        f"IRF {h.n_outputs}×{h.n_inputs}×{h.n_samples} ({h.quantity}{integral}, dt "
        f"{h.dt:.6g} s, delay {h.delay}, {t.bandwidth.mode} ×{t.bandwidth.factor}) from "
        f"{len(tests)} series → {out}",
    )
    return 0


def _seconds_within(args, longest: float) -> None:
    """The flags in seconds against the longest record read, as ``config --check``
    judges a job's keys (:data:`pyibs.job.check.UNIT_SLACK` times it at most)."""
    from ..job.check import UNIT_SLACK

    for flag, value in (("--record-length", args.record_length), ("--irf-duration",
                        args.irf_duration), ("--window", args.window)):  # fmt: skip
        if isinstance(value, float) and value > UNIT_SLACK * longest:
            raise ValueError(
                f"{flag} {value:g} s is more than {UNIT_SLACK:g} times the longest record "
                f"({longest * 1e3:.4g} ms); durations are in s (2 ms is 0.002)"
            )


# -------------------------------------------------------------------------- couple
def _couple(args) -> int:
    from .. import io as pio
    from ..job import read_force
    from ..prediction import predict_irfs

    _out_file(args.out, Coupled)
    parts = []
    for f in args.irfs:
        h = pio.read(f)
        if not isinstance(h, ImpulseResponse):
            raise ValueError(f"{f!r} holds {_a(type(h).__name__)}, not an ImpulseResponse")
        parts.append(h)
    interface = [(a, None if b == "ground" else b) for a, b in args.pair]
    if "=" not in args.load:
        raise ValueError(f"--load {args.load!r} must be DOF=FILE")
    dof, path = args.load.split("=", 1)
    _named("--load", args.load, dof, [lab for h in parts for lab in h.inputs])
    force, fs = read_force(path, impact=args.impact, process=args.process)
    if abs(fs - parts[0].fs) > 1e-9 * parts[0].fs:
        raise ValueError(
            f"the force {path!r} is sampled at {fs!r} Hz, the IRFs at {parts[0].fs!r}"
        )
    n = args.n_steps
    if args.duration is not None:
        n = round(args.duration / parts[0].dt)
    room = min(h.n_samples for h in parts)  # checked before any stability verdict
    if n is not None and n > room:
        given = f"--duration {args.duration:g}" if args.duration is not None else f"--n-steps {n}"
        raise ValueError(
            f"{given} asks for {n} steps; the IRFs hold {room} samples "
            f"({room * parts[0].dt * 1e3:.4g} ms); durations are in s (2 ms is 0.002)"
        )
    if args.recipe == "recommended":
        parts = recipe_flags.plan_coupling(args, parts, interface, n)
    res = predict_irfs(parts, interface, {dof: force}, n, method=args.method, warn=True).coupled
    out = pio.write(res, args.out)
    _say(
        args,
        f"coupled {len(parts)} part{'s' if len(parts) != 1 else ''}, {res.n_steps} steps, "
        f"{'stable' if res.stable else 'diverged'} → {out}",
    )
    return 0


# -------------------------------------------------------------------------- config
def _config(args) -> int:
    from ..job import EXAMPLE, load_job

    if args.example:
        sys.stdout.write(EXAMPLE)
        return 0
    job = load_job(args.check)
    check = _checked(args, job)
    _say(
        args,
        f"{args.check}: ok — {len(job.substructures)} substructure(s), "
        f"{len(job.interface)} interface pair(s), quantity {job.quantity}, "
        f"{check.fs:.6g} Hz, output {job.output.folder}",
    )
    for line in check.lines():
        _say(args, f"  {line}")
    return 0


def _checked(args, job):
    """:func:`pyibs.job.check_job` with a progress line per file (headers only)."""
    from ..job import check_job

    n = sum(len(s.records.files) for s in job.substructures)
    n += len(job.reference.records.files) if job.reference else 0
    with _progress(args, "checking") as progress:
        done = [0]

        def tick(path) -> None:
            done[0] += 1
            if progress is not None:
                progress(done[0], n, path.name)

        return check_job(job, progress=tick)


# ------------------------------------------------------------------------- parsers
def _common(p: argparse.ArgumentParser, handler) -> None:
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bars or messages")
    p.set_defaults(func=_guarded(handler))


def _run_parser(sub) -> None:
    """``pyibs run``."""
    p = sub.add_parser(
        "run",
        help="run a job file: identify → couple → validate → report",
        description="Run a TOML job (see `pyibs config --example`).",
    )
    p.add_argument("job", help="job file (TOML)")
    p.add_argument("--out", help="output folder (default: output.folder of the job)")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.add_argument(
        "--bootstrap",
        type=int,
        default=0,
        metavar="N",
        help="N bootstrap resamples of the impacts: bands and peak intervals at the "
        "job's [uncertainty] level (default 90 %%); warned below (1 - level)/2 * N >= 10, "
        "200 at 90 %%, about 1000 recommended; 0 (the default): none",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the bootstrap draws (default 0)")
    p.add_argument(
        "--jobs", type=int, default=1, metavar="N", help="bootstrap on N local processes"
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="bootstrap on a Dask cluster")
    dask_timeout_flag(p)
    _common(p, _run)


def _identify_parser(sub) -> None:
    """``pyibs identify``."""
    p = sub.add_parser(
        "identify",
        help="identify an IRF matrix from impact files",
        description="Identify the IRF of one substructure from its impact "
        "series (one or more files) and write it (suffix: "
        f"{', '.join(_suffixes(ImpulseResponse))}).",
    )
    p.add_argument("files", nargs="+", help="impact series (.uff .csv .mat .npz)")
    p.add_argument("--out", required=True, help="IRF file to write")
    p.add_argument("--force", help="the force channel (DOF label or column name)")
    p.add_argument("--responses", nargs="*", default=[], help="response DOFs to use")
    p.add_argument("--rename", action="append", metavar="OLD=NEW", help="rename a DOF label")
    p.add_argument(
        "--quantity", choices=QUANTITIES, help="response quantity where the files do not say"
    )
    p.add_argument(
        "--symmetry",
        action="append",
        metavar="A=B",
        help="mirror DOFs completing the matrix (repeat, both directions)",
    )
    p.add_argument(
        "--method",
        choices=choices_of(IRFSettings, "method"),
        default="time",
        help="time-domain least squares or frequency-domain H1 (default: time)",
    )
    p.add_argument(
        "--form",
        choices=choices_of(IRFSettings, "form"),
        default="full",
        help="time domain: the paper's full form or the square truncated one (default: full)",
    )
    p.add_argument(
        "--tail",
        choices=choices_of(IRFSettings, "tail"),
        default="fit",
        help="fit (the paper's) or exclude the rows holding the response beyond the IRF's "
        "end, which piles into its last samples (default: fit)",
    )
    recipe_flags.recipe_argument(p, recipe_flags.IDENTIFY_DECIDES, window=True)
    p.add_argument(
        "--delay",
        type=int,
        choices=(0, 1),
        help="index convention: 1 the paper's Cauchy product, 0 instantaneous "
        "(default: the recipe's; paper 1)",
    )
    p.add_argument("--n-samples", type=int, help="IRF length (default: the longest possible)")
    p.add_argument("--irf-duration", type=float, metavar="S", help="IRF length in s")
    moved_flag(p, "--duration", "--irf-duration S", "the IRF length")
    p.add_argument(
        "--bandwidth",
        choices=choices_of(Bandwidth, "mode"),
        help="band-limit the records before the estimate (default: the recipe's; paper original)",
    )
    p.add_argument(
        "--factor",
        help="bandwidth factor: integer, or auto (the recommended rule; default: the "
        "recipe's; paper 1)",
    )
    p.add_argument(
        "--record-length",
        type=recipe_flags.record_length,
        help="s of record after the trigger, or whole (default: the recipe's; paper 0.05, "
        "as pyibs.predict and a job)",
    )
    p.add_argument(
        "--pretrigger",
        type=int,
        metavar="N",
        help="samples kept before the trigger (default: the recipe's; paper 0)",
    )
    p.add_argument(
        "--integrate",
        action=argparse.BooleanOptionalAction,
        help="accelerations: identify their exact integral (the file then holds a "
        "velocity IRF; default: no, whatever the recipe decides)",
    )
    p.add_argument(
        "--keep-double-impacts", action="store_true", help="use impacts with a second hit too"
    )
    _common(p, _identify)


def _couple_parser(sub) -> None:
    """``pyibs couple``."""
    p = sub.add_parser(
        "couple",
        help="couple IRF files with a force",
        description="Couple IRF matrices (files) at interface pairs under "
        "a force and write the coupled result.",
    )
    p.add_argument("irfs", nargs="+", help="square IRF files of the substructures")
    recipe_flags.recipe_argument(p, "checks the coupling's stability first")
    p.add_argument(
        "--pair",
        nargs=2,
        action="append",
        required=True,
        metavar=("A", "B"),
        help="interface pair y_A = y_B (B 'ground' grounds A); repeat",
    )
    p.add_argument(
        "--load",
        required=True,
        metavar="DOF=FILE",
        help="force at DOF: an impact file or a time + force CSV",
    )
    p.add_argument("--impact", type=int, default=0, help="impact of the force file")
    p.add_argument(
        "--process",
        action="store_true",
        help="process the force as the job's records are: align to the trigger, force window",
    )
    p.add_argument("--n-steps", type=int, help="steps (default: as long as the IRFs allow)")
    p.add_argument(
        "--duration", type=float, metavar="S", help="steps as a duration in s (the coupling's)"
    )
    p.add_argument(
        "--method",
        choices=choices_of(CouplingSettings, "method"),
        default="auto",
        help="stepping (the paper's loop), fast (divide and conquer, equal to round-off) "
        "or auto (default)",
    )
    p.add_argument(
        "--out", required=True, help=f"coupled result file ({' '.join(_suffixes(Coupled))})"
    )
    _common(p, _couple)


def _plot_parser(sub) -> None:
    """``pyibs plot`` (:mod:`pyibs.cli.plot`)."""
    plot_parser(sub, _common)


def _config_parser(sub) -> None:
    """``pyibs config``."""
    p = sub.add_parser("config", help="print the job template or check a job file")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--example", action="store_true", help="print a commented job file")
    group.add_argument(
        "--check",
        metavar="JOB",
        help="validate a job file and check it against its files' headers (DOF labels, "
        "sampling rates, quantities, impacts; no data block is read)",
    )
    _common(p, _config)


def _lab_parser(sub) -> None:
    """``pyibs lab export`` (:mod:`pyibs.cli.lab`)."""
    lab_parser(sub, _common, _progress)


#: The sub-commands in the order ``pyibs --help`` lists them.
_PARSERS = (
    _run_parser,
    _identify_parser,
    _couple_parser,
    _plot_parser,
    _config_parser,
    _lab_parser,
)


def add_commands(sub) -> None:
    """Add the sub-parsers to ``sub`` (from ``ArgumentParser.add_subparsers``)."""
    for add in _PARSERS:
        add(sub)
