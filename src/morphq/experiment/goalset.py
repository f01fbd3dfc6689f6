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
- Goals run in parallel, one goal per task of the one worker pool
  (:func:`morphq.experiment.pool.run_tasks`: a local process pool of ``jobs`` workers that die
  with this process, or any ``concurrent.futures`` executor, a Dask cluster's); each worker
  keeps its model between goals, so that nearby goals share its cache.

A goal that no level-1 node reaches is refused before anything is learned, with the range of
the coefficient over the box (level-1 nodes and the corners of D).

Run directory (docs/results.md, "Goal sets"): ``config.toml`` (the set's configuration),
``summary.json`` (``"kind": "goal_set"``, one entry per goal, the evaluation totals), and one
ordinary run directory per goal, ``goal_<k>/`` (readable by :func:`morphq.experiment.results.load_result`),
each with ``coefficients.npz`` beside it: cl and cm at every node of every level
(``cl_<j>``, ``cm_<j>``), which the controller reports along a path. The directory is claimed
and recorded by :func:`morphq.experiment.goalset_summary.open_goal_set` (another set is refused
without ``force``); each goal's directory is written as soon as the goal finishes, and a goal
whose directory is complete for the same configuration and seed is read back, not learned
again, so an interrupted set (Ctrl-C, SIGTERM, SIGKILL) resumes where it stopped.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import dataclasses
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.goalset_summary import (
    MAX_GOALS,
    add_totals,
    distinct_from_summary,
    goal_entry,
    on_demand_goals,
    open_goal_set,
    recorded_refinement,
    set_summary,
    write_summary,
)
from morphq.experiment.goalset_targets import (
    COEFFICIENTS_NAME,
    check_reachable,
    goal_config,
    goal_dir_name,
    level1_coefficients,
    reachable_mask,
)
from morphq.experiment.store.read import reusable_summary

__all__ = [
    "FINER_NODES",
    "GoalSetResult",
    "add_goal",
    "condition_config",
    "condition_dir_name",
    "learn_goals",
    "open_conditions",
    "run_goal",
    "with_requirements",
    "write_conditions",
]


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


#: The aerodynamic model a worker process keeps between the goals of one set (its cache of
#: evaluated shapes is what neighbouring goals share), by the set's token.
_WORKER_MODEL: dict[str, Any] = {}


def _worker_model(token: str, aero: Any) -> Any:
    if token not in _WORKER_MODEL:
        _WORKER_MODEL.clear()  # one set at a time per worker
        _WORKER_MODEL[token] = aero
    return _WORKER_MODEL[token]


def run_goal(
    config: ExperimentConfig,
    seed: int,
    index: int,
    req: dict[str, float],
    aero: Any = None,
    token: str | None = None,
    refined: dict[str, Any] | None = None,
) -> tuple[int, Any, dict[str, Any], int]:
    """Learn goal ``index`` (requirement ``req``) of a set: one unit of the worker pool.

    Top-level and picklable, for a process pool or a Dask cluster. With a ``token``, a worker
    process keeps the model ``aero`` (the first it receives for that token) for every further
    goal of the set, so that neighbouring goals share its cache. Returns the goal's index, its
    :class:`~morphq.learn.records.ExperimentResult`, cl and cm at its nodes, and the model's
    cache misses during its run (its share of the set's aerodynamic evaluations). ``refined``:
    a goal learned on demand at tighter tolerances (:func:`goal_config`).
    """
    from morphq.aero.model import make_model
    from morphq.airfoil.problem import run_experiment

    if aero is None:
        aero = make_model(config.aero)
    model = aero if token is None else _worker_model(token, aero)
    before = int(model.evaluations)
    cfg = goal_config(config, req, refined)
    result = run_experiment(cfg, seed, aero=model)
    coeffs = _node_coefficients(cfg, model, result)
    return index, result, coeffs, int(model.evaluations) - before


@dataclass(frozen=True)
class GoalSetResult:
    """A learned goal set: its summary (summary.json) and where it was written."""

    summary: dict[str, Any]
    path: Path | None


def learn_goals(
    config: ExperimentConfig,
    seed: int = 0,
    *,
    jobs: int = 1,
    executor: cf.Executor | None = None,
    out: str | Path | None = None,
    on_done: Callable[[int, dict[str, Any]], None] | None = None,
    skip_unreachable: bool = False,
    force: bool = False,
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
        Worker processes (1: this process), from the one worker pool
        (:func:`morphq.experiment.pool.run_tasks`: they die with this process; SIGTERM and
        Ctrl-C stop it, keeping every goal finished so far).
    executor : concurrent.futures.Executor, optional
        Where to run the goals instead (e.g. ``distributed.Client(...).get_executor()``).
    out : path, optional
        The run directory (module docstring); nothing is written without it. It is claimed
        for this process, and each goal's directory is written as soon as the goal finishes.
    on_done : callable, optional
        ``on_done(index, entry)`` as each goal finishes or is reused (``entry["reused"]``).
    skip_unreachable : bool
        Leave out the goals no level-1 node reaches (listed in the summary under
        ``skipped``) instead of refusing the set; for a grid of (cl, cm) pairs of which the
        box meets only some.
    force : bool
        Replace what another set (or anything else) left in ``out`` instead of refusing it.

    Returns
    -------
    GoalSetResult

    Raises
    ------
    ValueError
        For an empty goal set, more than :data:`MAX_GOALS` goals, a goal out of reach of the
        box (:func:`check_reachable`), or an ``out`` that holds another set or another
        process's run (:func:`~morphq.experiment.goalset_summary.open_goal_set`), before
        anything is learned or written.
    KeyboardInterrupt
        On Ctrl-C (:class:`~morphq.experiment.pool.Terminated` on SIGTERM): the goals finished
        so far are in ``out``; the same call resumes.
    """
    from morphq.aero.model import make_model
    from morphq.experiment.pool import run_tasks

    if not isinstance(config, ExperimentConfig):
        raise TypeError(f"config must be an ExperimentConfig, got {type(config).__name__}")
    requirements = config.goal.requirements()
    if not config.goal.targets:
        raise ValueError("a goal set needs goal.targets (e.g. morphq learn --goals 0.3:0.9:0.01)")
    if len(requirements) > MAX_GOALS:
        raise ValueError(f"a goal set has at most {MAX_GOALS} goals, got {len(requirements)}")
    t0 = time.perf_counter()
    model = make_model(config.aero)
    level1 = level1_coefficients(config, model, seed)
    skipped: list[dict[str, float]] = []
    if skip_unreachable:
        config, requirements, skipped = _keep_reachable(config, requirements, level1)
    check_reachable(config, requirements, level1)
    level1_evals = int(model.evaluations)
    run_dir = None if out is None else Path(out)
    own = len(requirements)
    if run_dir is not None and run_dir.is_dir() and not force:
        # goals `control`/`fly` learned on demand into this set: kept, listed after its own
        extra = on_demand_goals(run_dir, config, seed)
        if extra:
            requirements = (*requirements, *extra)
            config = with_requirements(config, requirements)
    with contextlib.ExitStack() as stack:
        if run_dir is not None:
            stack.enter_context(open_goal_set(run_dir, config, seed, force=force))
        entries, todo = _reused_goals(run_dir, config, requirements, seed)
        if on_done is not None:
            for i in sorted(entries):
                on_done(i, entries[i])

        def finish(done: tuple[int, Any, dict[str, Any], int]) -> None:
            index = done[0]
            entries[index] = _write_goal(done, config, requirements[index], run_dir)
            if on_done is not None:
                on_done(index, entries[index])

        n_workers = max(1, jobs)
        token = None if executor is None and n_workers <= 1 else uuid.uuid4().hex
        tasks = [(config, seed, i, req, model, token) for i, req in todo]
        run_tasks(run_goal, tasks, finish, jobs=n_workers, executor=executor)
        goals = [entries[i] for i in range(len(requirements))]
        for entry in goals[own:]:
            entry["learned_on_demand"] = True
        summary = set_summary(config, seed, requirements, goals, level1, skipped)
        add_totals(summary, config, goals, level1_evals, n_workers, t0)
        if len(requirements) > own:
            summary["learned_on_demand"] = list(range(own, len(requirements)))
        if run_dir is not None:
            write_summary(run_dir / "summary.json", summary)
    return GoalSetResult(summary=summary, path=run_dir)


def _keep_reachable(
    config: ExperimentConfig, requirements: Sequence[dict[str, float]], level1: dict[str, Any]
) -> tuple[ExperimentConfig, tuple[dict[str, float], ...], list[dict[str, float]]]:
    """The set without the goals no level-1 node reaches: its config, goals, and those left out."""
    mask = reachable_mask(config, requirements, level1)
    skipped = [r for r, ok in zip(requirements, mask, strict=True) if not ok]
    if len(skipped) == len(requirements):
        check_reachable(config, requirements[:1], level1)  # raises, naming the ranges
    kept = [r for r, ok in zip(requirements, mask, strict=True) if ok]
    return with_requirements(config, kept), tuple(kept), skipped


def with_requirements(
    config: ExperimentConfig, requirements: Sequence[dict[str, float]]
) -> ExperimentConfig:
    """``config`` whose goal set is ``requirements`` (``goal.targets``, ``second_targets``)."""
    goal = config.goal
    second = goal.second_coefficient
    return dataclasses.replace(
        config,
        goal=dataclasses.replace(
            goal,
            targets=tuple(r[goal.coefficient] for r in requirements),
            second_targets=tuple(r[second] for r in requirements) if second else (),
        ),
    )


def _reused_goals(
    run_dir: Path | None,
    config: ExperimentConfig,
    requirements: Sequence[dict[str, float]],
    seed: int,
) -> tuple[dict[int, dict[str, Any]], list[tuple[int, dict[str, float]]]]:
    """The entries of the goals already complete in ``run_dir``, and the (index, goal) to learn."""
    entries: dict[int, dict[str, Any]] = {}
    todo: list[tuple[int, dict[str, float]]] = []
    for i, req in enumerate(requirements):
        done = None
        if run_dir is not None:
            goal_dir = run_dir / goal_dir_name(i)
            done = reusable_summary(
                goal_dir, goal_config(config, req), seed, needs=[COEFFICIENTS_NAME]
            )
            refined = None if done is not None else recorded_refinement(goal_dir)
            if refined:  # learned on demand at a tighter goal region: kept as it was
                cfg = goal_config(config, req, refined)
                done = reusable_summary(goal_dir, cfg, seed, needs=[COEFFICIENTS_NAME])
        if done is not None:  # its evaluations in the set, as recorded when it was learned
            evals = done.get("set_aero_evaluations", 0)
            evals = evals if isinstance(evals, int) and not isinstance(evals, bool) else 0
            entries[i] = goal_entry(i, req, done, max(evals, 0), distinct_from_summary(done))
            entries[i]["reused"] = True
            if done.get("refined"):
                entries[i]["refined"] = done["refined"]
        else:
            todo.append((i, req))
    return entries, todo


def _write_goal(
    done: tuple[int, Any, dict[str, Any], int],
    config: ExperimentConfig,
    requirement: dict[str, float],
    run_dir: Path | None,
    refined: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Write one finished goal's directory (coefficients first, its summary last); its entry
    (with ``refined``, in both: what the goal changed of the set's configuration)."""
    from morphq._output import atomic_write
    from morphq.experiment.store.layout import summary_dict
    from morphq.experiment.store.write import write_run

    index, result, coeffs, evals = done
    distinct = _distinct_nodes(config, result)
    # both kept in the goal's summary for a resumed set's totals
    extra: dict[str, Any] = {"distinct_nodes": distinct, "set_aero_evaluations": int(evals)}
    if refined:
        extra["refined"] = dict(refined)
    if run_dir is not None:
        goal_dir = run_dir / goal_dir_name(index)
        goal_dir.mkdir(exist_ok=True)
        with atomic_write(goal_dir / COEFFICIENTS_NAME) as handle:
            np.savez(handle, **coeffs)
        write_run(goal_dir, result, extra=extra)
    summary = summary_dict(result)
    summary.update(extra)
    entry = goal_entry(index, requirement, summary, evals, distinct)
    if refined:
        entry["refined"] = dict(refined)
    return entry


def add_goal(
    run_dir: str | Path,
    requirement: dict[str, float],
    *,
    aero: Any = None,
    refined: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Learn one more requirement into a goal-set run directory (``morphq control``'s on-demand
    learning), and record it there.

    The goal is learned with the set's configuration and seed, so it shares the set's level-1
    nodes and, with ``grid.placement = "domain"``, the finer nodes of its neighbours' regions;
    an ``aero`` model that already knows the coefficients at those nodes (e.g. read from the
    set's ``coefficients.npz``) makes them cost nothing. Under the run directory's lock, the goal
    is written as ``goal_<k>/`` (k = the number of goals so far) like the set's own, then
    config.toml and summary.json are rewritten with it appended (its entry marked
    ``"learned_on_demand": true``, with its evaluations and time). ``refined``
    (:func:`goal_config`) learns it at a goal region tighter than the set's: its entry and its
    directory record it (``"refined"``), and the set's cross-check and a rerun read it there.
    Where such a goal's run stops short (no node of a finer level within its region), it is
    learned again with :data:`FINER_NODES` times the nodes on every level after the first.

    Returns
    -------
    dict
        The goal's entry in summary.json.

    Raises
    ------
    ValueError
        For a directory that is not a goal set, one in use by another process, or a
        requirement the box cannot meet (:func:`check_reachable`).
    """
    from morphq.aero.model import make_model
    from morphq.experiment.config import config_to_dict
    from morphq.experiment.goalset_summary import RECORD_NAME, read_goal_set, record
    from morphq.experiment.store.layout import SUMMARY_NAME
    from morphq.experiment.store.lock import claim
    from morphq.experiment.store.write import write_config

    run = Path(run_dir)
    t0 = time.perf_counter()
    with claim(run, "RUN"):
        path = run / SUMMARY_NAME
        summary, config, _ = read_goal_set(run)  # every entry cross-checked
        seed = int(summary["seed"])
        req = {k: float(requirement[k]) for k in summary["requirement"]}
        model = make_model(config.aero) if aero is None else aero
        before = int(model.evaluations)
        level1 = level1_coefficients(config, model, seed)
        check_reachable(config, [req], level1)
        refined = _reachable_refinement(config, req, refined, level1)
        requirements = [dict(g["requirement"]) for g in summary["goals"]] + [req]
        index = len(requirements) - 1
        config = with_requirements(config, requirements)
        done = run_goal(config, seed, index, req, model, refined=refined)
        if refined and "finer_nodes" not in refined and _short(done[1], config):
            # its region holds no node of a finer level: more nodes there (along the band)
            refined = {**refined, "finer_nodes": FINER_NODES}
            done = run_goal(config, seed, index, req, model, refined=refined)
        entry = _write_goal(done, config, req, run, refined)
        entry["aero_evaluations"] = int(model.evaluations) - before
        entry["learned_on_demand"] = True
        entry["wall_time_s"] = time.perf_counter() - t0
        _append_goal(summary, entry, requirements, config_to_dict(config))
        write_config(run, config)
        write_summary(run / RECORD_NAME, record(config, seed))  # the set, as it now is
        write_summary(path, summary)
    return entry


#: The factor on the node count of the levels after the first for a goal learned on demand
#: whose tighter region (:func:`add_goal`) holds no node of a finer level.
FINER_NODES = 4


def _reachable_refinement(
    config: ExperimentConfig,
    req: dict[str, float],
    refined: dict[str, Any] | None,
    level1: dict[str, Any],
) -> dict[str, Any] | None:
    """``refined`` where some level-1 node lies within its region (what learning needs); else
    the same cm tolerance at the set's own ``initial_range`` (its weight scaled to match);
    else None (learned as the set's goals are)."""
    tries = [refined] if refined else []
    if refined and "initial_range" in refined:
        rest = {k: v for k, v in refined.items() if k != "initial_range"}
        if "second_weight" in rest:
            scale = float(config.goal.initial_range) / float(refined["initial_range"])
            rest["second_weight"] = float(rest["second_weight"]) * scale
        tries.append(rest)
    for r in tries:
        if r and reachable_mask(goal_config(config, req, r), [req], level1)[0]:
            return r
    return None


def _short(result: Any, config: ExperimentConfig) -> bool:
    """Whether a goal's run stopped short: before its last level, or without a pseudogoal
    there (no node of its finest level within its goal region)."""
    levels = result.levels
    return len(levels) < config.multiresolution.levels or not bool(np.any(levels[-1].goal))


def _append_goal(
    summary: dict[str, Any],
    entry: dict[str, Any],
    requirements: Sequence[dict[str, float]],
    config: dict[str, Any],
) -> None:
    """A goal set's summary with one more goal: its entry, counts, ranges and totals."""
    summary["goals"].append(entry)
    summary["n_goals"] = len(summary["goals"])
    names = list(summary["requirement"])
    summary["learned_range"] = {
        k: [min(r[k] for r in requirements), max(r[k] for r in requirements)] for k in names
    }
    e2e = [g["end_to_end_success"] for g in summary["goals"]]
    e2e = [v for v in e2e if v is not None]
    summary["end_to_end_min"] = min(e2e) if e2e else None
    summary["end_to_end_mean"] = float(np.mean(e2e)) if e2e else None
    summary["goals_with_full_success"] = sum(1 for v in e2e if v >= 1.0)
    summary["aero_evaluations"] = int(summary["aero_evaluations"]) + int(entry["aero_evaluations"])
    summary["separate_runs_aero_evaluations"] = int(
        summary["separate_runs_aero_evaluations"]
    ) + int(entry["distinct_nodes"])
    summary["config"] = config
    summary.setdefault("files", {}).setdefault("goals", []).append(entry["dir"])
    summary["learned_on_demand"] = [
        g["index"] for g in summary["goals"] if g.get("learned_on_demand")
    ]


def condition_dir_name(alpha: float) -> str:
    """Directory of the goal set learned at incidence ``alpha`` (degrees): ``alpha_<a>``."""
    return f"alpha_{float(alpha):g}"


def condition_config(config: ExperimentConfig, alpha: float) -> ExperimentConfig:
    """``config`` at the fixed incidence ``alpha`` (degrees).

    Raises
    ------
    ValueError
        If the incidence is a state axis of ``config`` (the controller then moves it itself).
    """
    if "incidence" in config.problem.state:
        raise ValueError(
            "--alpha: incidence is a state axis of this configuration (the controller moves "
            "it); --alpha learns goal sets at fixed incidences, for a state without it"
        )
    return dataclasses.replace(
        config, problem=dataclasses.replace(config.problem, incidence=float(alpha))
    )


def open_conditions(
    run_dir: str | Path,
    config: ExperimentConfig,
    alphas: Sequence[float],
    seed: int,
    *,
    force: bool = False,
) -> Any:
    """Claim ``run_dir`` for the goal sets of ``config`` at incidences ``alphas`` and record
    them (:func:`~morphq.experiment.goalset_summary.open_recorded`); the lock, held to the end.

    The same run (configuration, goals, seed, incidences) is resumed: each ``alpha_<a>`` goal
    set reuses its finished goals. Another run, or other files, is refused unless ``force``,
    which removes what it left.

    Raises
    ------
    ValueError
        For a directory another process holds, or one holding something else without ``force``.
    """
    from morphq.experiment.goalset_summary import conditions_record, open_recorded

    mine = conditions_record(config, seed, alphas)
    return open_recorded(run_dir, mine, config, force=force)


def write_conditions(
    run_dir: str | Path, config: ExperimentConfig, alphas: Sequence[float], seed: int
) -> dict[str, Any]:
    """Write the summary.json of a run of goal sets at several incidences (``--alpha``).

    Each goal set is ``alpha_<a>/`` (:func:`condition_dir_name`), learned by
    :func:`learn_goals` with :func:`condition_config`; they share the configuration, the seed
    and so their nodes (an evaluation is at one incidence, so no coefficient is shared). Read
    back, checked, by :meth:`morphq.experiment.conditions.FlightConditions.from_run`.
    """
    from morphq.experiment.goalset_summary import conditions_record
    from morphq.experiment.store.layout import SUMMARY_NAME
    from morphq.experiment.store.read import read_summary

    run = Path(run_dir)
    conditions = []
    for a in alphas:
        name = condition_dir_name(a)
        sub = read_summary(run / name / SUMMARY_NAME)
        conditions.append(
            {
                "alpha": float(a),
                "dir": name,
                "n_goals": sub["n_goals"],
                "aero_evaluations": sub["aero_evaluations"],
                "end_to_end_min": sub.get("end_to_end_min"),
            }
        )
    summary = {
        "schema_version": 1,
        "name": config.name,
        "state": list(config.problem.state),
        "requirement": list(config.goal.requirements()[0]),
        "conditions": conditions,
        "aero_evaluations": sum(int(c["aero_evaluations"]) for c in conditions),
        **conditions_record(config, seed, alphas),
    }
    write_summary(run / SUMMARY_NAME, summary)
    return summary
