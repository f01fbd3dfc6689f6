"""``morphq tune``: Optuna search of the nodes per level for the cheapest converging run."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Any

from morphq.commands import add_config_arguments

EXIT_NO_FEASIBLE = 1
EXIT_INTERRUPTED = 130


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``tune`` subcommand."""
    p = sub.add_parser(
        "tune",
        help="tune the nodes per level with Optuna (needs morphq[tune])",
        description=(
            "Search grid.nodes with Optuna's TPE sampler: each trial runs the configuration "
            "once per seed and costs the median over seeds of total episodes + aerodynamic "
            "evaluations (--objective); a trial is feasible when every level of every seed "
            "converged and every seed's end-to-end success is >= --min-success. Writes "
            "--out/tuning.json (every trial) and --out/best.toml (the best configuration, "
            "loadable with --config). See docs/tuning.md."
        ),
    )
    add_config_arguments(p)
    p.add_argument("--seeds", default="0-4", help="seeds every trial runs (default: 0-4)")
    p.add_argument(
        "--trials",
        type=int,
        default=30,
        help="complete trials the study should hold; a resumed study runs only the missing "
        "ones (default: 30)",
    )
    p.add_argument(
        "--bounds",
        default=None,
        metavar="LO:HI,...",
        help="node bounds per level, e.g. 50:400,100:800,200:3000 "
        "(default: a quarter to twice each level's configured nodes)",
    )
    p.add_argument(
        "--knob",
        dest="knobs",
        action="append",
        default=[],
        metavar="KEY=LO:HI",
        help="also search a scalar numeric setting, e.g. learning.discount=0.9:0.99 "
        "(uniform; integers for an integer setting; repeatable)",
    )
    p.add_argument(
        "--objective",
        default="episodes+evaluations",
        help="episodes+evaluations (default), episodes, evaluations, or weights like "
        "total_episodes=1,aero_evaluations=2",
    )
    p.add_argument(
        "--min-success",
        type=float,
        default=0.98,
        help="least end-to-end success of every seed (default: 0.98)",
    )
    p.add_argument("--jobs", type=int, default=1, help="worker processes per trial (default: 1)")
    p.add_argument("--sampler-seed", type=int, default=0, help="TPE sampler seed (default: 0)")
    p.add_argument(
        "--startup-trials",
        type=int,
        default=10,
        help="random trials before TPE models the results (default: 10)",
    )
    p.add_argument(
        "--storage",
        default=None,
        metavar="URL",
        help="Optuna storage, e.g. sqlite:///tune.db, to interrupt and resume the study "
        "(default: in memory)",
    )
    p.add_argument("--study-name", default=None, help="study name (default: morphq-tune-<name>)")
    p.add_argument("--out", default=None, help="output directory (default: runs/tune-<name>)")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


def parse_objective(text: str) -> str | dict[str, float]:
    """``"episodes"`` stays a name; ``"total_episodes=1,aero_evaluations=2"`` becomes weights."""
    if "=" not in text:
        return text
    weights: dict[str, float] = {}
    for item in text.split(","):
        key, _, raw = item.partition("=")
        try:
            weights[key.strip()] = float(raw)
        except ValueError:
            raise ValueError(
                f"--objective weights must be figure=number separated by commas, got {text!r}"
            ) from None
    return weights


def parse_knobs(items: list[str]) -> dict[str, tuple[float, float]]:
    """``["learning.discount=0.9:0.99"]`` -> ``{"learning.discount": (0.9, 0.99)}``.

    Bounds written as integers (``learning.max_steps=100:300``) stay integers.
    """
    knobs: dict[str, tuple[float, float]] = {}
    for item in items:
        key, _, rng = item.partition("=")
        lo_s, sep, hi_s = rng.partition(":")
        try:
            if not key.strip() or not sep:
                raise ValueError
            pair = tuple(
                int(v) if v.strip().lstrip("-").isdigit() else float(v) for v in (lo_s, hi_s)
            )
        except ValueError:
            raise ValueError(
                f"--knob takes section.key=lo:hi (e.g. learning.discount=0.9:0.99), got {item!r}"
            ) from None
        knobs[key.strip()] = (pair[0], pair[1])
    return knobs


def default_bounds(nodes: tuple[int, ...]) -> tuple[tuple[int, int], ...]:
    """A quarter to twice each level's nodes (at least 2)."""
    return tuple((max(2, math.ceil(n / 4)), max(2, 2 * n)) for n in nodes)


def run(args: argparse.Namespace) -> int:
    """Run the tuning study described by ``args``."""

    from morphq.experiment.config import load_config
    from morphq.experiment.study import parse_seeds

    try:
        from morphq.experiment import tuning
        from morphq.experiment.tuning import TrialRecord, TuningResult

        tuning.require_optuna()
    except ImportError as exc:
        raise ValueError(str(exc)) from None

    config = load_config(args.config, args.overrides)
    seeds = parse_seeds(args.seeds)
    from morphq._validate import check_int

    trials = check_int("--trials", args.trials, 1, 1_000_000)
    jobs = check_int("--jobs", args.jobs, 1, 256)
    if args.bounds is None:
        bounds = default_bounds(config.grid.nodes)
    else:
        bounds = tuning.parse_bounds(args.bounds)
        if len(bounds) != config.multiresolution.levels:
            raise ValueError(
                f"--bounds must give one lo:hi per level: the configuration has "
                f"{config.multiresolution.levels} levels, got {len(bounds)} ({args.bounds!r})"
            )
    out = Path(args.out) if args.out else Path("runs") / f"tune-{config.name}"
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out must be a directory, got the file {out}")

    finished = 0

    def on_trial(rec: TrialRecord, res: TuningResult) -> None:
        nonlocal finished
        finished = len(res.trials)
        if args.quiet:
            return
        if rec.feasible:
            why = "feasible"
        else:
            reasons = []
            if rec.success_shortfall > 0:
                worst = args.min_success - rec.success_shortfall
                reasons.append(
                    f"worst end-to-end {100 * worst:.1f} % < {100 * args.min_success:g} %"
                )
            if rec.unconverged_fraction > 0:
                reasons.append(f"{100 * rec.unconverged_fraction:.0f} % of levels not converged")
            why = "infeasible: " + ", ".join(reasons)
        best = (
            "none feasible"
            if res.best_number is None
            else (f"best {res.best_cost:g} (trial {res.best_number})")
        )
        knobs = "".join(f", {k} {v:.6g}" for k, v in rec.knobs)
        print(
            f"[{len(res.trials)}/{trials}] trial {rec.number}: nodes {list(rec.nodes)}{knobs}, "
            f"cost {rec.cost:g} (episodes {rec.episodes:g}, evaluations {rec.evaluations:g}), "
            f"{why}; {best}",
            file=sys.stderr,
            flush=True,
        )

    study_name = args.study_name or f"morphq-tune-{config.name}"
    try:
        result = _tune(tuning, config, args, seeds, trials, bounds, jobs, on_trial)
    except KeyboardInterrupt:
        if args.storage is None:
            hint = (
                "the study was kept in memory, so it cannot be resumed: pass "
                "--storage sqlite:///tune.db to make it resumable"
            )
        else:
            hint = (
                f"resume with the same command: study {study_name!r} in {args.storage} keeps "
                f"its finished trials and runs only the missing ones"
            )
        print(
            f"morphq tune: interrupted after {finished} of {trials} trials; {hint}",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    out.mkdir(parents=True, exist_ok=True)
    # best.toml is named after the study, so that `morphq learn --config best.toml` writes
    # runs/<study>-seed<N>, not over the runs of the configuration that was tuned
    best_config = (
        None
        if result.best_config is None
        else dataclasses.replace(result.best_config, name=study_name)
    )
    return _write(out, result, best_config)


def _tune(
    tuning: Any,
    config: Any,
    args: argparse.Namespace,
    seeds: Any,
    trials: int,
    bounds: Any,
    jobs: int,
    on_trial: Any,
) -> Any:
    return tuning.tune_nodes(
        config,
        seeds=seeds,
        trials=trials,
        bounds=bounds,
        knobs=parse_knobs(args.knobs),
        objective=parse_objective(args.objective),
        min_success=args.min_success,
        jobs=jobs,
        sampler_seed=args.sampler_seed,
        storage=args.storage,
        study_name=args.study_name,
        startup_trials=args.startup_trials,
        on_trial=on_trial,
    )


def _write(out: Path, result: Any, best_config: Any) -> int:
    """Write tuning.json and best.toml (``best_config``), print the table; the exit status."""
    import tomli_w

    from morphq.experiment import tuning
    from morphq.experiment.config import config_to_dict
    from morphq.experiment.rundir import atomic_write, json_safe

    doc: dict[str, Any] = result.as_dict()
    doc["best_config"] = None if best_config is None else config_to_dict(best_config)
    with atomic_write(out / "tuning.json") as fh:
        fh.write(json.dumps(json_safe(doc), indent=2).encode("utf-8") + b"\n")
    print(tuning.format_trials(result))
    if best_config is None:
        print(
            f"\nno feasible trial among {len(result.trials)}; wrote {out / 'tuning.json'} "
            f"(no best.toml)"
        )
        return EXIT_NO_FEASIBLE
    header = (
        f"# morphq tune: best of {len(result.trials)} trials (trial {result.best_number}), "
        f"nodes {list(result.best_nodes or ())}"
        + "".join(f", {k} = {v!r}" for k, v in (result.best_knobs or {}).items())
        + f", median cost {result.best_cost:g} over seeds "
        f"{list(result.seeds)}.\n"
    )
    with atomic_write(out / "best.toml") as fh:
        fh.write((header + tomli_w.dumps(config_to_dict(best_config))).encode("utf-8"))
    print(
        f"\nbest: trial {result.best_number}, nodes {list(result.best_nodes or ())}"
        + "".join(f", {k} {v:.6g}" for k, v in (result.best_knobs or {}).items())
        + f", cost {result.best_cost:g}\nwrote {out / 'tuning.json'} and {out / 'best.toml'} "
        f"(morphq learn --config {out / 'best.toml'})"
    )
    return 0
