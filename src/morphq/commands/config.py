"""``morphq config show [--config NAME] [--set KEY=VALUE]``: every configuration key.

Prints the configuration as TOML a user can edit and pass back with ``--config FILE``: every
table and key with its value, and the key's meaning and range as a comment, taken from the
comment of the field that declares it (:func:`morphq.experiment.config.key_meanings`), so
the printout cannot drift from the code. ``morphq config list`` names the shipped
configurations.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from morphq.commands import add_config_arguments

__all__ = ["register", "run"]

_EPILOG = """\
examples:
  morphq config show                          the paper's Table 3, every key explained
  morphq config show --config tuned > my.toml  start a configuration of your own from ours
  morphq learn --config my.toml               ... and run it
  morphq config list                          the shipped configurations
"""


def register(subparsers: Any) -> None:
    """Add the ``config`` subcommand."""
    p = subparsers.add_parser(
        "config",
        help="print every configuration key with its value, meaning and range (as TOML)",
        description=(
            "show: print a configuration as TOML a user can edit, every key with its value "
            "and, as a comment, its meaning and range. list: the shipped configurations."
        ),
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("action", choices=("show", "list"), help="show a configuration, or list them")
    add_config_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``morphq config`` with parsed arguments; return the exit status."""
    from morphq.experiment.config import config_toml, load_config, shipped_configs

    if args.action == "list":
        for name, line in shipped_configs().items():
            print(f"{name:16s} {line}")
        return 0
    config = load_config(args.config, args.overrides)
    source = "the paper's Table 3" if args.config is None else f"from {args.config}"
    extra = f", with --set {' '.join(args.overrides)}" if args.overrides else ""
    title = f"morphq configuration {config.name!r} ({source}{extra}): every key, value, meaning"
    sys.stdout.write(config_toml(config, title=title))
    return 0
