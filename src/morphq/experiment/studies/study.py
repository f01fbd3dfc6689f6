"""Studies: one configuration over many seeds (and many configurations), in parallel.

A study is a list of independent runs ``(config, seed)``. Each run is
:func:`run_one`, a pure, picklable top-level function of its arguments, so the same study runs
in this process, in a local process pool (:func:`run_study` with ``jobs > 1``), or on a Dask
cluster (``client.map(run_one, configs, seeds)``; see docs/studies.md). Every run writes its
own run directory ``<out>/seed<N>`` with :func:`morphq.experiment.store.write.write_run`; a run whose directory
already holds a complete ``summary.json`` for the same configuration and seed is read back, not
run again, so an interrupted study resumes where it stopped.

:func:`aggregate` reduces the runs' summaries to the median and spread (min, max, quartiles)
of every figure the reproduction reports: episodes per level, the episode at which each level
first reached the success threshold, final success per level, nodes, state-action pairs,
aerodynamic evaluations, final goal range and end-to-end success.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import json
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from morphq._output import atomic_write, csv_text, directory_records, write_text
from morphq._validate import check_distinct
from morphq.airfoil.config import ExperimentConfig
from morphq.airfoil.problem import run_experiment
from morphq.experiment.config import config_to_dict
from morphq.experiment.pool import process_pool
from morphq.experiment.store.checkpoint import config_diff
from morphq.experiment.store.layout import SUMMARY_NAME, json_safe, summary_dict
from morphq.experiment.store.lock import claim
from morphq.experiment.store.read import reusable_summary
from morphq.experiment.store.write import interrupted_write, run_files, write_config, write_run
from morphq.experiment.studies.study_report import LEVEL_FIGURES, RUN_FIGURES, aggregate, table_cell

__all__ = [
    "MAX_SEEDS",
    "RunDirectoryError",
    "StudyResult",
    "check_study_dir",
    "parse_seeds",
    "record_study_config",
    "run_one",
    "run_study",
]

#: Most seeds one study or tuning run accepts (a larger list is refused before it is built).
MAX_SEEDS = 100_000


def parse_seeds(text: str, option: str = "seeds") -> tuple[int, ...]:
    """Parse a seed list such as ``"0-9"``, ``"1,5,7"`` or ``"0-4,10"``; ``option`` names it
    in the messages (the command line's ``"--seeds"``).

    Raises
    ------
    ValueError
        If an item is not a non-negative integer or an ``a-b`` range with a <= b, or the list
        holds more than :data:`MAX_SEEDS` seeds (checked before the list is built).
    """
    seeds: list[int] = []
    shown = repr(text if len(text) <= 60 else text[:57] + "...")
    if len(text) > 1_000_000:
        raise ValueError(f"the seed list is {len(text)} characters long; at most 1000000")
    for item in text.split(","):
        part = item.strip()
        lo, dash, hi = part.partition("-")
        try:
            if dash:
                a, b = int(lo), int(hi)
                if a < 0 or b < a:
                    raise ValueError
                if len(seeds) + (b - a + 1) > MAX_SEEDS:
                    raise OverflowError
            else:
                a = int(part)
                if a < 0:
                    raise ValueError
                if len(seeds) + 1 > MAX_SEEDS:
                    raise OverflowError
                seeds.append(a)
                continue
            seeds.extend(range(a, b + 1))
        except OverflowError:
            raise ValueError(
                f"{option} {shown} make more than {MAX_SEEDS} runs; a study takes at most "
                f"{MAX_SEEDS} seeds"
            ) from None
        except ValueError:
            raise ValueError(
                f"{option} must be integers >= 0 or ranges like 0-9, separated by commas, "
                f"got {shown}"
            ) from None
    return check_distinct(seeds, f"{option} must not repeat, got {shown}")


def run_one(
    config: ExperimentConfig, seed: int, out: str | None = None, force: bool = False
) -> dict[str, Any]:
    """Run one experiment and return its summary (the content of summary.json).

    Pure apart from writing ``<out>/seed<N>`` when ``out`` is given; picklable, so it can be
    mapped over a process pool or a Dask cluster. If that directory already holds a complete
    run of the same configuration and seed, its summary is returned without running again.
    A run that stops with a ValueError (a goal no level-1 node of this seed's node set reaches,
    a model that gives no finite value at a node) returns ``{"seed", "failed": message,
    "levels": []}`` instead, and writes nothing.

    The directory is locked while the run writes it (:func:`morphq.runlock.claim`). One that
    holds another run (another configuration or seed) is refused with a
    :class:`RunDirectoryError` unless ``force``, never overwritten silently.
    """
    run_dir = None if out is None else Path(out) / f"seed{seed}"
    if run_dir is None:
        try:
            return summary_dict(run_experiment(config, seed))
        except ValueError as exc:
            return {"seed": seed, "failed": str(exc), "levels": []}
    with claim(run_dir, f"seed {seed}") as lock:
        done = reusable_summary(run_dir, config, seed)
        if done is not None:
            return done
        # a worker killed while writing leaves run files without summary.json: redone
        replace = force or interrupted_write(run_dir)
        if run_files(run_dir) and not replace:
            raise RunDirectoryError(
                f"{str(run_dir)!r} holds a run of another configuration or seed"
            )
        try:
            result = run_experiment(config, seed)
        except ValueError as exc:
            # a failure of this seed's run (e.g. its node set has no level-1 pseudogoal):
            # recorded, so one seed does not end the study; run_study raises if every seed fails
            if lock.created:
                lock.release()
                with contextlib.suppress(OSError):
                    run_dir.rmdir()
            return {"seed": seed, "failed": str(exc), "levels": []}
        if replace:
            for stale in run_files(run_dir):
                stale.unlink()
        write_run(run_dir, result)
    return summary_dict(result)


class RunDirectoryError(ValueError):
    """A study's directory, or one of its run directories, holds another study or run: refused,
    not overwritten (``force=True`` replaces it; the command line words the remedy)."""


#: File of a study directory recording the configuration its runs use.
STUDY_CONFIG = "config.toml"


def check_study_dir(out: str | Path, config: ExperimentConfig, *, force: bool = False) -> None:
    """Refuse a study directory that holds a study of another configuration (unless ``force``).

    The configuration is recorded in ``<out>/config.toml`` (by :func:`record_study_config`);
    for a directory without one, ``<out>/study.json`` of an earlier study is read.

    Raises
    ------
    RunDirectoryError
        Naming the differing keys, if the recorded configuration differs (or is not valid) and
        not ``force``.
    ValueError
        If ``out`` holds a run or a goal set of ``morphq learn`` (its ``summary.json``), with
        or without ``force``: a study never writes into another command's directory.
    """
    from morphq.experiment.config import config_from_dict, load_config

    p = Path(out)
    if SUMMARY_NAME in directory_records(p):
        raise ValueError(
            f"--out {str(p)!r} holds a run or goal set of morphq learn (its {SUMMARY_NAME}), not a study; "
            "a study writes study.json and seed<N>/ run directories: choose another --out"
        )
    recorded: dict[str, Any] | None = None
    if (p / STUDY_CONFIG).is_file():
        try:
            recorded = config_to_dict(load_config(str(p / STUDY_CONFIG)))
        except (ValueError, TypeError, OSError) as exc:
            if not force:
                raise RunDirectoryError(
                    f"{str(p / STUDY_CONFIG)!r} (the study's recorded configuration) is not a "
                    f"valid configuration ({exc})"
                ) from None
    elif (p / "study.json").is_file():
        try:
            doc = json.loads((p / "study.json").read_text(encoding="utf-8"))
            recorded = config_to_dict(config_from_dict(doc["config"]))
        except (ValueError, TypeError, KeyError, OSError, RecursionError):
            recorded = None
    if recorded is None or force:
        return
    diff = config_diff(config_to_dict(config), recorded, recorded_in="the study")
    if diff:
        shown = "; ".join(diff[:3])
        shown += f"; and {len(diff) - 3} more" if len(diff) > 3 else ""
        raise RunDirectoryError(
            f"study directory {str(p)!r} holds a study of another configuration ({shown})"
        )


def record_study_config(out: str | Path, config: ExperimentConfig) -> None:
    """Write the study's configuration to ``<out>/config.toml`` (atomically)."""
    Path(out).mkdir(parents=True, exist_ok=True)
    write_config(out, config)


@dataclass(frozen=True)
class StudyResult:
    """The summaries of a study's runs, in seed order, and their aggregate."""

    config: ExperimentConfig
    seeds: tuple[int, ...]
    summaries: tuple[dict[str, Any], ...]
    aggregate: dict[str, Any]


def run_study(
    config: ExperimentConfig,
    seeds: Sequence[int],
    *,
    jobs: int = 1,
    out: str | Path | None = None,
    on_done: Callable[[int, dict[str, Any]], None] | None = None,
    executor: cf.Executor | None = None,
    force: bool = False,
    on_reused: Callable[[int], None] | None = None,
) -> StudyResult:
    """Run ``config`` once per seed, ``jobs`` runs at a time, and aggregate the summaries.

    Parameters
    ----------
    config : ExperimentConfig
        The configuration every run uses.
    seeds : sequence of int
        One run per seed.
    jobs : int
        Worker processes (1 runs in this process).
    out : path, optional
        Study directory; each run goes to ``<out>/seed<N>`` and the aggregate to
        ``<out>/study.json`` and ``<out>/study.csv``.
    on_done : callable, optional
        Called as ``on_done(seed, summary)`` when each run finishes (for progress display).
    executor : concurrent.futures.Executor, optional
        Where to run; overrides ``jobs``. A Dask cluster's executor
        (``distributed.Client(address).get_executor()``) runs the study on the cluster; the run
        directories are then written by the workers, so ``out`` must be on storage they share.
    force : bool
        Replace run directories of ``out`` that hold another configuration's run (else such a
        directory ends the study with a ValueError naming it).
    on_reused : callable, optional
        Called as ``on_reused(seed)`` just before ``on_done`` for a seed whose complete run
        directory under ``out`` was read back here instead of being sent to a pool or cluster
        (for marking progress lines).

    Notes
    -----
    With ``jobs > 1`` the workers die with this process (killed, terminated or interrupted)
    and are killed when the study stops on an error (:func:`morphq.experiment.pool.process_pool`).
    On a Dask cluster a worker lost mid-run (killed, out of memory) is survived: Dask runs its
    tasks again elsewhere, and since a run is a pure function of (config, seed), the study's
    result is the serial one (tested by killing a worker process of a LocalCluster).
    """
    out_s = None if out is None else str(out)
    results: dict[int, dict[str, Any]] = {}
    to_run: Sequence[int] = seeds
    if out is not None:  # finished runs are read back here, not shipped to a pool or a cluster
        to_run = []
        for seed in seeds:
            kept = reusable_summary(Path(out) / f"seed{seed}", config, seed)
            if kept is None:
                to_run.append(seed)
                continue
            results[seed] = kept
            if on_reused is not None:
                on_reused(seed)
            if on_done is not None:
                on_done(seed, kept)
    with contextlib.ExitStack() as stack:
        if executor is None and jobs > 1:
            executor = stack.enter_context(process_pool(jobs))  # workers die with us
        futures: dict[cf.Future[dict[str, Any]], int] = {}
        done: Iterator[tuple[int, dict[str, Any]]]
        if executor is None:  # in this process, in seed order
            done = ((s, run_one(config, s, out_s, force)) for s in to_run)
        else:
            futures = {executor.submit(run_one, config, s, out_s, force): s for s in to_run}
            done = ((futures[f], f.result()) for f in cf.as_completed(futures))
        try:
            for seed, summary in done:
                results[seed] = summary
                if on_done is not None:
                    on_done(seed, summary)
        except BaseException:
            for fut in futures:  # a Dask cluster's pending runs (a local pool is killed)
                fut.cancel()
            raise
    summaries = tuple(results[s] for s in seeds)
    if summaries and all("failed" in s for s in summaries):
        raise ValueError(
            f"every run of the study failed; seed {seeds[0]}: {summaries[0]['failed']}"
        )
    study = StudyResult(config, tuple(seeds), summaries, aggregate(summaries))
    if out is not None:
        _write_study(Path(out), study)
    return study


def _write_study(out: Path, study: StudyResult) -> None:
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "config": config_to_dict(study.config),
        "seeds": list(study.seeds),
        "aggregate": study.aggregate,
    }
    with atomic_write(out / "study.json") as fh:
        fh.write(json.dumps(json_safe(doc), indent=2).encode("utf-8") + b"\n")
    n_levels = len(study.aggregate["levels"])
    header = ["seed", *RUN_FIGURES]
    for j in range(1, n_levels + 1):
        header += [f"l{j}_{key}" for key in (*LEVEL_FIGURES, "stop_reason")]
    header.append("failed")  # the error of a run that failed, else empty
    rows: list[list[str]] = [header]
    for s in study.summaries:
        row = [str(s.get("seed"))] + [table_cell(s.get(k)) for k in RUN_FIGURES]
        for j in range(n_levels):
            lv = s["levels"][j] if j < len(s["levels"]) else {}
            row += [table_cell(lv.get(k)) for k in (*LEVEL_FIGURES, "stop_reason")]
        row.append(str(s.get("failed", "")))
        rows.append(row)
    write_text(out / "study.csv", csv_text(rows))  # text cells neutralised for spreadsheets
