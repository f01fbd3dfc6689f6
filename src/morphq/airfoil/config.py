"""The airfoil experiment's configuration: which parameters form the state, the goal, and the
whole experiment (``[problem]``, ``[goal]`` and the tables of :mod:`morphq.learn.config` and
:mod:`morphq.aero.config`). Loaded from TOML by :mod:`morphq.experiment.config`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from morphq._validate import check_choice, check_int, check_range
from morphq.aero.config import PARAMETER_LIMITS, PARAMETERS, AeroConfig
from morphq.learn.config import (
    GridConfig,
    LearningConfig,
    LevelLearning,
    MultiresConfig,
    RefineConfig,
    StoppingConfig,
    goal_ranges,
)

__all__ = ["Coefficient", "ExperimentConfig", "GoalConfig", "ProblemConfig", "ProblemKind"]

Coefficient = Literal["cl", "cm"]
ProblemKind = Literal["airfoil", "objective"]


def _check_parameter(name: str, param: str, value: float) -> None:
    low, high, low_open = PARAMETER_LIMITS[param]
    check_range(name, value, low, high, low_open=low_open)


@dataclass(frozen=True, kw_only=True)
class ProblemConfig:
    """Which parameters form the state, their box D, and the values of the others.

    With ``kind = "objective"`` the state is not the airfoil's: the axes are any distinct
    names, D is any finite box, and the level values come from a user objective function
    (``run_experiment(config, objective=...)``, :func:`morphq.experiment.objective.learn_objective`); the
    fixed airfoil parameters below, ``goal.coefficient`` and ``[aero]`` are then unused.
    """

    state: tuple[str, ...] = ("thickness", "camber")  # state axes, a subset of PARAMETERS
    lower: tuple[float, ...] = (10.0, 0.0)  # lower bounds of D, one per state axis (units of each)
    upper: tuple[float, ...] = (18.0, 5.0)  # upper bounds of D, one per state axis
    thickness: float = 12.0  # fixed thickness when not in the state, % chord, in [0.01, 40]
    camber: float = 2.0  # fixed maximum camber when not in the state, % chord, in [0, 9.5]
    camber_pos: float = 40.0  # fixed location of max camber (paper: not given), % chord, [10, 90]
    incidence: float = 2.0  # fixed angle of attack when not in the state, degrees, [-30, 30]
    kind: ProblemKind = "airfoil"  # "airfoil" (axes from PARAMETERS) or "objective" (free axes)

    def __post_init__(self) -> None:
        check_choice("problem.kind", self.kind, ("airfoil", "objective"))
        airfoil = self.kind == "airfoil"
        if len(self.state) == 0:
            raise ValueError(
                "problem.state must name at least one "
                + ("of " + ", ".join(PARAMETERS) if airfoil else "axis")
            )
        for axis in self.state:
            if airfoil:
                check_choice("problem.state entries", axis, PARAMETERS)
            elif not isinstance(axis, str) or not axis.strip():
                raise ValueError(
                    f"problem.state entries must be non-empty names (problem.kind = 'objective'), "
                    f"got {axis!r}"
                )
        if len(set(self.state)) != len(self.state):
            raise ValueError(f"problem.state must not repeat an axis, got {list(self.state)}")
        for name, bounds in (("problem.lower", self.lower), ("problem.upper", self.upper)):
            if len(bounds) != len(self.state):
                raise ValueError(
                    f"{name} must have one value per state axis ({len(self.state)}), "
                    f"got {len(bounds)}"
                )
        for axis, lo, hi in zip(self.state, self.lower, self.upper, strict=True):
            if airfoil:
                _check_parameter(f"problem.lower for {axis}", axis, lo)
                _check_parameter(f"problem.upper for {axis}", axis, hi)
            else:  # any finite box
                check_range(f"problem.lower for {axis}", lo)
                check_range(f"problem.upper for {axis}", hi)
            if not lo < hi:
                raise ValueError(
                    f"problem.lower must be below problem.upper for {axis}, got {lo:g} >= {hi:g}"
                )
        for param in PARAMETERS:
            _check_parameter(f"problem.{param}", param, getattr(self, param))

    @property
    def ndim(self) -> int:
        """Number of state axes N."""
        return len(self.state)

    def full_state_columns(self) -> tuple[int | None, ...]:
        """For each of PARAMETERS, its column in the state vector, or None when fixed."""
        return tuple(self.state.index(p) if p in self.state else None for p in PARAMETERS)


@dataclass(frozen=True, kw_only=True)
class GoalConfig:
    """The aerodynamic goal: a target value of one coefficient, with a range."""

    coefficient: Coefficient = "cl"  # "cl" (lift) or "cm" (pitching moment about c/4)
    target: float = 0.3  # goal value g of the coefficient
    initial_range: float = 0.025  # goal range gr_1 of level 1; pseudogoals have |c - g| <= gr
    # A requirement on a second coefficient (docs/theory.md, "Requirement vectors"): "" for
    # none (the paper), else the distance to the requirement is
    # sqrt((c1 - target)**2 + (second_weight * (c2 - second_target))**2), in c1's units.
    second_coefficient: Literal["", "cl", "cm"] = ""  # "", or the other of "cl" and "cm"
    second_target: float = 0.0  # goal value of the second coefficient
    second_weight: float = 1.0  # scale of the second coefficient into the first's units, > 0
    # A set of requirements learned into one run directory (`morphq learn --goals`): empty
    # for one goal (the paper), else one target per goal (and second_targets beside them
    # when a second coefficient is required); `target` and `second_target` are then unused.
    targets: tuple[float, ...] = ()  # goal values of the first coefficient, one per goal
    second_targets: tuple[float, ...] = ()  # goal values of the second coefficient, or empty

    def __post_init__(self) -> None:
        check_choice("goal.coefficient", self.coefficient, ("cl", "cm"))
        check_range("goal.target", self.target)
        check_range("goal.initial_range", self.initial_range, 0.0, None, low_open=True)
        check_choice("goal.second_coefficient", self.second_coefficient, ("", "cl", "cm"))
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
            raise ValueError("goal.second_targets needs goal.second_coefficient ('cl' or 'cm')")
        if (
            self.second_coefficient
            and self.targets
            and (len(self.second_targets) != len(self.targets))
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
class ExperimentConfig:
    """A whole multiresolution learning experiment."""

    name: str = "paper"  # a label recorded in the results
    problem: ProblemConfig = field(default_factory=ProblemConfig)
    goal: GoalConfig = field(default_factory=GoalConfig)
    grid: GridConfig = field(default_factory=GridConfig)
    multiresolution: MultiresConfig = field(default_factory=MultiresConfig)
    learning: LearningConfig = field(default_factory=LearningConfig)
    stopping: StoppingConfig = field(default_factory=StoppingConfig)
    aero: AeroConfig = field(default_factory=AeroConfig)
    refine: RefineConfig = field(default_factory=RefineConfig)

    def __post_init__(self) -> None:
        if len(self.grid.nodes) != self.multiresolution.levels:
            raise ValueError(
                f"grid.nodes must list one node count per level "
                f"(multiresolution.levels = {self.multiresolution.levels}), "
                f"got {len(self.grid.nodes)}: {list(self.grid.nodes)}"
            )
        for name in self.learning.per_level:
            seq = getattr(self.learning, name)
            if len(seq) != self.multiresolution.levels:
                raise ValueError(
                    f"learning.{name} must list one value per level "
                    f"(multiresolution.levels = {self.multiresolution.levels}), "
                    f"got {len(seq)}: {list(seq)}"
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
