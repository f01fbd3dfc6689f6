"""``morphq learn``: run the multiresolution Q-learning experiment and save its run directory.

Builds the configuration (a shipped one or a TOML file, with ``--set`` overrides), calls
:func:`morphq.airfoil.problem.run_experiment` once with a progress display and a checkpointing
observer, writes the run directory (:mod:`morphq.experiment.store.write`, schema in ``docs/results.md``) and
prints where it went. ``--resume DIR`` continues an interrupted run from its last checkpoint and
ends with the result the uninterrupted run gives.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any, TextIO

from morphq.cli import interrupt_in
from morphq.commands import add_config_arguments, add_shared_flags, flags_named

if TYPE_CHECKING:  # pragma: no cover - the library is imported when a command runs
    from morphq.airfoil.config import ExperimentConfig
    from morphq.experiment.store.write import RunWriter

# the names of the run directory's files (morphq.experiment.store.checkpoint, runsummary), repeated
# here so that `morphq --help` does not import the library; tests/cli/test_cli_startup.py
# checks that they agree
CHECKPOINT_NAME = "checkpoint.npz"
LEGACY_CHECKPOINT_NAME = "checkpoint.pkl"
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
  morphq learn --objective mymodule:ridge --lower 0 0 --upper 1 1 --target 0.5 --config tuned
  morphq learn --list-configs

The run directory holds config.toml, summary.json, history.csv, level_<j>.npz and, while the
run is unfinished, checkpoint.npz (schema: docs/results.md). Ctrl-C stops at once; at most the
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
    add_shared_flags(
        p,
        out=(
            "DIR",
            "run directory to create (default: runs/<config-name>-seed<N>); must not exist "
            "or be empty unless --force",
        ),
    )
    p.add_argument(
        "--resume",
        metavar="DIR",
        help="continue the unfinished run in DIR from its last checkpoint",
    )
    add_shared_flags(
        p,
        force="overwrite the run files of a previous run in --out (other files are kept)",
        quiet="no progress display and no results table",
    )
    p.add_argument("--json", action="store_true", help="print summary.json on stdout at the end")
    p.add_argument(
        "--list-configs", action="store_true", help="list the shipped configurations and exit"
    )
    o = p.add_argument_group(
        "your own objective instead of the airfoil (docs/extending.md)",
        "the learning tables come from --config and --set as for the airfoil",
    )
    o.add_argument(
        "--objective",
        metavar="MODULE:FUNCTION",
        default=None,
        help="a function f(points (n, N)) -> (n,) values of your own code, e.g. "
        "mymodule:ridge (imported with the current directory first on the path; the run "
        "directory records it, so --resume imports it again)",
    )
    o.add_argument("--lower", type=float, nargs="+", metavar="X", help="lower bounds of the box D")
    o.add_argument("--upper", type=float, nargs="+", metavar="X", help="upper bounds of the box D")
    o.add_argument("--target", type=float, metavar="G", help="the goal value g of the objective")
    o.add_argument(
        "--initial-range",
        type=float,
        default=None,
        metavar="R",
        help="level 1's goal range gr_1 > 0 (default: the configuration's goal.initial_range)",
    )
    o.add_argument(
        "--axes", nargs="+", metavar="NAME", help="names of the box's axes (default x0 x1 ...)"
    )
    g = p.add_argument_group("a range of requirements (one controller per goal, docs/control.md)")
    g.add_argument(
        "--goals",
        metavar="RANGE",
        default=None,
        help="learn every goal of START:STOP:STEP (stop included) or a comma list, e.g. "
        "0.3:0.9:0.01, of the goal coefficient into one run directory (config key "
        "goal.targets); for a requirement on cl and cm together give both, "
        "cl=0.4:0.6:0.1;cm=-0.1:-0.04:0.02 (every pair; goal.second_weight scales cm)",
    )
    add_shared_flags(g, jobs="worker processes for --goals (default 1)")
    g.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run --goals on a Dask cluster at ADDRESS (needs morphq[dask])",
    )
    g.add_argument(
        "--skip-unreachable",
        action="store_true",
        help="leave out the goals the box cannot reach (e.g. of a grid of cl, cm pairs) "
        "instead of refusing the set",
    )
    alpha_help = "learn the goal set at each fixed incidence (deg) of LIST, e.g. 0,2,4,6"
    g.add_argument("--alpha", metavar="LIST", default=None, help=alpha_help)
    g.add_argument(
        "--placement",
        choices=("domain", "region"),
        default=None,
        help="node placement of a goal set's finer levels: domain (default; nearby goals "
        "share nodes and evaluations) or region (the paper's, each goal its own nodes)",
    )
    p.set_defaults(func=run)


class _Terminated(KeyboardInterrupt):
    """Raised by the SIGTERM handler so that a kill ends like Ctrl-C (with the resume hint)."""


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    raise _Terminated()


def _report(run_dir: Path, args: argparse.Namespace, *, written: bool = True) -> None:
    """Print the results table (unless quiet), the summary (--json) and the output paths
    (``wrote PATH`` lines, only when this command wrote them: ``written``)."""
    from morphq.commands.learn_report import budget_note, levels_table, low_success_note
    from morphq.experiment.store.write import run_files

    summary_path = run_dir / SUMMARY_NAME
    summary = json.loads(summary_path.read_text(encoding="utf-8"))
    paths = "\n".join(f"wrote {p}" for p in run_files(run_dir)) if written else ""
    if args.json:
        sys.stdout.write(summary_path.read_text(encoding="utf-8"))
        if not args.quiet:
            print(levels_table(summary), file=sys.stderr)
            if paths:
                print(paths, file=sys.stderr)
    else:
        if not args.quiet:
            print(levels_table(summary))
        if paths:
            print(paths)
    for note in (budget_note(summary), low_success_note(summary)):
        if note is not None and not args.quiet:
            print(note, file=sys.stderr if args.json else sys.stdout)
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
    from morphq.experiment.progress import CheckpointObserver, ObserverGroup, ProgressDisplay

    checkpointer = CheckpointObserver(writer, records, level_episodes)
    display = None if args.quiet else ProgressDisplay(config)
    observers: list[Any] = [checkpointer] if display is None else [checkpointer, display]
    previous = signal.getsignal(signal.SIGTERM)
    try:
        signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread (e.g. called from a test thread): no handler
        previous = None
    completed = False  # the handler stays until the report is printed
    try:
        writer.claim()  # a second run into the same directory exits 2 here, before any work
        from morphq.airfoil.problem import run_experiment  # loads numba kernels: interruptible
        from morphq.experiment.compiling import prepare_for

        prepare_for(config, quiet=args.quiet, stream=_notes(args))
        result = run_experiment(config, seed, observer=ObserverGroup(observers), resume=state)
        writer.finish(result)
        completed = True
    except BaseException as exc:
        if display is not None:
            display.close()
        interrupt = interrupt_in(exc)  # Ctrl-C, also inside compiled code (numba loading)
        if interrupt is None:
            if not (writer.path / CHECKPOINT_NAME).is_file():
                writer.discard()  # a failed start leaves no directory behind
            writer.release()
            raise
        status = EXIT_TERMINATED if isinstance(interrupt, _Terminated) else EXIT_INTERRUPTED
        what = "terminated" if isinstance(interrupt, _Terminated) else "interrupted"
        if (writer.path / SUMMARY_NAME).is_file() and not (writer.path / CHECKPOINT_NAME).exists():
            writer.release()
            print(f"morphq learn: {what}; the run is complete in {writer.path}", file=sys.stderr)
        elif (writer.path / CHECKPOINT_NAME).is_file():
            writer.release()
            print(
                f"morphq learn: {what}; resume with: morphq learn --resume {writer.path}",
                file=sys.stderr,
            )
        else:
            writer.discard()
            print(f"morphq learn: {what} before the first pause; nothing saved", file=sys.stderr)
        return status
    finally:
        if not completed and previous is not None:
            signal.signal(signal.SIGTERM, previous)
    try:  # the run is complete: a Ctrl-C or SIGTERM now only cuts the report short
        if display is not None:
            display.close()
        if writer.removed and not args.quiet:
            print(
                f"morphq learn: --force: replaced the previous run's {len(writer.removed)} "
                f"file(s) in {writer.path}",
                file=sys.stderr,
            )
        _report(writer.path, args)
    except KeyboardInterrupt as exc:
        what = "terminated" if isinstance(exc, _Terminated) else "interrupted"
        print(f"morphq learn: {what}; the run is complete in {writer.path}", file=sys.stderr)
        return EXIT_TERMINATED if isinstance(exc, _Terminated) else EXIT_INTERRUPTED
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return 0


def _notes(args: argparse.Namespace) -> TextIO:
    """Where the run's opening lines go: stdout, beside the results (stderr keeps one line
    for an error, issue 21), or stderr with ``--json`` (stdout holds the JSON alone)."""
    return sys.stderr if args.json else sys.stdout


def _list_configs() -> int:
    from morphq.experiment.config import shipped_configs

    configs = shipped_configs()
    width = max(map(len, configs), default=0)
    for name, description in configs.items():
        print(f"{name:<{width}}  {description}")
    return 0


def _check_complete(run_dir: Path, args: argparse.Namespace) -> None:
    """Refuse a complete ``--resume DIR`` that is a goal set, whose files are damaged, or
    whose run is not the ``--config``/``--set``/``--seed`` given (one line each, exit 2)."""
    from morphq.experiment.config import config_to_dict, load_config
    from morphq.experiment.store.checkpoint import config_diff
    from morphq.experiment.store.read import read_run, read_summary

    summary = read_summary(run_dir / SUMMARY_NAME)  # not JSON: one line naming the file
    if isinstance(summary, dict) and summary.get("kind") == "goal_set":
        raise ValueError(
            f"--resume: {str(run_dir)!r} holds a goal set; continue one by running the "
            "same `morphq learn --goals ... --out` again (finished goals are reused)"
        )
    files = read_run(run_dir)  # every file of the finished run checked, a damaged one named
    if args.seed is not None and args.seed != files.summary["seed"]:
        raise ValueError(
            f"--resume: {str(run_dir)!r} holds the complete run of seed "
            f"{files.summary['seed']}, not --seed {args.seed} (left alone)"
        )
    if args.config is not None or args.overrides:
        diff = config_diff(
            config_to_dict(load_config(args.config, args.overrides)),
            config_to_dict(files.config),
            recorded_in="the run",
        )
        if diff:
            shown = "; ".join(diff[:3])
            more = f"; and {len(diff) - 3} more" if len(diff) > 3 else ""
            raise ValueError(
                f"--resume: {str(run_dir)!r} holds a complete run of another configuration "
                f"({shown}{more}; left alone)"
            )


def _resume(args: argparse.Namespace) -> int:
    from morphq._output import check_path_text, not_found
    from morphq.experiment.config import load_config
    from morphq.experiment.store.checkpoint import load_checkpoint
    from morphq.experiment.store.write import RunWriter

    run_dir = check_path_text(args.resume, "--resume")  # "" is not "."
    if not run_dir.is_dir():
        raise FileNotFoundError(f"--resume: run directory {str(run_dir)!r} {not_found(run_dir)}")
    if args.out is not None and Path(args.out).resolve() != run_dir.resolve():
        raise ValueError(
            f"--out {args.out!r} differs from --resume {str(run_dir)!r}: a run is resumed in place"
        )
    if args.force:
        raise ValueError("--force cannot be combined with --resume (a resume keeps the run)")
    if (run_dir / SUMMARY_NAME).is_file():
        _check_complete(run_dir, args)
        print(f"morphq learn: {run_dir} is already complete; nothing to resume", file=sys.stderr)
        _report(run_dir, args, written=False)
        return 0
    if not any((run_dir / name).is_file() for name in (CHECKPOINT_NAME, LEGACY_CHECKPOINT_NAME)):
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


#: The flags that describe an objective's problem (they need --objective).
_OBJECTIVE_FLAGS = ("lower", "upper", "target", "initial_range", "axes")


def _objective_config(args: argparse.Namespace) -> Any:
    """The LearnerConfig of ``--objective``: its box and goal from the flags, every learning
    table from ``--config`` (Table 3's by default), then ``--set``. The objective is imported
    here, so that a path that does not import is refused before anything is written."""
    from morphq.experiment.config import load_config, sections, with_overrides
    from morphq.learn.config import BoxConfig, GoalConfig, LearnerConfig
    from morphq.learn.objective import load_objective

    load_objective(args.objective)  # ObjectiveImportError (a ValueError): one line, exit 2
    missing = [f"--{n}" for n in ("lower", "upper", "target") if getattr(args, n) is None]
    if missing:
        raise ValueError(
            f"--objective needs {', '.join(missing)} (the box D and the goal value g), e.g. "
            "--lower 0 0 --upper 1 1 --target 0.5"
        )
    counts = {"--lower": len(args.lower), "--upper": len(args.upper)}
    if args.axes is not None:
        counts["--axes"] = len(args.axes)
    if len(set(counts.values())) > 1:
        named = " and ".join(counts).replace(" and ", ", ", len(counts) - 2)
        given = ", ".join(f"{flag} {n}" for flag, n in counts.items())
        raise ValueError(f"{named} must give one value per axis of the box each, got {given}")
    base = load_config(args.config)
    tables = {
        name: getattr(base, name)
        for name in sections(LearnerConfig)
        if name not in ("problem", "goal")
    }
    initial = base.goal.initial_range if args.initial_range is None else args.initial_range
    flags = [f"--{n.replace('_', '-')}" for n in _OBJECTIVE_FLAGS if getattr(args, n) is not None]
    with flags_named(flags):  # the box and goal are the flags' (goal.initial_range: maybe not)
        problem = BoxConfig(
            state=tuple(args.axes or ()), lower=tuple(args.lower), upper=tuple(args.upper)
        )
        goal = GoalConfig(target=args.target, initial_range=initial)
    config = LearnerConfig(
        name=args.objective.rpartition(":")[2].replace(".", "_"),
        objective=args.objective,
        problem=problem,
        goal=goal,
        **tables,
    )
    return with_overrides(config, args.overrides)


def _refuse_goal_set_flags(args: argparse.Namespace, remedy: str) -> None:
    """Refuse the goal set's flags on a single run, which would ignore them (one line)."""
    given = [
        flag
        for flag, present in (
            ("--jobs", args.jobs != 1),
            ("--scheduler", args.scheduler is not None),
            ("--skip-unreachable", args.skip_unreachable),
            ("--alpha", args.alpha is not None),
            ("--placement", args.placement is not None),
        )
        if present
    ]
    if given:
        verb = "applies" if len(given) == 1 else "apply"
        raise ValueError(f"{', '.join(given)} {verb} to a goal set only: {remedy}")


def run(args: argparse.Namespace) -> int:
    """Run ``morphq learn`` with parsed arguments; return the exit status."""
    from morphq.experiment.config import load_config

    if args.list_configs:
        return _list_configs()
    given = [f"--{n.replace('_', '-')}" for n in _OBJECTIVE_FLAGS if getattr(args, n) is not None]
    if given and not args.objective:
        verb = "describes" if len(given) == 1 else "describe"
        raise ValueError(f"{', '.join(given)} {verb} an objective's problem: give --objective too")
    if args.resume is not None:
        _refuse_goal_set_flags(args, "a --resume continues one run")
        return _resume(args)
    seed = 0 if args.seed is None else args.seed
    if seed < 0:
        raise ValueError(f"--seed must be an integer >= 0, got {seed}")
    config = _objective_config(args) if args.objective else load_config(args.config, args.overrides)
    if args.goals is None and not config.goal.targets:
        _refuse_goal_set_flags(args, "give --goals RANGE (or goal.targets in the configuration)")
    if args.goals is not None or config.goal.targets:
        from morphq.commands.learn_goals import learn_goals

        return learn_goals(config, seed, args)
    if not args.quiet:  # the first line, before numba loads (issue 21: within 1 s)
        what = args.config if args.config is not None else "paper"
        levels = config.multiresolution.levels
        print(f"learning the {what} configuration, seed {seed}, {levels} levels", file=_notes(args))
    from morphq._output import check_out_path
    from morphq.experiment.store.write import RunWriter, default_run_dir

    out = check_out_path(args.out) if args.out is not None else default_run_dir(config, seed)
    writer = RunWriter(out, config, seed, force=args.force)
    return _execute(config, seed, writer, args)
