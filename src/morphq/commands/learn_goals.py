"""``morphq learn --goals``: a controller per requirement of a range, into one run directory.

Parses ``--goals`` (a range of the goal coefficient, or ``cl=...;cm=...``), runs
:func:`morphq.experiment.goalset.learn_goals` locally or on a Dask scheduler with a line per
finished goal, and prints the goal-set table. Re-exported by :mod:`morphq.commands.learn`.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from morphq.cli import EXIT_INTERRUPTED
from morphq.commands.learn_report import _fmt, goal_set_table
from morphq.experiment.config import ExperimentConfig
from morphq.experiment.rundir import default_run_dir

__all__: list[str] = []


def _parse_goals(
    text: str, config: ExperimentConfig
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``--goals``: a range of the goal coefficient, or ``cl=...;cm=...`` (every pair)."""
    from morphq.airfoil.requirements import COEFFICIENTS
    from morphq.experiment.goalset import parse_goal_range

    if "=" not in text:
        return parse_goal_range(text), ()
    ranges: dict[str, tuple[float, ...]] = {}
    for item in text.split(";"):
        key, _, raw = item.partition("=")
        key = key.strip().lower()
        if key not in COEFFICIENTS or key in ranges:
            raise ValueError(
                f"--goals takes NAME=RANGE items for {' and '.join(COEFFICIENTS)}, separated by "
                f"';', each name once, got {text!r}"
            )
        ranges[key] = parse_goal_range(raw, option=f"--goals {key}")
    first = config.goal.coefficient
    if first not in ranges:
        raise ValueError(
            f"--goals must give the goal coefficient goal.coefficient = {first!r}, got {text!r}"
        )
    others = [k for k in ranges if k != first]
    if not others:
        return ranges[first], ()
    if config.goal.second_coefficient != others[0]:
        raise ValueError(
            f"--goals gives {others[0]} beside {first}: set goal.second_coefficient = "
            f"{others[0]!r} (and goal.second_weight, its scale) with --set or in the config"
        )
    pairs = [(a, b) for a in ranges[first] for b in ranges[others[0]]]
    return tuple(a for a, _ in pairs), tuple(b for _, b in pairs)


def _learn_goals(config: ExperimentConfig, seed: int, args: argparse.Namespace) -> int:
    """``morphq learn --goals``: a controller per requirement, into one run directory."""
    from morphq._validate import check_int
    from morphq.experiment.goalset import goal_set_config

    if args.resume is not None:
        raise ValueError("--resume is for one goal's run; rerun --goals with the same --out")
    jobs = check_int("--jobs", args.jobs, 1, 256)
    if args.goals is not None:
        targets, second = _parse_goals(args.goals, config)
    else:
        targets, second = config.goal.targets, config.goal.second_targets
    config = goal_set_config(config, targets, second, placement=args.placement)
    out = Path(args.out) if args.out is not None else default_run_dir(config, seed)
    if out.exists() and not out.is_dir():
        raise ValueError(f"output directory {str(out)!r} exists and is not a directory")
    if out.is_dir() and any(out.iterdir()) and not (out / "config.toml").is_file():
        raise ValueError(f"output directory {str(out)!r} is not empty and holds no goal set")
    if args.force and out.is_dir():
        _clear_goal_set(out)
    n = len(targets)
    done = 0

    def on_done(index: int, entry: dict[str, Any]) -> None:
        nonlocal done
        done += 1
        if not args.quiet:
            req = ", ".join(f"{k} = {v:g}" for k, v in entry["requirement"].items())
            e2e = entry.get("end_to_end_success")
            print(
                f"[{done}/{n}] {req}: {entry['total_episodes']} episodes, end-to-end "
                f"{_fmt(e2e, '.1%')}, {entry['aero_evaluations']} new evaluations",
                file=sys.stderr,
                flush=True,
            )

    from morphq.experiment.compiling import prepare_for

    prepare_for(config, quiet=args.quiet)  # once, here, not in every worker at once
    try:
        result = _run_goal_set(config, seed, jobs, out, args, on_done)
    except KeyboardInterrupt:
        if args.scheduler:
            raise
        print(
            f"morphq learn: interrupted after {done} of {n} goals; the same command "
            f"continues (goals complete in {out} are reused)",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    summary = result.summary
    n = summary["n_goals"]
    if summary.get("skipped") and not args.quiet:
        print(
            f"morphq learn: --skip-unreachable: left out {len(summary['skipped'])} goal(s) the "
            f"box cannot reach (listed in summary.json under skipped)",
            file=sys.stderr,
        )
    if args.json:
        sys.stdout.write(json.dumps(summary, indent=2) + "\n")
    if not args.quiet:
        print(goal_set_table(summary), file=sys.stderr if args.json else sys.stdout)
    print(
        f"wrote {out}/summary.json, {out}/config.toml and {n} goal directories",
        file=sys.stderr if args.json else sys.stdout,
    )
    return 0


def _clear_goal_set(out: Path) -> None:
    """``--force``: remove only a goal set's own files, its summary and goal directories."""
    import re
    import shutil

    for entry in out.iterdir():
        if entry.is_dir() and re.fullmatch(r"goal_\d{3,}", entry.name):
            shutil.rmtree(entry)
    (out / "summary.json").unlink(missing_ok=True)


def _run_goal_set(
    config: ExperimentConfig,
    seed: int,
    jobs: int,
    out: Path,
    args: argparse.Namespace,
    on_done: Callable[[int, dict[str, Any]], None],
) -> Any:
    """:func:`~morphq.experiment.goalset.learn_goals` here, or on ``--scheduler``'s cluster."""
    from morphq.experiment.goalset import learn_goals

    if not args.scheduler:
        return learn_goals(
            config,
            seed,
            jobs=jobs,
            out=out,
            on_done=on_done,
            skip_unreachable=args.skip_unreachable,
        )
    try:
        from distributed import Client
    except ImportError:
        raise ValueError(
            "--scheduler needs Dask's distributed package: pip install 'morphq[dask]'"
        ) from None
    with Client(args.scheduler) as client:
        return learn_goals(
            config,
            seed,
            jobs=jobs,
            executor=client.get_executor(),
            out=out.resolve(),
            on_done=on_done,
            skip_unreachable=args.skip_unreachable,
        )
