"""Learning a controller for every requirement of a range, into one run directory.

``morphq learn --goals 0.3:0.9:0.01`` (or ``goal.targets`` in a configuration) learns one
multiresolution controller per goal (:func:`morphq.airfoil.problem.run_experiment` with the goal's
target), and shares the aerodynamic evaluations across goals:

- **Level 1 is common to all goals.** Its nodes depend on the generator and the seed only, so
  they are evaluated once (that is also the reachability check below).
- **Finer levels share nodes** when ``grid.placement = "domain"``
  (:func:`morphq.grid.points.domain_nodes`, the default of :func:`goal_set_config`): a level's nodes
  are the points of one sequence over D that fall in its region, so the regions of nearby goals,
  which overlap, share the points of their overlap; one cache (one
  :class:`~morphq.aero.AeroModel` per worker) evaluates each point once.
- Goals run in parallel in contiguous chunks (neighbouring goals share most nodes), on a local
  process pool (``jobs``) or any ``concurrent.futures`` executor (a Dask cluster's), like
  :func:`morphq.experiment.study.run_study`.

A goal that no level-1 node reaches is refused before anything is learned, with the range of
the coefficient over the box (level-1 nodes and the corners of D).

Run directory (docs/results.md, "Goal sets"): ``config.toml`` (the set's configuration),
``summary.json`` (``"kind": "goal_set"``, one entry per goal, the evaluation totals), and one
ordinary run directory per goal, ``goal_<k>/`` (readable by :func:`morphq.experiment.rundir.load_run`),
each with ``coefficients.npz`` beside it: cl and cm at every node of every level
(``cl_<j>``, ``cm_<j>``), which the controller reports along a path. A goal whose directory is
complete for the same configuration and seed is read back, not learned again, so an interrupted
set resumes.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import math
import multiprocessing
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import config_to_dict

__all__ = [
    "GOAL_SET_KIND",
    "GoalSetResult",
    "check_reachable",
    "goal_config",
    "goal_dir_name",
    "goal_set_config",
    "learn_goals",
    "parse_goal_range",
    "reachable_ranges",
]

GOAL_SET_KIND = "goal_set"
COEFFICIENTS_NAME = "coefficients.npz"


def goal_dir_name(index: int) -> str:
    """Directory of goal ``index`` (from 0) in a goal-set run: ``goal_<k>`` (3 digits)."""
    return f"goal_{index:03d}"


def parse_goal_range(text: str, *, option: str = "--goals") -> tuple[float, ...]:
    """Parse ``"0.3:0.9:0.01"`` (start:stop:step, stop included) or ``"0.3,0.45,0.6"``.

    Values are rounded to 10 decimals so that ``0.3 + 7 * 0.01`` is 0.37.

    Raises
    ------
    ValueError
        For a malformed item, a step <= 0, stop < start, or more than 10000 goals.
    """
    out: list[float] = []
    for item in str(text).split(","):
        part = item.strip()
        try:
            if ":" in part:
                bits = part.split(":")
                if len(bits) != 3:
                    raise ValueError
                a, b, step = (float(x) for x in bits)
                if not (math.isfinite(a) and math.isfinite(b) and step > 0 and b >= a):
                    raise ValueError
                count = math.floor((b - a) / step + 1e-9) + 1
                if count > 10_000:
                    raise ValueError(f"{option}: {part!r} gives {count} goals, at most 10000")
                out.extend(round(a + k * step, 10) for k in range(count))
            else:
                v = float(part)
                if not math.isfinite(v):
                    raise ValueError
                out.append(v)
        except ValueError as exc:
            if str(exc).startswith(option):
                raise
            raise ValueError(
                f"{option} takes start:stop:step (stop included, step > 0) or values separated "
                f"by commas, e.g. 0.3:0.9:0.01, got {text!r}"
            ) from None
    if len(set(out)) != len(out):
        raise ValueError(f"{option} must not repeat a goal, got {text!r}")
    return tuple(out)


def goal_set_config(
    config: ExperimentConfig,
    targets: Sequence[float],
    second_targets: Sequence[float] = (),
    *,
    placement: str = "domain",
) -> ExperimentConfig:
    """``config`` with the goal set ``targets`` (and ``second_targets``) and the node placement."""
    goal = dataclasses.replace(
        config.goal, targets=tuple(targets), second_targets=tuple(second_targets)
    )
    grid = config.grid
    if placement != grid.placement and grid.method != "lattice":
        grid = dataclasses.replace(grid, placement=placement)  # type: ignore[arg-type]
    return dataclasses.replace(config, goal=goal, grid=grid)


def goal_config(config: ExperimentConfig, requirement: dict[str, float]) -> ExperimentConfig:
    """The single-goal configuration of one requirement of a goal set."""
    goal = config.goal
    kwargs: dict[str, Any] = {"target": requirement[goal.coefficient], "targets": ()}
    kwargs["second_targets"] = ()
    if goal.second_coefficient:
        kwargs["second_target"] = requirement[goal.second_coefficient]
    return dataclasses.replace(config, goal=dataclasses.replace(goal, **kwargs))


def _level1_coefficients(config: ExperimentConfig, aero: Any, seed: int) -> dict[str, Any]:
    """cl and cm on the level-1 nodes and D's corners (the nodes are the same for every goal)."""
    from morphq.airfoil.problem import full_parameters
    from morphq.grid.points import sample_nodes

    lower = np.asarray(config.problem.lower, dtype=np.float64)
    upper = np.asarray(config.problem.upper, dtype=np.float64)
    children = np.random.SeedSequence(seed).spawn(2 + config.multiresolution.levels)
    nodes = sample_nodes(
        config.grid.method,
        config.grid.nodes[0],
        lower,
        upper,
        seed=np.random.default_rng(children[2]),
    )
    corners = np.array(np.meshgrid(*zip(lower, upper, strict=True))).reshape(lower.size, -1).T
    c_nodes = aero.coefficients(full_parameters(nodes, config.problem))
    c_corners = aero.coefficients(full_parameters(corners, config.problem))
    return {
        "nodes": nodes,
        "cl": np.asarray(c_nodes.cl),
        "cm": np.asarray(c_nodes.cm),
        "cl_all": np.concatenate([c_nodes.cl, c_corners.cl]),
        "cm_all": np.concatenate([c_nodes.cm, c_corners.cm]),
    }


def reachable_ranges(level1: dict[str, Any]) -> dict[str, list[float]]:
    """Range of cl and cm over the box, from the level-1 nodes and D's corners."""
    return {
        name: [float(np.min(level1[f"{name}_all"])), float(np.max(level1[f"{name}_all"]))]
        for name in ("cl", "cm")
    }


def reachable_mask(
    config: ExperimentConfig, requirements: Sequence[dict[str, float]], level1: dict[str, Any]
) -> list[bool]:
    """Whether some level-1 node lies within gr_1 of each requirement (what learning needs)."""
    from morphq.airfoil.requirements import requirement_distance

    goal = config.goal
    out = []
    for req in requirements:
        d = requirement_distance(
            level1["cl"], level1["cm"], req, first=goal.coefficient, weight=goal.second_weight
        )
        out.append(bool(np.any(d <= goal.initial_range)))
    return out


def check_reachable(
    config: ExperimentConfig, requirements: Sequence[dict[str, float]], level1: dict[str, Any]
) -> None:
    """Refuse a goal that no level-1 node reaches (before anything is learned).

    Raises
    ------
    ValueError
        Naming the first such goal, the range of its coefficient(s) over the box and the goal
        range gr_1 the learner needs a level-1 node within.
    """
    goal = config.goal
    ranges = reachable_ranges(level1)
    mask = reachable_mask(config, requirements, level1)
    bad = [req for req, ok in zip(requirements, mask, strict=True) if not ok]
    if bad:
        names = list(bad[0])
        what = ", ".join(f"{k} = {v:g}" for k, v in bad[0].items())
        spans = "; ".join(f"{k} spans [{ranges[k][0]:.3f}, {ranges[k][1]:.3f}]" for k in names)
        raise ValueError(
            f"{len(bad)} of {len(requirements)} goal(s) out of reach of the box, first: {what}: "
            f"no level-1 node lies within goal.initial_range = {goal.initial_range:g} of it "
            f"({spans} over D, from the level-1 nodes and D's corners)"
        )


def _node_coefficients(config: ExperimentConfig, aero: Any, result: Any) -> dict[str, Any]:
    from morphq.airfoil.problem import full_parameters

    out: dict[str, Any] = {}
    for lev in result.levels:
        c = aero.coefficients(full_parameters(lev.nodes, config.problem))
        out[f"cl_{int(lev.level)}"] = np.asarray(c.cl, dtype=np.float64)
        out[f"cm_{int(lev.level)}"] = np.asarray(c.cm, dtype=np.float64)
    return out


def _distinct_nodes(config: ExperimentConfig, result: Any) -> int:
    """Distinct shapes of one goal's run: what it evaluates with a cache of its own."""
    rows = np.concatenate([np.round(lev.nodes, 9) for lev in result.levels])
    return int(np.unique(rows, axis=0).shape[0])


def run_goal_chunk(
    config: ExperimentConfig,
    seed: int,
    jobs: Sequence[tuple[int, dict[str, float]]],
    aero: Any = None,
) -> list[tuple[int, Any, dict[str, Any], int]]:
    """Learn the goals ``jobs`` (index, requirement) with one shared aerodynamic model.

    Top-level and picklable, for a process pool or a Dask cluster. Returns, per goal, its
    index, its :class:`~morphq.learn.records.ExperimentResult`, cl and cm at its nodes, and the
    model's cache misses during its run (its share of the set's aerodynamic evaluations).
    """
    from morphq.aero import make_model
    from morphq.airfoil.problem import run_experiment

    model = make_model(config.aero) if aero is None else aero
    out = []
    for index, req in jobs:
        before = int(model.evaluations)
        cfg = goal_config(config, req)
        result = run_experiment(cfg, seed, aero=model)
        coeffs = _node_coefficients(cfg, model, result)
        out.append((index, result, coeffs, int(model.evaluations) - before))
    return out


@dataclass(frozen=True)
class GoalSetResult:
    """A learned goal set: its summary (summary.json) and where it was written."""

    summary: dict[str, Any]
    path: Path | None


def _chunks(items: list[Any], n: int) -> list[list[Any]]:
    n = max(1, min(n, len(items)))
    size = math.ceil(len(items) / n)
    return [items[i : i + size] for i in range(0, len(items), size)]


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


def _reusable_goal(goal_dir: Path, config: ExperimentConfig, seed: int) -> dict[str, Any] | None:
    path = goal_dir / "summary.json"
    if not path.is_file() or not (goal_dir / COEFFICIENTS_NAME).is_file():
        return None
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    if summary.get("seed") != seed or summary.get("config") != config_to_dict(config):
        return None
    return dict(summary)


def learn_goals(
    config: ExperimentConfig,
    seed: int = 0,
    *,
    jobs: int = 1,
    executor: cf.Executor | None = None,
    out: str | Path | None = None,
    on_done: Callable[[int, dict[str, Any]], None] | None = None,
    skip_unreachable: bool = False,
) -> GoalSetResult:
    """Learn a controller for every requirement of ``config.goal.targets``.

    Parameters
    ----------
    config : ExperimentConfig
        With ``goal.targets`` (and ``goal.second_targets`` for a requirement vector); see
        :func:`goal_set_config`.
    seed : int
        The seed of every goal's run (so that they share their level-1 nodes).
    jobs : int
        Worker processes (1: this process); goals go to them in contiguous chunks.
    executor : concurrent.futures.Executor, optional
        Where to run the chunks instead (e.g. ``distributed.Client(...).get_executor()``).
    out : path, optional
        The run directory (module docstring); nothing is written without it.
    on_done : callable, optional
        ``on_done(index, entry)`` as each goal finishes (progress display).
    skip_unreachable : bool
        Leave out the goals no level-1 node reaches (listed in the summary under
        ``skipped``) instead of refusing the set; for a grid of (cl, cm) pairs of which the
        box meets only some.

    Returns
    -------
    GoalSetResult

    Raises
    ------
    ValueError
        For an empty goal set, or a goal out of reach of the box (:func:`check_reachable`),
        before anything is learned or written.
    """
    from morphq._version import __version__
    from morphq.aero import make_model
    from morphq.experiment.rundir import (
        atomic_write,
        check_out_dir,
        json_safe,
        write_config,
        write_run,
    )

    if not isinstance(config, ExperimentConfig):
        raise TypeError(f"config must be an ExperimentConfig, got {type(config).__name__}")
    if config.problem.kind != "airfoil":
        raise ValueError("a goal set needs an airfoil problem (problem.kind = 'airfoil')")
    requirements = config.goal.requirements()
    if not config.goal.targets:
        raise ValueError("a goal set needs goal.targets (e.g. morphq learn --goals 0.3:0.9:0.01)")
    t0 = time.perf_counter()
    model = make_model(config.aero)
    level1 = _level1_coefficients(config, model, seed)
    skipped: list[dict[str, float]] = []
    if skip_unreachable:
        mask = reachable_mask(config, requirements, level1)
        skipped = [r for r, ok in zip(requirements, mask, strict=True) if not ok]
        if len(skipped) == len(requirements):
            check_reachable(config, requirements[:1], level1)  # raises, naming the ranges
        kept = [r for r, ok in zip(requirements, mask, strict=True) if ok]
        goal = config.goal
        config = dataclasses.replace(
            config,
            goal=dataclasses.replace(
                goal,
                targets=tuple(r[goal.coefficient] for r in kept),
                second_targets=tuple(r[goal.second_coefficient] for r in kept)
                if goal.second_coefficient
                else (),
            ),
        )
        requirements = tuple(kept)
    check_reachable(config, requirements, level1)
    level1_evals = int(model.evaluations)
    run_dir = None if out is None else Path(out)
    if run_dir is not None:
        if run_dir.is_dir() and not (run_dir / "config.toml").is_file():
            check_out_dir(run_dir)
        run_dir.mkdir(parents=True, exist_ok=True)
        write_config(run_dir, config)

    entries: dict[int, dict[str, Any]] = {}
    todo: list[tuple[int, dict[str, float]]] = []
    for i, req in enumerate(requirements):
        done = None
        if run_dir is not None:
            done = _reusable_goal(run_dir / goal_dir_name(i), goal_config(config, req), seed)
        if done is not None:
            entries[i] = _goal_entry(i, req, done, 0, _distinct_from_summary(done))
            entries[i]["reused"] = True
        else:
            todo.append((i, req))

    def finish(chunk_out: list[tuple[int, Any, dict[str, Any], int]]) -> None:
        from morphq.experiment.rundir import summary_dict

        for index, result, coeffs, evals in chunk_out:
            summary = summary_dict(result)
            distinct = _distinct_nodes(config, result)
            summary["distinct_nodes"] = distinct
            if run_dir is not None:
                goal_dir = run_dir / goal_dir_name(index)
                coeff_path = goal_dir / COEFFICIENTS_NAME
                goal_dir.mkdir(exist_ok=True)
                with atomic_write(coeff_path) as handle:
                    np.savez(handle, **coeffs)
                write_run(goal_dir, result)
                # distinct nodes kept in the goal's summary for a resumed set's totals
                with atomic_write(goal_dir / "summary.json") as handle:
                    handle.write((json.dumps(json_safe(summary), indent=2) + "\n").encode("utf-8"))
            entries[index] = _goal_entry(index, requirements[index], summary, evals, distinct)
            if on_done is not None:
                on_done(index, entries[index])

    n_workers = 1 if executor is None else max(1, jobs)
    if executor is None and jobs > 1:
        n_workers = jobs
    chunks = _chunks(todo, n_workers) if todo else []
    if executor is not None:
        futures = [executor.submit(run_goal_chunk, config, seed, c, model) for c in chunks]
        for fut in cf.as_completed(futures):
            finish(fut.result())
    elif n_workers <= 1:
        for c in chunks:
            finish(run_goal_chunk(config, seed, c, model))
    else:
        ctx = multiprocessing.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=n_workers, mp_context=ctx) as pool:
            futures = [pool.submit(run_goal_chunk, config, seed, c, model) for c in chunks]
            for fut in cf.as_completed(futures):
                finish(fut.result())

    goals = [entries[i] for i in range(len(requirements))]
    shared = level1_evals + sum(int(g["aero_evaluations"]) for g in goals)
    separate = sum(int(g["distinct_nodes"]) for g in goals)
    e2e = [g["end_to_end_success"] for g in goals if g["end_to_end_success"] is not None]
    names = list(requirements[0])
    summary: dict[str, Any] = {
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
        "aero_evaluations": shared,
        "level1_evaluations": level1_evals,
        "separate_runs_aero_evaluations": separate,
        "region_placement_aero_evaluations": len(goals) * sum(config.grid.nodes),
        "jobs": n_workers,
        "wall_time_s": time.perf_counter() - t0,
        "version": __version__,
        "config": config_to_dict(config),
        "files": {"config": "config.toml", "goals": [g["dir"] for g in goals]},
    }
    if run_dir is not None:
        with atomic_write(run_dir / "summary.json") as handle:
            handle.write((json.dumps(json_safe(summary), indent=2) + "\n").encode("utf-8"))
    return GoalSetResult(summary=summary, path=run_dir)


def _distinct_from_summary(summary: dict[str, Any]) -> int:
    value = summary.get("distinct_nodes")
    if isinstance(value, int):
        return value
    return int(sum(int(lv.get("nodes", 0)) for lv in summary.get("levels", [])))


def node_coefficients(goal_dir: str | Path, levels: int) -> list[dict[str, NDArray[np.float64]]]:
    """cl and cm at every node of each level of one goal, from its ``coefficients.npz``."""
    path = Path(goal_dir) / COEFFICIENTS_NAME
    with np.load(path, allow_pickle=False) as data:
        return [
            {
                "cl": np.asarray(data[f"cl_{j}"], dtype=np.float64),
                "cm": np.asarray(data[f"cm_{j}"], dtype=np.float64),
            }
            for j in range(1, levels + 1)
        ]
