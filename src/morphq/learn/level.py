"""One level of the multiresolution learner: its working state, its nodes and values, its
pauses, its snapshots and its result (Lampton, Valasek & Kumar 2011, Secs. 3-5; METHOD.md
sections 3-6).

:func:`morphq.learn.driver.learn` runs the levels in turn with these pieces: :func:`new_level`
builds level j (region, nodes, objective values, neighbour table, carried-over Q),
:func:`level_mdp` its MDP, :func:`pause` runs the two stopping tests after every batch of
episodes, :func:`snapshot` and :func:`restore` turn the working state into a resumable
:class:`~morphq.learn.records.RunState` and back, :func:`finish_level` into a
:class:`~morphq.learn.records.LevelResult`.

Level 1 covers the whole box D, so its nodes depend only on the configuration and the seed:
:func:`first_level_nodes` rebuilds them without learning (the Gymnasium environment of level 1,
the goal-set targets), with :func:`level_node_rng`, the node generator the driver gives level j
(child ``1 + j`` of ``np.random.SeedSequence(seed).spawn(2 + M)``; the driver's module
docstring, "Randomness").
"""

from __future__ import annotations

import math
from dataclasses import fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from morphq._validate import check_int
from morphq._version import __version__
from morphq.grid.neighbors import directional_neighbors
from morphq.grid.points import domain_nodes, sample_nodes
from morphq.learn.config import LearnerConfig
from morphq.learn.mdp import GridMDP, make_mdp
from morphq.learn.objective import Objective, evaluate_objective, objective_name
from morphq.learn.qlearning import greedy_policy
from morphq.learn.records import LevelResult, LevelState, PauseRecord, RunState
from morphq.learn.refine import carry_over, next_region, spacing_ratio
from morphq.learn.stopping import (
    SuccessEstimate,
    exact_success,
    level_converged,
    monte_carlo_success,
    policy_change,
    success_met,
)

__all__ = [
    "build_level",
    "describe_values",
    "evaluate_values",
    "finish_level",
    "first_level_nodes",
    "level_mdp",
    "level_node_rng",
    "new_level",
    "pause",
    "restore",
    "snapshot",
]


def level_node_rng(seed: int, levels: int, level: int) -> np.random.Generator:
    """The generator of level ``level``'s nodes in a run of ``levels`` levels and seed ``seed``.

    Parameters
    ----------
    seed : int
        The experiment seed (>= 0).
    levels : int
        M, the run's number of levels (``config.multiresolution.levels``).
    level : int
        j, 1 .. M.

    Returns
    -------
    numpy.random.Generator
        ``default_rng(SeedSequence(seed).spawn(2 + M)[1 + j])``, a fresh generator each call.
    """
    seed = check_int("seed", seed, 0, None)
    levels = check_int("levels", levels, 1, None)
    level = check_int("level", level, 1, levels)
    children = np.random.SeedSequence(seed).spawn(2 + levels)
    return np.random.default_rng(children[1 + level])


def first_level_nodes(config: LearnerConfig, seed: int) -> NDArray[np.float64]:
    """The ``grid.nodes[0]`` nodes of level 1 of ``learn(objective, config, seed)``.

    Parameters
    ----------
    config : LearnerConfig
        A :class:`~morphq.learn.config.LearnerConfig` or an experiment configuration: its box
        ``problem.lower``/``upper``, ``grid.method``, ``grid.nodes[0]`` and
        ``multiresolution.levels`` are read.
    seed : int
        The experiment seed; only the randomised generators (``scrambled_halton``, ``sobol``,
        ``random``) depend on it.

    Returns
    -------
    ndarray, shape (grid.nodes[0], N)
        The nodes in D, in the units of the box, in the driver's order.

    Examples
    --------
    >>> from morphq.learn.config import BoxConfig, GoalConfig, GridConfig, LearnerConfig
    >>> from morphq.learn.config import MultiresConfig
    >>> cfg = LearnerConfig(problem=BoxConfig(lower=(0.0, 0.0), upper=(1.0, 2.0)),
    ...                     goal=GoalConfig(target=1.0, initial_range=0.1),
    ...                     grid=GridConfig(nodes=(5, 9)), multiresolution=MultiresConfig(levels=2))
    >>> first_level_nodes(cfg, seed=0).shape
    (5, 2)
    """
    lower = np.asarray(config.problem.lower, dtype=np.float64)
    upper = np.asarray(config.problem.upper, dtype=np.float64)
    rng = level_node_rng(seed, config.multiresolution.levels, 1)
    return sample_nodes(config.grid.method, config.grid.nodes[0], lower, upper, seed=rng)


def evaluate_values(
    objective: Objective, nodes: NDArray[np.float64]
) -> tuple[NDArray[np.float64], int]:
    """The objective at the nodes and how many evaluations it cost.

    An objective with an ``evaluations`` count (the airfoil's, whose model caches) reports its
    own; any other costs one evaluation per node.
    """
    before = getattr(objective, "evaluations", None)
    values = evaluate_objective(objective, nodes)
    if before is None:
        return values, int(nodes.shape[0])
    return values, int(objective.evaluations) - int(before)  # type: ignore[attr-defined]


# --------------------------------------------------------------------------- the driver


def build_level(
    config: LearnerConfig,
    level: int,
    region: NDArray[np.float64],
    objective: Objective,
    node_rng: np.random.Generator,
    previous: LevelResult | None,
) -> LevelState:
    lower = np.asarray(config.problem.lower, dtype=np.float64)
    upper = np.asarray(config.problem.upper, dtype=np.float64)
    if config.grid.placement == "domain" and level > 1:
        nodes = domain_nodes(
            config.grid.method, config.grid.nodes[level - 1], region, lower, upper, seed=node_rng
        )
    else:
        nodes = sample_nodes(
            config.grid.method, config.grid.nodes[level - 1], region[0], region[1], seed=node_rng
        )
    values, evals = evaluate_values(objective, nodes)
    neighbors = np.ascontiguousarray(directional_neighbors(nodes, lower, upper), dtype=np.int64)
    n_act = neighbors.shape[1]
    if previous is None:
        q = np.zeros((nodes.shape[0], n_act))
    else:
        mr = config.multiresolution
        q = carry_over(
            mr.carry_over,
            previous,
            nodes,
            lower,
            upper,
            k=mr.idw_neighbors,
            ratio=spacing_ratio(previous.nodes.shape[0], previous.region, nodes.shape[0], region),
        )
    return LevelState(
        level=level,
        region=region,
        nodes=nodes,
        values=values,
        neighbors=neighbors,
        q=q,
        noted=np.zeros(q.shape, dtype=np.bool_),
        policy=None,
        aero_evaluations=evals,
    )


def _copies(state: LevelState) -> dict[str, Any]:
    """The :class:`LevelState` fields of ``state`` (a RunState too), arrays copied."""
    out = {f.name: getattr(state, f.name) for f in fields(LevelState)}
    return {k: v.copy() if isinstance(v, np.ndarray) else v for k, v in out.items()}


def snapshot(
    work: LevelState,
    config: Any,
    seed: int,
    finished: list[LevelResult],
    rng: np.random.Generator,
    elapsed: float,
) -> RunState[Any]:
    """A :class:`RunState` of the level in progress; its arrays are copies."""
    assert work.policy is not None
    return RunState(
        **_copies(work),
        config=config,
        seed=seed,
        finished=tuple(finished),
        elapsed_s=elapsed,
        rng_state=dict(rng.bit_generator.state),
        version=__version__,
    )


def restore(state: RunState[Any]) -> LevelState:
    """The working state of the level a snapshot was taken in (arrays copied)."""
    return LevelState(**_copies(state))


def finish_level(work: LevelState, goal: NDArray[np.bool_], goal_range: float) -> LevelResult:
    last_delta = work.history[-1].policy_change if work.history else math.nan
    q = work.q.copy()
    return LevelResult(
        level=work.level,
        region=work.region,
        nodes=work.nodes,
        values=work.values,
        neighbors=work.neighbors,
        q=q,
        goal=goal,
        goal_range=goal_range,
        pseudogoals=int(np.count_nonzero(goal)),
        episodes=work.episodes,
        first_success_episode=work.first_success_episode,
        success=work.last_success.success,
        success_low=work.last_success.low,
        success_high=work.last_success.high,
        success_method=work.last_success.method,
        policy_change=last_delta,
        stop_reason=work.stop_reason or "budget",
        q_updates=work.q_updates,
        aero_evaluations=work.aero_evaluations,
        wall_time_s=work.wall_time_s,
        history=work.history,
        noted=work.noted.copy(),
    )


def pause(
    work: LevelState,
    mdp: GridMDP,
    config: LearnerConfig,
    rng: np.random.Generator,
) -> LevelState:
    """The two stopping tests (METHOD.md section 5) at a pause: the state after it, whose
    ``history`` ends with this pause's record.

    The greedy policy (eq. 6) after the batch is compared with the previous pause's; the
    success is :func:`morphq.learn.stopping.monte_carlo_success` (rollouts drawn from the
    learning generator ``rng``, right after the batch's episodes) or the exact success.
    """
    policy = greedy_policy(work.q, work.noted)
    st, lc = config.stopping, config.level_learning(work.level)
    delta = math.nan if work.policy is None else policy_change(work.policy, policy, mdp.nongoal)
    if st.exact:
        est = exact_success(mdp.agent(work.q, work.noted), mdp.nongoal, lc.max_steps)
    else:
        agent = mdp.agent(work.q, work.noted)
        est = monte_carlo_success(agent, mdp.nongoal, st.rollouts, lc.max_steps, rng)
    first = work.first_success_episode
    if first is None and success_met(est.success, st.success):
        first = work.episodes
    record = PauseRecord(
        level=work.level,
        episode=work.episodes,
        policy_change=delta,
        success=est.success,
        success_low=est.low,
        success_high=est.high,
        q_updates=work.q_updates,
    )
    stop = work.stop_reason
    if level_converged(delta, est.success, st):
        stop = "converged"
    elif work.episodes >= lc.episodes:
        stop = "budget"
    return replace(
        work,
        policy=policy,  # the first pause only stores pi_1
        last_success=est,
        first_success_episode=first,
        history=(*work.history, record),
        stop_reason=stop,
    )


def describe_values(objective: Objective) -> str:
    """What the level values are, for messages: the objective's ``description`` (the airfoil's
    coefficient name) or its name."""
    description = getattr(objective, "description", None)
    if isinstance(description, str):
        return description
    return f"the objective {objective_name(objective)}"


def new_level(
    config: LearnerConfig,
    level: int,
    finished: list[LevelResult],
    objective: Objective,
    node_rng: np.random.Generator,
) -> LevelState:
    """Build level ``level``: its region from the previous level (D for level 1), its nodes."""
    lower = np.asarray(config.problem.lower, dtype=np.float64)
    upper = np.asarray(config.problem.upper, dtype=np.float64)
    previous = finished[-1] if finished else None
    if previous is None:
        region = np.stack([lower, upper])
    else:
        region = next_region(previous, lower, upper, config.multiresolution.margin)
    return build_level(config, level, region, objective, node_rng, previous)


def level_mdp(
    work: LevelState, config: LearnerConfig, goal_range: float, objective: Objective
) -> tuple[GridMDP, LevelState]:
    """The level's MDP, and the state with a level without pseudogoals or without non-goal
    nodes marked stopped."""
    mdp = make_mdp(work.values, work.neighbors, config.goal.target, goal_range)
    if not mdp.goal.any():
        if work.level == 1:
            raise ValueError(
                f"no level-1 node reaches the goal: goal.target = {config.goal.target:g} "
                f"+- goal.initial_range = {config.goal.initial_range:g}, but "
                f"{describe_values(objective)} on the {mdp.n} level-1 nodes spans "
                f"[{work.values.min():.6g}, {work.values.max():.6g}]"
            )
        none = SuccessEstimate(0.0, 0.0, 0.0, 0, "none")
        return mdp, replace(work, stop_reason="no_pseudogoals", last_success=none)
    if mdp.nongoal.size == 0:
        every = SuccessEstimate(1.0, 1.0, 1.0, 0, "exact")
        return mdp, replace(work, stop_reason="all_goal", last_success=every)
    return mdp, work
