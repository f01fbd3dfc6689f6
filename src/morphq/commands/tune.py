"""``morphq tune``: Optuna search of the nodes per level for the cheapest converging run."""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path
from typing import Any

from morphq.commands import add_config_arguments, add_shared_flags

EXIT_NO_FEASIBLE = 1


def register(subparsers: Any) -> None:
    """Add the ``tune`` subcommand."""
    p = subparsers.add_parser(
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
    add_shared_flags(p, jobs="worker processes per trial (default: 1)")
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
    add_shared_flags(
        p,
        out=("DIR", "output directory (default: runs/tune-<name>)"),
        quiet="no progress lines on stderr",
        force="replace the tuning.json and best.toml of another tuning in --out (the same "
        "study, with the same --study-name and --storage, replaces them without it)",
    )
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


#: First bytes of every SQLite 3 database file.
_SQLITE_MAGIC = b"SQLite format 3\x00"


def check_storage(url: str) -> str:
    """Check an Optuna storage URL before any work: one line saying what is wrong, else ``url``.

    Parses it as an SQLAlchemy URL, loads its dialect and database driver, and for SQLite
    checks that an existing file is an SQLite database, else that the file can be created
    (:func:`morphq._output.check_output`).

    Raises
    ------
    ValueError
        For a malformed URL, an unknown dialect, a missing driver, a path that is not a
        regular file or whose directory cannot take a new file, or a file that is not an SQLite
        database.
    """
    try:
        from sqlalchemy.engine import make_url
        from sqlalchemy.exc import ArgumentError, NoSuchModuleError
    except ImportError:  # pragma: no cover - optuna depends on SQLAlchemy
        return url
    try:
        parsed = make_url(url)
    except (ArgumentError, ValueError, TypeError):
        raise ValueError(
            f"--storage {url!r} is not a database URL; use e.g. sqlite:///tune.db or "
            "postgresql://user@host/db"
        ) from None
    backend = parsed.get_backend_name()
    try:
        dialect = parsed.get_dialect()
    except NoSuchModuleError:
        raise ValueError(
            f"--storage: unknown database dialect {backend!r} in {url!r} (known: sqlite, "
            "postgresql, mysql, ...)"
        ) from None
    try:
        dialect.import_dbapi()
    except ImportError as exc:
        name = getattr(exc, "name", None) or str(exc)
        raise ValueError(
            f"--storage: the {backend} driver {name!r} is not installed (pip install it, or use "
            "sqlite:///FILE)"
        ) from None
    if backend == "sqlite" and not _in_memory(url):
        from morphq._output import check_output, check_path_text

        db = check_path_text(str(parsed.database), "--storage")  # a name over 255 bytes
        if db.is_file():  # (also through a link: SQLite writes it in place, replacing nothing)
            try:
                with db.open("rb") as fh:
                    head = fh.read(len(_SQLITE_MAGIC))
            except OSError as exc:
                raise ValueError(f"--storage: cannot read {str(db)!r}: {exc.strerror}") from None
            if head and head != _SQLITE_MAGIC:
                raise ValueError(f"--storage: {str(db)!r} is not an SQLite database")
        else:  # a device, FIFO or directory refused; a new file's directory must take it
            check_output(db, "--storage")
    return url


def _in_memory(url: str) -> bool:
    """An SQLite storage that keeps nothing (``sqlite://``, ``sqlite:///:memory:``); a URL
    already checked by :func:`check_storage`."""
    from sqlalchemy.engine import make_url

    parsed = make_url(url)
    return parsed.get_backend_name() == "sqlite" and parsed.database in (None, "", ":memory:")


def default_bounds(nodes: tuple[int, ...]) -> tuple[tuple[int, int], ...]:
    """A quarter to twice each level's nodes (at least 2)."""
    return tuple((max(2, math.ceil(n / 4)), max(2, 2 * n)) for n in nodes)


def run(args: argparse.Namespace) -> int:
    """Run the tuning study described by ``args``."""
    import tomli_w

    from morphq._output import check_out_path
    from morphq._validate import check_int
    from morphq.experiment.config import config_to_dict, load_config
    from morphq.experiment.pool import Terminated, sigterm_raises
    from morphq.experiment.store.layout import json_safe
    from morphq.experiment.studies.study import parse_seeds

    try:
        from morphq.experiment.studies import tuning
        from morphq.experiment.studies.trials import (
            TrialRecord,
            TuningResult,
            check_knobs,
            objective_weights,
        )

        tuning.require_optuna()
    except ImportError as exc:
        raise ValueError(str(exc)) from None

    config = load_config(args.config, args.overrides)
    from morphq.commands import refuse_goal_targets

    refuse_goal_targets(config, "tune")
    seeds = parse_seeds(args.seeds, "--seeds")
    trials = check_int("--trials", args.trials, 1, 1_000_000)
    jobs = check_int("--jobs", args.jobs, 1, 256)
    bounds = _bounds(tuning, args.bounds, config)
    default = Path("runs") / f"tune-{config.name}"
    out = check_out_path(default if args.out is None else args.out)  # now, not after the trials
    storage = None if args.storage is None else check_storage(args.storage)
    name = args.study_name if args.study_name is not None else f"morphq-tune-{config.name}"
    check_tuning_out(out, name, storage, args.force)
    # checked before the kernels compile, so that a bad one is one line and nothing else
    searched: dict[str, Any] = {
        "knobs": parse_knobs(args.knobs),
        "objective": parse_objective(args.objective),
    }
    check_knobs(config, searched["knobs"])
    objective_weights(searched["objective"])

    def on_trial(rec: TrialRecord, res: TuningResult) -> None:
        if not args.quiet:
            print(_trial_line(rec, res, trials, args.min_success), file=sys.stderr, flush=True)

    try:
        with sigterm_raises():
            from morphq.experiment.compiling import prepare_for

            # once, here, not in every worker at once; for any size: the trials choose the nodes
            prepare_for(config, quiet=args.quiet, any_size=True)
            result = _tune(
                tuning, config, seeds, trials, bounds, jobs, storage, on_trial, args, searched
            )
    except KeyboardInterrupt as exc:
        what = "terminated" if isinstance(exc, Terminated) else "interrupted"
        hint = (
            f"; resume with the same command (the trials are in {storage})"
            if storage is not None
            else " (an in-memory study is lost: use --storage to resume one)"
        )
        print(f"morphq tune: {what}{hint}", file=sys.stderr)
        return 143 if isinstance(exc, Terminated) else 130
    if result.best_config is not None:
        # best.toml is named after the study, so that `morphq learn --config best.toml` writes
        # runs/<study>-seed<N>, not over the runs of the configuration that was tuned
        name = args.study_name or f"morphq-tune-{config.name}"
        result = dataclasses.replace(
            result, best_config=dataclasses.replace(result.best_config, name=name)
        )
    return _write(result, out, tomli_w, config_to_dict, json_safe, storage)


def check_tuning_out(out: Path, name: str, storage: str | None, force: bool) -> None:
    """Refuse an ``--out`` that holds another command's directory (a run, goal set or study:
    its summary.json, study.json or checkpoint), or the tuning.json of another tuning (another
    study name or storage) unless ``force``: its trials and best would be replaced. The same
    study (rerun, or resumed from ``storage``) writes over its own files.

    Raises
    ------
    ValueError
        One line naming what ``out`` holds and what to do.
    """
    from morphq._output import directory_records

    for marker in directory_records(out):
        if marker in ("summary.json", "study.json", "checkpoint.npz"):
            raise ValueError(
                f"--out {str(out)!r} holds a run, goal set or study of another morphq command "
                f"(its {marker}); a tuning writes tuning.json and best.toml: choose another --out"
            )
    previous = out / "tuning.json"
    if force or not previous.is_file():
        return
    try:
        doc = json.loads(previous.read_text(encoding="utf-8"))
        before = (doc["study_name"], doc["storage"])
    except (OSError, ValueError, TypeError, KeyError):
        before = None
    if before != (name, storage):
        what = "unreadable" if before is None else f"of study {before[0]!r}, storage {before[1]}"
        raise ValueError(
            f"--out {str(out)!r} holds the tuning.json of another tuning ({what}); choose "
            f"another --out, or pass --force to replace it (this one: study {name!r}, "
            f"storage {storage})"
        )


def _bounds(tuning: Any, text: str | None, config: Any) -> tuple[tuple[int, int], ...]:
    """The node-count bounds per level: ``--bounds`` (one lo:hi per level) or the defaults."""
    if text is None:
        return default_bounds(config.grid.nodes)
    from morphq.experiment.studies.trials import parse_bounds

    bounds = parse_bounds(text)
    if len(bounds) != config.multiresolution.levels:
        raise ValueError(
            f"--bounds must give one lo:hi per level: the configuration has "
            f"{config.multiresolution.levels} levels, got {len(bounds)} ({text!r})"
        )
    return tuple(bounds)


def _trial_line(rec: Any, res: Any, trials: int, min_success: float) -> str:
    """The progress line of one trial: its nodes, knobs and cost, why (in)feasible, the best."""
    if rec.feasible:
        why = "feasible"
    else:
        reasons = []
        if rec.success_shortfall > 0:
            worst = min_success - rec.success_shortfall
            reasons.append(f"worst end-to-end {100 * worst:.1f} % < {100 * min_success:g} %")
        if rec.unconverged_fraction > 0:
            reasons.append(f"{100 * rec.unconverged_fraction:.0f} % of levels not converged")
        why = "infeasible: " + ", ".join(reasons)
    best = (
        "none feasible"
        if res.best_number is None
        else (f"best {res.best_cost:g} (trial {res.best_number})")
    )
    knobs = "".join(f", {k} {v:.6g}" for k, v in rec.knobs)
    return (
        f"[{len(res.trials)}/{trials}] trial {rec.number}: nodes {list(rec.nodes)}{knobs}, "
        f"cost {rec.cost:g} (episodes {rec.episodes:g}, evaluations {rec.evaluations:g}), "
        f"{why}; {best}"
    )


def _tune(
    tuning: Any,
    config: Any,
    seeds: Any,
    trials: int,
    bounds: Any,
    jobs: int,
    storage: str | None,
    on_trial: Any,
    args: argparse.Namespace,
    searched: dict[str, Any],
) -> Any:
    from sqlalchemy.exc import SQLAlchemyError  # an Optuna dependency

    try:
        return tuning.tune_nodes(
            config,
            seeds=seeds,
            trials=trials,
            bounds=bounds,
            knobs=searched["knobs"],
            objective=searched["objective"],
            min_success=args.min_success,
            jobs=jobs,
            sampler_seed=args.sampler_seed,
            storage=storage,
            study_name=args.study_name,
            startup_trials=args.startup_trials,
            on_trial=on_trial,
        )
    except SQLAlchemyError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ValueError(f"--storage {storage!r}: the database failed: {first}") from None


def _write(
    result: Any,
    out: Path,
    tomli_w: Any,
    config_to_dict: Any,
    json_safe: Any,
    storage: str | None = None,
) -> int:
    """The trials table and the best on stdout, then ``tuning.json`` and (a feasible trial)
    ``best.toml`` into ``out``, both or neither (:func:`morphq._output.write_files`).

    The results are printed before the write, so that a write that fails at the end (a full
    disk) loses none of them: it is one line naming the file and the errno, and where the
    trials are kept (``storage``), exit 2.
    """
    import errno

    from morphq._output import write_files
    from morphq.experiment.studies.trials import format_trials

    doc: dict[str, Any] = result.as_dict()
    doc["best_config"] = None if result.best_config is None else config_to_dict(result.best_config)
    texts = {"tuning.json": json.dumps(json_safe(doc), indent=2) + "\n"}
    print(format_trials(result))
    if result.best_config is None:
        print(f"\nno feasible trial among {len(result.trials)}", flush=True)
    else:
        header = (
            f"# morphq tune: best of {len(result.trials)} trials (trial {result.best_number}), "
            f"nodes {list(result.best_nodes or ())}"
            + "".join(f", {k} = {v!r}" for k, v in (result.best_knobs or {}).items())
            + f", median cost {result.best_cost:g} over seeds "
            f"{list(result.seeds)}.\n"
        )
        texts["best.toml"] = header + tomli_w.dumps(config_to_dict(result.best_config))
        print(
            f"\nbest: trial {result.best_number}, nodes {list(result.best_nodes or ())}"
            + "".join(f", {k} {v:.6g}" for k, v in (result.best_knobs or {}).items())
            + f", cost {result.best_cost:g}",
            flush=True,
        )
    try:
        write_files(out, texts, "--out")
    except OSError as exc:
        code = errno.errorcode.get(exc.errno or 0, str(exc.errno))
        kept = (
            f"the trials are kept in {storage}: rerun the same command (same --storage) to "
            "read them back and write them, without running them again"
            if storage is not None and not _in_memory(storage)
            else "the table above is the trials' only copy (--storage keeps them)"
        )
        raise ValueError(f"{exc.strerror} [{code}]; {kept}") from None
    if result.best_config is None:
        stale = out / "best.toml"  # an earlier tuning's best: not this tuning.json's
        if stale.is_file():
            stale.unlink()
            print(f"wrote {out / 'tuning.json'} (no best.toml: removed the earlier one)")
        else:
            print(f"wrote {out / 'tuning.json'} (no best.toml)")
        return EXIT_NO_FEASIBLE
    print(
        f"wrote {out / 'tuning.json'} and {out / 'best.toml'} "
        f"(morphq learn --config {out / 'best.toml'})"
    )
    return 0
