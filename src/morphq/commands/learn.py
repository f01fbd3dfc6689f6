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

from morphq.cli import interrupt_in
from morphq.commands import add_config_arguments

if TYPE_CHECKING:  # pragma: no cover - the library is imported when a command runs
    from morphq.experiment.config import ExperimentConfig
    from morphq.experiment.runwriter import RunWriter

# the names of the run directory's files (morphq.experiment.checkpoint, runsummary), repeated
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
    g.add_argument(
        "--jobs", type=int, default=1, metavar="N", help="worker processes for --goals (default 1)"
    )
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
    g.add_argument(
        "--placement",
        choices=("domain", "region"),
        default="domain",
        help="node placement of a goal set's finer levels: domain (default; nearby goals "
        "share nodes and evaluations) or region (the paper's, each goal its own nodes)",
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
    lines.extend(_exact_lines(summary))
    return "\n".join(lines)


def _exact_lines(summary: dict[str, Any]) -> list[str]:
    """The exact end-to-end figure, its failures and the refinement (summary.json keys)."""
    exact = summary.get("end_to_end_exact")
    if exact is None:
        return []
    ver = summary.get("verification") or {}
    lines = [
        f"exact end-to-end success {_fmt(exact, '.2%')} (every level-1 start weighted by its "
        f"share of D; {_fmt(summary.get('end_to_end_exact_last_level'), '.2%')} through the "
        f"last level's policy)"
    ]
    shares = {k: v for k, v in (ver.get("failure_share") or {}).items() if v}
    if shares:
        where = []
        for f in (ver.get("failures") or [])[:3]:
            vals = ", ".join(f"{v:.4g}" for v in f.get("values", []))
            where.append(
                f"level {f['level']} nodes {f['nodes']} ({summary['goal']['coefficient']} {vals}): "
                f"{f['kind']} {_fmt(f['share'], '.2%')}"
            )
        lines.append(
            "  fails: "
            + ", ".join(f"{k} {_fmt(v, '.2%')}" for k, v in shares.items())
            + ("; largest: " + "; ".join(where) if where else "")
        )
    misses = ver.get("optimum_misses") or []
    if any(misses):
        lines.append(
            "  value iteration: the optimal policy itself fails from "
            + ", ".join(f"{m} non-goal nodes of level {j}" for j, m in enumerate(misses, 1) if m)
            + " (the graph misses the goal there; refinement adds nodes, a discount per seed "
            "would not generalise)"
        )
    ref = summary.get("refinement")
    if ref:
        hist = ref.get("end_to_end_history") or []
        lines.append(
            f"  refinement: {ref['nodes_added']} nodes added in "
            f"{len({r['round'] for r in ref['rounds']})} rounds, {ref['episodes']} episodes, "
            f"exact end to end {' -> '.join(_fmt(h, '.2%') for h in hist)} "
            f"(stopped: {ref['stop_reason']})"
        )
    return lines


#: Below this exact (or, in older runs, sampled) end-to-end success a run says so.
LOW_SUCCESS = 0.98


def low_success_note(summary: dict[str, Any]) -> str | None:
    """One line when the run's end-to-end success is below 98 %, naming what fixes it."""
    value = summary.get("end_to_end_exact", summary.get("end_to_end_success"))
    if value is None or not math.isfinite(value) or value >= LOW_SUCCESS:
        return None
    refine = (summary.get("config") or {}).get("refine") or {}
    name = summary.get("name", "?")
    if refine.get("enabled"):
        fix = (
            "failure-driven refinement stopped short "
            f"({(summary.get('refinement') or {}).get('stop_reason', '?')}): raise "
            "refine.max_nodes / refine.max_rounds (--set)"
        )
    elif summary.get("state") == ["thickness", "camber"] and summary["goal"]["coefficient"] == "cl":
        fix = "--config tuned reaches it (failure-driven refinement, docs/reproduction.md)"
    else:
        fix = "--set refine.enabled=true adds nodes where the controller fails"
    return (
        f"note: the controller reaches the goal from only {value:.2%} of D "
        f"(configuration {name!r}, below {LOW_SUCCESS:.0%}); {fix}"
    )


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
    note = low_success_note(summary)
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


def _list_configs() -> int:
    from morphq.experiment.config import shipped_configs

    configs = shipped_configs()
    width = max(map(len, configs), default=0)
    for name, description in configs.items():
        print(f"{name:<{width}}  {description}")
    return 0


def _resume(args: argparse.Namespace) -> int:
    from morphq.experiment.config import load_config
    from morphq.experiment.rundir import load_checkpoint
    from morphq.experiment.runwriter import RunWriter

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
        try:
            kind = json.loads((run_dir / SUMMARY_NAME).read_text(encoding="utf-8")).get("kind")
        except (json.JSONDecodeError, AttributeError):
            kind = None
        if kind == "goal_set":
            raise ValueError(
                f"--resume: {str(run_dir)!r} holds a goal set; continue one by running the "
                "same `morphq learn --goals ... --out` again (finished goals are reused)"
            )
        print(f"morphq learn: {run_dir} is already complete; nothing to resume", file=sys.stderr)
        _report(run_dir, args)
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


def run(args: argparse.Namespace) -> int:
    """Run ``morphq learn`` with parsed arguments; return the exit status."""
    from morphq.experiment.config import load_config
    from morphq.experiment.rundir import default_run_dir
    from morphq.experiment.runwriter import RunWriter

    if args.list_configs:
        return _list_configs()
    if args.resume is not None:
        return _resume(args)
    seed = 0 if args.seed is None else args.seed
    if seed < 0:
        raise ValueError(f"--seed must be an integer >= 0, got {seed}")
    config = load_config(args.config, args.overrides)
    if args.goals is not None or config.goal.targets:
        return _learn_goals(config, seed, args)
    out = Path(args.out) if args.out is not None else default_run_dir(config, seed)
    writer = RunWriter(out, config, seed, force=args.force)
    return _execute(config, seed, writer, args)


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
    from morphq.experiment.goalset import goal_set_config, learn_goals
    from morphq.experiment.rundir import default_run_dir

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
    if args.force and out.is_dir():  # only a goal set's own files: summary and goal dirs
        import re
        import shutil

        for entry in out.iterdir():
            if entry.is_dir() and re.fullmatch(r"goal_\d{3,}", entry.name):
                shutil.rmtree(entry)
        (out / "summary.json").unlink(missing_ok=True)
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

    if args.scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise ValueError(
                "--scheduler needs Dask's distributed package: pip install 'morphq[dask]'"
            ) from None
        with Client(args.scheduler) as client:
            result = learn_goals(
                config,
                seed,
                jobs=jobs,
                executor=client.get_executor(),
                out=out.resolve(),
                on_done=on_done,
                skip_unreachable=args.skip_unreachable,
            )
    else:
        try:
            result = learn_goals(
                config,
                seed,
                jobs=jobs,
                out=out,
                on_done=on_done,
                skip_unreachable=args.skip_unreachable,
            )
        except KeyboardInterrupt:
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


def goal_set_table(summary: dict[str, Any]) -> str:
    """The table printed at the end of ``morphq learn --goals``: one row per goal, totals."""
    names = summary["requirement"]
    head = " ".join(f"{k:>8}" for k in names)
    n_levels = max(len(g["levels"]) for g in summary["goals"])
    eps = " ".join(f"{'ep l' + str(j + 1):>6}" for j in range(n_levels))
    lines = [f"{head} {eps} {'end-to-end':>10} {'new evals':>9}"]
    for g in summary["goals"]:
        vals = " ".join(f"{g['requirement'][k]:>8.4g}" for k in names)
        ep = " ".join(
            f"{g['levels'][j]['episodes'] if j < len(g['levels']) else '-':>6}"
            for j in range(n_levels)
        )
        lines.append(
            f"{vals} {ep} {_fmt(g['end_to_end_success'], '.2%'):>10} {g['aero_evaluations']:>9}"
        )
    lines.append(
        f"{summary['n_goals']} goals; end-to-end success min {_fmt(summary['end_to_end_min'], '.2%')}, "
        f"mean {_fmt(summary['end_to_end_mean'], '.2%')}, 100 % for "
        f"{summary['goals_with_full_success']} goals; final goal range "
        f"+-{summary['final_goal_range']:g}"
    )
    lines.append(
        f"aerodynamic evaluations: {summary['aero_evaluations']} for the set (shared cache), "
        f"{summary['separate_runs_aero_evaluations']} for {summary['n_goals']} separate runs "
        f"of the same nodes, {summary['region_placement_aero_evaluations']} for separate runs "
        f"with the paper's node placement; {summary['wall_time_s']:.1f} s, "
        f"{summary['jobs']} worker(s)"
    )
    return "\n".join(lines)
