"""Figures: units on every axis, and no two labels overlap (issue 18, item 7).

The overlap check measures every text of a saved figure (titles, axis and tick labels,
legends, annotations) with matplotlib's own text extents after drawing it as saved.
"""

import itertools

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.text import Text

from pyibs import plotting


def texts(fig):
    """Every visible, non-empty text artist of ``fig`` and its extent in pixels."""
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    renderer = canvas.get_renderer()
    found, seen = [], set()
    for t in fig.findobj(Text):
        if id(t) in seen or not (t.get_visible() and t.get_text().strip()):
            continue
        seen.add(id(t))
        found.append((t.get_text(), t.get_window_extent(renderer)))
    return found


def overlaps(fig) -> list[tuple[str, str]]:
    found = texts(fig)
    return [
        (a, b)
        for (a, ea), (b, eb) in itertools.combinations(found, 2)
        if ea.overlaps(eb) and ea.intersection(ea, eb).width * ea.intersection(ea, eb).height > 1
    ]


def test_filter_corner_labels_never_overlap(tmp_path):
    """The corners of many factors close together (irf_spectra_*.png) are staggered."""
    freqs = np.linspace(0, 51_200, 1025)
    spec = {"S1:1 velocity": 1.0 / (1.0 + 1j * freqs / 3e3)}
    cutoffs = {q: 0.8 * 51_200 / q for q in (2, 3, 4, 5, 6, 8, 10, 12, 16, 20, 24, 32)}
    fig, axes = plotting.grid(1, 1, width=4.6, height=3.0)
    plotting.irf_spectra(freqs, spec, cutoffs, ax=axes[0, 0], marks={"f1 S0": 2.8e3})
    plotting.save(fig, tmp_path / "spectra.png")
    assert overlaps(fig) == []


def test_diverging_trace_is_cut_with_its_time(tmp_path):
    t = np.arange(400) / 102_400
    ref = np.sin(2 * np.pi * 1e3 * t)
    bad = ref * np.exp(t / 2e-4)  # exceeds 10 × the reference after ~0.46 ms
    fig, axes = plotting.grid(1, 1, width=4.6, height=2.6)
    ax = plotting.responses(t, ref, {"IBS": (t, bad)}, ax=axes[0, 0], ylabel="velocity in m/s")
    plotting.legends(fig, axes)
    plotting.save(fig, tmp_path / "ibs.png")
    line = next(ln for ln in ax.get_lines() if ln.get_label().startswith("IBS"))
    k = int(np.argmax(np.abs(bad) > plotting.DIVERGED))
    assert line.get_xdata().size == k
    assert f"diverges at {t[k] * 1e3:.3g} ms" in line.get_label()
    assert overlaps(fig) == []


@pytest.mark.parametrize("quantity", ["displacement", "velocity", "acceleration"])
def test_irf_axes_name_their_unit(quantity):
    assert plotting.IRF_AXIS[quantity].endswith("per N·s")
