"""Studies: one configuration over many seeds (and many configurations), in parallel.

A study is a list of independent runs ``(config, seed)``. Each run is
:func:`run_one`, a pure, picklable top-level function of its arguments, so the same study runs
in this process, in a local process pool (:func:`run_study` with ``jobs > 1``), or on a Dask
cluster (``client.map(run_one, configs, seeds)``; see docs/studies.md). Every run writes its
own run directory ``<out>/seed<N>`` with :func:`morphq.experiment.rundir.write_run`; a run whose directory
already holds a complete ``summary.json`` for the same configuration and seed is read back, not
run again, so an interrupted study resumes where it stopped.

:func:`aggregate` reduces the runs' summaries to the median and spread (min, max, quartiles)
of every figure the reproduction reports: episodes per level, the episode at which each level
first reached the success threshold, final success per level, nodes, state-action pairs,
aerodynamic evaluations, final goal range and end-to-end success.
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import io
import json
import math
import multiprocessing
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from morphq.airfoil.problem import run_experiment
from morphq.experiment.config import ExperimentConfig, config_to_dict
from morphq.experiment.rundir import atomic_write, json_safe, summary_dict, write_run

__all__ = [
    "StudyResult",
    "aggregate",
    "format_table",
    "parse_seeds",
    "run_one",
    "run_study",
]

#: Figures per level that :func:`aggregate` summarises, with their summary.json keys.
LEVEL_FIGURES: tuple[str, ...] = (
    "nodes",
    "pseudogoals",
    "episodes",
    "first_success_episode",
    "success",
    "policy_change",
)
#: Whole-run figures that :func:`aggregate` summarises.
RUN_FIGURES: tuple[str, ...] = (
    "total_nodes",
    "total_state_action_pairs",
    "total_episodes",
    "aero_evaluations",
    "q_updates",
    "end_to_end_success",
    "end_to_end_last_level",
    "end_to_end_exact",
    "end_to_end_exact_last_level",
    "wall_time_s",
)


def parse_seeds(text: str) -> tuple[int, ...]:
    """Parse a seed list such as ``"0-9"``, ``"1,5,7"`` or ``"0-4,10"``.

    Raises
    ------
    ValueError
        If an item is not a non-negative integer or an ``a-b`` range with a <= b.
    """
    seeds: list[int] = []
    for item in text.split(","):
        part = item.strip()
        lo, dash, hi = part.partition("-")
        try:
            if dash:
                a, b = int(lo), int(hi)
                if a < 0 or b < a:
                    raise ValueError
                seeds.extend(range(a, b + 1))
            else:
                a = int(part)
                if a < 0:
                    raise ValueError
                seeds.append(a)
        except ValueError:
            raise ValueError(
                f"seeds must be non-negative integers or ranges like 0-9, separated by commas, "
                f"got {text!r}"
            ) from None
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must not repeat, got {text!r}")
    return tuple(seeds)


def _reusable(run_dir: Path, config: ExperimentConfig, seed: int) -> dict[str, Any] | None:
    path = run_dir / "summary.json"
    if not path.is_file():
        return None
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    if summary.get("seed") != seed or summary.get("config") != config_to_dict(config):
        return None
    return dict(summary)


def run_one(config: ExperimentConfig, seed: int, out: str | None = None) -> dict[str, Any]:
    """Run one experiment and return its summary (the content of summary.json).

    Pure apart from writing ``<out>/seed<N>`` when ``out`` is given; picklable, so it can be
    mapped over a process pool or a Dask cluster. If that directory already holds a complete
    run of the same configuration and seed, its summary is returned without running again.
    A run that stops with a ValueError (a goal no level-1 node of this seed's node set reaches,
    a model that gives no finite value at a node) returns ``{"seed", "failed": message,
    "levels": []}`` instead, and writes nothing.
    """
    run_dir = None if out is None else Path(out) / f"seed{seed}"
    if run_dir is not None:
        done = _reusable(run_dir, config, seed)
        if done is not None:
            return done
    try:
        result = run_experiment(config, seed)
    except ValueError as exc:
        # a failure of this seed's run (e.g. its node set has no level-1 pseudogoal): recorded,
        # so one seed does not end the study; run_study raises if every seed fails
        return {"seed": seed, "failed": str(exc), "levels": []}
    if run_dir is not None:
        write_run(run_dir, result)
    return summary_dict(result)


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
        A worker lost mid-run (killed, out of memory) is survived: Dask runs its tasks again
        elsewhere, and since a run is a pure function of (config, seed), the study's result is
        the serial one (tested by killing a worker process of a LocalCluster).
    on_reused : callable, optional
        Called as ``on_reused(seed)`` just before ``on_done`` for a seed whose complete run
        directory under ``out`` was read back instead of run (for marking progress lines).
    """
    out_s = None if out is None else str(out)
    results: dict[int, dict[str, Any]] = {}
    if out is not None:  # finished runs are read here, not shipped to a pool or a cluster
        todo = []
        for seed in seeds:
            done = _reusable(Path(out) / f"seed{seed}", config, seed)
            if done is None:
                todo.append(seed)
                continue
            results[seed] = done
            if on_reused is not None:
                on_reused(seed)
            if on_done is not None:
                on_done(seed, done)
        seeds_to_run: Sequence[int] = todo
    else:
        seeds_to_run = seeds
    if executor is not None:
        futures = {executor.submit(run_one, config, s, out_s): s for s in seeds_to_run}
        for fut in cf.as_completed(futures):
            seed = futures[fut]
            results[seed] = fut.result()
            if on_done is not None:
                on_done(seed, results[seed])
    elif jobs <= 1:
        for seed in seeds_to_run:
            results[seed] = run_one(config, seed, out_s)
            if on_done is not None:
                on_done(seed, results[seed])
    else:
        ctx = multiprocessing.get_context("spawn")  # no fork of a process holding threads
        with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            futures = {pool.submit(run_one, config, s, out_s): s for s in seeds_to_run}
            for fut in cf.as_completed(futures):
                seed = futures[fut]
                results[seed] = fut.result()
                if on_done is not None:
                    on_done(seed, results[seed])
    summaries = tuple(results[s] for s in seeds)
    if summaries and all("failed" in s for s in summaries):
        raise ValueError(
            f"every run of the study failed; seed {seeds[0]}: {summaries[0]['failed']}"
        )
    study = StudyResult(config, tuple(seeds), summaries, aggregate(summaries))
    if out is not None:
        _write_study(Path(out), study)
    return study


def _stats(values: Sequence[float | None]) -> dict[str, Any]:
    vals = [float(v) for v in values if v is not None and not _isnan(v)]
    missing = len(values) - len(vals)
    if not vals:
        return {"n": 0, "missing": missing, "median": None, "min": None, "max": None}
    arr = np.asarray(vals)
    q1, med, q3 = np.percentile(arr, [25, 50, 75])
    return {
        "n": len(vals),
        "missing": missing,
        "median": float(med),
        "q1": float(q1),
        "q3": float(q3),
        "min": float(arr.min()),
        "max": float(arr.max()),
        "mean": float(arr.mean()),
    }


def _isnan(v: Any) -> bool:
    return isinstance(v, float) and math.isnan(v)


def aggregate(summaries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Median and spread over runs of every figure in :data:`LEVEL_FIGURES` and :data:`RUN_FIGURES`.

    A level that some runs did not reach, or a first-success episode that never came, counts
    as missing (``missing`` in its entry) rather than as a number. Runs that failed (see
    :func:`run_one`) are left out of every figure and listed under ``failed``.
    """
    failed = [{"seed": s.get("seed"), "error": s["failed"]} for s in summaries if "failed" in s]
    summaries = [s for s in summaries if "failed" not in s]
    n_levels = max((len(s["levels"]) for s in summaries), default=0)
    levels = []
    for j in range(n_levels):
        entry: dict[str, Any] = {"level": j + 1}
        for key in LEVEL_FIGURES:
            vals = [s["levels"][j].get(key) if j < len(s["levels"]) else None for s in summaries]
            entry[key] = _stats(vals)
        reasons: dict[str, int] = {}
        for s in summaries:
            if j < len(s["levels"]):
                r = str(s["levels"][j].get("stop_reason"))
                reasons[r] = reasons.get(r, 0) + 1
        entry["stop_reasons"] = reasons
        entry["goal_range"] = summaries[0]["levels"][j]["goal_range"] if summaries else None
        levels.append(entry)
    runs = {key: _stats([s.get(key) for s in summaries]) for key in RUN_FIGURES}
    e2e = [s.get("end_to_end_success") for s in summaries]
    return {
        "runs": len(summaries),
        "seeds": [s.get("seed") for s in summaries],
        "failed": failed,
        "levels": levels,
        "totals": runs,
        "final_goal_range": summaries[0].get("final_goal_range") if summaries else None,
        "end_to_end_min": min((v for v in e2e if v is not None), default=None),
        "exact": _exact_aggregate(summaries),
    }


def _exact_aggregate(summaries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The exact end-to-end figures over runs: worst run, runs below 99 % and 98 %, and per
    failure kind the runs where it occurs and its largest D-share (summary ``verification``)."""
    exact = [(s.get("seed"), s.get("end_to_end_exact")) for s in summaries]
    known = [(seed, v) for seed, v in exact if v is not None]
    kinds: dict[str, dict[str, Any]] = {}
    for s in summaries:
        shares = (s.get("verification") or {}).get("failure_share") or {}
        for kind, share in shares.items():
            if share:
                k = kinds.setdefault(kind, {"runs": 0, "max_share": 0.0})
                k["runs"] += 1
                k["max_share"] = max(k["max_share"], float(share))
    worst = min(known, key=lambda x: x[1], default=(None, None))
    return {
        "runs": len(known),
        "min": worst[1],
        "worst_seed": worst[0],
        "below_99": sum(1 for _, v in known if v < 0.99),
        "below_98": sum(1 for _, v in known if v < 0.98),
        "refined_runs": sum(1 for s in summaries if (s.get("refinement") or {}).get("nodes_added")),
        "failure_kinds": kinds,
    }


def _fmt(entry: dict[str, Any], digits: int = 0, pct: bool = False) -> str:
    if entry.get("median") is None:
        return f"never ({entry['missing']} runs)" if entry.get("missing") else "-"
    scale = 100.0 if pct else 1.0
    f = f"{{:.{digits}f}}"
    med, lo, hi = (f.format(entry[k] * scale) for k in ("median", "min", "max"))
    text = med if lo == hi else f"{med} [{lo}, {hi}]"
    if entry.get("missing"):
        text += f" ({entry['missing']} never)"
    return text + ("%" if pct else "")


def format_table(agg: dict[str, Any]) -> str:
    """A plain-text table of the aggregate: median [min, max] over runs."""
    lines = [f"runs: {agg['runs']}   (median [min, max] over seeds {agg['seeds']})"]
    for f in agg.get("failed", []):
        lines.append(f"failed: seed {f['seed']}: {f['error']}")
    lines.append("")
    lines.append(
        f"{'level':>5}  {'nodes':>14}  {'pseudogoals':>14}  {'episodes':>20}  "
        f"{'first >= threshold':>20}  {'success':>22}  stop reasons"
    )
    for lv in agg["levels"]:
        reasons = ", ".join(f"{k} {v}" for k, v in sorted(lv["stop_reasons"].items()))
        lines.append(
            f"{lv['level']:>5}  {_fmt(lv['nodes']):>14}  {_fmt(lv['pseudogoals']):>14}  "
            f"{_fmt(lv['episodes']):>20}  {_fmt(lv['first_success_episode']):>20}  "
            f"{_fmt(lv['success'], 1, pct=True):>22}  {reasons}"
        )
    t = agg["totals"]
    lines += [
        "",
        f"total nodes            {_fmt(t['total_nodes'])}",
        f"state-action pairs     {_fmt(t['total_state_action_pairs'])}",
        f"total episodes         {_fmt(t['total_episodes'])}",
        f"aero evaluations       {_fmt(t['aero_evaluations'])}",
        f"final goal range       +-{agg['final_goal_range']:g}"
        if agg["final_goal_range"] is not None
        else "final goal range       -",
        f"end-to-end success     {_fmt(t['end_to_end_success'], 1, pct=True)}",
        f"  by the last level    {_fmt(t['end_to_end_last_level'], 1, pct=True)}",
        *_exact_lines(agg),
        f"wall time per run (s)  {_fmt(t['wall_time_s'], 2)}",
    ]
    return "\n".join(lines)


def _exact_lines(agg: dict[str, Any]) -> list[str]:
    t, ex = agg["totals"], agg.get("exact") or {}
    if not ex.get("runs"):
        return []
    kinds = ", ".join(
        f"{k} in {v['runs']} (up to {100 * v['max_share']:.2f}%)"
        for k, v in sorted(ex["failure_kinds"].items())
    )
    return [
        f"exact end to end       {_fmt(t['end_to_end_exact'], 2, pct=True)}; worst seed "
        f"{ex['worst_seed']}; {ex['below_99']} runs below 99 %, {ex['below_98']} below 98 %",
        f"  by the last level    {_fmt(t['end_to_end_exact_last_level'], 1, pct=True)}",
        f"  failures             {kinds or 'none'}; {ex['refined_runs']} runs refined",
    ]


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
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for s in study.summaries:
        row = [str(s.get("seed"))] + [_cell(s.get(k)) for k in RUN_FIGURES]
        for j in range(n_levels):
            lv = s["levels"][j] if j < len(s["levels"]) else {}
            row += [_cell(lv.get(k)) for k in (*LEVEL_FIGURES, "stop_reason")]
        row.append(str(s.get("failed", "")))
        writer.writerow(row)
    with atomic_write(out / "study.csv") as fh:
        fh.write(buf.getvalue().encode("utf-8"))


def _cell(v: Any) -> str:
    if v is None or _isnan(v):
        return ""
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)
