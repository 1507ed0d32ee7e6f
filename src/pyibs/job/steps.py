"""The steps of a coupling job before the coupling: read, process, identify.

Each step is a function of the job's settings (:mod:`pyibs.job.config`) that
:func:`pyibs.job.run_job` chains and a user may call alone (:mod:`pyibs.job` exports them).
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from .. import io as pio
from ..estimation import estimate_irf, force_lengths
from ..filtering import downsample, lowpass
from ..pipeline import crop_records
from ..preprocess import align_to_trigger, detect_double_impact, exclude_impacts, force_window
from ..quantities import integrated
from ..signals import ImpactTest, ImpulseResponse
from .config import Bandwidth, IRFSettings, Preprocess, Records

# ------------------------------------------------------------------------- reading
_SERIES_READERS = {
    ".npz": pio.read_native,
    ".csv": pio.read_csv,
    ".mat": pio.read_mat,
    ".uff": pio.read_uff_series,
    ".unv": pio.read_uff_series,
    ".uf": pio.read_uff_series,
}


def read_records(records: Records, *, what: str = "records") -> list[tuple[Path, ImpactTest]]:
    """Read every file of ``records`` into impact series (a UFF file may hold several).

    ``force``, ``quantity`` and ``dofs`` (as ``rename``) go to the readers that take
    them; otherwise the labels are renamed afterwards and the force DOF is checked.
    ``responses`` then keeps the listed outputs of each series.

    Returns
    -------
    list of (path, ImpactTest)
    """
    out = []
    for path in records.files:
        where = f"{what} file {str(path)!r}"
        reader = _SERIES_READERS.get(path.suffix.lower())
        if reader is None:
            raise ValueError(f"{where}: suffix {path.suffix!r} is not one of {pio.SUFFIXES}")
        params = inspect.signature(reader).parameters
        opts = dict(records.read)
        unknown = [k for k in opts if k not in params or k == "path"]
        if unknown:
            known = [k for k in params if k != "path"]
            raise ValueError(
                f"{where}: read option {unknown[0]!r} is not known to {reader.__name__}, "
                f"which takes {known}"
            )
        for key, val in (("force", records.force), ("quantity", records.quantity)):
            if val is not None and key in params:
                opts.setdefault(key, val)
        if records.dofs and "rename" in params:
            opts["rename"] = dict(records.dofs)
        got = reader(path, **opts)
        for test in got if isinstance(got, list) else [got]:
            if not isinstance(test, ImpactTest):
                raise ValueError(f"{where} holds a {type(test).__name__}, not impact records")
            if records.dofs and "rename" not in params:
                test = _rename(test, records.dofs)
            wrong = records.force is not None and test.input != records.force
            if wrong and "force" not in params:
                raise ValueError(
                    f"{where}: the force is at {test.input!r}, force = {records.force!r}"
                )
            if records.responses is not None:
                keep = [o for o in test.outputs if o in records.responses]
                if not keep:
                    raise ValueError(
                        f"{where}: none of responses {list(records.responses)} is among "
                        f"its outputs {list(test.outputs)}"
                    )
                test = test.select(outputs=keep)
            out.append((path, test))
    return out


def _rename(test: ImpactTest, dofs: Mapping[str, str]) -> ImpactTest:
    return test.replace(
        outputs=tuple(dofs.get(o, o) for o in test.outputs), input=dofs.get(test.input, test.input)
    )


# ---------------------------------------------------------------------- processing
def preprocess_test(
    test: ImpactTest,
    preprocess: Preprocess | None = None,
    bandwidth: Bandwidth | None = None,
    *,
    integrate: bool = False,
) -> tuple[ImpactTest, np.ndarray]:
    """Process one raw series as :class:`Preprocess` describes.

    ``integrate``: accelerations are replaced by their exact running integral
    (:func:`pyibs.quantities.integrated`) after the crop and before the bandwidth and the
    alignment, from the record's start — which must be at rest, before the impacts.

    Returns
    -------
    test : ImpactTest
        Aligned, force-windowed records (at ``fs / factor`` when downsampled).
    kept : ndarray of int
        Index in the raw series of each impact kept.
    """
    preprocess = Preprocess() if preprocess is None else preprocess
    bandwidth = Bandwidth() if bandwidth is None else bandwidth
    kept = np.arange(test.n_impacts)
    if preprocess.double_impacts == "exclude":
        mask = detect_double_impact(test, warn=False)
        if mask.any():
            test, kept = exclude_impacts(test, mask), kept[~mask]
    level = preprocess.trigger_level
    if preprocess.record_length is not None:
        # filter only what is used plus a margin on both sides, the study's crop: the
        # zero-phase filter's edge transients stay out of the record kept
        test = crop_records(test, preprocess.record_length, preprocess.filter_margin, level)
    if integrate:
        test = integrated(test)
    if bandwidth.mode == "downsample":
        test = downsample(test, bandwidth.factor)
    elif bandwidth.mode == "lowpass":
        test = lowpass(test, bandwidth.factor)
    test = align_to_trigger(test, level=level, pretrigger=preprocess.pretrigger)
    test = force_window(
        test, threshold=preprocess.window_threshold, padding=preprocess.window_padding
    )
    if preprocess.record_length is not None:
        n = round(preprocess.record_length * test.fs)
        test = test.replace(forces=test.forces[:, :n], responses=test.responses[:, :, :n])
    return test, kept


def irf_length(test: ImpactTest, irf: IRFSettings | None = None, delay: int = 1) -> int:
    """IRF samples Q to estimate from a processed series (see :class:`IRFSettings`)."""
    irf = IRFSettings() if irf is None else irf
    if irf.duration is not None:
        return max(round(irf.duration * test.fs), 1)
    if irf.n_samples != "auto":
        return int(irf.n_samples)
    n = test.n_samples
    if irf.method == "time" and irf.form == "full":
        return max(n - int(force_lengths(test.forces).max()) + 1 - delay, 1)
    return max(n - delay, 1)


def identify(
    tests,
    *,
    irf: IRFSettings | None = None,
    delay: int = 1,
    symmetry: Mapping[str, str] | None = None,
    name: str = "substructure",
) -> ImpulseResponse:
    """The square IRF matrix of one substructure from its processed series.

    One column block per series (:func:`pyibs.estimate_irf`), joined with
    :meth:`ImpulseResponse.from_blocks` and, with ``symmetry`` (DOF → mirror DOF),
    completed by :meth:`ImpulseResponse.completed_by_symmetry`.
    """
    irf = IRFSettings() if irf is None else irf
    columns = []
    for k, test in enumerate(tests):
        n_avg = None if irf.n_averages is None else min(irf.n_averages, test.n_impacts)
        try:
            columns.append(
                estimate_irf(
                    test,
                    irf_length(test, irf, delay),
                    method=irf.method,
                    form=irf.form,
                    delay=delay,
                    regularization=irf.regularization,
                    n_averages=n_avg,
                )
            )
        except ValueError as exc:
            raise ValueError(f"{name}, series {k} (input {test.input!r}): {exc}") from exc
    try:
        h = ImpulseResponse.from_blocks(columns)
        if symmetry:
            h = h.completed_by_symmetry(symmetry)
    except ValueError as exc:
        raise ValueError(f"{name}: {exc}") from exc
    if set(h.outputs) != set(h.inputs):
        raise ValueError(
            f"{name}: the IRF has outputs {list(h.outputs)} and inputs {list(h.inputs)}; "
            "coupling needs a square matrix: hit every DOF or give a symmetry"
        )
    return h.select(outputs=h.inputs)
