"""Coupling jobs: a TOML file from recorded impact series to a validated IBS prediction.

A job file names the substructures (their measurement files and how to read them), the
preprocessing, the bandwidth, the IRF estimator, the interface, the load, an optional
reference measurement and the output folder; :func:`load_job` parses and validates it
into a :class:`Job`, :func:`run_job` runs it::

    identify (per substructure: read → reject double impacts → bandwidth → align →
              force window → estimate_irf per series → from_blocks → symmetry)
      → couple (the load at one DOF, the interface pairs, optional joints)
      → validate (the reference's responses at the compared DOFs, metrics.score)
      → band (the calibrated prediction band at the load DOF, pyibs.uncertainty;
              the [uncertainty] table, pyibs.job.uncertainty_table)
      → write (coupled result, IRFs, results.json, report.md, figures/, atomically)

The commented template :data:`EXAMPLE` (``pyibs config --example``) documents every
key. Unknown keys, wrong types and missing files are errors that name the key (and the
path). Paths are relative to the job file.
"""

from __future__ import annotations

from .check import JobCheck, check_job
from .config import (
    FORMATS,
    Bandwidth,
    CouplingSettings,
    InterfacePair,
    IRFSettings,
    Job,
    Load,
    Output,
    Preprocess,
    Records,
    Reference,
    Substructure,
    load_job,
    parse_job,
)
from .example import EXAMPLE
from .run import Comparison, JobResult, read_force, run_job
from .steps import identify, irf_length, preprocess_test, read_record_headers, read_records
from .uncertainty_table import UncertaintySettings

__all__ = [
    "EXAMPLE",
    "FORMATS",
    "Bandwidth",
    "Comparison",
    "CouplingSettings",
    "IRFSettings",
    "InterfacePair",
    "Job",
    "JobCheck",
    "JobResult",
    "Load",
    "Output",
    "Preprocess",
    "Records",
    "Reference",
    "Substructure",
    "UncertaintySettings",
    "check_job",
    "identify",
    "irf_length",
    "load_job",
    "parse_job",
    "preprocess_test",
    "read_force",
    "read_record_headers",
    "read_records",
    "run_job",
]
