"""Subcommands of the ``morphq`` command line, one module each (see :mod:`morphq.cli`)."""

from __future__ import annotations

import argparse


def add_config_arguments(
    p: argparse.ArgumentParser,
    *,
    config_help: str = "a TOML configuration file, or the name of a shipped one (default: paper)",
    set_help: str = "override a configuration key, e.g. learning.discount=0.9 (repeatable)",
) -> None:
    """Add the ``--config FILE|NAME`` and repeatable ``--set KEY=VALUE`` options.

    They land in ``args.config`` (None: the paper's Table 3) and ``args.overrides`` (a list),
    the two arguments of :func:`morphq.experiment.config.load_config`.
    """
    p.add_argument("--config", metavar="FILE|NAME", default=None, help=config_help)
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help=set_help,
    )
