"""The ``pyibs`` command: a thin shell over the library functions."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from ._version import __version__


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pyibs",
        description=(
            "Experimental Impulse-Based Substructuring: identify impulse response "
            "functions from hammer tests and couple them in the time domain."
        ),
    )
    parser.add_argument("--version", action="version", version=f"pyibs {__version__}")
    parser.add_subparsers(dest="command", metavar="COMMAND")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    return 0  # pragma: no cover - subcommands arrive with later features


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
