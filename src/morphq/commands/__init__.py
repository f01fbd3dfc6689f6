"""Subcommands of the ``morphq`` command line, one module each (see :mod:`morphq.cli`)."""

from __future__ import annotations

import argparse
import contextlib
import functools
import re
from collections.abc import Iterable, Iterator

#: The flag that sets each configuration key (or airfoil parameter), where a command builds
#: the value from its flags: ``aero``'s :class:`~morphq.aero.config.AeroConfig` and NACA
#: section, ``learn --objective``'s box and goal, ``learn --alpha``'s incidence. Within
#: :func:`flags_named`, a refusal of such a value names the flag the user typed; a value that
#: came from a TOML file or ``--set`` keeps its key.
FLAGS: dict[str, str] = {
    "aero.model": "--model",
    "aero.panels": "--panels",
    "aero.closed_trailing_edge": "--closed-te",
    "aero.reynolds": "--re",
    "aero.mach": "--mach",
    "aero.naca_style": "--naca-style",
    "aero.rotate_to_chord": "--rotate-to-chord",
    "aero.ncrit": "--ncrit",
    "aero.xtr_top": "--xtr",
    "aero.xtr_bottom": "--xtr",
    "thickness": "--thickness",
    "camber": "--camber",
    "camber_pos": "--camber-pos",
    "problem.state": "--axes",
    "problem.lower": "--lower",
    "problem.upper": "--upper",
    "problem.incidence": "--alpha",
    "goal.target": "--target",
    "goal.initial_range": "--initial-range",
}


def name_flags(text: str, flags: Iterable[str]) -> str:
    """``text`` with each :data:`FLAGS` key whose flag is in ``flags`` replaced by the flag
    (``KEY = VALUE`` becoming ``FLAG VALUE``).

    Examples
    --------
    >>> name_flags("aero.panels must be an integer in [20, 2000], got 10", ["--panels"])
    '--panels must be an integer in [20, 2000], got 10'
    >>> name_flags("aero.mach > 0 needs aero.model = 'vortex'", ["--mach", "--model"])
    "--mach > 0 needs --model 'vortex'"
    """
    given = set(flags)
    for key, flag in FLAGS.items():
        if flag in given:
            pattern = rf"(?<![\w.-]){re.escape(key)}(?![\w])( = )?"
            text = re.sub(pattern, functools.partial(_flag_for, flag), text)
    return text


def _flag_for(flag: str, match: re.Match[str]) -> str:
    """The text that replaces a key's ``match``: the flag, and a space for ``KEY = ``."""
    return flag + (" " if match.group(1) else "")


@contextlib.contextmanager
def flags_named(flags: Iterable[str]) -> Iterator[None]:
    """Within: a ``ValueError`` or ``TypeError`` names the ``flags`` (given on the command
    line) in place of the configuration keys they set (:func:`name_flags`); same type, same
    traceback."""
    try:
        yield
    except (ValueError, TypeError) as exc:
        if exc.args and isinstance(exc.args[0], str):
            exc.args = (name_flags(exc.args[0], flags), *exc.args[1:])
        raise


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


def refuse_goal_targets(config: object, command: str) -> None:
    """Refuse a configuration with ``goal.targets`` (a goal set's) on a command that runs one
    goal per run (``study``, ``tune``): it would learn ``goal.target`` alone (one line)."""
    goal = getattr(config, "goal", None)
    targets = tuple(getattr(goal, "targets", ()) or ())
    if targets:
        raise ValueError(
            f"the configuration's goal.targets ({len(targets)} goals) describe a goal set, which "
            f"morphq {command} does not run (it would learn goal.target = "
            f"{getattr(goal, 'target', None)!r} alone): learn the set with morphq learn "
            "--goals, or --set goal.targets=[]"
        )


def add_run_or_study_dir(p: argparse.ArgumentParser) -> None:
    """Add the positional ``DIR`` (``args.run_dir``) of the commands that read a finished run
    directory (``morphq learn``), a study directory (``morphq study``) or a goal set: ``plot``
    and ``report``."""
    p.add_argument(
        "run_dir",
        metavar="DIR",
        help="a run directory (morphq learn) or a study directory (morphq study)",
    )


def add_shared_flags(
    p: argparse.ArgumentParser | argparse._ArgumentGroup,
    *,
    quiet: str | None = None,
    out: tuple[str, str] | None = None,
    force: str | None = None,
    jobs: str | None = None,
    jobs_default: int | None = 1,
) -> None:
    """Add the flags that mean the same on every command that has them (issue 21).

    - ``-q/--quiet`` (``args.quiet``): no progress and no tables on the terminal; the paths
      written and errors are still printed. ``quiet`` says what it hides on this command.
    - ``--out`` (``args.out``, default None: the command's own default): where to write;
      ``out`` is ``(METAVAR, help)``.
    - ``--force`` (``args.force``): replace what a previous run of the command wrote there.
    - ``--jobs N`` (``args.jobs``, default ``jobs_default``, 1; None: the command chooses from
      the cores): worker processes.

    Each argument is the command's help text for that flag, or None to leave it out.
    """
    if quiet is not None:
        p.add_argument("-q", "--quiet", action="store_true", help=quiet)
    if out is not None:
        p.add_argument("--out", metavar=out[0], default=None, help=out[1])
    if force is not None:
        p.add_argument("--force", action="store_true", help=force)
    if jobs is not None:
        p.add_argument("--jobs", type=int, default=jobs_default, metavar="N", help=jobs)
