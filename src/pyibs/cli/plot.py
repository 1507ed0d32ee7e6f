"""``pyibs plot``: a figure of any pyibs file (impacts, IRF or coupled result)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["plot_parser"]


def _say(args, text: str) -> None:
    if not args.quiet:
        print(text)


def _plot(args) -> int:
    from .. import io as pio
    from .. import plotting
    from ..signals import SI_UNITS, Coupled, ImpactTest, ImpulseResponse

    obj = pio.read(args.file)
    fig, axes = plotting.grid(2, 1, width=7.0, height=2.8)
    top, bottom = axes[:, 0]
    if isinstance(obj, Coupled):
        t = obj.time
        plotting.responses(
            t,
            None,
            {k: (t, obj.responses[k]) for k in obj.labels},
            ax=top,
            ylabel=f"{obj.quantity} in {SI_UNITS[obj.quantity]}",
            title="coupled responses",
        )
        lam = {
            f"{a} – {b or 'ground'}": (t, obj.interface_forces[r])
            for r, (a, b) in enumerate(obj.interface)
        }
        plotting.responses(t, None, lam, ax=bottom, ylabel="λ in N", title="interface forces")
    elif isinstance(obj, ImpulseResponse):
        t = obj.time
        lines = {f"{o} ← {i}": (t, obj.entry(o, i)) for i in obj.inputs for o in obj.outputs}
        label = plotting.IRF_AXIS[obj.quantity]
        plotting.responses(t, None, lines, ax=top, ylabel=label, title="impulse responses")
        plotting.irf_start(
            {k: (tt[:8], y[:8]) for k, (tt, y) in lines.items()},
            ax=bottom,
            ylabel=label,
            title="first samples",
        )
    elif isinstance(obj, ImpactTest):
        t = obj.time
        plotting.responses(
            t,
            None,
            {f"impact {i}": (t, f) for i, f in enumerate(obj.forces)},
            ax=top,
            ylabel="force in N",
            title=f"forces at {obj.input}",
        )
        lines = {
            f"{o} impact {i}": (t, obj.responses[i, k])
            for i in range(obj.n_impacts)
            for k, o in enumerate(obj.outputs)
        }
        plotting.responses(
            t,
            None,
            lines,
            ax=bottom,
            title="responses",
            ylabel=f"{obj.quantity} in {SI_UNITS[obj.quantity]}",
        )
    else:  # pragma: no cover - pyibs.io.read returns one of the three
        raise ValueError(f"cannot plot a {type(obj).__name__}")
    for ax in (top, bottom):
        if len(ax.get_lines()) <= 12:
            ax.legend(fontsize=plotting.LEGEND_SIZE - 1)
    out = Path(args.out) if args.out else Path(args.file).with_suffix(".png")
    plotting.save(fig, out)
    _say(args, f"wrote {out}")
    return 0


def plot_parser(sub, common) -> None:
    """``pyibs plot``."""
    p = sub.add_parser("plot", help="plot a pyibs file (impacts, IRF or coupled result)")
    p.add_argument("file", help="file to plot (.npz .csv .mat .uff)")
    p.add_argument("--out", help="PNG to write (default: FILE with suffix .png)")
    common(p, _plot)
