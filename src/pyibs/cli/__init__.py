"""The ``pyibs`` command: a thin shell over the library (see ``pyibs --help``).

``main`` is the console script (``pyibs = "pyibs.cli:main"``); :mod:`pyibs.cli.main`
builds the parser and runs ``demo``, :mod:`pyibs.cli.commands` the other sub-commands.
"""

from .main import build_parser, main

__all__ = ["build_parser", "main"]
