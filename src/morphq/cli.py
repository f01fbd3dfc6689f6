"""Command-line interface: ``morphq <command> ...``.

Each subcommand lives in ``morphq.commands.<name>`` and exposes ``register(subparsers)``, which
adds its parser and sets ``func`` to a callable ``(args) -> int``. The subcommand builds a
configuration, calls one library function, writes its results and prints where they went; it
contains no numerics.

User errors (``ValueError``, ``TypeError``, ``FileNotFoundError`` and :class:`MorphqError`)
print one line on stderr and exit with status 2, never a traceback. Ctrl-C exits with 130.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from morphq import __version__

#: Subcommand modules, in the order ``morphq --help`` lists them.
COMMANDS: tuple[str, ...] = (
    "aero", "learn", "study", "tune", "nodes", "plot", "report", "control", "fly", "export",
)  # fmt: skip

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with one subparser per available command module."""
    parser = argparse.ArgumentParser(
        prog="morphq",
        description=(
            "Multiresolution Q-learning for a morphing airfoil "
            "(Lampton, Valasek & Kumar 2011), with a doublet panel method."
        ),
    )
    parser.add_argument("--version", action="version", version=f"morphq {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        try:
            module = importlib.import_module(f"morphq.commands.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"morphq.commands.{name}":
                continue  # command not built yet
            raise
        module.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the process exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("morphq: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except (ValueError, TypeError, FileNotFoundError, IsADirectoryError, PermissionError) as exc:
        print(f"morphq {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except BrokenPipeError:
        return 0
