"""The airfoil experiment's configuration: a :class:`~morphq.learn.config.LearnerConfig` whose
box is over the airfoil's parameters, the values of the parameters that stay fixed, and the
aerodynamic model (``[aero]``, :mod:`morphq.aero.config`). Loaded from TOML by
:mod:`morphq.experiment.config`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from morphq._validate import check_choice, check_range
from morphq.aero.config import PARAMETER_LIMITS, PARAMETERS, AeroConfig
from morphq.airfoil.requirements import COEFFICIENTS
from morphq.learn.config import BoxConfig, GoalConfig, LearnerConfig

__all__ = ["ExperimentConfig", "ProblemConfig"]


def _check_parameter(name: str, param: str, value: float) -> None:
    low, high, low_open = PARAMETER_LIMITS[param]
    check_range(name, value, low, high, low_open=low_open)


@dataclass(frozen=True, kw_only=True)
class ProblemConfig(BoxConfig):
    """The box D over some of the airfoil's parameters, and the values of the others."""

    state: tuple[str, ...] = ("thickness", "camber")  # state axes, a subset of PARAMETERS
    lower: tuple[float, ...] = (10.0, 0.0)  # lower bounds of D, one per state axis (units of each)
    upper: tuple[float, ...] = (18.0, 5.0)  # upper bounds of D, one per state axis
    thickness: float = 12.0  # fixed thickness when not in the state, % chord, in [0.01, 40]
    camber: float = 2.0  # fixed maximum camber when not in the state, % chord, in [0, 9.5]
    camber_pos: float = 40.0  # fixed location of max camber (paper: not given), % chord, [10, 90]
    incidence: float = 2.0  # fixed angle of attack when not in the state, degrees, [-30, 30]

    def __post_init__(self) -> None:
        super().__post_init__()
        for param in PARAMETERS:
            _check_parameter(f"problem.{param}", param, getattr(self, param))

    def axis_kind(self) -> str:
        return "of " + ", ".join(PARAMETERS)

    def check_axis(self, axis: Any) -> None:
        check_choice("problem.state entries", axis, PARAMETERS)

    def check_bound(self, name: str, axis: str, value: float) -> None:
        _check_parameter(name, axis, value)

    def fixed(self) -> dict[str, float]:
        """The airfoil's parameters that are not state axes, with their fixed values."""
        return {p: float(getattr(self, p)) for p in PARAMETERS if p not in self.state}

    def full_state_columns(self) -> tuple[int | None, ...]:
        """For each of PARAMETERS, its column in the state vector, or None when fixed."""
        return tuple(self.state.index(p) if p in self.state else None for p in PARAMETERS)


@dataclass(frozen=True, kw_only=True)
class ExperimentConfig(LearnerConfig):
    """The airfoil experiment: a learning problem over the airfoil's parameters, with the
    aerodynamic model whose coefficient (``goal.coefficient``, cl or cm) is the objective.

    The paper's Table 3 is ``morphq.experiment.config.load_config("paper")``.
    """

    name: str = "paper"  # a label recorded in the results
    problem: ProblemConfig = field(default_factory=ProblemConfig)
    goal: GoalConfig = field(
        default_factory=lambda: GoalConfig(coefficient="cl", target=0.3, initial_range=0.025)
    )
    aero: AeroConfig = field(default_factory=AeroConfig)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.problem, ProblemConfig):
            raise TypeError(
                f"problem must be a ProblemConfig (the airfoil's parameters), got "
                f"{type(self.problem).__name__}"
            )
        check_choice("goal.coefficient", self.goal.coefficient, COEFFICIENTS)
        check_choice("goal.second_coefficient", self.goal.second_coefficient, ("", *COEFFICIENTS))
