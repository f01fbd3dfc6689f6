"""Experiment configuration: the frozen, keyword-only dataclasses, loaded from TOML.

The dataclasses live with what they configure (:mod:`morphq.airfoil.config` for the problem,
the goal and the whole experiment, :mod:`morphq.learn.config` for the learner,
:mod:`morphq.aero.config` for the model) and are re-exported here, beside the TOML reading.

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
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from morphq.aero.config import PARAMETER_LIMITS, PARAMETERS, AeroConfig
from morphq.airfoil.config import ExperimentConfig, GoalConfig, ProblemConfig
from morphq.learn.config import (
    PER_LEVEL_LEARNING,
    GridConfig,
    LearningConfig,
    LevelLearning,
    MultiresConfig,
    RefineConfig,
    StoppingConfig,
)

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
    "RefineConfig",
    "StoppingConfig",
    "config_from_dict",
    "config_to_dict",
    "load_config",
    "shipped_configs",
    "with_overrides",
]

_SECTIONS: dict[str, type] = {
    "problem": ProblemConfig,
    "goal": GoalConfig,
    "grid": GridConfig,
    "multiresolution": MultiresConfig,
    "learning": LearningConfig,
    "stopping": StoppingConfig,
    "aero": AeroConfig,
    "refine": RefineConfig,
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


#: Keys left out of :func:`config_to_dict` while they hold their default (added after runs
#: had been written; an older run's configuration reads back the same).
_OPTIONAL_DEFAULTS: tuple[tuple[str, Any], ...] = (
    ("grid.placement", "region"),
    ("goal.second_coefficient", ""),
    ("goal.second_target", 0.0),
    ("goal.second_weight", 1.0),
    ("goal.targets", []),
    ("goal.second_targets", []),
    ("aero.naca_style", "standard"),
    ("aero.rotate_to_chord", False),
    ("aero.ncrit", 9.0),
    ("aero.xtr_top", 1.0),
    ("aero.xtr_bottom", 1.0),
)


def config_to_dict(config: ExperimentConfig) -> dict[str, Any]:
    """The configuration as nested plain dicts and lists (TOML/JSON serialisable).

    Every field is included except ``problem.kind`` when it has its default ``"airfoil"``,
    ``aero.mach`` when it is 0, and the ``refine`` table when it is the default (refinement
    off).
    """

    def plain(value: Any) -> Any:
        if isinstance(value, tuple):
            return [plain(v) for v in value]
        return value

    out: dict[str, Any] = {"name": config.name}
    for section in _SECTIONS:
        sub = getattr(config, section)
        out[section] = {f.name: plain(getattr(sub, f.name)) for f in dataclasses.fields(sub)}
    for key, default in _OPTIONAL_DEFAULTS:
        section, name = key.split(".")
        if out[section][name] == default:
            # new keys with their default are left out, so that the paper's configuration
            # serialises exactly as before they existed
            del out[section][name]
    if config.problem.kind == "airfoil":
        # the default is left out, so that an airfoil configuration serialises (config.toml,
        # summary.json, checkpoints, study reuse checks) exactly as before the field existed
        del out["problem"]["kind"]
    if config.aero.mach == 0.0:
        del out["aero"]["mach"]  # likewise: incompressible runs serialise as before
    if config.refine == RefineConfig():
        del out["refine"]  # likewise: runs without refinement serialise as before it existed
    return out


def shipped_configs() -> dict[str, str]:
    """Names of the configurations shipped in the package, with their one-line descriptions."""
    out: dict[str, str] = {}
    for entry in sorted(resources.files("morphq.configs").iterdir(), key=lambda p: p.name):
        if entry.name.endswith(".toml"):
            first = entry.read_text(encoding="utf-8").splitlines()[0]
            out[entry.name.removesuffix(".toml")] = first.lstrip("# ").strip()
    return out


#: Largest configuration file read (a real one is a few kilobytes).
MAX_CONFIG_BYTES = 1 << 20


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
