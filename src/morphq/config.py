"""Experiment configuration: frozen, keyword-only dataclasses loaded from TOML.

The paper's Table 3 (Lampton, Valasek & Kumar 2011) ships inside the package as
``morphq/configs/paper.toml`` and is what :func:`load_config` returns with no file. A TOML file
has one table per dataclass below (``[problem]``, ``[goal]``, ``[grid]``,
``[multiresolution]``, ``[learning]``, ``[stopping]``, ``[aero]``); a file may give any subset
of keys, the rest keep the defaults of the configuration it is laid over (the paper's by
default). Unknown tables or keys, and values of the wrong type, are errors.

Overrides ``"section.key=value"`` (the command line's ``--set``) parse ``value`` as a TOML value
(``learning.discount=0.9``, ``grid.nodes=[200, 400, 2000]``), falling back to a bare string
(``grid.method=sobol``).

``learning.learning_rate``, ``learning.discount``, ``learning.max_steps`` and
``learning.episodes`` may each be one value for every level or a list with one value per level
(``discount = [0.9, 0.9, 0.97]``); :meth:`ExperimentConfig.level_learning` resolves them for a
level. A scalar serialises as a scalar, a list as a list.

Every field is validated in ``__post_init__``; variants are made with ``dataclasses.replace``
or :func:`with_overrides`, so a configuration object is always valid, hashable and picklable.
"""

from __future__ import annotations

import dataclasses
import tomllib
import types
import typing
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from morphq._validate import check_int, check_range

__all__ = [
    "PARAMETERS",
    "PARAMETER_LIMITS",
    "PER_LEVEL_LEARNING",
    "AeroConfig",
    "ExperimentConfig",
    "GoalConfig",
    "GridConfig",
    "LearningConfig",
    "LevelLearning",
    "MultiresConfig",
    "ProblemConfig",
    "StoppingConfig",
    "config_from_dict",
    "config_to_dict",
    "load_config",
    "shipped_configs",
    "with_overrides",
]

#: The airfoil's four shape/flight parameters, in the canonical order of a full state
#: ``(thickness %c, max camber %c, location of max camber %c, angle of attack deg)``.
PARAMETERS: tuple[str, ...] = ("thickness", "camber", "camber_pos", "incidence")

#: Allowed range of each parameter (low, high, low_open): thickness in (0, 40] % chord,
#: camber in [0, 9.5] % chord, camber position in [10, 90] % chord, incidence in [-30, 30] deg.
PARAMETER_LIMITS: dict[str, tuple[float, float, bool]] = {
    "thickness": (0.0, 40.0, True),
    "camber": (0.0, 9.5, False),
    "camber_pos": (10.0, 90.0, False),
    "incidence": (-30.0, 30.0, False),
}

Generator = Literal["halton", "scrambled_halton", "sobol", "random", "lattice"]
CarryOver = Literal["idw", "zero", "scaled"]
Coefficient = Literal["cl", "cm"]
AeroModelName = Literal["doublet", "xfoil"]
ProblemKind = Literal["airfoil", "objective"]


def _check_choice(name: str, value: Any, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")


def _check_parameter(name: str, param: str, value: float) -> None:
    low, high, low_open = PARAMETER_LIMITS[param]
    check_range(name, value, low, high, low_open=low_open)


@dataclass(frozen=True, kw_only=True)
class ProblemConfig:
    """Which parameters form the state, their box D, and the values of the others.

    With ``kind = "objective"`` the state is not the airfoil's: the axes are any distinct
    names, D is any finite box, and the level values come from a user objective function
    (``run_experiment(config, objective=...)``, :func:`morphq.objective.learn_objective`); the
    fixed airfoil parameters below, ``goal.coefficient`` and ``[aero]`` are then unused.
    """

    state: tuple[str, ...] = ("thickness", "camber")  # state axes, a subset of PARAMETERS
    lower: tuple[float, ...] = (10.0, 0.0)  # lower bounds of D, one per state axis (units of each)
    upper: tuple[float, ...] = (18.0, 5.0)  # upper bounds of D, one per state axis
    thickness: float = 12.0  # fixed thickness when not in the state, % chord, in (0, 40]
    camber: float = 2.0  # fixed maximum camber when not in the state, % chord, in [0, 9.5]
    camber_pos: float = 40.0  # fixed location of max camber (paper: not given), % chord, [10, 90]
    incidence: float = 2.0  # fixed angle of attack when not in the state, degrees, [-30, 30]
    kind: ProblemKind = "airfoil"  # "airfoil" (axes from PARAMETERS) or "objective" (free axes)

    def __post_init__(self) -> None:
        _check_choice("problem.kind", self.kind, ("airfoil", "objective"))
        airfoil = self.kind == "airfoil"
        if len(self.state) == 0:
            raise ValueError(
                "problem.state must name at least one "
                + ("of " + ", ".join(PARAMETERS) if airfoil else "axis")
            )
        for axis in self.state:
            if airfoil:
                _check_choice("problem.state entries", axis, PARAMETERS)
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

    def __post_init__(self) -> None:
        _check_choice("goal.coefficient", self.coefficient, ("cl", "cm"))
        check_range("goal.target", self.target)
        check_range("goal.initial_range", self.initial_range, 0.0, None, low_open=True)


#: Most nodes one level may have (a level of 10^6 nodes takes ~0.4 GB and a minute to build).
MAX_NODES = 1_000_000
#: Largest configuration file read (a real one is a few kilobytes).
MAX_CONFIG_BYTES = 1 << 20


@dataclass(frozen=True, kw_only=True)
class GridConfig:
    """How each level's nodes are generated."""

    method: Generator = "halton"  # halton, scrambled_halton, sobol, random or lattice
    nodes: tuple[int, ...] = (181, 359, 2003)  # nodes v_j of each level, one per level

    def __post_init__(self) -> None:
        _check_choice(
            "grid.method", self.method, ("halton", "scrambled_halton", "sobol", "random", "lattice")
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
        _check_choice("multiresolution.carry_over", self.carry_over, ("idw", "zero", "scaled"))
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
class AeroConfig:
    """The aerodynamic model that computes the coefficients (the environment)."""

    model: AeroModelName = "doublet"  # "doublet" (the paper's panel method) or "xfoil"
    panels: int = 160  # number of surface panels, >= 20
    closed_trailing_edge: bool = False  # NACA thickness with -0.1036 (closed) or -0.1015 (open)
    reynolds: float = 0.0  # Reynolds number for viscous XFOIL; 0 means inviscid

    def __post_init__(self) -> None:
        _check_choice("aero.model", self.model, ("doublet", "xfoil"))
        check_int("aero.panels", self.panels, 20, 2000)
        if not isinstance(self.closed_trailing_edge, bool):
            raise TypeError(
                f"aero.closed_trailing_edge must be true or false, got {self.closed_trailing_edge!r}"
            )
        check_range("aero.reynolds", self.reynolds, 0.0, 1e9)
        if self.reynolds > 0 and self.model != "xfoil":
            raise ValueError(
                f"aero.reynolds > 0 (viscous) needs aero.model = 'xfoil', got {self.model!r}"
            )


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
        gr, gf = self.goal.initial_range, self.multiresolution.shrink
        return tuple(gr * gf**j for j in range(self.multiresolution.levels))


_SECTIONS: dict[str, type] = {
    "problem": ProblemConfig,
    "goal": GoalConfig,
    "grid": GridConfig,
    "multiresolution": MultiresConfig,
    "learning": LearningConfig,
    "stopping": StoppingConfig,
    "aero": AeroConfig,
}


def _coerce(section: str, key: str, hint: Any, value: Any) -> Any:
    """Coerce a TOML value to the field's annotated type, or raise TypeError naming the key."""
    where = f"{section}.{key}"
    origin = typing.get_origin(hint)
    if origin is Literal:
        return value  # checked by __post_init__ against the choices
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise TypeError(f"{where} must be a list, got {value!r}")
        (item,) = {a for a in typing.get_args(hint) if a is not Ellipsis}
        return tuple(_coerce(section, key, item, v) for v in value)
    if origin in (typing.Union, types.UnionType):
        # a scalar or a list of them (LearningConfig's per-level fields): coerce by the arm
        # the value's shape selects, so errors name the scalar type as before
        arms = [a for a in typing.get_args(hint) if a is not type(None)]
        seq = [a for a in arms if typing.get_origin(a) is tuple]
        scalar = [a for a in arms if typing.get_origin(a) is not tuple]
        if isinstance(value, list | tuple) and seq:
            (item,) = {a for a in typing.get_args(seq[0]) if a is not Ellipsis}
            return tuple(_coerce(section, f"{key}[{i}]", item, v) for i, v in enumerate(value))
        if len(scalar) == 1:
            return _coerce(section, key, scalar[0], value)
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise TypeError(f"{where} must be true or false, got {value!r}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise TypeError(f"{where} must be an integer, got {value!r}")
        return value
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise TypeError(f"{where} must be a number, got {value!r}")
        return float(value)
    if hint is str:
        if not isinstance(value, str):
            raise TypeError(f"{where} must be a string, got {value!r}")
        return value
    return value


def _section_from_dict(section: str, cls: type, data: Any, base: Any) -> Any:
    if not isinstance(data, dict):
        raise TypeError(f"[{section}] must be a table, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(
            f"unknown key(s) in [{section}]: {', '.join(unknown)}; allowed: {', '.join(sorted(names))}"
        )
    values = {k: _coerce(section, k, hints[k], v) for k, v in data.items()}
    return dataclasses.replace(base, **values)


def config_from_dict(
    data: dict[str, Any], base: ExperimentConfig | None = None
) -> ExperimentConfig:
    """Build a configuration from nested dicts (as read from TOML), laid over ``base``.

    Raises
    ------
    ValueError
        For an unknown table or key, or a value out of its range.
    TypeError
        For a value of the wrong type.
    """
    base = ExperimentConfig() if base is None else base
    unknown = sorted(set(data) - set(_SECTIONS) - {"name"})
    if unknown:
        raise ValueError(
            f"unknown table(s) in configuration: {', '.join(unknown)}; "
            f"allowed: name, {', '.join(_SECTIONS)}"
        )
    kwargs: dict[str, Any] = {}
    if "name" in data:
        kwargs["name"] = _coerce("config", "name", str, data["name"])
    for section, cls in _SECTIONS.items():
        if section in data:
            kwargs[section] = _section_from_dict(
                section, cls, data[section], getattr(base, section)
            )
    # ExperimentConfig checks cross-section consistency on construction
    fields = {f.name: getattr(base, f.name) for f in dataclasses.fields(base)}
    fields.update(kwargs)
    return ExperimentConfig(**fields)


def config_to_dict(config: ExperimentConfig) -> dict[str, Any]:
    """The configuration as nested plain dicts and lists (TOML/JSON serialisable).

    Every field is included except ``problem.kind`` when it has its default ``"airfoil"``.
    """

    def plain(value: Any) -> Any:
        if isinstance(value, tuple):
            return [plain(v) for v in value]
        return value

    out: dict[str, Any] = {"name": config.name}
    for section in _SECTIONS:
        sub = getattr(config, section)
        out[section] = {f.name: plain(getattr(sub, f.name)) for f in dataclasses.fields(sub)}
    if config.problem.kind == "airfoil":
        # the default is left out, so that an airfoil configuration serialises (config.toml,
        # summary.json, checkpoints, study reuse checks) exactly as before the field existed
        del out["problem"]["kind"]
    return out


def shipped_configs() -> dict[str, str]:
    """Names of the configurations shipped in the package, with their one-line descriptions."""
    out: dict[str, str] = {}
    for entry in sorted(resources.files("morphq.configs").iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".toml"):
            first = entry.read_text(encoding="utf-8").splitlines()[0]
            out[entry.name.removesuffix(".toml")] = first.lstrip("# ").strip()
    return out


def _read_toml(text: str, source: str) -> dict[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{source} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ValueError(f"{source} is nested too deeply to be a configuration") from None


def load_config(
    path: str | Path | None = None, overrides: typing.Sequence[str] = ()
) -> ExperimentConfig:
    """Load a configuration.

    Parameters
    ----------
    path : str, Path or None
        A TOML file, or the name of a shipped configuration (``"paper"``, see
        :func:`shipped_configs`). None gives the paper's Table 3.
    overrides : sequence of str
        ``"section.key=value"`` items applied in order after the file.

    Raises
    ------
    FileNotFoundError
        If ``path`` is neither a file nor a shipped name.
    ValueError, TypeError
        For malformed TOML, unknown keys, wrong types or out-of-range values.
    """
    paper = resources.files("morphq.configs").joinpath("paper.toml").read_text(encoding="utf-8")
    config = config_from_dict(_read_toml(paper, "the shipped paper configuration"))
    if path is not None:
        p = Path(path)
        if p.is_file():
            size = p.stat().st_size
            if size > MAX_CONFIG_BYTES:
                raise ValueError(
                    f"config file {str(p)!r} is {size} bytes; a configuration is at most "
                    f"{MAX_CONFIG_BYTES} bytes"
                )
            try:
                text = p.read_text(encoding="utf-8")
            except UnicodeDecodeError as exc:
                raise ValueError(
                    f"config file {str(p)!r} is not UTF-8 text ({exc.reason})"
                ) from None
            data = _read_toml(text, str(p))
        elif str(path) in shipped_configs():
            text = resources.files("morphq.configs").joinpath(f"{path}.toml").read_text("utf-8")
            data = _read_toml(text, f"the shipped configuration {path!r}")
        else:
            raise FileNotFoundError(
                f"config file {str(path)!r} not found (shipped configurations: "
                f"{', '.join(shipped_configs())})"
            )
        config = config_from_dict(data, base=config)
    return with_overrides(config, overrides)


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raise ValueError(f"--set value {text[:40]!r}... is nested too deeply") from None


def with_overrides(config: ExperimentConfig, overrides: typing.Sequence[str]) -> ExperimentConfig:
    """Apply ``"section.key=value"`` overrides (see the module docstring).

    All overrides are applied together (a later one for the same key wins), so keys that must
    agree, such as ``grid.nodes`` and ``multiresolution.levels``, can be changed in one call.
    """
    data: dict[str, Any] = {}
    for item in overrides:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--set takes section.key=value, got {item!r}")
        value = _parse_value(raw.strip())
        if key == "name":
            data["name"] = value
            continue
        section, dot, sub = key.partition(".")
        if not dot or not sub or "." in sub:
            raise ValueError(
                f"--set key must be section.key (sections: {', '.join(_SECTIONS)}), got {key!r}"
            )
        table = data.setdefault(section, {})
        if not isinstance(table, dict):
            raise ValueError(f"--set key must be section.key, got {key!r}")
        table[sub] = value
    return config_from_dict(data, base=config) if data else config
