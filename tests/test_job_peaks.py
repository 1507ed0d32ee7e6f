"""The words on a job's peak count: minor reference peaks and where the count ended."""

from types import SimpleNamespace as NS

import numpy as np

from pyibs.job.peaks import MINOR_PEAK, count_note, minor_peaks


def _comparison(values, matched, peaks):
    """A comparison whose reference holds ``values`` at samples 1, 3, 5, … (zeros
    between), scored with ``peaks`` in a row and ``matched`` per reference peak."""
    ref = np.zeros(2 * len(values) + 1)
    ref[1::2] = values
    times = tuple(float(i) for i in range(1, ref.size, 2))
    score = NS(
        reference_peak_times=times,
        reference_peak_kinds=tuple(int(np.sign(x)) for x in values),
        matched=tuple(matched),
        peaks=peaks,
    )
    return NS(time=np.arange(ref.size, dtype=float), reference=ref, score=score)


def test_a_count_ended_by_a_minor_peak_says_so():
    # the tutorial export's S2:2 in small: a pulse, two bumps of 6 %, three more pulses
    c = _comparison([1.0, 0.06, -0.06, 0.95, 1.0, 0.97], [1, 0, 0, 1, 1, 1], peaks=1)
    assert minor_peaks(c).tolist() == [False, True, True, False, False, False]
    note = count_note(c)
    assert note.startswith(f"2 of the 6 reference peaks are minor, below {100 * MINOR_PEAK:.0f} %")
    assert "the count ended at peak 2, a minor one at 6.0 %" in note
    assert note.endswith("4 of the 4 major peaks are predicted within ±10 %")
    # a miss at a major peak is no minor peak's doing; without minor peaks, no words
    c = _comparison([1.0, 0.9, 0.06], [1, 0, 1], peaks=1)
    assert "count ended" not in count_note(c) and "1 of the 2 major" in count_note(c)
    assert count_note(_comparison([1.0, 0.9], [1, 0], peaks=1)) == ""


def test_the_reports_major_peaks_column_counts_the_major_peaks_predicted():
    from pyibs.job.report import _major

    # matched anywhere in the window: peak 5 missed, the two 6 % bumps left out by name
    c = _comparison([1.0, 0.06, -0.06, 0.95, 1.0, 0.97], [1, 0, 0, 1, 0, 1], peaks=1)
    assert _major(c) == "3 of 4 (2 minor left out)"
    assert _major(_comparison([1.0, 0.9], [1, 0], peaks=1)) == "1 of 2"  # none minor: no words
