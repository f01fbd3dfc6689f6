"""The multiresolution driver: levels of Q-learning on ever finer node sets around the goal.

:func:`learn` runs the whole algorithm of Lampton, Valasek & Kumar (2011), Secs. 4, 5 and 7,
as restated by METHOD.md sections 5-7, on any objective over a box D:

1. Level j has a box region R_j (R_1 = D), ``grid.nodes[j-1]`` nodes from the point generator
   scaled into R_j (:func:`morphq.grid.points.sample_nodes`), the objective's value at each
   node (for the airfoil, a coefficient of the aerodynamic model; see :mod:`morphq.airfoil`),
   the directional-neighbour table normalised by D
   (:func:`morphq.grid.neighbors.directional_neighbors`) and the goal range
   ``gr_j = gr_1 * gf**(j-1)``.
2. It learns by one-step Q-learning (:mod:`morphq.learn.qlearning`) in batches of
   ``pause_every`` episodes; at every pause the stopping tests of :mod:`morphq.learn.stopping`
   run, and the level stops when both are met or after its episode budget.
3. ``R_{j+1}`` and the carry-over of Q to its nodes come from :mod:`morphq.learn.refine`.
4. After the last level the controller is verified exactly (:mod:`morphq.learn.verify`: every
   level-1 start weighted by its share of D, with the failure classes); with
   ``refine.enabled`` nodes are added where it fails and learning continues
   (:mod:`morphq.learn.repair`); then the hierarchical controller's end-to-end success from
   uniformly drawn states in D is measured (:mod:`morphq.learn.controller`).

Randomness. ``np.random.SeedSequence(seed).spawn(2 + M)`` gives three kinds of children: child
0 feeds the **learning generator** (episodes, exploration and the Monte Carlo rollouts, in that
order, one stream across all levels), child 1 the end-to-end evaluation, children 2.. the node
generator of each level (used only by the randomised generators). The learning generator's
``bit_generator.state`` is saved in every :class:`RunState` snapshot, so a run resumed from a
pause continues the same stream and ends with the same result as an uninterrupted run.

:func:`learn` is pure apart from its observer and the objective: it prints nothing and writes
no file.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any, TypeVar

import numpy as np

from morphq._validate import check_int
from morphq._version import __version__
from morphq.learn.config import LearnerConfig
from morphq.learn.controller import HierarchicalController, end_to_end_breakdown
from morphq.learn.failures import Verification
from morphq.learn.level import (
    evaluate_values,
    finish_level,
    level_mdp,
    level_node_rng,
    new_level,
    pause,
    restore,
    snapshot,
)
from morphq.learn.mdp import make_mdp
from morphq.learn.objective import Objective, check_objective, goal_objective
from morphq.learn.qlearning import run_episodes
from morphq.learn.records import (
    END_TO_END_TRIALS,
    ExperimentResult,
    LevelResult,
    LevelState,
    NullObserver,
    Observer,
    RunState,
)
from morphq.learn.repair import refine_levels
from morphq.learn.verify import optimal_misses, verify_controller

__all__ = ["learn"]

C = TypeVar("C", bound=LearnerConfig)


def _check_resume(resume: Any, config: Any, seed: int) -> None:
    if not isinstance(resume, RunState):
        raise TypeError(f"resume must be a RunState, got {type(resume).__name__}")
    if resume.config != config or resume.seed != seed:
        raise ValueError(
            f"resume must come from a run with the same config and seed (seed {seed}), got "
            f"a state of seed {resume.seed} and config {resume.config.name!r}"
            + ("" if resume.config == config else " with different settings")
        )


@dataclass
class _Run:
    """What stays fixed while the levels run: config, seed, generator, observer, clock."""

    config: Any
    seed: int
    rng: np.random.Generator
    observer: Any
    t_start: float
    elapsed0: float
    finished: list[LevelResult] = field(default_factory=list)

    def notify(self, name: str, *args: Any) -> None:
        fn = getattr(self.observer, name, None)
        if fn is not None:
            fn(*args)


def _run_level(
    run: _Run, work: LevelState, goal_range: float, objective: Objective, t_level: float
) -> LevelResult:
    """Learn one level in batches of ``pause_every`` episodes until it stops (the level's wall
    time counts from ``t_level``, on top of what a resumed level had spent)."""
    config, st = run.config, run.config.stopping
    base_wall = work.wall_time_s
    mdp, work = level_mdp(work, config, goal_range, objective)
    lc = config.level_learning(work.level)  # this level's learning rate, discount, limits
    run.notify("level_started", work.level, mdp.n, lc.episodes, goal_range)
    while work.stop_reason is None:
        batch = min(st.pause_every, lc.episodes - work.episodes)
        updates = run_episodes(mdp.agent(work.q, work.noted), mdp.episodes(batch, lc), run.rng)
        work = replace(work, episodes=work.episodes + batch, q_updates=work.q_updates + updates)
        work = pause(work, mdp, config, run.rng)
        work = replace(work, wall_time_s=base_wall + time.perf_counter() - t_level)
        elapsed = run.elapsed0 + time.perf_counter() - run.t_start
        state = snapshot(work, config, run.seed, run.finished, run.rng, elapsed)
        run.notify("paused", state, work.history[-1])
    work = replace(work, wall_time_s=base_wall + time.perf_counter() - t_level)
    result = finish_level(work, mdp.goal, goal_range)
    run.notify("level_finished", result)
    return result


def _optimum_misses(levels: tuple[LevelResult, ...], config: Any) -> list[int]:
    """Per level, the non-goal nodes from which the greedy policy of Q* (value iteration at
    the level's discount) fails: where it is not 0 the graph itself misses the goal."""
    out = []
    for lev in levels:
        lc = config.level_learning(lev.level)
        if not lev.goal.any():
            out.append(int(np.count_nonzero(~lev.goal)))
            continue
        mdp = make_mdp(lev.values, lev.neighbors, config.goal.target, lev.goal_range)
        misses = optimal_misses(mdp, lc.discount, lc.max_steps)
        out.append(int(misses.size))
    return out


def _verify_or_refine(
    run: _Run, objective: Objective
) -> tuple[tuple[LevelResult, ...], Verification, dict[str, Any] | None]:
    """The exact verification of the learned controller; with ``refine.enabled``, after the
    failure-driven refinement (:mod:`morphq.learn.repair`) it ends."""
    config = run.config
    levels = tuple(run.finished)
    lower = np.asarray(config.problem.lower, dtype=np.float64)
    upper = np.asarray(config.problem.upper, dtype=np.float64)
    if config.refine.enabled:

        def evaluate(points: np.ndarray) -> tuple[np.ndarray, int]:
            return evaluate_values(objective, points)

        def refined(record: Any, before: float) -> None:
            run.notify("refined", record, before)

        levels, record, verification = refine_levels(
            levels, config, lower, upper, evaluate, run.rng, refined
        )
        return levels, verification, record.to_dict()
    steps = [config.level_learning(j).max_steps for j in range(1, len(levels) + 1)]
    verification = verify_controller(
        levels,
        lower,
        upper,
        config.goal.target,
        config.goal_ranges()[-1],
        steps,
        goal_ranges=[lev.goal_range for lev in levels],
    )
    return levels, verification, None


def _summarise(
    run: _Run, objective: Objective, eval_rng: np.random.Generator, trials: int
) -> ExperimentResult[Any]:
    """The exact verification (and refinement), the hierarchical controller's sampled
    end-to-end success, and the run's totals."""
    config = run.config
    levels, verification, refinement = _verify_or_refine(run, objective)
    verified = verification.to_dict(levels)
    verified["optimum_misses"] = _optimum_misses(levels, config)
    controller = HierarchicalController.from_levels(levels, config)
    e2e, e2e_last = end_to_end_breakdown(controller, trials, eval_rng)
    total_nodes = sum(int(lev.nodes.shape[0]) for lev in levels)
    return ExperimentResult(
        config=config,
        seed=run.seed,
        levels=levels,
        end_to_end_success=e2e.success,
        end_to_end_low=e2e.low,
        end_to_end_high=e2e.high,
        end_to_end_trials=e2e.trials,
        total_nodes=total_nodes,
        total_state_action_pairs=2 * config.problem.ndim * total_nodes,
        total_episodes=sum(lev.episodes + lev.refine_episodes for lev in levels),
        aero_evaluations=sum(lev.aero_evaluations + lev.refine_aero_evaluations for lev in levels),
        q_updates=sum(lev.q_updates for lev in levels),
        wall_time_s=run.elapsed0 + time.perf_counter() - run.t_start,
        version=__version__,
        end_to_end_last_level=e2e_last,
        end_to_end_exact=verification.end_to_end,
        end_to_end_exact_last_level=verification.last_level,
        verification=verified,
        refinement=refinement,
    )


def learn(
    objective: Objective,
    config: C,
    seed: int = 0,
    *,
    observer: Observer | None = None,
    resume: RunState[C] | None = None,
    end_to_end_trials: int = END_TO_END_TRIALS,
) -> ExperimentResult[C]:
    """Learn, by multiresolution Q-learning, to drive ``objective`` to its goal within a box.

    Parameters
    ----------
    objective : callable
        ``objective(points (n, N)) -> (n,)`` finite values, evaluated once per level on that
        level's nodes (in the units of D, columns in the order of the box's axes; it receives a
        copy). It may carry an ``evaluations`` count (reported as ``aero_evaluations``; else
        one per node) and a ``description`` for messages. Pass the same one again to resume.
        To run in other processes it must be picklable.
    config : LearnerConfig
        The box D (``problem``), the goal (``goal.target``, ``goal.initial_range``) and how to
        learn (``grid``, ``multiresolution``, ``learning``, ``stopping``, ``refine``); the
        airfoil's :class:`~morphq.airfoil.config.ExperimentConfig` is one.
    seed : int
        Seed >= 0 of all randomness (see the module docstring).
    observer : Observer, optional
        Receives ``level_started``, ``paused`` (with a :class:`RunState` to checkpoint) and
        ``level_finished``; methods it lacks are skipped.
    resume : RunState, optional
        A snapshot from an earlier run with the same config and seed; the run continues from
        it and ends exactly as the uninterrupted run would (wall times and, if the objective
        caches, evaluation counts of later levels aside).
    end_to_end_trials : int
        States drawn uniformly in D for the end-to-end success.

    Returns
    -------
    ExperimentResult
        With ``config`` the configuration given.

    Raises
    ------
    TypeError
        If ``objective`` is not callable, ``resume`` not a RunState, or the objective's output
        not real numbers.
    ValueError
        For a bad seed, a resume state of another config or seed, an objective whose output is
        not one finite value per state, or a goal that no level-1 node reaches (naming
        goal.target, goal.initial_range and the range of values seen).

    Examples
    --------
    >>> import functools, numpy as np
    >>> from morphq.learn import BoxConfig, GoalConfig, GridConfig, LearnerConfig, MultiresConfig
    >>> cfg = LearnerConfig(problem=BoxConfig(lower=(0.0, 0.0), upper=(1.0, 1.0)),
    ...                     goal=GoalConfig(target=1.0, initial_range=0.1),
    ...                     grid=GridConfig(nodes=(50, 100)), multiresolution=MultiresConfig(levels=2))
    >>> result = learn(functools.partial(np.sum, axis=1), cfg, seed=0)  # doctest: +SKIP
    """
    check_objective(objective)
    objective = goal_objective(objective, config.goal)  # two coefficients: their distance
    seed = check_int("seed", seed, 0, None)
    end_to_end_trials = check_int("end_to_end_trials", end_to_end_trials, 1, None)
    if resume is not None:
        _check_resume(resume, config, seed)
    children = np.random.SeedSequence(seed).spawn(2 + config.multiresolution.levels)
    run = _Run(
        config=config,
        seed=seed,
        rng=np.random.default_rng(children[0]),
        observer=observer if observer is not None else NullObserver(),
        t_start=time.perf_counter(),
        elapsed0=0.0,
    )
    work: LevelState | None = None
    if resume is not None:
        run.finished = list(resume.finished)
        work = restore(resume)
        run.rng.bit_generator.state = resume.rng_state
        run.elapsed0 = resume.elapsed_s
    ranges = config.goal_ranges()
    for level in range(1 if work is None else work.level, config.multiresolution.levels + 1):
        t_level = time.perf_counter()
        if work is None:
            node_rng = level_node_rng(seed, config.multiresolution.levels, level)
            work = new_level(config, level, run.finished, objective, node_rng)
        result = _run_level(run, work, ranges[level - 1], objective, t_level)
        run.finished.append(result)
        work = None
        if result.stop_reason == "no_pseudogoals":
            break
    return _summarise(run, objective, np.random.default_rng(children[1]), end_to_end_trials)
