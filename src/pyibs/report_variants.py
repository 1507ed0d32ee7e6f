"""Deprecated: moved to :mod:`pyibs.study.variant_tables` (this shim is removed in pyibs 0.3)."""

from ._deprecation import shim

__getattr__, __dir__ = shim(__name__)
