"""Shared helpers of the benchmarks/beyond_*.py scripts (docs/beyond.md).

Each case is one configuration run once per seed (``morphq.airfoil.problem.run_experiment``, the same
function ``morphq study`` maps over seeds) in a pool of spawned processes. A run that raises
is recorded with its error message instead of a summary, so a failing case shows in the table
rather than stopping the script. The tables print median [min, max] over the seeds.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import multiprocessing
import statistics
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from morphq.experiment.config import ExperimentConfig, config_to_dict

HEADER = (
    "| case | total episodes | episodes l1 / l2 / l3 | converged (both criteria) l1/l2/l3 "
    "| aero evaluations | end-to-end success | worst seed | wall time, s |\n"
    "|---|---|---|---|---|---|---|---|"
)


def run_case(config: ExperimentConfig, seed: int) -> dict[str, Any]:
    """Run one (config, seed); the summary plus level-1 coverage, or {"error": message}."""
    from morphq.airfoil.problem import run_experiment
    from morphq.experiment.rundir import summary_dict
    from morphq.grid.coverage import coverage

    try:
        result = run_experiment(config, seed)
    except (ValueError, RuntimeError, FloatingPointError) as exc:
        return {"seed": seed, "error": f"{type(exc).__name__}: {exc}"}
    summary = summary_dict(result)
    lv1 = result.levels[0]
    cov = coverage(lv1.nodes, config.problem.lower, config.problem.upper)
    summary["l1_coverage"] = cov.as_dict()
    summary["regions"] = [np.asarray(lv.region).tolist() for lv in result.levels]
    last = result.levels[-1]
    summary["last_goal_nodes"] = np.asarray(last.nodes)[np.asarray(last.goal)].tolist()
    return summary


def run_cases(
    cases: dict[str, ExperimentConfig], seeds: Sequence[int], jobs: int = 2
) -> dict[str, list[dict[str, Any]]]:
    """Run every case over every seed, ``jobs`` processes at a time; results in seed order."""
    out: dict[str, list[dict[str, Any]]] = {k: [{} for _ in seeds] for k in cases}
    ctx = multiprocessing.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
        futures = {
            pool.submit(run_case, cfg, s): (label, i)
            for label, cfg in cases.items()
            for i, s in enumerate(seeds)
        }
        for fut in cf.as_completed(futures):
            label, i = futures[fut]
            out[label][i] = fut.result()
    return out


def spread(values: Sequence[float], digits: int = 0, scale: float = 1.0) -> str:
    """``median [min, max]`` (just the value when all agree)."""
    vals = [v * scale for v in values if v is not None and not np.isnan(v)]
    if not vals:
        return "-"
    f = f"{{:.{digits}f}}"
    med, lo, hi = (f.format(x) for x in (statistics.median(vals), min(vals), max(vals)))
    return med if lo == hi else f"{med} [{lo}, {hi}]"


def row(label: str, runs: list[dict[str, Any]]) -> str:
    """One Markdown table row of a case's runs (see HEADER)."""
    ok = [r for r in runs if "error" not in r]
    errors = [r for r in runs if "error" in r]
    if not ok:
        msg = errors[0]["error"].replace("|", "/")
        return f"| {label} | error in all {len(runs)} runs: {msg} | | | | | | |"
    n_levels = max(len(r["levels"]) for r in ok)
    per_level = " / ".join(
        spread([r["levels"][j]["episodes"] for r in ok if j < len(r["levels"])])
        for j in range(n_levels)
    )
    conv = "/".join(
        str(
            sum(
                1
                for r in ok
                if j < len(r["levels"]) and r["levels"][j]["stop_reason"] == "converged"
            )
        )
        for j in range(n_levels)
    )
    e2e = [r["end_to_end_success"] for r in ok]
    worst = min(ok, key=lambda r: r["end_to_end_success"])
    text = (
        f"| {label} | {spread([r['total_episodes'] for r in ok])} | {per_level} | {conv} "
        f"| {spread([r['aero_evaluations'] for r in ok])} | {spread(e2e, 2, 100.0)} % "
        f"| {worst['end_to_end_success'] * 100:.2f} % (seed {worst['seed']}) "
        f"| {spread([r['wall_time_s'] for r in ok], 2)} |"
    )
    if errors:
        text += f" ({len(errors)} runs failed: {errors[0]['error']})"
    return text


def passes(runs: list[dict[str, Any]], threshold: float = 0.98) -> bool:
    """Every seed ran, converged by both criteria at every level, and reached ``threshold``."""
    return all(
        "error" not in r
        and r["end_to_end_success"] >= threshold
        and all(lv["stop_reason"] == "converged" for lv in r["levels"])
        for r in runs
    )


def parser(description: str) -> argparse.ArgumentParser:
    """The common command line: --seeds N, --jobs N, --out DIR."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 (default 10)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--out", type=Path, default=None, help="where to write results.json")
    return ap


def save(out: Path | None, name: str, payload: dict[str, Any]) -> Path:
    """Write the raw per-seed results to ``<out or a temp dir>/<name>.json``; return the path."""
    base = out if out is not None else Path(tempfile.mkdtemp(prefix="morphq-beyond-"))
    base.mkdir(parents=True, exist_ok=True)
    path = base / f"{name}.json"

    def safe(o: Any) -> Any:
        if isinstance(o, ExperimentConfig):
            return config_to_dict(o)
        if isinstance(o, np.generic):
            return o.item()
        return str(o)

    path.write_text(json.dumps(payload, default=safe, indent=1), encoding="utf-8")
    return path


def versions() -> str:
    """A one-line record of the versions and the time."""
    import morphq

    return f"morphq {morphq.__version__}, numpy {np.__version__}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
