"""Configurations read from and written to TOML: a :class:`~morphq.learn.config.LearnerConfig`
(any objective) or an :class:`~morphq.airfoil.config.ExperimentConfig` (the airfoil).

The dataclasses live with what they configure (:mod:`morphq.learn.config` for the learning
problem and its tables, :mod:`morphq.airfoil.config` for the airfoil's box and the whole
experiment, :mod:`morphq.aero.config` for the model); this module reads and writes them,
table by table and key by key, from their fields alone (so a new key needs no edit here).

The paper's Table 3 (Lampton, Valasek & Kumar 2011) ships inside the package as
``morphq/configs/paper.toml`` and is what :func:`load_config` returns with no file. A TOML file
has one table per field of the configuration (``[problem]``, ``[goal]``, ``[grid]``,
``[multiresolution]``, ``[learning]``, ``[stopping]``, ``[refine]``, ``[aero]``); a file may give any subset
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
import functools
import inspect
import io
import textwrap
import tokenize
import tomllib
import types
import typing
from importlib import resources
from pathlib import Path
from typing import Any, Literal

from morphq._validate import describe_path
from morphq.airfoil.config import ExperimentConfig
from morphq.learn.config import LearnerConfig

__all__ = [
    "config_from_dict",
    "config_to_dict",
    "config_toml",
    "key_meanings",
    "load_config",
    "sections",
    "shipped_configs",
    "top_keys",
    "with_overrides",
]

#: The class a configuration record without an ``[aero]`` table reads back as.
AnyConfig = LearnerConfig | ExperimentConfig


def sections(cls: type[LearnerConfig]) -> dict[str, type]:
    """The tables of a configuration class, in order: ``{"problem": ProblemConfig, ...}``."""
    hints = typing.get_type_hints(cls)
    return {
        f.name: hints[f.name]
        for f in dataclasses.fields(cls)
        if dataclasses.is_dataclass(hints[f.name])
    }


def top_keys(cls: type[LearnerConfig]) -> dict[str, type]:
    """The keys of a configuration class outside its tables: ``{"name": str, "objective": str}``."""
    hints = typing.get_type_hints(cls)
    return {
        f.name: hints[f.name]
        for f in dataclasses.fields(cls)
        if not dataclasses.is_dataclass(hints[f.name])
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
    if base is None:
        return cls(**values)
    return dataclasses.replace(base, **values)


def config_from_dict(data: dict[str, Any], base: AnyConfig | None = None) -> Any:
    """Build a configuration from nested dicts (as read from TOML), laid over ``base``.

    With no ``base``, a record with an ``[aero]`` table is an airfoil experiment (laid over
    :class:`ExperimentConfig`'s defaults) and one without is a :class:`LearnerConfig` (whose
    ``[problem]`` box and ``[goal]`` target and range must then be given).

    Raises
    ------
    ValueError
        For an unknown table or key, or a value out of its range.
    TypeError
        For a value of the wrong type.
    """
    if not isinstance(data, dict):
        raise TypeError(f"a configuration must be a table, got {type(data).__name__}")
    problem = data.get("problem")
    if isinstance(problem, dict) and "kind" in problem:
        # a record of schema 1 (summary.json "schema_version" 1) named the problem's kind; an
        # objective's record carried an unused [aero] table
        problem = dict(problem)
        kind = problem.pop("kind")
        data = {**data, "problem": problem}
        if kind == "objective":
            data.pop("aero", None)
    start: LearnerConfig | None
    if base is None:
        cls: type[LearnerConfig] = ExperimentConfig if "aero" in data else LearnerConfig
        start = ExperimentConfig() if cls is ExperimentConfig else None
    else:
        cls, start = type(base), base
    tables, keys = sections(cls), top_keys(cls)
    unknown = sorted(set(data) - set(tables) - set(keys))
    if unknown:
        raise ValueError(
            f"unknown table(s) in configuration: {', '.join(unknown)}; "
            f"allowed: {', '.join([*keys, *tables])}"
        )
    kwargs: dict[str, Any] = {}
    for key, hint in keys.items():
        if key in data:
            kwargs[key] = _coerce("config", key, hint, data[key])
        elif start is not None:
            kwargs[key] = getattr(start, key)
    for section, table in tables.items():
        old = None if start is None else getattr(start, section)
        if section in data:
            kwargs[section] = _section_from_dict(section, table, data[section], old)
        elif old is not None:
            kwargs[section] = old
        elif section in ("problem", "goal"):
            raise ValueError(f"a configuration without [aero] must give its [{section}] table")
    # the configuration checks cross-table consistency on construction
    return cls(**kwargs)


def config_to_dict(config: LearnerConfig) -> dict[str, Any]:
    """The configuration as nested plain dicts and lists (TOML/JSON serialisable): every key
    of every table (an :class:`ExperimentConfig` has an ``[aero]`` table, a
    :class:`LearnerConfig` none)."""

    def plain(value: Any) -> Any:
        if isinstance(value, tuple):
            return [plain(v) for v in value]
        return value

    out: dict[str, Any] = {key: getattr(config, key) for key in top_keys(type(config))}
    for section in sections(type(config)):
        sub = getattr(config, section)
        out[section] = {f.name: plain(getattr(sub, f.name)) for f in dataclasses.fields(sub)}
    return out


@functools.cache
def _class_comments(cls: type) -> dict[str, str]:
    """``{field: comment}`` of the fields a class itself declares: the comment ending the
    field's line, else the comment lines just above it."""
    try:
        source = inspect.getsource(cls)
    except (OSError, TypeError):  # pragma: no cover - no source (a frozen build)
        return {}
    out: dict[str, str] = {}
    above: list[str] = []
    depth = 0
    tokens = list(tokenize.generate_tokens(io.StringIO(source).readline))
    for i, tok in enumerate(tokens):
        if tok.type == tokenize.OP and tok.string in "([{":
            depth += 1
        elif tok.type == tokenize.OP and tok.string in ")]}":
            depth -= 1
        elif tok.type == tokenize.COMMENT:
            text = tok.string.lstrip("#").strip()
            if tok.line.strip().startswith("#"):
                above.append(text)
            else:  # a comment ending a line: the field it ends, if any
                line = tok.line.strip()
                name = line.split(":", 1)[0].strip()
                if name.isidentifier() and ":" in line:
                    out[name] = text  # wins over the lines above
                above = []
        elif tok.type == tokenize.NAME and depth == 0 and tok.start[1] == 4:
            nxt = tokens[i + 1] if i + 1 < len(tokens) else None
            if nxt is not None and nxt.string == ":" and above:
                out.setdefault(tok.string, " ".join(above))
            above = []
    return out


def key_meanings(cls: type) -> dict[str, str]:
    """The meaning and range of each field of a configuration table, from its comment in the
    class that declares it (a subclass's own comment first): the one place a key is described.

    Examples
    --------
    >>> from morphq.learn.config import StoppingConfig
    >>> key_meanings(StoppingConfig)["pause_every"]
    'episodes between pauses, >= 1'
    """
    out: dict[str, str] = {}
    for klass in cls.__mro__:
        if dataclasses.is_dataclass(klass):
            for name, text in _class_comments(klass).items():
                out.setdefault(name, text)
    return {f.name: out.get(f.name, "") for f in dataclasses.fields(cls)}


def _toml_value(value: Any) -> str:
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    import tomli_w

    return tomli_w.dumps({"v": value}).split("=", 1)[1].strip()


def config_toml(config: LearnerConfig, *, title: str = "") -> str:
    """The configuration as TOML a user can edit: every key with its value, and its meaning
    and range as a comment (``morphq config show``); it reads back as ``config``."""
    record = config_to_dict(config)
    lines = [f"# {title}" if title else "# a morphq configuration", ""]
    meanings = key_meanings(type(config))
    for key in top_keys(type(config)):
        text, meaning = f"{key} = {_toml_value(record[key])}", meanings[key]
        if len(text) + len(meaning) + 4 > 100:
            lines += textwrap.wrap(meaning, 96, initial_indent="# ", subsequent_indent="# ")
            lines.append(text)
        else:
            lines.append(f"{text}  # {meaning}")
    for section, cls in sections(type(config)).items():
        doc = (inspect.getdoc(cls) or "").split("\n\n")[0].replace("``", "")
        lines += [
            "",
            f"[{section}]",
            *textwrap.wrap(doc, 96, initial_indent="# ", subsequent_indent="# "),
        ]
        table = key_meanings(cls)
        for key, value in record[section].items():
            text, meaning = f"{key} = {_toml_value(value)}", table[key]
            if len(text) + len(meaning) + 4 > 100:  # a long meaning goes above its key
                lines += textwrap.wrap(meaning, 96, initial_indent="# ", subsequent_indent="# ")
                lines.append(text)
            else:
                lines.append(f"{text}  # {meaning}" if meaning else text)
    return "\n".join(lines) + "\n"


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


def load_config(path: str | Path | None = None, overrides: typing.Sequence[str] = ()) -> Any:
    """Load a configuration: an :class:`ExperimentConfig` laid over the paper's, or, for a file
    with an ``objective`` key and no ``[aero]`` table, a :class:`LearnerConfig`.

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
        For a ``path`` that is there but not a file (a directory: named), malformed TOML,
        unknown keys, wrong types or out-of-range values.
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
            shipped = ", ".join(shipped_configs())
            kind = describe_path(p)
            if not kind.startswith("missing") and kind != "a dangling symbolic link":
                raise ValueError(
                    f"config file {str(path)!r} is {kind}: give a TOML file or the name of a "
                    f"shipped configuration ({shipped})"
                )
            raise FileNotFoundError(
                f"config file {str(path)!r} not found (shipped configurations: {shipped})"
            )
        if "aero" not in data and "objective" in data:
            # a learning problem of an objective (a run of morphq learn --objective, or
            # written by hand): a LearnerConfig, whose tables default to Table 3's values
            config = config_from_dict(data)
        else:
            config = config_from_dict(data, base=config)
    return with_overrides(config, overrides)


def _parse_value(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raise ValueError(f"--set value {text[:40]!r}... is nested too deeply") from None


C = typing.TypeVar("C", bound=LearnerConfig)


def with_overrides(config: C, overrides: typing.Sequence[str]) -> C:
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
        if key in top_keys(type(config)):
            data[key] = value
            continue
        section, dot, sub = key.partition(".")
        if not dot or not sub or "." in sub:
            raise ValueError(
                f"--set key must be section.key (sections: "
                f"{', '.join(sections(type(config)))}), got {key!r}"
            )
        table = data.setdefault(section, {})
        if not isinstance(table, dict):
            raise ValueError(f"--set key must be section.key, got {key!r}")
        table[sub] = value
    out: C = config_from_dict(data, base=config) if data else config
    return out
