"""The ``modalcorr`` command line.

Each subcommand lives in its own module under :mod:`correlation.commands` and exposes
``register(subparsers)``; this module only builds the parser and maps errors to exit codes:
0 success, 2 bad input (one line on stderr naming file, record and field), 1 internal error.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from typing import Sequence

from ema.errors import InputError, ModalcorrError

__all__ = ["main", "build_parser", "COMMANDS"]

#: Subcommand modules, in the order ``--help`` lists them.
COMMANDS: tuple[str, ...] = (
    "run",
    "info",
    "frf",
    "fe-modes",
    "simulate-test",
    "fit-rayleigh",
    "correlate",
    "update",
    "spires",
    "absorber",
    "identify",
    "diagnose",
)

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT = 0, 1, 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="modalcorr",
        description="Experimental modal analysis and FE–test correlation (see README.md).",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    _verbosity(parser)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        module = importlib.import_module(f"correlation.commands.{name.replace('-', '_')}")
        module.register(sub)
    for command in sub.choices.values():  # -q/-v also after the subcommand
        _verbosity(command, default=argparse.SUPPRESS)
    return parser


def _verbosity(parser: argparse.ArgumentParser, default: object = False) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument("-q", "--quiet", action="store_true", default=default, help="print errors only")
    group.add_argument("-v", "--verbose", action="store_true", default=default, help="print details of every stage")


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_INPUT
    logging.basicConfig(
        level=logging.WARNING if args.quiet else logging.DEBUG if args.verbose else logging.INFO,
        format="%(message)s",
        stream=sys.stderr,
    )
    try:
        return int(args.handler(args) or EXIT_OK)
    except InputError as err:
        print(f"modalcorr {args.command}: error: {err}", file=sys.stderr)
        return EXIT_INPUT
    except ModalcorrError as err:
        print(f"modalcorr {args.command}: {type(err).__name__}: {err}", file=sys.stderr)
        return EXIT_INTERNAL
    except KeyboardInterrupt:
        print("modalcorr: interrupted", file=sys.stderr)
        return 130


def _version() -> str:
    from ema import __version__

    return __version__


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
