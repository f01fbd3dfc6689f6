"""``morphq learn``: run the multiresolution Q-learning experiment and save its run directory.

Builds the configuration (a shipped one or a TOML file, with ``--set`` overrides), calls
:func:`morphq.airfoil.problem.run_experiment` once with a progress display and a checkpointing
observer, writes the run directory (:mod:`morphq.experiment.rundir`, schema in ``docs/results.md``) and
prints where it went. ``--resume DIR`` continues an interrupted run from its last checkpoint and
ends with the result the uninterrupted run gives.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any

from morphq.commands import add_config_arguments

if TYPE_CHECKING:  # pragma: no cover - the library is imported when a command runs
    from morphq.experiment.config import ExperimentConfig
    from morphq.experiment.rundir import RunWriter

# the names of the run directory's files (morphq.experiment.rundir), repeated here so that
# `morphq --help` does not import the library; tests/cli/test_cli_learn.py checks they agree
CHECKPOINT_NAME = "checkpoint.pkl"
SUMMARY_NAME = "summary.json"

__all__ = ["register", "run"]

EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143  # 128 + SIGTERM

_EPILOG = """\
examples:
  morphq learn                                 the paper's experiment (Table 3), seed 0
  morphq learn --seed 3 --out runs/p3          another seed, chosen directory
  morphq learn --set learning.discount=0.9 --set learning.episodes=2000
  morphq learn --config my.toml --quiet --json > summary.json
  morphq learn --resume runs/paper-seed0       finish an interrupted run
  morphq learn --list-configs

The run directory holds config.toml, summary.json, history.csv, level_<j>.npz and, while the
run is unfinished, checkpoint.pkl (schema: docs/results.md). Ctrl-C stops at once; at most the
work since the last pause (every stopping.pause_every episodes) is lost.
"""


def register(subparsers: Any) -> None:
    """Add the ``learn`` subcommand."""
    p = subparsers.add_parser(
        "learn",
        help="run the multiresolution Q-learning experiment and save a run directory",
        description=(
            "Run multiresolution Q-learning (Lampton, Valasek & Kumar 2011) on the configured "
            "problem and save the results in a run directory."
        ),
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_config_arguments(
        p,
        set_help="override one setting, e.g. learning.discount=0.9 or grid.nodes=[100,200,800] "
        "(repeatable, applied in order after --config)",
    )
    p.add_argument(
        "--seed", type=int, default=None, metavar="N", help="random seed, >= 0 (default: 0)"
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        help="run directory to create (default: runs/<config-name>-seed<N>); must not exist "
        "or be empty unless --force",
    )
    p.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the unfinished run in DIR from its last checkpoint",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="overwrite the run files of a previous run in --out (other files are kept)",
    )
    p.add_argument("--json", action="store_true", help="print summary.json on stdout at the end")
    p.add_argument(
        "-q", "--quiet", action="store_true", help="no progress display and no results table"
    )
    p.add_argument(
        "--list-configs", action="store_true", help="list the shipped configurations and exit"
    )
    p.set_defaults(func=run)


class _Terminated(KeyboardInterrupt):
    """Raised by the SIGTERM handler so that a kill ends like Ctrl-C (with the resume hint)."""


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    raise _Terminated()


def _fmt(x: Any, spec: str = ".1%") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, spec)


def _table(summary: dict[str, Any]) -> str:
    """The per-level results table printed at the end of a run."""
    head = (
        f"{'level':>5} {'nodes':>6} {'goal range':>10} {'pseudo':>6} {'episodes':>8} "
        f"{'first>=thr':>10} {'success':>8} {'delta_pi':>8}  stop reason"
    )
    lines = [head]
    for lv in summary["levels"]:
        first = lv.get("first_success_episode")
        lines.append(
            f"{lv['level']:>5} {lv['nodes']:>6} {lv['goal_range']:>10.4g} "
            f"{lv.get('pseudogoals', '-'):>6} {lv['episodes']:>8} "
            f"{first if first is not None else '-':>10} {_fmt(lv['success']):>8} "
            f"{_fmt(lv['policy_change'], '.2%'):>8}  {lv['stop_reason']}"
        )
    lines.append(
        f"total: {summary['total_nodes']} nodes, "
        f"{summary.get('total_state_action_pairs', '-')} state-action pairs, "
        f"{summary['total_episodes']} of {summary['episode_budget']} episodes, "
        f"{summary.get('aero_evaluations', '-')} aerodynamic evaluations; "
        f"end-to-end success {_fmt(summary['end_to_end_success'], '.2%')} "
        f"(95 % interval [{_fmt(summary.get('end_to_end_low'), '.2%')}, "
        f"{_fmt(summary.get('end_to_end_high'), '.2%')}] over "
        f"{summary.get('end_to_end_trials', '-')} shapes, "
        f"{_fmt(summary.get('end_to_end_last_level'), '.2%')} through the last level's policy); "
        f"{_fmt(summary.get('wall_time_s'), '.2f')} s"
    )
    return "\n".join(lines)


def _report(run_dir: Path, args: argparse.Namespace) -> None:
    """Print the results table (unless quiet), the summary (--json) and the output paths."""
    from morphq.experiment.rundir import run_files

    summary_path = run_dir / SUMMARY_NAME
    summary = json.loads(summary_path.read_text(encoding="utf-8"))
    paths = "\n".join(f"wrote {p}" for p in run_files(run_dir))
    if args.json:
        sys.stdout.write(summary_path.read_text(encoding="utf-8"))
        if not args.quiet:
            print(_table(summary), file=sys.stderr)
            print(paths, file=sys.stderr)
    else:
        if not args.quiet:
            print(_table(summary))
        print(paths)
    sys.stdout.flush()


def _execute(
    config: ExperimentConfig,
    seed: int,
    writer: RunWriter,
    args: argparse.Namespace,
    *,
    state: Any = None,
    records: tuple[Any, ...] = (),
    level_episodes: dict[int, int] | None = None,
) -> int:
    from morphq.airfoil.problem import run_experiment
    from morphq.experiment.progress import CheckpointObserver, ObserverGroup, ProgressDisplay

    checkpointer = CheckpointObserver(writer, records, level_episodes)
    display = None if args.quiet else ProgressDisplay(config)
    observers: list[Any] = [checkpointer] if display is None else [checkpointer, display]
    previous = signal.getsignal(signal.SIGTERM)
    try:
        signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread (e.g. called from a test thread): no handler
        previous = None
    try:
        result = run_experiment(config, seed, observer=ObserverGroup(observers), resume=state)
        writer.finish(result)
    except KeyboardInterrupt as exc:
        if display is not None:
            display.close()
        status = EXIT_TERMINATED if isinstance(exc, _Terminated) else EXIT_INTERRUPTED
        what = "terminated" if isinstance(exc, _Terminated) else "interrupted"
        if (writer.path / CHECKPOINT_NAME).is_file():
            print(
                f"morphq learn: {what}; resume with: morphq learn --resume {writer.path}",
                file=sys.stderr,
            )
        else:
            writer.discard()
            print(f"morphq learn: {what} before the first pause; nothing saved", file=sys.stderr)
        return status
    except BaseException:
        if display is not None:
            display.close()
        if not (writer.path / CHECKPOINT_NAME).is_file():
            writer.discard()  # a failed start leaves no directory behind
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    if display is not None:
        display.close()
    if writer.removed and not args.quiet:
        print(
            f"morphq learn: --force: replaced the previous run's {len(writer.removed)} file(s) "
            f"in {writer.path}",
            file=sys.stderr,
        )
    _report(writer.path, args)
    return 0


def _list_configs() -> int:
    from morphq.experiment.config import shipped_configs

    configs = shipped_configs()
    width = max(map(len, configs), default=0)
    for name, description in configs.items():
        print(f"{name:<{width}}  {description}")
    return 0


def _resume(args: argparse.Namespace) -> int:
    from morphq.experiment.config import load_config
    from morphq.experiment.rundir import RunWriter, load_checkpoint

    run_dir = Path(args.resume)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"--resume: run directory {str(run_dir)!r} not found")
    if args.out is not None and Path(args.out).resolve() != run_dir.resolve():
        raise ValueError(
            f"--out {args.out!r} differs from --resume {str(run_dir)!r}: a run is resumed in place"
        )
    if args.force:
        raise ValueError("--force cannot be combined with --resume (a resume keeps the run)")
    if (run_dir / SUMMARY_NAME).is_file():
        print(f"morphq learn: {run_dir} is already complete; nothing to resume", file=sys.stderr)
        _report(run_dir, args)
        return 0
    if not (run_dir / CHECKPOINT_NAME).is_file():
        raise FileNotFoundError(
            f"--resume: {str(run_dir)!r} holds no {CHECKPOINT_NAME} (the run stopped before its "
            "first pause, or this is not a run directory); start it again with --out"
        )
    requested = None
    if args.config is not None or args.overrides:
        requested = load_config(args.config, args.overrides)
    if args.seed is not None and args.seed < 0:
        raise ValueError(f"--seed must be an integer >= 0, got {args.seed}")
    checkpoint = load_checkpoint(run_dir, config=requested, seed=args.seed)
    writer = RunWriter(run_dir, checkpoint.config, checkpoint.seed, resume=True)
    if not args.quiet:
        last = checkpoint.records[-1] if checkpoint.records else None
        where = f" at level {last.level}, episode {last.episode}" if last else ""
        print(f"morphq learn: resuming {run_dir}{where}", file=sys.stderr)
    return _execute(
        checkpoint.config,
        checkpoint.seed,
        writer,
        args,
        state=checkpoint.state,
        records=checkpoint.records,
        level_episodes=checkpoint.level_episodes,
    )


def run(args: argparse.Namespace) -> int:
    """Run ``morphq learn`` with parsed arguments; return the exit status."""
    from morphq.experiment.config import load_config
    from morphq.experiment.rundir import RunWriter, default_run_dir

    if args.list_configs:
        return _list_configs()
    if args.resume is not None:
        return _resume(args)
    seed = 0 if args.seed is None else args.seed
    if seed < 0:
        raise ValueError(f"--seed must be an integer >= 0, got {seed}")
    config = load_config(args.config, args.overrides)
    out = Path(args.out) if args.out is not None else default_run_dir(config, seed)
    writer = RunWriter(out, config, seed, force=args.force)
    return _execute(config, seed, writer, args)
