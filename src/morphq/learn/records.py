"""What a run produces: pause records, level and experiment results, resumable run state, and
the observer protocol that receives them (:func:`morphq.learn.learn`).

``ExperimentResult`` is the one result type of a run: :func:`morphq.learn.learn` and
:func:`morphq.airfoil.run_experiment` return it, :func:`morphq.experiment.results.load_result`
reads it back from a run directory (equal fields and arrays), and studies take it. Its ``config`` is whatever
configuration the run was given (an :class:`~morphq.experiment.config.ExperimentConfig` for the
airfoil, a :class:`~morphq.learn.config.LearnerConfig` for the generic learner).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Generic, Literal, Protocol, TypeVar

import numpy as np
from numpy.typing import NDArray

from morphq.learn.config import LearnerConfig
from morphq.learn.stopping import SuccessEstimate

__all__ = [
    "END_TO_END_TRIALS",
    "ExperimentResult",
    "LevelGrid",
    "LevelResult",
    "LevelState",
    "NullObserver",
    "Observer",
    "PauseRecord",
    "RunState",
    "StopReason",
]

#: Shapes drawn uniformly in D for the end-to-end success (Wilson half-width <= 0.003 at 98 %).
END_TO_END_TRIALS = 10_000

StopReason = Literal["converged", "budget", "no_pseudogoals", "all_goal"]

#: The configuration type a result carries.
C = TypeVar("C", bound=LearnerConfig)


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
class LevelGrid:
    """Level j's state space and Q table: the region R_j, its nodes, the objective's value at
    each node, the directional-neighbour table and Q (METHOD.md sections 3-4).

    The first fields of a level in progress (:class:`LevelState`) and of a finished one
    (:class:`LevelResult`).
    """

    level: int  # 1-based
    region: NDArray[np.float64]  # (2, N): lower, upper of R_j
    nodes: NDArray[np.float64]  # (n, N)
    values: NDArray[np.float64]  # (n,) objective value (the airfoil's: goal coefficient)
    neighbors: NDArray[np.int64]  # (n, 2N), -1 for a boundary
    q: NDArray[np.float64]  # (n, 2N)


@dataclass(frozen=True, eq=False)
class LevelResult(LevelGrid):
    """What one level learned and how it stopped (the :class:`LevelGrid` fields first)."""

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
    aero_evaluations: int  # states no earlier level evaluated (a fresh model's cache misses)
    wall_time_s: float
    history: tuple[PauseRecord, ...]
    noted: NDArray[np.bool_]  # (n, 2N) boundaries noted while learning (read by the controller)
    # failure-driven refinement (morphq.learn.repair; None / 0 when it added nothing here)
    added_round: NDArray[np.int64] | None = None  # (n,) 0 for original nodes, r if added in round r
    refine_episodes: int = 0  # learning episodes of the refinement on this level
    refine_aero_evaluations: int = 0  # objective evaluations of the nodes it added

    def value_function(self) -> NDArray[np.float64]:
        """V(s) = max of Q(s, a) over the moves not noted as boundaries (paper eq. (7)).

        NaN where every move is noted; the Q rows of pseudogoals as learned (they are terminal
        and never updated; METHOD.md section 5).
        """
        from morphq.learn.qlearning import value_function  # numba loads on first use

        return value_function(self.q, self.noted)

    def greedy_action(self) -> NDArray[np.int64]:
        """pi(s) = argmax of Q(s, a) over the moves not noted (paper eq. (6)); -1 if all are.

        The learning core's rule (lowest index on ties): a move into a boundary never tried
        while learning is not noted and can be greedy; a greedy rollout fails there
        (:meth:`greedy_into_boundary`).
        """
        from morphq.learn.qlearning import greedy_policy  # numba loads on first use

        return greedy_policy(self.q, self.noted)

    def greedy_into_boundary(self) -> NDArray[np.bool_]:
        """Non-goal nodes whose greedy move has no neighbour (a greedy rollout fails there)."""
        action = self.greedy_action()
        rows = np.arange(action.size)
        target = np.where(action >= 0, self.neighbors[rows, np.maximum(action, 0)], -1)
        out: NDArray[np.bool_] = (action >= 0) & (target < 0) & ~self.goal
        return out


@dataclass(frozen=True, eq=False)
class ExperimentResult(Generic[C]):
    """A whole multiresolution experiment."""

    config: C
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
    # exact end-to-end success (morphq.learn.verify: every level-1 start weighted by its D-share)
    end_to_end_exact: float = math.nan
    end_to_end_exact_last_level: float = math.nan  # exact share through the last level's policy
    verification: dict[str, Any] | None = None  # failure classes, shares, where (docs/results.md)
    refinement: dict[str, Any] | None = None  # morphq.learn.repair record; None when it is off

    @property
    def state(self) -> tuple[str, ...]:
        """Names of the state axes (``config.problem.state``)."""
        return tuple(self.config.problem.state)

    @property
    def domain(self) -> NDArray[np.float64]:
        """(2, N) lower and upper bounds of the box D."""
        problem = self.config.problem
        return np.array([problem.lower, problem.upper], dtype=np.float64)


@dataclass(frozen=True, eq=False)
class LevelState(LevelGrid):
    """A level in progress: its :class:`LevelGrid`, what it has learned and how far it has gone.

    The driver's working state between pauses (replaced at every step with
    :func:`dataclasses.replace`; the Q-learning kernel updates ``q`` and ``noted`` in place) and
    the part of a :class:`RunState` from which the level resumes.
    """

    noted: NDArray[np.bool_]  # (n, 2N) boundaries noted while learning
    policy: NDArray[np.int64] | None  # greedy policy of the last pause (None before the first)
    episodes: int = 0  # episodes done in this level
    q_updates: int = 0  # Q updates in this level
    history: tuple[PauseRecord, ...] = ()  # this level's pauses
    first_success_episode: int | None = None  # first pause episode whose success >= threshold
    last_success: SuccessEstimate = field(  # at the last pause (none before the first)
        default_factory=lambda: SuccessEstimate(math.nan, math.nan, math.nan, 0, "none")
    )
    stop_reason: str | None = None  # set by the pause (or the MDP) that stopped the level
    aero_evaluations: int = 0  # objective evaluations of this level so far
    wall_time_s: float = 0.0  # of this level so far


@dataclass(frozen=True, eq=False, kw_only=True)
class RunState(LevelState, Generic[C]):
    """Picklable snapshot of a run at a pause, from which :func:`run_experiment` resumes: the
    level in progress (the :class:`LevelState` fields; ``policy`` is set) and the run around it.

    ``stop_reason`` is set when the pause stopped the level (the next call finishes it and
    goes on with the next level). Arrays are copies owned by the snapshot.
    """

    config: C
    seed: int
    finished: tuple[LevelResult, ...]  # levels already finished
    elapsed_s: float  # of the whole run so far
    rng_state: dict[str, Any] = field(repr=False)  # learning generator's bit_generator.state
    version: str = ""


class Observer(Protocol):
    """Receives progress; every method is optional in practice (see :class:`NullObserver`)."""

    def level_started(self, level: int, nodes: int, budget: int, goal_range: float) -> None: ...
    def paused(self, state: RunState[Any], record: PauseRecord) -> None: ...
    def level_finished(self, result: LevelResult) -> None: ...


class NullObserver:
    """An observer that does nothing (a base class for partial observers)."""

    def level_started(self, level: int, nodes: int, budget: int, goal_range: float) -> None:
        """Called when a level starts (or resumes)."""

    def paused(self, state: RunState[Any], record: PauseRecord) -> None:
        """Called at every pause with a snapshot to checkpoint."""

    def level_finished(self, result: LevelResult) -> None:
        """Called when a level stops."""

    def refined(self, record: Any, before: float) -> None:
        """Called after each level refined in a round (:class:`morphq.learn.repair.RefineRound`)."""
