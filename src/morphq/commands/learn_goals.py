"""``morphq learn --goals``: a controller per requirement of a range, into one run directory.

Parses ``--goals`` (a range of the goal coefficient, or ``cl=...;cm=...``), runs
:func:`morphq.experiment.goalset.learn_goals` locally or on a Dask scheduler with a line per
finished goal, and prints the goal-set table. Re-exported by :mod:`morphq.commands.learn`.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from morphq.airfoil.config import ExperimentConfig
from morphq.cli import EXIT_INTERRUPTED
from morphq.commands import flags_named
from morphq.commands.learn_report import fmt_share, goal_set_table
from morphq.experiment.store.write import default_run_dir

__all__ = ["learn_goals"]


def _parse_goals(
    text: str, config: ExperimentConfig
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """``--goals``: a range of the goal coefficient, or ``cl=...;cm=...`` (every pair)."""
    from morphq.airfoil.requirements import COEFFICIENTS
    from morphq.experiment.goalset_targets import parse_goal_range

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


def learn_goals(
    config: ExperimentConfig, seed: int, args: argparse.Namespace, client: Any = None
) -> int:
    """``morphq learn --goals``: a controller per requirement, into one run directory.

    ``client``: the Dask client of ``--scheduler`` when the caller connected it (the goal sets
    at several incidences share one); else this call connects it, before any work.
    """
    from morphq._output import check_out_path
    from morphq._validate import check_int
    from morphq.experiment.goalset_targets import goal_set_config
    from morphq.experiment.pool import Terminated, sigterm_raises
    from morphq.experiment.progress import SetProgress

    if args.resume is not None:
        raise ValueError("--resume is for one goal's run; rerun --goals with the same --out")
    if getattr(args, "alpha", None):
        return _learn_conditions(config, seed, args)
    jobs = check_int("--jobs", args.jobs, 1, 256)
    if args.goals is not None:
        targets, second = _parse_goals(args.goals, config)
    else:
        targets, second = config.goal.targets, config.goal.second_targets
    config = goal_set_config(config, targets, second, placement=args.placement or "domain")
    out = check_out_path(default_run_dir(config, seed) if args.out is None else args.out)
    n = len(targets)
    progress = SetProgress(n, _goal_line, quiet=args.quiet)
    scheduler = _scheduler(args.scheduler) if client is None else contextlib.nullcontext(client)
    try:
        with scheduler as client:
            from morphq.experiment.compiling import prepare_for

            prepare_for(config, quiet=args.quiet)  # once, here, not in every worker at once
            with sigterm_raises():
                result = _run_goal_set(config, seed, jobs, out, args, progress, client)
    except KeyboardInterrupt as exc:
        done = progress.done
        what = "terminated" if isinstance(exc, Terminated) else "interrupted"
        hint = (
            f"run the same command again to resume (the {done} finished goal(s) in {out} are "
            "kept and reused)"
            if done
            else "nothing was finished"
        )
        print(f"morphq learn: {what} after {done} of {n} goals; {hint}", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else EXIT_INTERRUPTED
    summary = result.summary
    n = summary["n_goals"]
    if summary.get("skipped") and not args.quiet:
        print(
            f"morphq learn: --skip-unreachable: left out {len(summary['skipped'])} goal(s) the "
            f"box cannot reach (listed in summary.json under skipped)",
            file=sys.stderr,
        )
    if summary.get("learned_on_demand") and not args.quiet:
        print(
            f"morphq learn: kept {len(summary['learned_on_demand'])} goal(s) that control/fly "
            "learned on demand into this set (listed after its own; --force drops them)",
            file=sys.stderr,
        )
    if args.json:
        sys.stdout.write(json.dumps(summary, indent=2) + "\n")
    if not args.quiet:
        print(goal_set_table(summary), file=sys.stderr if args.json else sys.stdout)
    reused = sum(1 for g in summary["goals"] if g.get("reused"))
    learned = n - reused

    def dirs(k: int) -> str:
        return f"{k} goal director{'y' if k == 1 else 'ies'}"

    as_it = "as it was" if reused == 1 else "as they were"
    goals = (
        f" and {dirs(learned)}" + (f"; {reused} reused {as_it}" if reused else "")
        if learned
        else f"; its {dirs(n)} reused {as_it} (nothing to learn)"
    )
    print(
        f"wrote {out}/summary.json, {out}/config.toml{goals}",
        file=sys.stderr if args.json else sys.stdout,
    )
    return 0


def _goal_line(index: int, entry: dict[str, Any]) -> str:
    """The progress line of a finished (or reused) goal of a set."""
    req = ", ".join(f"{k} = {v:g}" for k, v in entry["requirement"].items())
    tag = " (reused)" if entry.get("reused") else ""
    return (
        f"{req}: {entry['total_episodes']} episodes, end-to-end "
        f"{fmt_share(entry.get('end_to_end_success'), '.1%')}, {entry['aero_evaluations']} new "
        f"evaluations{tag}"
    )


def _learn_conditions(config: ExperimentConfig, seed: int, args: argparse.Namespace) -> int:
    """``--alpha 0,2,4,6``: the goal set at each incidence, into ``alpha_<a>/`` of ``--out``.

    The directory is claimed and recorded for the whole run
    (:func:`~morphq.experiment.goalset.open_conditions`: another run is refused without
    ``--force``); each incidence's goal set is written goal by goal, and a rerun resumes.
    """
    from morphq._output import check_out_path
    from morphq.experiment.goalset import (
        condition_config,
        condition_dir_name,
        open_conditions,
        write_conditions,
    )
    from morphq.experiment.goalset_summary import discard_unstarted
    from morphq.experiment.goalset_targets import goal_set_config, parse_goal_range

    alphas = parse_goal_range(args.alpha, option="--alpha")
    if args.goals is not None:
        targets, second = _parse_goals(args.goals, config)
    else:
        targets, second = config.goal.targets, config.goal.second_targets
    config = goal_set_config(config, targets, second, placement=args.placement or "domain")
    with flags_named(["--alpha"]):  # problem.incidence is --alpha's
        configs = [condition_config(config, a) for a in alphas]  # checked before anything runs
    out = check_out_path(default_run_dir(config, seed) if args.out is None else args.out)
    with _scheduler(args.scheduler) as client:  # once, before the directory is claimed
        lock = open_conditions(out, config, alphas, seed, force=args.force)
        try:
            for a, cfg in zip(alphas, configs, strict=True):
                if not args.quiet:
                    print(f"morphq learn: incidence {a:g} deg", file=sys.stderr, flush=True)
                sub = argparse.Namespace(**{**vars(args), "alpha": None, "force": False})
                sub.out = str(out / condition_dir_name(a))
                code = learn_goals(cfg, seed, sub, client)
                if code != 0:
                    discard_unstarted(lock)  # nothing learned: nothing left behind
                    return code
            write_conditions(out, config, alphas, seed)
        except BaseException:
            discard_unstarted(lock)
            raise
    lock.release()
    print(
        f"wrote {out}/summary.json: goal sets at incidences {', '.join(f'{a:g}' for a in alphas)}"
    )
    return 0


@contextlib.contextmanager
def _scheduler(address: str | None) -> Iterator[Any]:
    """The Dask client of ``--scheduler ADDRESS`` (None without one): connected within 10 s
    (:func:`morphq.commands.scheduler.connect_scheduler`), closed at the end."""
    if not address:
        yield None
        return
    from morphq.commands.scheduler import connect_scheduler

    client = connect_scheduler(address)
    try:
        yield client
    finally:
        with contextlib.suppress(Exception):
            client.close(timeout=2)


def _run_goal_set(
    config: ExperimentConfig,
    seed: int,
    jobs: int,
    out: Path,
    args: argparse.Namespace,
    on_done: Callable[[int, dict[str, Any]], None],
    client: Any,
) -> Any:
    """:func:`~morphq.experiment.goalset.learn_goals` here, or on the Dask ``client``'s
    cluster (``--scheduler``, connected by :func:`morphq.commands.scheduler.connect_scheduler`)."""
    from morphq.experiment import goalset

    learn = functools.partial(
        goalset.learn_goals,
        config,
        seed,
        jobs=jobs,
        on_done=on_done,
        skip_unreachable=args.skip_unreachable,
        force=args.force,
    )
    if client is None:
        return learn(out=out)
    return learn(executor=client.get_executor(), out=out.resolve())
