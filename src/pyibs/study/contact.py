"""Laboratory case of hybrid coupling: a measured rod struck by a numerical rod.

An aluminium rod ("S1", 300 mm, the paper's) is measured in the virtual laboratory
(:func:`pyibs.lab.measure_rod`, steel tip, laser velocities at both ends); its velocity
IRFs are estimated as the study does (alignment to the trigger, force window,
time-domain least squares, the second column by the rod's symmetry). A numerical rod
("R", FE bar of the same material and diameter) arrives at ``v0`` and strikes end 1
through a penalty contact with clearance; it enters as a Newmark IRF at the measured
``dt`` (:func:`pyibs.models.numerical_part`) with its free response. The prediction is
compared with the fully numerical reference: both rods as FE bars (the measured one
with the laboratory's foam bed and damping), the same contact, non-linear Newmark
(:func:`pyibs.models.newmark_nonlinear`).

:func:`run_contact_case` returns the numbers, :func:`contact_figure` draws them and
:func:`write_contact_section` writes figure and a markdown section for the report.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._repr import compact_repr
from ..estimation import estimate_irf
from ..lab import LabConfig, RodScenario, measure_rod
from ..laws import Contact
from ..models import EN_AW_7075, Rod, bar, foam_stiffness, newmark_free_response
from ..models.hybrid import newmark_nonlinear, numerical_part
from ..prediction import predict_irfs
from ..preprocess import TRIGGER_LEVEL, WINDOW_THRESHOLD, align_to_trigger, force_window
from ..signals import ImpulseResponse

__all__ = [
    "ContactCaseResult",
    "ContactSettings",
    "append_contact_section",
    "contact_figure",
    "run_contact_case",
    "write_contact_section",
]


@dataclass(frozen=True)
class ContactSettings:
    """What a contact case was run with: the laboratory seed, the striker's speed (m/s),
    the contact's clearance (m) and penalty stiffness (N/m), the IRFs' convention, the
    steps and the striker's length (m)."""

    seed: int
    v0: float
    gap: float
    stiffness: float
    delay: int
    n_steps: int
    striker_length: float


@dataclass(frozen=True, eq=False)
class ContactCaseResult:
    """Prediction (experimental S1 + numerical striker) against the numerical reference.

    Attributes
    ----------
    time : ndarray
        Sample times in s of the responses; force sample m acts at ``time[m] + delay dt``.
    force, force_reference : ndarray
        Contact force (compression positive, N) predicted and reference.
    velocity, velocity_reference : ndarray
        Velocity of S1's far end (S1:2) in m/s.
    peak, peak_reference : float
        First contact force peak in N.
    peak_time, peak_time_reference : float
        Its time in s.
    contact_time, contact_time_reference : float
        First contact in s.
    separation_time, separation_time_reference : float
        First separation in s (NaN if the parts never separate in the window).
    settings : ContactSettings
        Seed, v0, gap, stiffness, delay, steps, striker length.
    """

    __repr__ = compact_repr  # a line, not the data (pyibs._repr)

    time: np.ndarray
    force: np.ndarray
    force_reference: np.ndarray
    velocity: np.ndarray
    velocity_reference: np.ndarray
    peak: float
    peak_reference: float
    peak_time: float
    peak_time_reference: float
    contact_time: float
    contact_time_reference: float
    separation_time: float
    separation_time_reference: float
    settings: ContactSettings


def _events(force: np.ndarray, dt: float) -> tuple[float, float, float, float]:
    """Peak, its time, first contact and first separation of a compression force."""
    on = np.flatnonzero(force > 0)
    if on.size == 0:
        return 0.0, np.nan, np.nan, np.nan
    start = int(on[0])
    off = np.flatnonzero(force[start:] <= 0)
    end = start + int(off[0]) if off.size else force.size
    k = start + int(np.argmax(force[start:end]))
    sep = end * dt if off.size else np.nan
    return float(force[k]), k * dt, start * dt, sep


def measured_irf(
    seed: int, n_samples: int, *, delay: int = 0, duration: float = 0.12
) -> ImpulseResponse:
    """Velocity IRF matrix of the laboratory's S1 (300 mm aluminium, steel tip)."""
    cfg = LabConfig(duration=duration)
    records = measure_rod("S1", 0.3, "aluminium", "steel", seed=seed, config=cfg)
    columns = []
    for test in records["velocity"]:
        test = force_window(
            align_to_trigger(test, level=TRIGGER_LEVEL), threshold=WINDOW_THRESHOLD
        )
        nz = test.forces != 0
        m = int((test.forces.shape[1] - np.argmax(nz[:, ::-1], axis=1)).max())
        q = n_samples
        keep = q + m - 1 + delay
        test = test.replace(forces=test.forces[:, :keep], responses=test.responses[:, :, :keep])
        columns.append(estimate_irf(test, q, method="time", delay=delay))
    return ImpulseResponse.from_blocks(columns).completed_by_symmetry(
        {"S1:1": "S1:2", "S1:2": "S1:1"}
    )


def reference_model(config: LabConfig | None = None, n_elements: int = 30):
    """FE bar of the laboratory's S1: foam bed and damping as the laboratory's truth."""
    cfg = LabConfig() if config is None else config
    scen = RodScenario("S1", 0.3, "aluminium", "steel", cfg)
    rod = scen.rod
    f_foam = cfg.foam_frequency("aluminium")
    alpha = 2 * (cfg.foam_loss_factor / 2) * 2 * np.pi * f_foam  # the rigid mode's ζ
    f1 = rod.material.c / (2 * rod.length)
    beta = cfg.loss_factor_of("aluminium") / (2 * np.pi * f1)
    return bar("S1", rod, n_elements, support=foam_stiffness(rod, f_foam), rayleigh=(alpha, beta))


def _hybrid_coupling(exp, num, striker, interface, v0: float, n_steps: int):
    """IBS of the measured S1 and the numerical striker, which starts at ``v0``."""
    free = newmark_free_response(striker, exp.dt, n_steps + 1, "velocity", v0=v0)
    free = {lab: free[lab] for lab in ("R:1", "R:2")}
    return predict_irfs([exp, num], interface, {}, n_steps, warn=True, free_responses=free).coupled


def _event_times(force: np.ndarray, dt: float, delay: int) -> list[float]:
    """:func:`_events` of a contact force, its times where λ acts."""
    # λ[m] acts at the sample it closes, m + delay: event times are read there
    lag = np.array([0.0, delay * dt, delay * dt, delay * dt])
    return [float(x) for x in np.array(_events(force, dt)) + lag]


def run_contact_case(
    seed: int = 0,
    *,
    v0: float = 0.2,
    gap: float = 5e-5,
    stiffness: float = 1e7,
    striker_length: float = 0.2,
    n_steps: int = 1024,
    delay: int = 0,
) -> ContactCaseResult:
    """The laboratory contact case (see the module docstring).

    Parameters
    ----------
    seed : int
        Laboratory seed.
    v0 : float
        Striker velocity in m/s towards S1.
    gap : float
        Initial clearance in m.
    stiffness : float
        Penalty contact stiffness in N/m.
    striker_length : float
        Length of the numerical rod in m (same material and diameter as S1).
    n_steps : int
        Steps coupled (also the IRF length).
    delay : {0, 1}
        Index convention of the estimated IRFs (the numerical part follows it).
    """
    exp = measured_irf(seed, n_steps + 1, delay=delay)
    dt = exp.dt
    cfg = LabConfig()
    striker = bar("R", Rod(EN_AW_7075, striker_length, np.pi * cfg.diameter**2 / 4), 16)
    num = numerical_part(striker, like=exp, dofs=("R:1", "R:2"))
    interface = [("R:2", "S1:1", Contact(stiffness, gap=gap))]
    res = _hybrid_coupling(exp, num, striker, interface, v0, n_steps)
    ref = newmark_nonlinear(
        [reference_model(cfg), striker],
        interface,
        {},
        dt,
        n_steps,
        initial=[None, (0.0, v0)],
        delay=delay,
    )
    force, force_ref = -res.interface_forces[0], -ref.interface_forces[0]
    ev, ev_ref = _event_times(force, dt, delay), _event_times(force_ref, dt, delay)
    return ContactCaseResult(
        time=res.time,
        force=force,
        force_reference=force_ref,
        velocity=np.asarray(res.responses["S1:2"]),
        velocity_reference=ref.velocity["S1:2"],
        peak=ev[0],
        peak_reference=ev_ref[0],
        peak_time=ev[1],
        peak_time_reference=ev_ref[1],
        contact_time=ev[2],
        contact_time_reference=ev_ref[2],
        separation_time=ev[3],
        separation_time_reference=ev_ref[3],
        settings=ContactSettings(
            seed=seed,
            v0=v0,
            gap=gap,
            stiffness=stiffness,
            delay=delay,
            n_steps=n_steps,
            striker_length=striker_length,
        ),
    )


# --------------------------------------------------------------------------- figure
def contact_force_plot(result: ContactCaseResult, *, ax=None):
    """Contact force, prediction against reference, around the first contact."""
    from ..plotting import axes_or_new

    ax = axes_or_new(ax)
    d = result.settings.delay
    dt = result.time[1] - result.time[0]
    t = (result.time + d * dt) * 1e3
    ax.plot(t, result.force_reference, color="0.3", lw=2.0, label="numerical reference")
    ax.plot(t, result.force, color="C3", lw=1.2, ls="--", label="hybrid IBS (measured S1)")
    for x, c in ((result.separation_time_reference, "0.3"), (result.separation_time, "C3")):
        if np.isfinite(x):
            ax.axvline(x * 1e3, color=c, lw=0.8, ls=":")
    end = result.separation_time_reference
    end = 3 * end if np.isfinite(end) else t[-1] / 1e3
    ax.set_xlim(0.0, min(end * 1e3, t[-1]))
    ax.set_xlabel("time in ms")
    ax.set_ylabel("contact force in N")
    ax.set_title("numerical rod striking the measured S1: contact force")
    ax.legend(loc="upper right", fontsize="small")
    return ax


def far_end_plot(result: ContactCaseResult, *, ax=None):
    """Velocity of S1's far end, prediction against reference."""
    from ..plotting import axes_or_new

    ax = axes_or_new(ax)
    t = result.time * 1e3
    ax.plot(t, result.velocity_reference, color="0.3", lw=2.0, label="numerical reference")
    ax.plot(t, result.velocity, color="C0", lw=1.2, ls="--", label="hybrid IBS")
    ax.set_xlabel("time in ms")
    ax.set_ylabel("velocity S1:2 in m/s")
    ax.set_title("far end of S1")
    ax.legend(loc="upper right", fontsize="small")
    return ax


def contact_figure(result: ContactCaseResult):
    """Both panels in one figure; returns the :class:`matplotlib.figure.Figure`."""
    from ..plotting import grid

    fig, axes = grid(1, 2, width=5.0, height=3.2)
    contact_force_plot(result, ax=axes[0, 0])
    far_end_plot(result, ax=axes[0, 1])
    return fig


def write_contact_section(
    out_dir,
    result: ContactCaseResult | None = None,
    *,
    seed: int = 0,
    figure_dir: str = "",
) -> str:
    """Write ``contact_case.png`` into ``out_dir/figure_dir`` and return the markdown
    section that shows it (linked relative to ``out_dir``)."""
    from ..plotting import save

    result = run_contact_case(seed) if result is None else result
    out = Path(out_dir)
    link = f"{figure_dir}/contact_case.png" if figure_dir else "contact_case.png"
    save(contact_figure(result), out / link)
    s = result.settings

    def ms(x):
        return f"{x * 1e3:.3f}" if np.isfinite(x) else "—"

    def dev(a, b):
        return f"{100 * (a - b) / b:+.2f} %" if b else "—"

    return "\n".join(
        [
            "## Hybrid coupling: a numerical rod striking the measured S1",
            "",
            f"The measured aluminium rod S1 (virtual laboratory, seed {s.seed}, velocity "
            f"IRFs estimated in delay {s.delay}) is struck at end 1 by a numerical "
            f"{s.striker_length * 1e3:.0f} mm rod arriving at {s.v0} m/s through a "
            f"penalty contact ({s.stiffness:.3g} N/m, clearance {s.gap * 1e6:.0f} µm). "
            "Reference: both rods as FE bars, the same contact, non-linear Newmark.",
            "",
            "| | hybrid IBS | numerical reference | deviation |",
            "|---|---|---|---|",
            f"| first contact force peak (N) | {result.peak:.1f} | {result.peak_reference:.1f} "
            f"| {dev(result.peak, result.peak_reference)} |",
            f"| time of the peak (ms) | {ms(result.peak_time)} | "
            f"{ms(result.peak_time_reference)} | |",
            f"| first contact (ms) | {ms(result.contact_time)} | "
            f"{ms(result.contact_time_reference)} | |",
            f"| separation (ms) | {ms(result.separation_time)} | "
            f"{ms(result.separation_time_reference)} | |",
            "",
            f"![contact case]({link})",
            "",
        ]
    )


def append_contact_section(out_dir, *, seed: int = 0) -> dict[str, Path]:
    """Add the contact case to a written demo report: ``figures/contact_case.png`` and a
    section at the end of ``report.md`` (the hook of ``pyibs demo``)."""
    from .._files import atomic_write

    out = Path(out_dir)
    text = write_contact_section(out, seed=seed, figure_dir="figures")
    report = out / "report.md"
    old = report.read_text(encoding="utf-8") if report.exists() else ""
    body = (old.rstrip("\n") + "\n\n" if old else "") + text
    atomic_write(report, lambda tmp: tmp.write_text(body, encoding="utf-8"))
    return {"contact_case.png": out / "figures" / "contact_case.png", "report.md": report}
