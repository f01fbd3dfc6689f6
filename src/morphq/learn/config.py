"""The description of a learning problem, :class:`LearnerConfig`: the box D and its axes
(``[problem]``), the goal (``[goal]``), the nodes per level (``[grid]``), the multiresolution
schedule (``[multiresolution]``), Q-learning (``[learning]``), stopping (``[stopping]``) and the
failure-driven refinement after the last level (``[refine]``).

It is the one configuration :func:`morphq.learn.learn` reads. The airfoil's
:class:`morphq.airfoil.config.ExperimentConfig` is a LearnerConfig (a subclass) whose box is over
the airfoil's parameters, plus the aerodynamic model (``[aero]``). Each field carries its
meaning and range in its comment, which ``morphq config show`` prints.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal, NamedTuple

from morphq._validate import check_choice, check_int, check_range
from morphq.learn.objective import check_objective_path

__all__ = [
    "MAX_NODES",
    "PER_LEVEL_LEARNING",
    "BoxConfig",
    "CarryOver",
    "Generator",
    "GoalConfig",
    "GridConfig",
    "LearnerConfig",
    "LearningConfig",
    "LevelLearning",
    "MultiresConfig",
    "RefineConfig",
    "StoppingConfig",
    "check_name",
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


class LevelLearning(NamedTuple):
    """The learning settings of one level, every value a scalar (:meth:`LearningConfig.at`).

    A named tuple, so that the Q-learning kernel takes it as it is
    (:class:`morphq.learn.qlearning_python.Episodes`).
    """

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
        # floats and ints, the one typing the kernel is compiled for (TOML ``epsilon = 1`` is an int)
        kinds = {"max_steps": int, "episodes": int}
        typed: dict[str, Any] = {k: kinds.get(k, float)(v) for k, v in values.items()}
        return LevelLearning(**typed)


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


def check_name(name: str, value: Any) -> str:
    """A non-empty name (an axis, a coefficient), or raise naming ``name``."""
    if not isinstance(value, str) or not value.strip():
        raise ValueError(f"{name} must be a non-empty name, got {value!r}")
    return value


@dataclass(frozen=True, kw_only=True)
class BoxConfig:
    """The box D of the state space (the ``[problem]`` table): its axes and their bounds.

    The airfoil's :class:`morphq.airfoil.config.ProblemConfig` is this box with the axes drawn
    from the airfoil's parameters and the values of the parameters that stay fixed.
    """

    state: tuple[str, ...] = ()  # names of the state axes, distinct; empty: x0, x1, ...
    lower: tuple[float, ...]  # lower bounds of D, one per state axis, finite (units of each)
    upper: tuple[float, ...]  # upper bounds of D, one per state axis, each above its lower

    def __post_init__(self) -> None:
        for name in ("state", "lower", "upper"):
            value = getattr(self, name)
            if isinstance(value, str) or not isinstance(value, tuple | list):
                raise TypeError(f"problem.{name} must be a list, got {value!r}")
        object.__setattr__(self, "lower", tuple(float(x) for x in self.lower))
        object.__setattr__(self, "upper", tuple(float(x) for x in self.upper))
        if not self.state:
            object.__setattr__(self, "state", tuple(f"x{k}" for k in range(len(self.lower))))
        object.__setattr__(self, "state", tuple(self.state))
        if len(self.state) == 0:
            raise ValueError(f"problem.state must name at least one {self.axis_kind()}")
        for axis in self.state:
            self.check_axis(axis)
        if len(set(self.state)) != len(self.state):
            raise ValueError(f"problem.state must not repeat an axis, got {list(self.state)}")
        for name, bounds in (("problem.lower", self.lower), ("problem.upper", self.upper)):
            if len(bounds) != len(self.state):
                raise ValueError(
                    f"{name} must have one value per state axis ({len(self.state)}), "
                    f"got {len(bounds)}"
                )
        for axis, lo, hi in zip(self.state, self.lower, self.upper, strict=True):
            self.check_bound(f"problem.lower for {axis}", axis, lo)
            self.check_bound(f"problem.upper for {axis}", axis, hi)
            if not lo < hi:
                raise ValueError(
                    f"problem.lower must be below problem.upper for {axis}, got {lo:g} >= {hi:g}"
                )

    def axis_kind(self) -> str:
        """What an axis is, for messages (the airfoil: one of its parameters)."""
        return "axis"

    def check_axis(self, axis: Any) -> None:
        """Raise unless ``axis`` may name a state axis (here: any non-empty name)."""
        check_name("problem.state entries", axis)

    def check_bound(self, name: str, axis: str, value: float) -> None:
        """Raise unless ``value`` may bound ``axis`` (here: any finite number)."""
        check_range(name, value)

    def fixed(self) -> dict[str, float]:
        """The problem's parameters held fixed beside the state axes (none for a plain box)."""
        return {}

    @property
    def ndim(self) -> int:
        """Number of state axes N."""
        return len(self.state)


@dataclass(frozen=True, kw_only=True)
class GoalConfig:
    """The goal (the ``[goal]`` table): a target value of the objective, with a range.

    The objective's value is named ``coefficient`` (the airfoil: ``cl`` or ``cm``). A second
    coefficient makes the goal a requirement vector (docs/theory.md, "Requirement vectors"):
    the distance to it is ``sqrt((c1 - target)**2 + (second_weight * (c2 - second_target))**2)``
    in c1's units, and the objective hands the learner ``target + distance``.
    """

    coefficient: str = "c"  # name of the objective's value (the airfoil: "cl" or "cm")
    target: float  # goal value g of the coefficient, finite
    initial_range: float  # goal range gr_1 of level 1; pseudogoals have |c - g| <= gr, > 0
    second_coefficient: str = ""  # "" for one coefficient (the paper), else the second's name
    second_target: float = 0.0  # goal value of the second coefficient, finite
    second_weight: float = 1.0  # scale of the second coefficient into the first's units, > 0
    # A set of requirements learned into one run directory (`morphq learn --goals`): empty
    # for one goal (the paper), else one target per goal (and second_targets beside them
    # when a second coefficient is required); `target` and `second_target` are then unused.
    targets: tuple[float, ...] = ()  # goal values of the first coefficient, one per goal
    second_targets: tuple[float, ...] = ()  # goal values of the second coefficient, or empty

    def __post_init__(self) -> None:
        check_name("goal.coefficient", self.coefficient)
        object.__setattr__(self, "target", check_range("goal.target", self.target))
        initial = check_range("goal.initial_range", self.initial_range, 0.0, None, low_open=True)
        object.__setattr__(self, "initial_range", initial)
        if self.second_coefficient:
            check_name("goal.second_coefficient", self.second_coefficient)
        if self.second_coefficient == self.coefficient:
            raise ValueError(
                f"goal.second_coefficient must differ from goal.coefficient "
                f"({self.coefficient!r}), got {self.second_coefficient!r}"
            )
        check_range("goal.second_target", self.second_target)
        check_range("goal.second_weight", self.second_weight, 0.0, None, low_open=True)
        for name in ("targets", "second_targets"):
            value = getattr(self, name)
            if isinstance(value, list):
                object.__setattr__(self, name, tuple(value))
            for i, v in enumerate(getattr(self, name)):
                check_range(f"goal.{name}[{i}]", v)
        if self.second_targets and not self.second_coefficient:
            raise ValueError("goal.second_targets needs goal.second_coefficient")
        if (
            self.second_coefficient
            and self.targets
            and len(self.second_targets) != len(self.targets)
        ):
            raise ValueError(
                f"goal.second_targets must give one value per goal.targets entry "
                f"({len(self.targets)}), got {len(self.second_targets)}"
            )
        pairs = list(
            zip(self.targets, self.second_targets or [0.0] * len(self.targets), strict=True)
        )
        if len(set(pairs)) != len(pairs):
            raise ValueError("goal.targets must not repeat a requirement")

    @property
    def requirement(self) -> dict[str, float]:
        """The single goal's requirement, e.g. ``{"cl": 0.3}`` or ``{"cl": 0.5, "cm": -0.05}``."""
        out: dict[str, float] = {self.coefficient: float(self.target)}
        if self.second_coefficient:
            out[self.second_coefficient] = float(self.second_target)
        return out

    def requirements(self) -> tuple[dict[str, float], ...]:
        """Every requirement of a goal set (``targets``), or the single one."""
        if not self.targets:
            return (self.requirement,)
        out: list[dict[str, float]] = []
        for i, t in enumerate(self.targets):
            req: dict[str, float] = {self.coefficient: float(t)}
            if self.second_coefficient:
                req[self.second_coefficient] = float(self.second_targets[i])
            out.append(req)
        return tuple(out)


@dataclass(frozen=True, kw_only=True)
class LearnerConfig:
    """A learning problem: a box, a goal, and how to learn (every table but ``[aero]``).

    The airfoil's :class:`morphq.airfoil.config.ExperimentConfig` is a LearnerConfig whose box
    is over the airfoil's parameters, plus the aerodynamic model. Variants are made with
    ``dataclasses.replace``; :mod:`morphq.experiment.config` reads and writes them as TOML.

    Examples
    --------
    >>> from morphq.learn.config import BoxConfig, GoalConfig, GridConfig, LearnerConfig
    >>> from morphq.learn.config import MultiresConfig
    >>> cfg = LearnerConfig(problem=BoxConfig(lower=(0.0,), upper=(1.0,)),
    ...                     goal=GoalConfig(target=0.5, initial_range=0.05),
    ...                     grid=GridConfig(nodes=(50, 100)),
    ...                     multiresolution=MultiresConfig(levels=2))
    >>> cfg.goal_ranges()
    (0.05, 0.010000000000000002)
    >>> cfg.problem.state
    ('x0',)
    """

    name: str = "objective"  # a label recorded in the results
    # the objective's import path, "pkg.module:function" (morphq learn --objective): imported
    # by run_experiment when no objective is passed; "" when it is given in Python (or, for
    # the airfoil, the aerodynamic model is the objective)
    objective: str = ""
    problem: BoxConfig  # the box D: state axes and bounds
    goal: GoalConfig  # target and level-1 goal range
    grid: GridConfig = field(default_factory=GridConfig)
    multiresolution: MultiresConfig = field(default_factory=MultiresConfig)
    learning: LearningConfig = field(default_factory=LearningConfig)
    stopping: StoppingConfig = field(default_factory=StoppingConfig)
    refine: RefineConfig = field(default_factory=RefineConfig)

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise TypeError(f"name must be a string, got {self.name!r}")
        if self.objective:
            check_objective_path(self.objective)
        levels = self.multiresolution.levels
        if len(self.grid.nodes) != levels:
            raise ValueError(
                f"grid.nodes must list one node count per level (multiresolution.levels = "
                f"{levels}), got {len(self.grid.nodes)}: {list(self.grid.nodes)}"
            )
        for name in self.learning.per_level:
            seq = getattr(self.learning, name)
            if len(seq) != levels:
                raise ValueError(
                    f"learning.{name} must list one value per level (multiresolution.levels "
                    f"= {levels}), got {len(seq)}: {list(seq)}"
                )

    def level_learning(self, level: int) -> LevelLearning:
        """The learning settings of level ``level`` (1-based), per-level lists resolved.

        Raises
        ------
        ValueError
            If ``level`` is not in [1, multiresolution.levels].
        """
        check_int("level", level, 1, self.multiresolution.levels)
        return self.learning.at(level)

    def episode_budget(self) -> int:
        """Episode budget of the whole run: the sum of every level's ``learning.episodes``."""
        levels = range(1, self.multiresolution.levels + 1)
        return sum(self.level_learning(j).episodes for j in levels)

    def goal_ranges(self) -> tuple[float, ...]:
        """Goal range gr_j of every level: gr_1 * gf**(j-1)."""
        mr = self.multiresolution
        return goal_ranges(self.goal.initial_range, mr.shrink, mr.levels)
