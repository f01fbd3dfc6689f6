"""The learner's configuration: nodes per level, the multiresolution schedule, Q-learning and
stopping, and the failure-driven refinement after the last level (the ``[grid]``,
``[multiresolution]``, ``[learning]``, ``[stopping]`` and ``[refine]`` tables).

:class:`LearnerConfig` bundles them with a box D and a goal for :func:`morphq.learn.learn`;
:class:`morphq.experiment.config.ExperimentConfig` (the airfoil's configuration, with its
``[problem]``, ``[goal]`` and ``[aero]`` tables) provides the same attributes
(:class:`LearnerSettings`), so the learner runs either.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, Protocol

from morphq._validate import check_choice, check_int, check_range

__all__ = [
    "MAX_NODES",
    "PER_LEVEL_LEARNING",
    "BoxConfig",
    "CarryOver",
    "Generator",
    "GoalRange",
    "GridConfig",
    "LearnerConfig",
    "LearnerSettings",
    "LearningConfig",
    "LevelLearning",
    "MultiresConfig",
    "RefineConfig",
    "StoppingConfig",
    "goal_ranges",
]

Generator = Literal["halton", "scrambled_halton", "sobol", "random", "lattice"]
CarryOver = Literal["idw", "zero", "scaled"]


#: Most nodes one level may have (a level of 10^6 nodes takes ~0.4 GB and a minute to build).
MAX_NODES = 1_000_000


@dataclass(frozen=True, kw_only=True)
class GridConfig:
    """How each level's nodes are generated."""

    method: Generator = "halton"  # halton, scrambled_halton, sobol, random or lattice
    nodes: tuple[int, ...] = (181, 359, 2003)  # nodes v_j of each level, one per level
    # "region" (the paper): level j's generator scaled into R_j; "domain": the first v_j
    # points of one sequence over D that fall in R_j (so that runs for nearby goals share
    # their nodes and evaluations; morphq.grid.points.domain_nodes)
    placement: Literal["region", "domain"] = "region"

    def __post_init__(self) -> None:
        check_choice(
            "grid.method", self.method, ("halton", "scrambled_halton", "sobol", "random", "lattice")
        )
        check_choice("grid.placement", self.placement, ("region", "domain"))
        if self.placement == "domain" and self.method == "lattice":
            raise ValueError(
                "grid.placement = 'domain' needs a sequence generator (halton, "
                "scrambled_halton, sobol or random), got grid.method = 'lattice'"
            )
        if len(self.nodes) == 0:
            raise ValueError("grid.nodes must list the node count of every level, got []")
        for n in self.nodes:
            check_int("grid.nodes entries", n, 2, MAX_NODES)


@dataclass(frozen=True, kw_only=True)
class MultiresConfig:
    """The multiresolution schedule (paper section 4)."""

    levels: int = 3  # number of levels M; must equal len(grid.nodes)
    shrink: float = 0.2  # goal-range factor gf: gr_{j+1} = gf * gr_j, in (0, 1)
    margin: float = 1.0  # widening of the next region, in node spacings of level j, in (0, 100]
    carry_over: CarryOver = "idw"  # Q carried to new nodes: idw, zero, or scaled (by spacing)
    idw_neighbors: int = 4  # old nodes used by inverse-distance weighting, >= 1

    def __post_init__(self) -> None:
        check_int("multiresolution.levels", self.levels, 1, 20)
        check_range("multiresolution.shrink", self.shrink, 0.0, 1.0, low_open=True, high_open=True)
        # > 0: with no margin, pseudogoals sharing a coordinate (a lattice row, or a single
        # pseudogoal) would bound a region of zero width
        check_range("multiresolution.margin", self.margin, 0.0, 100.0, low_open=True)
        check_choice("multiresolution.carry_over", self.carry_over, ("idw", "zero", "scaled"))
        check_int("multiresolution.idw_neighbors", self.idw_neighbors, 1, 64)


#: The fields of :class:`LearningConfig` that may be given per level (a list, one per level).
PER_LEVEL_LEARNING: tuple[str, ...] = ("learning_rate", "discount", "max_steps", "episodes")


@dataclass(frozen=True, kw_only=True)
class LevelLearning:
    """The learning settings of one level, every value a scalar (:meth:`LearningConfig.at`)."""

    learning_rate: float  # step size of the Q update
    discount: float  # discount factor gamma
    epsilon: float  # exploration probability
    max_steps: int  # step limit of an episode and of a greedy rollout
    episodes: int  # episode budget of the level


@dataclass(frozen=True, kw_only=True)
class LearningConfig:
    """One-step Q-learning within a level (paper section 2, eq. (1)).

    ``learning_rate``, ``discount``, ``max_steps`` and ``episodes`` are each either one value
    for every level (the paper's form) or a list with one value per level, coarsest first
    (TOML ``discount = [0.9, 0.9, 0.97]``); :meth:`at` gives the scalar settings of one level.
    """

    learning_rate: float | tuple[float, ...] = 0.01  # step size of the Q update, in (0, 1]
    discount: float | tuple[float, ...] = 0.7  # discount factor gamma, in [0, 1)
    epsilon: float = 1.0  # exploration probability of the epsilon-greedy behaviour, in [0, 1]
    max_steps: int | tuple[int, ...] = 200  # step limit of an episode and a greedy rollout, >= 1
    episodes: int | tuple[int, ...] = 5000  # episode budget of each level, >= 1

    def __post_init__(self) -> None:
        for name in PER_LEVEL_LEARNING:
            value = getattr(self, name)
            if isinstance(value, list):  # built in Python with a list: store a (hashable) tuple
                value = tuple(value)
                object.__setattr__(self, name, value)
            if isinstance(value, tuple):
                if len(value) == 0:
                    raise ValueError(
                        f"learning.{name} must be a value or a list of one value per level, got []"
                    )
                for i, v in enumerate(value):
                    self._check(name, f"learning.{name}[{i}]", v)
            else:
                self._check(name, f"learning.{name}", value)
        check_range("learning.epsilon", self.epsilon, 0.0, 1.0)

    @staticmethod
    def _check(field_name: str, name: str, value: Any) -> None:
        if field_name == "learning_rate":
            check_range(name, value, 0.0, 1.0, low_open=True)
        elif field_name == "discount":
            check_range(name, value, 0.0, 1.0, high_open=True)
        elif field_name == "max_steps":
            check_int(name, value, 1, 1_000_000)
        else:
            check_int(name, value, 1, 100_000_000)

    @property
    def per_level(self) -> tuple[str, ...]:
        """Names of the fields given as a list (one value per level)."""
        return tuple(n for n in PER_LEVEL_LEARNING if isinstance(getattr(self, n), tuple))

    def at(self, level: int) -> LevelLearning:
        """The settings of level ``level`` (1-based, coarsest first), every value a scalar.

        A scalar field applies to every level; a list gives its entry ``level - 1``.

        Raises
        ------
        ValueError
            If ``level`` is below 1 or beyond the length of a list.
        """
        check_int("level", level, 1, None)
        values: dict[str, Any] = {"epsilon": self.epsilon}
        for name in PER_LEVEL_LEARNING:
            value = getattr(self, name)
            if isinstance(value, tuple):
                if level > len(value):
                    raise ValueError(
                        f"level must be in [1, {len(value)}] (learning.{name} has "
                        f"{len(value)} values), got {level}"
                    )
                value = value[level - 1]
            values[name] = value
        return LevelLearning(**values)


@dataclass(frozen=True, kw_only=True)
class StoppingConfig:
    """The stopping criteria tested at every pause (paper section 5)."""

    pause_every: int = 100  # episodes between pauses, >= 1
    policy_change: float = 0.05  # met when the fraction of changed greedy actions is below, (0, 1]
    success: float = 0.98  # met when the greedy success rate is at least this, in (0, 1]
    rollouts: int = 500  # Monte Carlo greedy rollouts per pause, >= 1
    exact: bool = False  # use the exact success over every non-goal node instead of rollouts

    def __post_init__(self) -> None:
        check_int("stopping.pause_every", self.pause_every, 1, 100_000_000)
        check_range("stopping.policy_change", self.policy_change, 0.0, 1.0, low_open=True)
        check_range("stopping.success", self.success, 0.0, 1.0, low_open=True)
        check_int("stopping.rollouts", self.rollouts, 1, 100_000_000)
        if not isinstance(self.exact, bool):
            raise TypeError(f"stopping.exact must be true or false, got {self.exact!r}")


@dataclass(frozen=True, kw_only=True)
class RefineConfig:
    """Failure-driven refinement after the last level (ours, not the paper's; off by default).

    The whole controller is verified exactly (:mod:`morphq.learn.verify`); while its end-to-end
    success is below ``target``, nodes are added where it fails, the level's graph is rebuilt
    and learning continues from the current Q, within the budgets below
    (:mod:`morphq.learn.repair`).
    """

    enabled: bool = False  # refine at all (the paper's algorithm: false)
    target: float = 0.995  # exact end-to-end success to reach, in (0, 1]
    max_nodes: int = 400  # nodes added over all rounds and levels, >= 1
    nodes_per_round: int = 24  # nodes added to one level in one round, >= 1
    max_rounds: int = 12  # verification rounds, >= 1
    episodes: int = 2000  # learning episodes of a refined level per round at most, >= 1
    max_episodes: int = 20000  # refinement episodes over all rounds, >= 1

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise TypeError(f"refine.enabled must be true or false, got {self.enabled!r}")
        check_range("refine.target", self.target, 0.0, 1.0, low_open=True)
        check_int("refine.max_nodes", self.max_nodes, 1, 10_000_000)
        check_int("refine.nodes_per_round", self.nodes_per_round, 1, 10_000_000)
        check_int("refine.max_rounds", self.max_rounds, 1, 10_000)
        check_int("refine.episodes", self.episodes, 1, 100_000_000)
        check_int("refine.max_episodes", self.max_episodes, 1, 1_000_000_000)


def goal_ranges(initial_range: float, shrink: float, levels: int) -> tuple[float, ...]:
    """Goal range gr_j of every level: ``gr_1 * gf**(j-1)`` (METHOD.md section 6)."""
    return tuple(initial_range * shrink**j for j in range(levels))


@dataclass(frozen=True, kw_only=True)
class BoxConfig:
    """The box D of the state space: one (lower, upper) pair per axis, in the axes' units."""

    lower: tuple[float, ...]  # lower bounds of D, one per axis, finite
    upper: tuple[float, ...]  # upper bounds of D, one per axis, each above its lower bound

    def __post_init__(self) -> None:
        object.__setattr__(self, "lower", tuple(float(x) for x in self.lower))
        object.__setattr__(self, "upper", tuple(float(x) for x in self.upper))
        if len(self.lower) == 0 or len(self.lower) != len(self.upper):
            raise ValueError(
                f"lower and upper must give the same number (>= 1) of bounds, got "
                f"{len(self.lower)} and {len(self.upper)}"
            )
        for k, (lo, hi) in enumerate(zip(self.lower, self.upper, strict=True)):
            check_range(f"lower[{k}]", lo)
            check_range(f"upper[{k}]", hi)
            if not lo < hi:
                raise ValueError(f"lower[{k}] must be below upper[{k}], got {lo:g} >= {hi:g}")

    @property
    def ndim(self) -> int:
        """Number of state axes N."""
        return len(self.lower)


@dataclass(frozen=True, kw_only=True)
class GoalRange:
    """The goal: a target value g of the objective with the level-1 range gr_1."""

    target: float  # goal value g of the objective
    initial_range: float  # goal range gr_1 of level 1; pseudogoals have |c - g| <= gr, > 0

    def __post_init__(self) -> None:
        check_range("target", self.target)
        check_range("initial_range", self.initial_range, 0.0, None, low_open=True)


class LearnerSettings(Protocol):
    """What the learner reads of a configuration (:class:`LearnerConfig` and
    :class:`morphq.experiment.config.ExperimentConfig` both provide it)."""

    @property
    def name(self) -> str: ...
    @property
    def problem(self) -> Any: ...  # .lower, .upper (tuples), .ndim
    @property
    def goal(self) -> Any: ...  # .target, .initial_range
    @property
    def grid(self) -> GridConfig: ...
    @property
    def multiresolution(self) -> MultiresConfig: ...
    @property
    def stopping(self) -> StoppingConfig: ...
    @property
    def refine(self) -> RefineConfig: ...
    def level_learning(self, level: int) -> LevelLearning: ...
    def goal_ranges(self) -> tuple[float, ...]: ...


@dataclass(frozen=True, kw_only=True)
class LearnerConfig:
    """The generic learner's configuration: a box, a goal, and how to learn.

    Examples
    --------
    >>> from morphq.learn.config import BoxConfig, GoalRange, GridConfig, LearnerConfig
    >>> from morphq.learn.config import MultiresConfig
    >>> cfg = LearnerConfig(problem=BoxConfig(lower=(0.0,), upper=(1.0,)),
    ...                     goal=GoalRange(target=0.5, initial_range=0.05),
    ...                     grid=GridConfig(nodes=(50, 100)),
    ...                     multiresolution=MultiresConfig(levels=2))
    >>> cfg.goal_ranges()
    (0.05, 0.010000000000000002)
    """

    name: str = "objective"  # a label recorded in the results
    problem: BoxConfig  # the box D
    goal: GoalRange  # target and level-1 range
    grid: GridConfig = field(default_factory=GridConfig)
    multiresolution: MultiresConfig = field(default_factory=MultiresConfig)
    learning: LearningConfig = field(default_factory=LearningConfig)
    stopping: StoppingConfig = field(default_factory=StoppingConfig)
    refine: RefineConfig = field(default_factory=RefineConfig)

    def __post_init__(self) -> None:
        levels = self.multiresolution.levels
        if len(self.grid.nodes) != levels:
            raise ValueError(
                f"grid.nodes must list one node count per level (multiresolution.levels = "
                f"{levels}), got {len(self.grid.nodes)}: {list(self.grid.nodes)}"
            )
        for name in self.learning.per_level:
            if len(getattr(self.learning, name)) != levels:
                raise ValueError(
                    f"learning.{name} must list one value per level (multiresolution.levels "
                    f"= {levels}), got {list(getattr(self.learning, name))}"
                )

    def level_learning(self, level: int) -> LevelLearning:
        """The learning settings of level ``level`` (1-based), per-level lists resolved."""
        check_int("level", level, 1, self.multiresolution.levels)
        return self.learning.at(level)

    def goal_ranges(self) -> tuple[float, ...]:
        """Goal range gr_j of every level: gr_1 * gf**(j-1)."""
        mr = self.multiresolution
        return goal_ranges(self.goal.initial_range, mr.shrink, mr.levels)
