"""File names of the run directory, and results converted to plain data (summary.json rows).

The names and columns of the run-directory schema (``docs/results.md``), and the conversion of
the learning core's result objects (:mod:`morphq.learn.records`) to JSON-ready data:
:func:`summary_dict` (summary.json) and :func:`history_rows` (history.csv). No file access.
"""

from __future__ import annotations

import dataclasses
import math
import platform
import re
from collections.abc import Iterable, Mapping
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from morphq._version import __version__
from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import config_to_dict

if TYPE_CHECKING:  # pragma: no cover
    from morphq.learn.records import ExperimentResult, LevelResult, PauseRecord

__all__ = [
    "CONFIG_NAME",
    "HISTORY_COLUMNS",
    "HISTORY_NAME",
    "LEVEL_ARRAYS",
    "LEVEL_FILE",
    "SCHEMA_VERSION",
    "SUMMARY_NAME",
    "TEMP_FILE",
    "format_cell",
    "history_rows",
    "json_safe",
    "level_name",
    "result_fields",
    "summary_dict",
]

#: Version of the run-directory schema recorded in summary.json (docs/results.md).
SCHEMA_VERSION = 2  # 2: every configuration key written; no problem.kind

SUMMARY_NAME = "summary.json"
HISTORY_NAME = "history.csv"
CONFIG_NAME = "config.toml"

#: Arrays of every level_<j>.npz, in the order written.
LEVEL_ARRAYS: tuple[str, ...] = ("nodes", "values", "neighbors", "q", "goal", "region")

#: Columns of history.csv.
HISTORY_COLUMNS: tuple[str, ...] = (
    "level",
    "episode",
    "total_episode",
    "policy_change",
    "delta_pi",  # the same value under the paper's name (issue 4's column list)
    "success",
    "success_low",
    "success_high",
    "q_updates",
)

#: Fields of a LevelResult that go to level_<j>.npz or history.csv rather than summary.json.
_LEVEL_ARRAY_FIELDS = frozenset({"nodes", "values", "neighbors", "q", "goal", "history"})

#: A level file's name (group 1: the level).
LEVEL_FILE = re.compile(r"^level_(\d+)\.npz$")
#: A temporary file of an atomic write into a run directory (left by a killed process).
TEMP_FILE = re.compile(
    r"^\.(summary\.json|history\.csv|config\.toml|checkpoint\.npz|level_\d+\.npz)\..+\.tmp$"
)


def level_name(level: int) -> str:
    """File name of level ``level``'s arrays (levels count from 1): ``level_<j>.npz``."""
    return f"level_{level}.npz"


def json_safe(value: Any) -> Any:
    """Convert ``value`` to JSON-ready plain data: NaN and infinities become None (JSON null).

    Tuples and NumPy arrays become lists, NumPy scalars Python numbers, dataclasses dicts and
    paths strings; dict keys become strings.
    """
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        x = float(value)
        return x if math.isfinite(x) else None
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, np.ndarray):
        return [json_safe(v) for v in value.tolist()]
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: json_safe(getattr(value, f.name)) for f in dataclasses.fields(value)}
    raise TypeError(f"cannot store a value of type {type(value).__name__} in JSON: {value!r}")


def result_fields(obj: Any) -> dict[str, Any]:
    """The fields of a result object (a dataclass, or any object with attributes)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
    return dict(vars(obj))


#: Distributions whose version decides a run's numbers, beyond morphq's own dependencies, by
#: the aerodynamic model the run used.
MODEL_DISTRIBUTIONS: dict[str, tuple[str, ...]] = {"neuralfoil": ("neuralfoil", "aerosandbox")}


def _versions(model: str = "doublet") -> dict[str, str]:
    """Versions of Python, morphq and the distributions the run's numbers depend on."""
    out = {"morphq": __version__, "python": platform.python_version()}
    for dist in ("numpy", "scipy", "numba", *MODEL_DISTRIBUTIONS.get(model, ())):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:  # pragma: no cover - installed if the run used it
            out[dist] = "not installed"
    out["platform"] = platform.platform()
    return out


def _level_entry(result: LevelResult) -> dict[str, Any]:
    entry: dict[str, Any] = {}
    for name, value in result_fields(result).items():
        if name == "region":
            region = np.asarray(value, dtype=np.float64)
            entry["region"] = {"lower": json_safe(region[0]), "upper": json_safe(region[1])}
        elif name in _LEVEL_ARRAY_FIELDS or isinstance(value, np.ndarray):
            continue  # arrays go to level_<j>.npz, the history to history.csv
        else:
            entry[name] = json_safe(value)
    entry["state_action_pairs"] = int(np.asarray(result.q).size)
    entry["nodes"] = int(np.asarray(result.nodes).shape[0])
    entry["pauses"] = len(result.history)
    entry["file"] = level_name(int(result.level))
    return entry


def summary_dict(result: ExperimentResult) -> dict[str, Any]:
    """The content of summary.json for an :class:`~morphq.learn.records.ExperimentResult`.

    Every field of the result except the configuration object and the per-level arrays, plus
    the resolved configuration as a dict, the schema version, the software versions, and per
    level the fields of its LevelResult except arrays and history (see docs/results.md).
    NaN and infinities are stored as null.
    """
    config: ExperimentConfig = result.config
    out: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "name": config.name,
        "seed": int(result.seed),
        "state": list(config.problem.state),
        "goal": {"coefficient": config.goal.coefficient, "target": config.goal.target},
    }
    for name, value in result_fields(result).items():
        if name in ("config", "levels", "seed"):
            continue
        out[name] = json_safe(value)
    levels = [_level_entry(level) for level in result.levels]
    out["levels"] = levels
    out["levels_run"] = len(levels)
    out["final_goal_range"] = levels[-1]["goal_range"] if levels else None
    out["episode_budget"] = config.episode_budget()  # sum of the per-level budgets
    out.setdefault("version", __version__)
    # an objective's run (a LearnerConfig) has no aerodynamic model
    out["versions"] = _versions(config.aero.model if isinstance(config, ExperimentConfig) else "")
    out["config"] = config_to_dict(config)
    out["files"] = {
        "config": CONFIG_NAME,
        "history": HISTORY_NAME,
        "levels": [level_name(int(level.level)) for level in result.levels],
    }
    return out


def history_rows(
    records: Iterable[PauseRecord | Mapping[str, Any]],
    level_episodes: Mapping[int, int] | None = None,
) -> list[dict[str, Any]]:
    """Rows of history.csv from pause records (PauseRecord objects or dicts of their fields).

    ``total_episode`` counts episodes over all levels: a level's records are offset by the
    episodes used in the levels before it, taken from ``level_episodes`` (level -> episodes) or,
    for a level missing there, from its last record.
    """
    names = ("level", "episode", "policy_change", "success", "success_low", "success_high",
             "q_updates")  # fmt: skip
    rows_in: list[Mapping[str, Any]] = [
        r if isinstance(r, Mapping) else {k: getattr(r, k) for k in names} for r in records
    ]
    episodes = dict(level_episodes or {})
    last: dict[int, int] = {}
    for r in rows_in:
        last[int(r["level"])] = max(last.get(int(r["level"]), 0), int(r["episode"]))
    offsets: dict[int, int] = {}
    total = 0
    for level in sorted(set(episodes) | set(last)):
        offsets[level] = total
        total += int(episodes.get(level, last.get(level, 0)))
    rows = []
    for r in rows_in:
        level = int(r["level"])
        rows.append(
            {
                "level": level,
                "episode": int(r["episode"]),
                "total_episode": offsets[level] + int(r["episode"]),
                "policy_change": float(r["policy_change"]),
                "delta_pi": float(r["policy_change"]),
                "success": float(r["success"]),
                "success_low": float(r["success_low"]),
                "success_high": float(r["success_high"]),
                "q_updates": int(r["q_updates"]),
            }
        )
    return rows


def format_cell(value: Any) -> str:
    """A history.csv cell: ``nan`` for NaN, the shortest exact repr of a float."""
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(value)
    return str(value)
