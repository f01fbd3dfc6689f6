"""The multiresolution driver: levels of Q-learning on ever finer node sets around the goal.

:func:`run_experiment` runs the whole algorithm of Lampton, Valasek & Kumar (2011), Secs. 4,
5 and 7, as restated by METHOD.md sections 5-7:

1. Level j has a box region R_j (R_1 = D), ``grid.nodes[j-1]`` nodes from the point generator
   scaled into R_j (:func:`morphq.grids.sample_nodes`), the goal coefficient at each node from
   the aerodynamic model (or the value of a user objective, ``objective=``; see
   :mod:`morphq.objective`), the directional-neighbour table normalised by D
   (:func:`morphq.neighbors.directional_neighbors`) and the goal range
   ``gr_j = gr_1 * gf**(j-1)``.
2. It learns by one-step Q-learning (:mod:`morphq.qlearning`) in batches of ``pause_every``
   episodes; at every pause the stopping tests of :mod:`morphq.stopping` run, and the level
   stops when both are met or after its episode budget.
3. ``R_{j+1}`` is the bounding box of level j's pseudogoals widened by ``margin`` node spacings
   of level j (:func:`morphq.grids.node_spacing` of ``v_j`` nodes in R_j, per axis) and clipped
   to D (:func:`next_region`); the new nodes' Q values are carried over from level j action
   by action (:func:`carry_over`).
4. After the last level the hierarchical controller's end-to-end success from uniformly drawn
   shapes in D is measured (:mod:`morphq.evaluation`).

Randomness. ``np.random.SeedSequence(seed).spawn(2 + M)`` gives three kinds of children: child
0 feeds the **learning generator** (episodes, exploration and the Monte Carlo rollouts, in that
order, one stream across all levels), child 1 the end-to-end evaluation, children 2.. the node
generator of each level (used only by the randomised generators). The learning generator's
``bit_generator.state`` is saved in every :class:`RunState` snapshot, so a run resumed from a
pause continues the same stream and ends with the same result as an uninterrupted run.

:func:`run_experiment` is pure apart from its observer: it prints nothing and writes no file.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011. Shepard, "A
two-dimensional interpolation function for irregularly-spaced data", ACM 1968 (inverse-distance
weighting).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array, check_int
from morphq.config import PARAMETERS, ExperimentConfig
from morphq.env import full_parameters, make_mdp
from morphq.qlearning import run_batch
from morphq.stopping import (
    SuccessEstimate,
    exact_success,
    level_converged,
    policy_change,
    success_from_wins,
    success_met,
)

if TYPE_CHECKING:  # pragma: no cover
    from morphq.aero import AeroModel

__all__ = [
    "END_TO_END_TRIALS",
    "ExperimentResult",
    "LevelResult",
    "Observer",
    "PauseRecord",
    "RunState",
    "carry_over",
    "idw_interpolate",
    "next_region",
    "run_experiment",
    "spacing_ratio",
]

#: Shapes drawn uniformly in D for the end-to-end success (Wilson half-width <= 0.003 at 98 %).
END_TO_END_TRIALS = 10_000

StopReason = Literal["converged", "budget", "no_pseudogoals", "all_goal"]


# --------------------------------------------------------------------------- records


@dataclass(frozen=True)
class PauseRecord:
    """One pause of a level (one row of history.csv)."""

    level: int  # 1-based level
    episode: int  # episodes done in this level at this pause
    policy_change: float  # delta_pi (NaN at the first pause, which only stores pi_1)
    success: float  # greedy success rate at this pause
    success_low: float  # 95 % Wilson interval of the success (exact: equal to success)
    success_high: float
    q_updates: int  # cumulative Q updates in this level


@dataclass(frozen=True, eq=False)
class LevelResult:
    """What one level learned and how it stopped."""

    level: int  # 1-based
    region: NDArray[np.float64]  # (2, N): lower, upper of R_j
    nodes: NDArray[np.float64]  # (n, N)
    values: NDArray[np.float64]  # (n,) goal coefficient at each node
    neighbors: NDArray[np.int64]  # (n, 2N), -1 for a boundary
    q: NDArray[np.float64]  # (n, 2N)
    goal: NDArray[np.bool_]  # (n,) pseudogoal mask
    goal_range: float  # gr_j
    pseudogoals: int  # number of pseudogoals
    episodes: int  # episodes used
    first_success_episode: int | None  # first pause episode whose success >= threshold
    success: float  # greedy success at the last pause
    success_low: float
    success_high: float
    success_method: str  # "monte_carlo" or "exact"
    policy_change: float  # delta_pi at the last pause (NaN if there was only one)
    stop_reason: str  # "converged" | "budget" | "no_pseudogoals" | "all_goal"
    q_updates: int
    aero_evaluations: (
        int  # distinct states not evaluated by an earlier level (fresh-model cache misses)
    )
    wall_time_s: float
    history: tuple[PauseRecord, ...]
    noted: NDArray[np.bool_]  # (n, 2N) boundaries noted while learning (read by the controller)


@dataclass(frozen=True, eq=False)
class ExperimentResult:
    """A whole multiresolution experiment."""

    config: ExperimentConfig
    seed: int
    levels: tuple[LevelResult, ...]
    end_to_end_success: float  # hierarchical controller from uniform shapes in D
    end_to_end_low: float  # 95 % Wilson interval
    end_to_end_high: float
    end_to_end_trials: int
    total_nodes: int  # sum of v_j over the levels run, eq. (4)
    total_state_action_pairs: int  # 2N * sum v_j, eq. (5)
    total_episodes: int
    aero_evaluations: int
    q_updates: int
    wall_time_s: float
    version: str  # morphq.__version__
    # share of the shapes that reached the final range through the last level's own policy
    # (the rest of the successes ended at a coarser level's node already within it)
    end_to_end_last_level: float = math.nan


@dataclass(frozen=True, eq=False)
class RunState:
    """Picklable snapshot of a run at a pause, from which :func:`run_experiment` resumes.

    ``stop_reason`` is set when the pause stopped the level (the next call finishes it and
    goes on with the next level). Arrays are copies owned by the snapshot.
    """

    config: ExperimentConfig
    seed: int
    level: int  # 1-based level in progress
    finished: tuple[LevelResult, ...]  # levels already finished
    region: NDArray[np.float64]
    nodes: NDArray[np.float64]
    values: NDArray[np.float64]
    neighbors: NDArray[np.int64]
    q: NDArray[np.float64]
    noted: NDArray[np.bool_]
    policy: NDArray[np.int64]  # greedy policy stored at this pause
    episodes: int
    q_updates: int
    history: tuple[PauseRecord, ...]
    first_success_episode: int | None
    last_success: SuccessEstimate
    stop_reason: str | None
    aero_evaluations: int  # of this level so far
    level_wall_time_s: float  # of this level so far
    elapsed_s: float  # of the whole run so far
    rng_state: dict[str, Any] = field(repr=False)  # learning generator's bit_generator.state
    version: str = ""


class Observer(Protocol):
    """Receives progress; every method is optional in practice (see :class:`NullObserver`)."""

    def level_started(self, level: int, nodes: int, budget: int, goal_range: float) -> None: ...
    def paused(self, state: RunState, record: PauseRecord) -> None: ...
    def level_finished(self, result: LevelResult) -> None: ...


class NullObserver:
    """An observer that does nothing (a base class for partial observers)."""

    def level_started(self, level: int, nodes: int, budget: int, goal_range: float) -> None:
        """Called when a level starts (or resumes)."""

    def paused(self, state: RunState, record: PauseRecord) -> None:
        """Called at every pause with a snapshot to checkpoint."""

    def level_finished(self, result: LevelResult) -> None:
        """Called when a level stops."""


# --------------------------------------------------------------------------- regions and carry-over


def next_region(
    pseudogoal_nodes: NDArray[np.float64],
    n_nodes: int,
    region: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    margin: float,
) -> NDArray[np.float64]:
    """R_{j+1}: the bounding box of level j's pseudogoals, widened, clipped to D.

    Parameters
    ----------
    pseudogoal_nodes : ndarray, shape (m, N), m >= 1
        Level j's pseudogoal coordinates.
    n_nodes : int
        v_j, the number of level-j nodes.
    region : ndarray, shape (2, N)
        R_j.
    lower, upper : ndarray, shape (N,)
        The domain D.
    margin : float
        Widening in node spacings of level j (``margin * node_spacing(v_j, R_j)`` per axis).

    Returns
    -------
    ndarray, shape (2, N)

    Notes
    -----
    Lampton, Valasek & Kumar (2011), Sec. 4; METHOD.md section 6 ("widened by a margin of about
    one node spacing of level j, clipped to D").
    """
    from morphq.grids import node_spacing, region_around

    spacing = node_spacing(n_nodes, region[0], region[1])
    return region_around(pseudogoal_nodes, lower, upper, margin * spacing)


def spacing_ratio(
    n_old: int, region_old: NDArray[np.float64], n_new: int, region_new: NDArray[np.float64]
) -> float:
    """Ratio of typical node spacings, new over old: ``(vol_new / n_new / (vol_old / n_old))**(1/N)``.

    The geometric mean over the axes of :func:`morphq.grids.node_spacing`'s per-axis ratios.
    The reward of a move (eq. 10) is about the coefficient's gradient times the move's length,
    so Q values learned on level j are on a reward scale this ratio times larger than level
    j+1's (METHOD.md section 9); ``carry_over="scaled"`` multiplies by it.
    """
    ndim = region_old.shape[1]
    vol_old = float(np.prod(region_old[1] - region_old[0]))
    vol_new = float(np.prod(region_new[1] - region_new[0]))
    return float((vol_new / n_new / (vol_old / n_old)) ** (1.0 / ndim))


def idw_interpolate(
    old_points: NDArray[np.float64],
    old_values: NDArray[np.float64],
    old_mask: NDArray[np.bool_],
    new_points: NDArray[np.float64],
    k: int,
    power: float = 2.0,
) -> NDArray[np.float64]:
    """Inverse-distance weighting of a table of values, column by column.

    Parameters
    ----------
    old_points : ndarray, shape (n, N)
        Where the values are known (already normalised coordinates).
    old_values : ndarray, shape (n, A)
    old_mask : ndarray of bool, shape (n, A)
        Which entries are known; the others take no part.
    new_points : ndarray, shape (m, N)
    k : int
        Number of nearest old points (by Euclidean distance) considered for each new point.
    power : float
        Weights ``1 / d**power`` (Shepard 1968).

    Returns
    -------
    ndarray, shape (m, A)
        For each new point and column, the weighted mean over those of its k nearest old
        points whose entry is known; an old point at distance 0 with a known entry gives its
        value exactly (the nearest such one if several); 0 when none of the k is known.
    """
    from scipy.spatial import cKDTree

    k = min(check_int("k", k, 1, None), old_points.shape[0])
    dist, idx = cKDTree(old_points).query(new_points, k=k)
    dist = np.asarray(dist, dtype=np.float64).reshape(new_points.shape[0], k)
    idx = np.asarray(idx, dtype=np.int64).reshape(new_points.shape[0], k)
    vals = old_values[idx]  # (m, k, A)
    known = old_mask[idx]  # (m, k, A)
    exact = dist == 0.0
    with np.errstate(divide="ignore"):
        w = np.where(exact, 0.0, dist ** (-power))[:, :, None] * known
    wsum = w.sum(axis=1)
    out = np.where(wsum > 0, (w * vals).sum(axis=1) / np.where(wsum > 0, wsum, 1.0), 0.0)
    # a coincident old point with a known entry is reproduced exactly
    hit = exact[:, :, None] & known  # (m, k, A)
    any_hit = hit.any(axis=1)
    if np.any(any_hit):
        first = hit.argmax(axis=1)  # nearest coincident known point (query is sorted by d)
        picked = np.take_along_axis(vals, first[:, None, :], axis=1)[:, 0, :]
        out = np.where(any_hit, picked, out)
    result: NDArray[np.float64] = out
    return result


def carry_over(
    scheme: str,
    old_nodes: NDArray[np.float64],
    old_q: NDArray[np.float64],
    old_neighbors: NDArray[np.int64],
    old_goal: NDArray[np.bool_],
    new_nodes: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    *,
    k: int = 4,
    ratio: float = 1.0,
) -> NDArray[np.float64]:
    """Initial Q table of level j+1 from level j's, action by action (METHOD.md section 6).

    Parameters
    ----------
    scheme : {"idw", "zero", "scaled"}
        ``"idw"``: inverse-distance weighting (power 2) over the ``k`` nearest level-j nodes in
        coordinates normalised by D; ``"zero"``: start from Q = 0 (no carry-over);
        ``"scaled"``: idw times ``ratio`` (:func:`spacing_ratio`, new over old).
    old_nodes, old_q, old_neighbors, old_goal : level j's nodes, Q, neighbours, pseudogoals.
    new_nodes : ndarray, shape (m, N)
    lower, upper : ndarray, shape (N,)
        The domain D.
    k : int
        Nearest level-j nodes used by idw.
    ratio : float
        Scale factor of ``"scaled"``.

    Returns
    -------
    ndarray, shape (m, 2N), float64, C-contiguous

    Notes
    -----
    What is interpolated is level j's *learned* table: ``Q(s, a)`` at every move that exists
    at a non-goal node, and 0 for every action of a pseudogoal (a terminal state has value 0;
    its Q row is never updated). A move without a neighbour at an old node was never learned
    and takes no part. The paper (Sec. 7.1) says only that "the action-values for the new
    states are interpolated from the previous discretization".
    """
    m, n_act = new_nodes.shape[0], old_q.shape[1]
    if scheme == "zero":
        return np.zeros((m, n_act))
    if scheme not in ("idw", "scaled"):
        raise ValueError(f"scheme must be one of 'idw', 'zero', 'scaled', got {scheme!r}")
    span = upper - lower
    learned = np.where(old_goal[:, None], 0.0, old_q)
    known = (old_neighbors >= 0) | old_goal[:, None]
    out = idw_interpolate((old_nodes - lower) / span, learned, known, (new_nodes - lower) / span, k)
    if scheme == "scaled":
        out = out * ratio
    return np.ascontiguousarray(out)


# --------------------------------------------------------------------------- the driver


@dataclass
class _Level:
    """Mutable working state of the level in progress."""

    level: int
    region: NDArray[np.float64]
    nodes: NDArray[np.float64]
    values: NDArray[np.float64]
    neighbors: NDArray[np.int64]
    q: NDArray[np.float64]
    noted: NDArray[np.bool_]
    policy: NDArray[np.int64] | None
    episodes: int = 0
    q_updates: int = 0
    history: list[PauseRecord] = field(default_factory=list)
    first_success_episode: int | None = None
    last_success: SuccessEstimate = field(
        default_factory=lambda: SuccessEstimate(math.nan, math.nan, math.nan, 0, "none")
    )
    stop_reason: str | None = None
    aero_evaluations: int = 0
    wall_time_s: float = 0.0


def _state_keys(aero: Any, params: NDArray[np.float64]) -> set[tuple[float, ...]] | None:
    """The model's cache keys of ``params`` (None for a model without ``_keys``)."""
    keys = getattr(aero, "_keys", None)
    if keys is None:
        return None
    return {tuple(row) for row in np.asarray(keys(params)).tolist()}


def _coefficients(
    aero: Any,
    points: NDArray[np.float64],
    config: ExperimentConfig,
    seen: set[tuple[float, ...]] | None = None,
) -> tuple[NDArray[np.float64], int]:
    """The goal coefficient at ``points`` and the number of evaluations they cost this run.

    With ``seen`` (the cache keys of the states of this run's earlier levels, updated here),
    the count is the number of distinct states not evaluated by an earlier level: what a fresh
    model's cache misses are in an uninterrupted run, whatever the model's cache held before
    (a resumed run starts with a cold cache and would otherwise count more).
    """
    before = int(aero.evaluations)
    params = full_parameters(points, config.problem)
    keys = _state_keys(aero, params) if seen is not None else None
    coeffs = aero.coefficients(params)
    name = config.goal.coefficient
    raw = np.asarray(getattr(coeffs, name), dtype=np.float64)
    bad = np.flatnonzero(~np.isfinite(raw))
    if bad.size:  # e.g. viscous XFOIL points that did not converge
        i = int(bad[0])
        shape = ", ".join(f"{p} {v:g}" for p, v in zip(PARAMETERS, params[i], strict=True))
        raise ValueError(
            f"the {config.aero.model} model gave no finite {name} at {bad.size} of "
            f"{raw.size} nodes (first: node {i}, {shape}); the learner needs a value at "
            f"every node"
        )
    values = check_finite_array(f"aerodynamic {name}", raw, ndim=1)
    if keys is not None and seen is not None:
        count = len(keys - seen)
        seen |= keys
        return values, count
    return values, int(aero.evaluations) - before


def _build_level(
    config: ExperimentConfig,
    level: int,
    region: NDArray[np.float64],
    aero: Any,
    node_rng: np.random.Generator,
    previous: LevelResult | None,
    objective: Callable[[NDArray[np.float64]], ArrayLike] | None = None,
    seen: set[tuple[float, ...]] | None = None,
) -> _Level:
    from morphq.grids import sample_nodes
    from morphq.neighbors import directional_neighbors

    lower = np.asarray(config.problem.lower, dtype=np.float64)
    upper = np.asarray(config.problem.upper, dtype=np.float64)
    nodes = sample_nodes(
        config.grid.method, config.grid.nodes[level - 1], region[0], region[1], seed=node_rng
    )
    if objective is None:
        values, evals = _coefficients(aero, nodes, config, seen)
    else:
        from morphq.objective import evaluate_objective

        values, evals = evaluate_objective(objective, nodes), int(nodes.shape[0])
    neighbors = np.ascontiguousarray(directional_neighbors(nodes, lower, upper), dtype=np.int64)
    n_act = neighbors.shape[1]
    if previous is None:
        q = np.zeros((nodes.shape[0], n_act))
    else:
        mr = config.multiresolution
        q = carry_over(
            mr.carry_over,
            previous.nodes,
            previous.q,
            previous.neighbors,
            previous.goal,
            nodes,
            lower,
            upper,
            k=mr.idw_neighbors,
            ratio=spacing_ratio(previous.nodes.shape[0], previous.region, nodes.shape[0], region),
        )
    return _Level(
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


def _snapshot(
    work: _Level,
    config: ExperimentConfig,
    seed: int,
    finished: list[LevelResult],
    rng: np.random.Generator,
    elapsed: float,
) -> RunState:
    from morphq import __version__

    assert work.policy is not None
    return RunState(
        config=config,
        seed=seed,
        level=work.level,
        finished=tuple(finished),
        region=work.region.copy(),
        nodes=work.nodes.copy(),
        values=work.values.copy(),
        neighbors=work.neighbors.copy(),
        q=work.q.copy(),
        noted=work.noted.copy(),
        policy=work.policy.copy(),
        episodes=work.episodes,
        q_updates=work.q_updates,
        history=tuple(work.history),
        first_success_episode=work.first_success_episode,
        last_success=work.last_success,
        stop_reason=work.stop_reason,
        aero_evaluations=work.aero_evaluations,
        level_wall_time_s=work.wall_time_s,
        elapsed_s=elapsed,
        rng_state=dict(rng.bit_generator.state),
        version=__version__,
    )


def _from_snapshot(state: RunState) -> _Level:
    return _Level(
        level=state.level,
        region=state.region.copy(),
        nodes=state.nodes.copy(),
        values=state.values.copy(),
        neighbors=state.neighbors.copy(),
        q=np.ascontiguousarray(state.q.copy()),
        noted=np.ascontiguousarray(state.noted.copy()),
        policy=state.policy.copy(),
        episodes=state.episodes,
        q_updates=state.q_updates,
        history=list(state.history),
        first_success_episode=state.first_success_episode,
        last_success=state.last_success,
        stop_reason=state.stop_reason,
        aero_evaluations=state.aero_evaluations,
        wall_time_s=state.level_wall_time_s,
    )


def _finish(work: _Level, goal: NDArray[np.bool_], goal_range: float) -> LevelResult:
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
        history=tuple(work.history),
        noted=work.noted.copy(),
    )


def _pause(
    work: _Level,
    mdp: Any,
    config: ExperimentConfig,
    policy: NDArray[np.int64],
    wins: int,
) -> PauseRecord:
    """The two stopping tests (METHOD.md section 5) at a pause; updates ``work``.

    ``policy`` and ``wins`` come from :func:`morphq.qlearning.run_batch` (the greedy policy
    after the batch and the Monte Carlo successes, drawn from the learning generator).
    """
    st, lc = config.stopping, config.level_learning(work.level)
    delta = math.nan if work.policy is None else policy_change(work.policy, policy, mdp.nongoal)
    work.policy = policy  # the first pause only stores pi_1
    if st.exact:
        est = exact_success(work.q, work.noted, mdp.neighbors, mdp.goal, mdp.nongoal, lc.max_steps)
    else:
        est = success_from_wins(wins, st.rollouts)
    work.last_success = est
    if work.first_success_episode is None and success_met(est.success, st.success):
        work.first_success_episode = work.episodes
    record = PauseRecord(
        level=work.level,
        episode=work.episodes,
        policy_change=delta,
        success=est.success,
        success_low=est.low,
        success_high=est.high,
        q_updates=work.q_updates,
    )
    work.history.append(record)
    if level_converged(delta, est.success, st):
        work.stop_reason = "converged"
    elif work.episodes >= lc.episodes:
        work.stop_reason = "budget"
    return record


def run_experiment(
    config: ExperimentConfig,
    seed: int = 0,
    *,
    observer: Observer | None = None,
    resume: RunState | None = None,
    aero: AeroModel | None = None,
    end_to_end_trials: int = END_TO_END_TRIALS,
    objective: Callable[[NDArray[np.float64]], ArrayLike] | None = None,
) -> ExperimentResult:
    """Run the multiresolution Q-learning experiment (Lampton, Valasek & Kumar 2011).

    Parameters
    ----------
    config : ExperimentConfig
        The experiment (the paper's Table 3 is ``morphq.config.load_config()``).
    seed : int
        Seed >= 0 of all randomness (see the module docstring).
    observer : Observer, optional
        Receives ``level_started``, ``paused`` (with a :class:`RunState` to checkpoint) and
        ``level_finished``; methods it lacks are skipped.
    resume : RunState, optional
        A snapshot from an earlier run with the same config and seed; the run continues from
        it and ends exactly as the uninterrupted run would, in every field but wall times
        (``aero_evaluations`` counts the run's distinct states, whatever the model's cache).
    aero : AeroModel, optional
        The aerodynamic model; by default ``morphq.aero.make_model(config.aero)``. Anything
        with ``coefficients(params (n, 4)) -> (.cl, .cm)`` and an ``evaluations`` count works.
    end_to_end_trials : int
        Shapes drawn uniformly in D for the end-to-end success.
    objective : callable, optional
        Any objective function of the state, ``objective(points (n, N)) -> (n,)`` finite
        values, evaluated once per level on that level's nodes (in the units of D, columns in
        the order of ``problem.state``; it receives a copy). When given it replaces the
        aerodynamic model as the level values c(x): pseudogoals, rewards (eq. 10),
        carry-over, stopping, checkpoints and the result are as for the airfoil, and
        ``aero_evaluations`` counts the states it evaluated. Required when
        ``config.problem.kind == "objective"``; pass the same one again to resume. To run in
        other processes (a process pool, Dask) it must be picklable: a module-level function
        or a ``functools.partial`` of one is, a lambda or a nested function is not.

    Returns
    -------
    ExperimentResult

    Raises
    ------
    TypeError
        If ``config`` is not an ExperimentConfig, ``resume`` not a RunState, ``objective`` not
        callable or its output not real numbers.
    ValueError
        For a bad seed, a resume state of another config or seed, both ``aero`` and
        ``objective``, no ``objective`` for a problem of kind "objective", an objective whose
        output is not one finite value per state, or a goal that no level-1 node reaches
        (naming goal.target, goal.initial_range and the range of values seen).
    """
    if not isinstance(config, ExperimentConfig):
        raise TypeError(f"config must be an ExperimentConfig, got {type(config).__name__}")
    seed = check_int("seed", seed, 0, None)
    end_to_end_trials = check_int("end_to_end_trials", end_to_end_trials, 1, None)
    if resume is not None:
        if not isinstance(resume, RunState):
            raise TypeError(f"resume must be a RunState, got {type(resume).__name__}")
        if resume.config != config or resume.seed != seed:
            raise ValueError(
                f"resume must come from a run with the same config and seed (seed {seed}), got "
                f"a state of seed {resume.seed} and config {resume.config.name!r}"
                + ("" if resume.config == config else " with different settings")
            )
    if objective is not None:
        if not callable(objective):
            raise TypeError(
                f"objective must be a callable (n, N) -> (n,), got {type(objective).__name__}"
            )
        if aero is not None:
            raise ValueError(
                "pass either aero or objective to run_experiment, not both (an objective "
                "replaces the aerodynamic model)"
            )
    elif config.problem.kind == "objective":
        raise ValueError(
            "problem.kind = 'objective' needs an objective function: pass "
            "run_experiment(config, objective=...) (or use morphq.objective.learn_objective)"
        )
    obs: Any = observer if observer is not None else NullObserver()

    def notify(name: str, *args: Any) -> None:
        fn = getattr(obs, name, None)
        if fn is not None:
            fn(*args)

    t_start = time.perf_counter()
    if aero is None and objective is None:
        from morphq.aero import make_model

        aero = make_model(config.aero)
    levels_total = config.multiresolution.levels
    ss = np.random.SeedSequence(seed)
    children = ss.spawn(2 + levels_total)
    rng = np.random.default_rng(children[0])
    lower = np.asarray(config.problem.lower, dtype=np.float64)
    upper = np.asarray(config.problem.upper, dtype=np.float64)
    ranges = config.goal_ranges()
    st = config.stopping

    finished: list[LevelResult] = []
    work: _Level | None = None
    elapsed0 = 0.0
    if resume is not None:
        finished = list(resume.finished)
        work = _from_snapshot(resume)
        rng.bit_generator.state = resume.rng_state
        elapsed0 = resume.elapsed_s
    start_level = 1 if work is None else work.level
    # cache keys of the states evaluated by this run's levels so far, so that the evaluation
    # count of a level does not depend on what the model's cache held (resume = uninterrupted)
    seen: set[tuple[float, ...]] | None = None
    if objective is None:
        seen = set()
        done: list[NDArray[np.float64]] = [lev.nodes for lev in finished]
        for nodes in done + ([work.nodes] if work is not None else []):
            keys = _state_keys(aero, full_parameters(nodes, config.problem))
            if keys is None:
                seen = None
                break
            seen |= keys

    for level in range(start_level, levels_total + 1):
        goal_range = ranges[level - 1]
        t_level = time.perf_counter()
        if work is None:
            previous = finished[-1] if finished else None
            if previous is None:
                region = np.stack([lower, upper])
            else:
                region = next_region(
                    previous.nodes[previous.goal],
                    previous.nodes.shape[0],
                    previous.region,
                    lower,
                    upper,
                    config.multiresolution.margin,
                )
            work = _build_level(
                config,
                level,
                region,
                aero,
                np.random.default_rng(children[1 + level]),
                previous,
                objective,
                seen,
            )
            base_wall = 0.0
        else:
            base_wall = work.wall_time_s
        mdp = make_mdp(work.values, work.neighbors, config.goal.target, goal_range)
        if not mdp.goal.any():
            if level == 1:
                what: str
                if objective is None:
                    what = config.goal.coefficient
                else:
                    from morphq.objective import objective_name

                    what = f"the objective {objective_name(objective)}"
                raise ValueError(
                    f"no level-1 node reaches the goal: goal.target = {config.goal.target:g} "
                    f"+- goal.initial_range = {config.goal.initial_range:g}, but "
                    f"{what} on the {mdp.n} level-1 nodes spans "
                    f"[{work.values.min():.6g}, {work.values.max():.6g}]"
                )
            work.stop_reason = "no_pseudogoals"
            work.last_success = SuccessEstimate(0.0, 0.0, 0.0, 0, "none")
        elif mdp.nongoal.size == 0:
            work.stop_reason = "all_goal"
            work.last_success = SuccessEstimate(1.0, 1.0, 1.0, 0, "exact")
        lc = config.level_learning(level)  # this level's learning rate, discount, limits
        notify("level_started", level, mdp.n, lc.episodes, goal_range)
        while work.stop_reason is None:
            batch = min(st.pause_every, lc.episodes - work.episodes)
            updates, policy, wins = run_batch(
                work.q,
                work.noted,
                mdp.neighbors,
                mdp.rewards,
                mdp.goal,
                mdp.nongoal,
                batch,
                lc.learning_rate,
                lc.discount,
                lc.epsilon,
                lc.max_steps,
                0 if st.exact else st.rollouts,
                rng,
            )
            work.q_updates += updates
            work.episodes += batch
            record = _pause(work, mdp, config, policy, wins)
            work.wall_time_s = base_wall + time.perf_counter() - t_level
            elapsed = elapsed0 + time.perf_counter() - t_start
            notify("paused", _snapshot(work, config, seed, finished, rng, elapsed), record)
        work.wall_time_s = base_wall + time.perf_counter() - t_level
        result = _finish(work, mdp.goal, goal_range)
        finished.append(result)
        notify("level_finished", result)
        work = None
        if result.stop_reason == "no_pseudogoals":
            break

    from morphq import __version__
    from morphq.evaluation import HierarchicalController, end_to_end_breakdown

    levels = tuple(finished)
    steps = [config.level_learning(j).max_steps for j in range(1, len(levels) + 1)]
    controller = HierarchicalController(
        levels,
        lower,
        upper,
        config.goal.target,
        ranges[-1],
        steps[0] if len(set(steps)) == 1 else steps,
    )
    e2e, e2e_last = end_to_end_breakdown(
        controller, end_to_end_trials, np.random.default_rng(children[1])
    )
    total_nodes = sum(int(lev.nodes.shape[0]) for lev in levels)
    return ExperimentResult(
        config=config,
        seed=seed,
        levels=levels,
        end_to_end_success=e2e.success,
        end_to_end_low=e2e.low,
        end_to_end_high=e2e.high,
        end_to_end_trials=e2e.trials,
        total_nodes=total_nodes,
        total_state_action_pairs=2 * config.problem.ndim * total_nodes,
        total_episodes=sum(lev.episodes for lev in levels),
        aero_evaluations=sum(lev.aero_evaluations for lev in levels),
        q_updates=sum(lev.q_updates for lev in levels),
        wall_time_s=elapsed0 + time.perf_counter() - t_start,
        version=__version__,
        end_to_end_last_level=e2e_last,
    )
