"""Case studies: run several configurations over seeds and tabulate them (docs/beyond.md).

A *case* is one configuration run once per seed. :func:`run_case` runs one (configuration,
seed) and returns its summary (the content of summary.json) with a few figures more; a run that
raises is recorded as ``{"seed", "error"}`` so that a failing case shows in the table instead of
stopping the study. :func:`run_cases` maps every case over every seed in a pool of spawned
processes. :func:`case_row` makes one Markdown row (:data:`CASE_HEADER`) of a case's runs, with
``median [min, max]`` over the seeds (:func:`spread`); :func:`passes` says whether every seed
ran, converged at every level by both criteria and reached an end-to-end success threshold.

The ``experiments/beyond_*.py`` scripts are built on these functions.

Examples
--------
>>> from morphq.experiment.studies.analysis import spread
>>> spread([3.0, 1.0, 2.0])
'2 [1, 3]'
>>> spread([0.981, 0.99], digits=1, scale=100.0)
'98.5 [98.1, 99.0]'
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
import statistics
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from morphq.aero.model import AeroModel
from morphq.airfoil.config import ExperimentConfig
from morphq.airfoil.problem import run_experiment
from morphq.experiment.store.layout import summary_dict
from morphq.grid.coverage import coverage

__all__ = ["CASE_HEADER", "case_row", "passes", "run_case", "run_cases", "spread"]

#: Header of the Markdown table whose rows :func:`case_row` makes.
CASE_HEADER = (
    "| case | total episodes | episodes l1 / l2 / l3 | converged (both criteria) l1/l2/l3 "
    "| aero evaluations | end-to-end success | worst seed | wall time, s |\n"
    "|---|---|---|---|---|---|---|---|"
)

#: Exceptions of a run that are recorded as the run's error rather than raised.
_RUN_ERRORS = (ValueError, RuntimeError, FloatingPointError)


def run_case(
    config: ExperimentConfig, seed: int, *, aero: AeroModel | None = None
) -> dict[str, Any]:
    """Run one (configuration, seed); its summary with level-1 coverage, or its error.

    Parameters
    ----------
    config : ExperimentConfig
        The case's configuration.
    seed : int
        The run's seed.
    aero : AeroModel, optional
        The aerodynamic model (default: the one the configuration names).

    Returns
    -------
    dict
        The run's summary (:func:`morphq.experiment.store.layout.summary_dict`) plus
        ``l1_coverage`` (:func:`morphq.grid.coverage.coverage` of level 1's nodes in D),
        ``regions`` (each level's region as ``[lower, upper]``) and ``last_goal_nodes`` (the
        last level's pseudogoals); or ``{"seed": seed, "error": "Type: message"}`` if the run
        raised a ValueError, RuntimeError or FloatingPointError.
    """
    try:
        result = run_experiment(config, seed, aero=aero)
    except _RUN_ERRORS as exc:
        return {"seed": seed, "error": f"{type(exc).__name__}: {exc}"}
    summary = summary_dict(result)
    cov = coverage(result.levels[0].nodes, config.problem.lower, config.problem.upper)
    summary["l1_coverage"] = cov.as_dict()
    summary["regions"] = [np.asarray(lv.region).tolist() for lv in result.levels]
    last = result.levels[-1]
    summary["last_goal_nodes"] = np.asarray(last.nodes)[np.asarray(last.goal)].tolist()
    return summary


def run_cases(
    cases: Mapping[str, ExperimentConfig], seeds: Sequence[int], jobs: int = 2
) -> dict[str, list[dict[str, Any]]]:
    """Every case over every seed (:func:`run_case`), ``jobs`` processes at a time.

    Returns each case's runs in seed order. With ``jobs <= 1`` the runs go in this process, one
    after the other; otherwise in a pool of spawned processes (no fork of a process holding
    threads).
    """
    tasks = [(label, i, cfg, s) for label, cfg in cases.items() for i, s in enumerate(seeds)]
    out: dict[str, list[dict[str, Any]]] = {k: [{} for _ in seeds] for k in cases}
    if jobs <= 1:
        for label, i, cfg, s in tasks:
            out[label][i] = run_case(cfg, s)
        return out
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        futures = {pool.submit(run_case, cfg, s): (label, i) for label, i, cfg, s in tasks}
        for fut in cf.as_completed(futures):
            label, i = futures[fut]
            out[label][i] = fut.result()
    return out


def _present(values: Sequence[float | None]) -> list[float]:
    return [float(v) for v in values if v is not None and not math.isnan(float(v))]


def spread(values: Sequence[float | None], digits: int = 0, scale: float = 1.0) -> str:
    """``median [min, max]`` of the values times ``scale``, ``digits`` decimals.

    None and NaN are left out; ``-`` when nothing is left; just the median when the three
    agree at that precision.
    """
    vals = [v * scale for v in _present(values)]
    if not vals:
        return "-"
    med, lo, hi = (f"{x:.{digits}f}" for x in (statistics.median(vals), min(vals), max(vals)))
    return med if lo == hi else f"{med} [{lo}, {hi}]"


def _level_column(ok: Sequence[Mapping[str, Any]], n_levels: int) -> tuple[str, str]:
    """The per-level episodes (spread) and converged counts of the successful runs."""
    episodes = " / ".join(
        spread([r["levels"][j]["episodes"] for r in ok if j < len(r["levels"])])
        for j in range(n_levels)
    )
    converged = "/".join(
        str(
            sum(
                1
                for r in ok
                if j < len(r["levels"]) and r["levels"][j]["stop_reason"] == "converged"
            )
        )
        for j in range(n_levels)
    )
    return episodes, converged


def case_row(label: str, runs: Sequence[Mapping[str, Any]]) -> str:
    """One Markdown row (:data:`CASE_HEADER`) of a case's runs (:func:`run_case` results).

    The worst seed is the one of lowest end-to-end success; runs that failed are counted after
    the row with the first error, and a case whose every run failed gets a row saying so.
    """
    ok = [r for r in runs if "error" not in r]
    errors = [r for r in runs if "error" in r]
    if not ok:
        msg = str(errors[0]["error"]).replace("|", "/") if errors else "no runs"
        return f"| {label} | error in all {len(runs)} runs: {msg} | | | | | | |"
    per_level, converged = _level_column(ok, max(len(r["levels"]) for r in ok))
    e2e = [r.get("end_to_end_success") for r in ok]
    rated = [r for r in ok if _present([r.get("end_to_end_success")])]
    if rated:
        worst_run = min(rated, key=lambda r: float(r["end_to_end_success"]))
        worst = f"{worst_run['end_to_end_success'] * 100:.2f} % (seed {worst_run['seed']})"
    else:
        worst = "-"
    text = (
        f"| {label} | {spread([r['total_episodes'] for r in ok])} | {per_level} | {converged} "
        f"| {spread([r['aero_evaluations'] for r in ok])} | {spread(e2e, 2, 100.0)} % "
        f"| {worst} | {spread([r['wall_time_s'] for r in ok], 2)} |"
    )
    if errors:
        text += f" ({len(errors)} runs failed: {errors[0]['error']})"
    return text


def passes(runs: Sequence[Mapping[str, Any]], threshold: float = 0.98) -> bool:
    """Whether every seed ran, converged at every level and reached ``threshold`` end to end.

    Converged means the level stopped by both criteria (``stop_reason == "converged"``); an
    end-to-end success stored as null (NaN) does not pass.
    """
    return all(
        "error" not in r
        and bool(_present([r.get("end_to_end_success")]))
        and float(r["end_to_end_success"]) >= threshold
        and all(lv["stop_reason"] == "converged" for lv in r["levels"])
        for r in runs
    )
