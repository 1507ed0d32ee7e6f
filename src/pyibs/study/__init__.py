"""The paper's study as a parameter sweep: laboratory records → IRFs → IBS → scores.

For every case (material × tip × quantity × IRF domain × bandwidth × averages × index
convention) the pipeline of ``DESIGN.md`` runs on the virtual laboratory's records:

1. per rod and series: reject double impacts (on the raw records), limit the bandwidth
   if the case asks (``lowpass`` or ``downsample``, on the raw records with pre-trigger),
   align to the trigger (pre-trigger removed) and force-window;
2. estimate the IRF column of each substructure (S1, S2) from its series, join the
   series (a laser sees one rod end per series) and complete the symmetric 2×2 matrix;
3. couple S1 and S2 at ``("S1:2", "S2:1")`` for the material's window with the force of
   the reference impact of the S0 series, processed like the parts;
4. score the driving point S1:1 against the reference's S0:1 (:func:`pyibs.metrics.score`)
   and report errors at the far end (S2:2 against S0:2) and against the unfiltered
   reference.

Processed records and IRFs are cached by the keys they depend on, so cases sharing them
(e.g. the two frequency-domain index variants share the processed records; the IRF is
estimated once per delay) compute them once. The runner never prints; it reports
through an optional ``progress(done, total, description)`` callback.

Modules: :mod:`~pyibs.study.cases` (``Case``, ``StudyConfig``, the results),
:mod:`~pyibs.study.runner` (one (material, tip) group), :mod:`~pyibs.study.sweep`
(``run_study``, ``run_paper_study``), :mod:`~pyibs.study.variants` (the variants beyond
the paper), :mod:`~pyibs.study.report` with :mod:`~pyibs.study.tables`,
:mod:`~pyibs.study.variant_tables` and :mod:`~pyibs.study.figures`,
:mod:`~pyibs.study.recipes` (paper vs recommended vs oracle) and
:mod:`~pyibs.study.contact` (the laboratory contact case).
"""

from .cases import (
    AVERAGES,
    INTERFACE,
    PAPER_FACTORS,
    REFERENCE_IMPACT,
    VARIANTS,
    Case,
    CaseResult,
    StudyConfig,
    StudyResult,
    Traces,
    mirror,
)
from .sweep import run_paper_study, run_study

__all__ = [
    "AVERAGES",
    "INTERFACE",
    "PAPER_FACTORS",
    "REFERENCE_IMPACT",
    "VARIANTS",
    "Case",
    "CaseResult",
    "StudyConfig",
    "StudyResult",
    "Traces",
    "mirror",
    "run_paper_study",
    "run_study",
]
