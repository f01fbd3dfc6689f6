"""A goal set's summary.json: one entry per goal, the set's totals, a goal's run read back.

Used by :func:`morphq.experiment.goalset.learn_goals` (docs/results.md, "Goal sets").
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import config_to_dict
from morphq.experiment.goalset_targets import (
    GOAL_SET_KIND,
    goal_dir_name,
    reachable_ranges,
)

__all__: list[str] = []


def _goal_entry(
    index: int, req: dict[str, float], summary: dict[str, Any], evals: int, distinct: int
) -> dict[str, Any]:
    return {
        "index": index,
        "requirement": req,
        "dir": goal_dir_name(index),
        "levels": [
            {
                k: lv.get(k)
                for k in (
                    "level", "nodes", "goal_range", "pseudogoals", "episodes", "success",
                    "policy_change", "stop_reason",
                )
            }
            for lv in summary["levels"]
        ],
        "end_to_end_success": summary.get("end_to_end_success"),
        "end_to_end_last_level": summary.get("end_to_end_last_level"),
        "total_episodes": summary.get("total_episodes"),
        "aero_evaluations": evals,
        "distinct_nodes": distinct,
        "wall_time_s": summary.get("wall_time_s"),
    }  # fmt: skip


def _add_totals(
    summary: dict[str, Any],
    config: ExperimentConfig,
    goals: list[dict[str, Any]],
    level1_evals: int,
    n_workers: int,
    t0: float,
) -> None:
    """The evaluation totals, workers, time, version, config and files of the set's summary."""
    summary["aero_evaluations"] = level1_evals + sum(int(g["aero_evaluations"]) for g in goals)
    summary["level1_evaluations"] = level1_evals
    summary["separate_runs_aero_evaluations"] = sum(int(g["distinct_nodes"]) for g in goals)
    summary["region_placement_aero_evaluations"] = len(goals) * sum(config.grid.nodes)
    summary["jobs"] = n_workers
    summary["wall_time_s"] = time.perf_counter() - t0
    summary["version"] = _version()
    summary["config"] = config_to_dict(config)
    summary["files"] = {"config": "config.toml", "goals": [g["dir"] for g in goals]}


def _version() -> str:
    from morphq._version import __version__

    return __version__


def _write_summary(path: Path, summary: dict[str, Any]) -> None:
    from morphq.experiment.store.layout import json_safe
    from morphq.experiment.store.output import atomic_write

    with atomic_write(path) as handle:
        handle.write((json.dumps(json_safe(summary), indent=2) + "\n").encode("utf-8"))


def _set_summary(
    config: ExperimentConfig,
    seed: int,
    requirements: Sequence[dict[str, float]],
    goals: list[dict[str, Any]],
    level1: dict[str, Any],
    skipped: list[dict[str, float]],
) -> dict[str, Any]:
    """The goal set's summary.json up to its evaluation totals (filled in by :func:`learn_goals`)."""
    e2e = [g["end_to_end_success"] for g in goals if g["end_to_end_success"] is not None]
    names = list(requirements[0])
    return {
        "schema_version": 1,
        "kind": GOAL_SET_KIND,
        "name": config.name,
        "seed": int(seed),
        "state": list(config.problem.state),
        "requirement": names,
        "goals": goals,
        "n_goals": len(goals),
        "learned_range": {
            k: [min(r[k] for r in requirements), max(r[k] for r in requirements)] for k in names
        },
        "reachable": reachable_ranges(level1),
        "skipped": skipped,
        "final_goal_range": config.goal_ranges()[-1],
        "end_to_end_min": min(e2e) if e2e else None,
        "end_to_end_mean": float(np.mean(e2e)) if e2e else None,
        "goals_with_full_success": sum(1 for v in e2e if v >= 1.0),
    }


def _distinct_from_summary(summary: dict[str, Any]) -> int:
    value = summary.get("distinct_nodes")
    if isinstance(value, int):
        return value
    return int(sum(int(lv.get("nodes", 0)) for lv in summary.get("levels", [])))
