"""The run directory: writing a learning run's results and checkpoints, and reading them back.

A run directory (schema: ``docs/results.md``) holds

``config.toml``
    the resolved configuration (every key), readable by :func:`morphq.experiment.config.load_config`;
``summary.json``
    the run's provenance and figures, per level and in total; its presence marks a complete run;
``history.csv``
    one row per pause of every level (episode, policy change, success and its interval);
``level_<j>.npz``
    the arrays of level ``j`` (from 1): ``nodes``, ``values``, ``neighbors``, ``q``, ``goal``,
    ``region``;
``checkpoint.pkl``
    the learning state at the last pause, present while the run is unfinished (it is removed once
    ``summary.json`` is written); :func:`load_checkpoint` refuses one written by another morphq
    version or for another configuration or seed.

Every file is written atomically: to a temporary file in the same directory, then moved over the
target with :func:`os.replace`, so a reader (or a resumed run after a kill) sees either the old
or the new file, never a torn one. A run directory is therefore always either complete
(``summary.json``) or resumable (``checkpoint.pkl``), or holds nothing but ``config.toml``.

This module has no numerics: it converts the learning core's result objects
(:mod:`morphq.learn.driver`) to files and files to plain objects (:func:`load_run`).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import json
import math
import os
import pickle
import platform
import re
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np
import tomli_w
from numpy.typing import NDArray

from morphq._version import __version__
from morphq.experiment.config import ExperimentConfig, config_from_dict, config_to_dict

if TYPE_CHECKING:  # pragma: no cover
    from morphq.learn.records import ExperimentResult, LevelResult, PauseRecord, RunState

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_NAME",
    "CONFIG_NAME",
    "HISTORY_COLUMNS",
    "HISTORY_NAME",
    "LEVEL_ARRAYS",
    "SCHEMA_VERSION",
    "SUMMARY_NAME",
    "Checkpoint",
    "LevelData",
    "RunData",
    "RunWriter",
    "atomic_write",
    "check_out_dir",
    "default_run_dir",
    "history_rows",
    "json_safe",
    "level_name",
    "load_checkpoint",
    "load_run",
    "read_history",
    "run_files",
    "save_checkpoint",
    "summary_dict",
    "write_config",
    "write_history",
    "write_level",
    "write_run",
    "write_summary",
]

#: Version of the run-directory schema recorded in summary.json (docs/results.md).
SCHEMA_VERSION = 1
#: Version of the checkpoint file layout; a checkpoint of another format is refused.
CHECKPOINT_FORMAT = 1

SUMMARY_NAME = "summary.json"
HISTORY_NAME = "history.csv"
CONFIG_NAME = "config.toml"
CHECKPOINT_NAME = "checkpoint.pkl"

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

_LEVEL_FILE = re.compile(r"^level_(\d+)\.npz$")
_TEMP_FILE = re.compile(
    r"^\.(summary\.json|history\.csv|config\.toml|checkpoint\.pkl|level_\d+\.npz)\..+\.tmp$"
)
_CHECKPOINT_MAGIC = "morphq-checkpoint"


def level_name(level: int) -> str:
    """File name of level ``level``'s arrays (levels count from 1): ``level_<j>.npz``."""
    return f"level_{level}.npz"


# --------------------------------------------------------------------------------------------
# atomic writes


@contextlib.contextmanager
def atomic_write(path: str | Path, *, fsync: bool = False) -> Iterator[IO[bytes]]:
    """Open a temporary file next to ``path`` for binary writing; move it over ``path`` on success.

    Parameters
    ----------
    path : str or Path
        The target file. Its directory must exist.
    fsync : bool
        Flush the file to the disk before the move (survives a power loss, not only a killed
        process; slower).

    Notes
    -----
    The temporary file is created in the target's directory, so :func:`os.replace` is an atomic
    rename on POSIX and Windows. If the block raises (including KeyboardInterrupt), the temporary
    file is removed and the target is left as it was.
    """
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            yield handle
            handle.flush()
            if fsync:
                os.fsync(handle.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _write_text(path: Path, text: str, fsync: bool = False) -> None:
    with atomic_write(path, fsync=fsync) as handle:
        handle.write(text.encode("utf-8"))


# --------------------------------------------------------------------------------------------
# plain-data conversion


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


def _fields(obj: Any) -> dict[str, Any]:
    """The fields of a result object (a dataclass, or any object with attributes)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}
    return dict(vars(obj))


def _versions() -> dict[str, str]:
    out = {"morphq": __version__, "python": platform.python_version()}
    for dist in ("numpy", "scipy", "numba"):
        try:
            out[dist] = metadata.version(dist)
        except metadata.PackageNotFoundError:  # pragma: no cover - all are dependencies
            out[dist] = "not installed"
    out["platform"] = platform.platform()
    return out


def _level_entry(result: LevelResult) -> dict[str, Any]:
    entry: dict[str, Any] = {}
    for name, value in _fields(result).items():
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
    for name, value in _fields(result).items():
        if name in ("config", "levels", "seed"):
            continue
        out[name] = json_safe(value)
    levels = [_level_entry(level) for level in result.levels]
    out["levels"] = levels
    out["levels_run"] = len(levels)
    out["final_goal_range"] = levels[-1]["goal_range"] if levels else None
    out["episode_budget"] = config.episode_budget()  # sum of the per-level budgets
    out.setdefault("version", __version__)
    out["versions"] = _versions()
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


def _format_cell(value: Any) -> str:
    if isinstance(value, float):
        return "nan" if math.isnan(value) else repr(value)
    return str(value)


# --------------------------------------------------------------------------------------------
# writing


def write_config(run_dir: str | Path, config: ExperimentConfig) -> Path:
    """Write the resolved configuration (every key) to ``run_dir/config.toml``."""
    path = Path(run_dir) / CONFIG_NAME
    header = (
        f"# Resolved configuration of a morphq {__version__} learning run "
        "(every key; load it with `morphq learn --config` or morphq.experiment.config.load_config).\n"
    )
    _write_text(path, header + tomli_w.dumps(config_to_dict(config)))
    return path


def write_summary(run_dir: str | Path, result: ExperimentResult) -> Path:
    """Write ``run_dir/summary.json`` (see :func:`summary_dict`); return its path."""
    path = Path(run_dir) / SUMMARY_NAME
    text = json.dumps(summary_dict(result), indent=2, allow_nan=False) + "\n"
    _write_text(path, text)
    return path


def write_history(
    run_dir: str | Path, records: Iterable[Any], level_episodes: Mapping[int, int] | None = None
) -> Path:
    """Write ``run_dir/history.csv``: one row per pause (see :func:`history_rows`)."""
    path = Path(run_dir) / HISTORY_NAME
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(HISTORY_COLUMNS)
    for row in history_rows(records, level_episodes):
        writer.writerow([_format_cell(row[c]) for c in HISTORY_COLUMNS])
    _write_text(path, buffer.getvalue())
    return path


def write_level(run_dir: str | Path, result: LevelResult) -> Path:
    """Write level ``result.level``'s arrays to ``run_dir/level_<j>.npz`` (uncompressed)."""
    path = Path(run_dir) / level_name(int(result.level))
    arrays: dict[str, Any] = {
        "nodes": np.asarray(result.nodes, dtype=np.float64),
        "values": np.asarray(result.values, dtype=np.float64),
        "neighbors": np.asarray(result.neighbors, dtype=np.int64),
        "q": np.asarray(result.q, dtype=np.float64),
        "goal": np.asarray(result.goal, dtype=bool),
        "region": np.asarray(result.region, dtype=np.float64),
    }
    for name, value in _fields(result).items():  # further arrays of the result, e.g. noted
        if isinstance(value, np.ndarray) and name not in arrays:
            arrays[name] = value
    arrays["level"] = np.int64(result.level)
    arrays["goal_range"] = np.float64(result.goal_range)
    with atomic_write(path) as handle:
        np.savez(handle, **arrays)
    return path


def write_run(
    run_dir: str | Path, result: ExperimentResult, *, remove_checkpoint: bool = True
) -> dict[str, Path]:
    """Write a finished run: config, every level, history, then summary.json last.

    The checkpoint, if any, is removed after summary.json is in place (``remove_checkpoint``).
    Returns the written paths by kind (``config``, ``history``, ``summary``, ``level_<j>``).
    """
    run = Path(run_dir)
    run.mkdir(parents=True, exist_ok=True)
    paths: dict[str, Path] = {"config": write_config(run, result.config)}
    records: list[Any] = []
    for level in result.levels:
        paths[f"level_{int(level.level)}"] = write_level(run, level)
        records.extend(level.history)
    episodes = {int(level.level): int(level.episodes) for level in result.levels}
    paths["history"] = write_history(run, records, episodes)
    # stale level files of an earlier, longer attempt would be misread as part of this run
    written = {int(level.level) for level in result.levels}
    for stale in run.iterdir():
        m = _LEVEL_FILE.match(stale.name)
        if m and int(m.group(1)) not in written:
            stale.unlink()
    paths["summary"] = write_summary(run, result)
    if remove_checkpoint:
        with contextlib.suppress(FileNotFoundError):
            (run / CHECKPOINT_NAME).unlink()
    return paths


# --------------------------------------------------------------------------------------------
# checkpoints


@dataclass(frozen=True)
class Checkpoint:
    """A checkpoint read back: the core's RunState and what the run layer stored around it."""

    state: RunState  # the learning core's snapshot at the pause
    config: ExperimentConfig  # the run's configuration
    seed: int  # the run's seed
    version: str  # morphq version that wrote it
    records: tuple[Any, ...] = ()  # every pause so far (PauseRecord objects)
    level_episodes: dict[int, int] = field(default_factory=dict)  # finished level -> episodes
    extra: dict[str, Any] = field(default_factory=dict)  # anything else the writer stored


def save_checkpoint(
    run_dir: str | Path,
    state: RunState,
    config: ExperimentConfig,
    seed: int,
    *,
    records: Sequence[Any] = (),
    level_episodes: Mapping[int, int] | None = None,
    fsync: bool = False,
) -> Path:
    """Pickle ``state`` atomically to ``run_dir/checkpoint.pkl``, with the version and config.

    Parameters
    ----------
    run_dir : str or Path
        The run directory (must exist).
    state : RunState
        The learning core's snapshot at a pause (:class:`morphq.learn.records.RunState`).
    config : ExperimentConfig
        The run's resolved configuration, stored as a dict to check a resume against.
    seed : int
        The run's seed.
    records : sequence of PauseRecord
        The pauses so far (stored so that history.csv can be rebuilt on resume).
    level_episodes : mapping of int to int
        Episodes used by each finished level.
    fsync : bool
        Flush to disk before the move (see :func:`atomic_write`).

    Notes
    -----
    A checkpoint is a pickle: load only checkpoints you wrote yourself (unpickling runs code).
    """
    payload = {
        "magic": _CHECKPOINT_MAGIC,
        "format": CHECKPOINT_FORMAT,
        "version": __version__,
        "config": config_to_dict(config),
        "seed": int(seed),
        "records": list(records),  # PauseRecord objects (or dicts of their fields)
        "level_episodes": {int(k): int(v) for k, v in (level_episodes or {}).items()},
        "state": state,
    }
    path = Path(run_dir) / CHECKPOINT_NAME
    with atomic_write(path, fsync=fsync) as handle:
        pickle.dump(payload, handle, protocol=pickle.HIGHEST_PROTOCOL)
    return path


def _config_diff(a: dict[str, Any], b: dict[str, Any], prefix: str = "") -> list[str]:
    keys = sorted(set(a) | set(b))
    out: list[str] = []
    for key in keys:
        name = f"{prefix}{key}"
        va, vb = a.get(key), b.get(key)
        if isinstance(va, dict) and isinstance(vb, dict):
            out.extend(_config_diff(va, vb, f"{name}."))
        elif va != vb:
            out.append(f"{name} = {vb!r} in the checkpoint, {va!r} requested")
    return out


def load_checkpoint(
    path: str | Path, config: ExperimentConfig | None = None, seed: int | None = None
) -> Checkpoint:
    """Read a checkpoint written by :func:`save_checkpoint`, refusing an incompatible one.

    Parameters
    ----------
    path : str or Path
        ``checkpoint.pkl`` or the run directory holding it.
    config : ExperimentConfig or None
        If given, the checkpoint must be for exactly this configuration.
    seed : int or None
        If given, the checkpoint must be for this seed.

    Raises
    ------
    FileNotFoundError
        If there is no checkpoint.
    ValueError
        If the file is not a morphq checkpoint, was written by another checkpoint format or
        morphq version, or is for another configuration or seed.
    """
    p = Path(path)
    if p.is_dir():
        p = p / CHECKPOINT_NAME
    if not p.is_file():
        raise FileNotFoundError(f"no checkpoint at {str(p)!r}: nothing to resume")
    try:
        with p.open("rb") as handle:
            payload = pickle.load(handle)
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, IndexError) as exc:
        raise ValueError(
            f"{str(p)!r} is not a readable morphq checkpoint ({type(exc).__name__}: {exc}); "
            "it may come from another morphq version"
        ) from None
    if not isinstance(payload, dict) or payload.get("magic") != _CHECKPOINT_MAGIC:
        raise ValueError(f"{str(p)!r} is not a morphq checkpoint")
    if payload.get("format") != CHECKPOINT_FORMAT or payload.get("version") != __version__:
        raise ValueError(
            f"checkpoint {str(p)!r} was written by morphq {payload.get('version')} "
            f"(checkpoint format {payload.get('format')}); this is morphq {__version__} "
            f"(format {CHECKPOINT_FORMAT}), which cannot resume it reproducibly: resume with "
            "that version, or start a new run"
        )
    stored = payload["config"]
    saved_config = config_from_dict(stored, base=ExperimentConfig())
    if config is not None:
        diff = _config_diff(config_to_dict(config), stored)
        if diff:
            raise ValueError(
                f"checkpoint {str(p)!r} is for a different configuration: " + "; ".join(diff)
            )
    if seed is not None and int(seed) != int(payload["seed"]):
        raise ValueError(
            f"checkpoint {str(p)!r} is for seed {payload['seed']}, not the requested seed {seed}"
        )
    known = {"magic", "format", "version", "config", "seed", "records", "level_episodes", "state"}
    return Checkpoint(
        state=payload["state"],
        config=saved_config,
        seed=int(payload["seed"]),
        version=str(payload["version"]),
        records=tuple(payload.get("records", ())),
        level_episodes={int(k): int(v) for k, v in payload.get("level_episodes", {}).items()},
        extra={k: v for k, v in payload.items() if k not in known},
    )


# --------------------------------------------------------------------------------------------
# output directory handling


def default_run_dir(config: ExperimentConfig, seed: int, root: str | Path = "runs") -> Path:
    """The default run directory ``runs/<config-name>-seed<N>``.

    Characters of the name other than letters, digits, ``.``, ``_`` and ``-`` become ``_``.
    """
    name = re.sub(r"[^A-Za-z0-9._-]+", "_", config.name).strip("._") or "run"
    return Path(root) / f"{name}-seed{int(seed)}"


def run_files(run_dir: str | Path) -> list[Path]:
    """The files of ``run_dir`` that belong to a run (the ones :func:`write_run` writes)."""
    run = Path(run_dir)
    if not run.is_dir():
        return []
    names = {SUMMARY_NAME, HISTORY_NAME, CONFIG_NAME, CHECKPOINT_NAME}
    return sorted(
        p
        for p in run.iterdir()
        if p.is_file() and (p.name in names or _LEVEL_FILE.match(p.name) is not None)
    )


def check_out_dir(path: str | Path, *, force: bool = False) -> None:
    """Refuse to write a run into ``path`` if that would overwrite something.

    Raises
    ------
    ValueError
        If ``path`` is a file, or a directory that is not empty and ``force`` is false.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"output directory {str(p)!r} exists and is not a directory")
    if force or not p.is_dir():
        return
    entries = sorted(e.name for e in p.iterdir())
    if not entries:
        return
    shown = ", ".join(entries[:5]) + (", ..." if len(entries) > 5 else "")
    if (p / CHECKPOINT_NAME).is_file() and not (p / SUMMARY_NAME).is_file():
        hint = f"it holds an unfinished run: continue it with --resume {p}, "
    elif (p / SUMMARY_NAME).is_file():
        hint = "it holds a finished run: "
    else:
        hint = ""
    raise ValueError(
        f"output directory {str(p)!r} is not empty ({shown}); {hint}choose another --out, "
        "or pass --force to overwrite it"
    )


class RunWriter:
    """Writes one run's files into its directory, creating it only at the first write.

    Nothing touches the disk until :meth:`open` (called by every write): a run that fails
    validation before its first pause leaves no directory behind, and with ``force`` a
    previous run's files are removed only then.

    Parameters
    ----------
    path : str or Path
        The run directory.
    config : ExperimentConfig
        The resolved configuration (written to config.toml on open).
    seed : int
        The run's seed.
    force : bool
        Remove a previous run's files (:func:`run_files`) on open instead of refusing.
    resume : bool
        The directory holds this run's checkpoint already: keep its files.
    """

    def __init__(
        self,
        path: str | Path,
        config: ExperimentConfig,
        seed: int,
        *,
        force: bool = False,
        resume: bool = False,
        fsync: bool = False,
    ) -> None:
        self.path = Path(path)
        self.config = config
        self.seed = int(seed)
        self.force = force
        self.resume = resume
        self.fsync = fsync
        self.created = False  # whether this writer made the directory
        self.removed: list[Path] = []  # a previous run's files removed under force
        self.opened = False
        if not resume:
            check_out_dir(self.path, force=force)

    def open(self) -> None:
        """Create the directory (or clear a previous run under ``force``) and write config.toml."""
        if self.opened:
            return
        if not self.path.exists():
            self.path.mkdir(parents=True)
            self.created = True
        elif not self.resume:
            check_out_dir(self.path, force=self.force)
            for stale in run_files(self.path):
                stale.unlink()
                self.removed.append(stale)
        for torn in self.path.glob(".*.tmp"):  # a killed process's unfinished atomic writes
            if _TEMP_FILE.match(torn.name):
                torn.unlink()
        write_config(self.path, self.config)
        self.opened = True

    def checkpoint(
        self,
        state: RunState,
        records: Sequence[Any],
        level_episodes: Mapping[int, int],
    ) -> Path:
        """Save the checkpoint (with the pauses so far, from which history.csv is rebuilt)."""
        self.open()
        path = save_checkpoint(
            self.path,
            state,
            self.config,
            self.seed,
            records=records,
            level_episodes=level_episodes,
            fsync=self.fsync,
        )
        return path

    def level(
        self, result: LevelResult, records: Sequence[Any], level_episodes: Mapping[int, int]
    ) -> Path:
        """Write a finished level's arrays, and history.csv with the pauses so far."""
        self.open()
        path = write_level(self.path, result)
        write_history(self.path, records, level_episodes)
        return path

    def finish(self, result: ExperimentResult) -> dict[str, Path]:
        """Write the finished run (see :func:`write_run`) and remove the checkpoint."""
        self.open()
        return write_run(self.path, result)

    def discard(self) -> None:
        """Remove what this writer created, if it created the directory (after a failed start)."""
        if not self.created:
            return
        for p in run_files(self.path):
            p.unlink()
        with contextlib.suppress(OSError):
            self.path.rmdir()
        self.created = False
        self.opened = False


# --------------------------------------------------------------------------------------------
# reading back


@dataclass(frozen=True)
class LevelData:
    """One level's arrays from level_<j>.npz and its summary.json entry."""

    level: int  # 1-based
    nodes: NDArray[np.float64]  # (n, N) node coordinates, in the state's units
    values: NDArray[np.float64]  # (n,) the goal's coefficient at each node
    neighbors: NDArray[np.int64]  # (n, 2N) neighbour index per action, -1 = boundary
    q: NDArray[np.float64]  # (n, 2N) action values
    goal: NDArray[np.bool_]  # (n,) pseudogoal mask
    region: NDArray[np.float64]  # (2, N) lower and upper bounds of the level's region
    noted: NDArray[np.bool_]  # (n, 2N) boundary moves noted while learning (never chosen again)
    info: dict[str, Any]  # the level's entry of summary.json ({} if unknown)
    # (n,) 0 for the level's own nodes, r for a node added in refinement round r (None: none)
    added_round: NDArray[np.int64] | None = None

    @property
    def goal_range(self) -> float:
        """The level's goal range (from summary.json)."""
        return float(self.info.get("goal_range", math.nan))

    def value_function(self) -> NDArray[np.float64]:
        """V(s) = max of Q(s, a) over the moves not noted as boundaries (paper eq. (7)).

        NaN where every move is noted. The stored Q rows of pseudogoals are returned as stored
        (they are terminal and never updated; METHOD.md section 5).
        """
        q = np.where(self.noted, -np.inf, self.q)
        v = q.max(axis=1)
        return np.where(np.isfinite(v), v, np.nan)

    def greedy_action(self) -> NDArray[np.int64]:
        """pi(s) = argmax of Q(s, a) over the moves not noted (paper eq. (6)); -1 if all are.

        The same rule as the learning core's greedy policy (lowest index on ties): a move into
        a boundary that was never tried while learning is not noted and can be greedy; such a
        greedy rollout fails there (:meth:`greedy_into_boundary`).
        """
        q = np.where(self.noted, -np.inf, self.q)
        action = np.argmax(q, axis=1).astype(np.int64)
        return np.where((~self.noted).any(axis=1), action, -1)

    def greedy_into_boundary(self) -> NDArray[np.bool_]:
        """Non-goal nodes whose greedy move has no neighbour (a greedy rollout fails there)."""
        action = self.greedy_action()
        rows = np.arange(action.size)
        target = np.where(action >= 0, self.neighbors[rows, np.maximum(action, 0)], -1)
        return (action >= 0) & (target < 0) & ~self.goal


@dataclass(frozen=True)
class RunData:
    """A run directory read back by :func:`load_run`."""

    path: Path
    summary: dict[str, Any]  # summary.json as loaded
    config: ExperimentConfig  # the resolved configuration
    history: dict[str, NDArray[Any]]  # history.csv: column name -> array (one entry per pause)
    levels: tuple[LevelData, ...]  # level_1.npz, level_2.npz, ...

    @property
    def seed(self) -> int:
        """The run's seed."""
        return int(self.summary["seed"])

    @property
    def state(self) -> tuple[str, ...]:
        """Names of the state axes (a subset of morphq.experiment.config.PARAMETERS)."""
        return self.config.problem.state

    @property
    def domain(self) -> NDArray[np.float64]:
        """(2, N) lower and upper bounds of the domain D."""
        return np.array([self.config.problem.lower, self.config.problem.upper], dtype=np.float64)


def read_history(path: str | Path) -> dict[str, NDArray[Any]]:
    """Read history.csv into column arrays (int64 for counts, float64 otherwise; ``nan`` kept)."""
    p = Path(path)
    with p.open(encoding="utf-8", newline="") as handle:
        reader = csv.DictReader(handle)
        rows = list(reader)
        columns = reader.fieldnames or []
    missing = [c for c in ("level", "episode", "policy_change", "success") if c not in columns]
    if missing:
        raise ValueError(f"{str(p)!r} lacks the history column(s) {', '.join(missing)}")
    ints = {"level", "episode", "total_episode", "q_updates"}
    out: dict[str, NDArray[Any]] = {}
    for c in columns:
        dtype = np.int64 if c in ints else np.float64
        out[c] = np.array([(int if c in ints else float)(row[c]) for row in rows], dtype=dtype)
    return out


def load_run(path: str | Path) -> RunData:
    """Read a complete run directory back into plain objects (no learning, no aerodynamics).

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a directory, or lacks summary.json (an unfinished run: resume it
        first) or one of the files it lists.
    ValueError
        If a file is malformed.
    """
    run = Path(path)
    if not run.is_dir():
        raise FileNotFoundError(f"run directory {str(run)!r} not found")
    summary_path = run / SUMMARY_NAME
    if not summary_path.is_file():
        hint = (
            f" (it holds a checkpoint: finish it with `morphq learn --resume {run}`)"
            if (run / CHECKPOINT_NAME).is_file()
            else ""
        )
        raise FileNotFoundError(f"{str(run)!r} holds no finished run: no {SUMMARY_NAME}{hint}")
    try:
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"{str(summary_path)!r} is not valid JSON: {exc}") from None
    if isinstance(summary, dict) and summary.get("kind") == "goal_set":
        raise ValueError(
            f"{str(run)!r} holds a goal set (morphq learn --goals): each goal's run is one of "
            f"its directories goal_000, goal_001, ...; use morphq control or morphq fly on the "
            "set itself"
        )
    if not isinstance(summary, dict) or "config" not in summary or "levels" not in summary:
        raise ValueError(f"{str(summary_path)!r} is not a morphq run summary")
    config = config_from_dict(summary["config"], base=ExperimentConfig())
    history_path = run / HISTORY_NAME
    if not history_path.is_file():
        raise FileNotFoundError(f"{str(history_path)!r} not found")
    history = read_history(history_path)
    levels = []
    for entry in summary["levels"]:
        j = int(entry["level"])
        npz_path = run / level_name(j)
        if not npz_path.is_file():
            raise FileNotFoundError(f"{str(npz_path)!r} (listed in {SUMMARY_NAME}) not found")
        with np.load(npz_path, allow_pickle=False) as data:
            missing = [k for k in LEVEL_ARRAYS if k not in data.files]
            if missing:
                raise ValueError(f"{str(npz_path)!r} lacks the array(s) {', '.join(missing)}")
            if "added_round" in data.files and data["added_round"].shape != data["values"].shape:
                raise ValueError(
                    f"{str(npz_path)!r}: added_round must have one entry per node "
                    f"{data['values'].shape}, got shape {data['added_round'].shape}"
                )
            levels.append(
                LevelData(
                    level=j,
                    nodes=np.asarray(data["nodes"], dtype=np.float64),
                    values=np.asarray(data["values"], dtype=np.float64),
                    neighbors=np.asarray(data["neighbors"], dtype=np.int64),
                    q=np.asarray(data["q"], dtype=np.float64),
                    goal=np.asarray(data["goal"], dtype=bool),
                    region=np.asarray(data["region"], dtype=np.float64),
                    noted=(
                        np.asarray(data["noted"], dtype=bool)
                        if "noted" in data.files
                        else np.asarray(data["neighbors"]) < 0
                    ),
                    info=dict(entry),
                    added_round=(
                        np.asarray(data["added_round"], dtype=np.int64)
                        if "added_round" in data.files
                        else None
                    ),
                )
            )
    return RunData(path=run, summary=summary, config=config, history=history, levels=tuple(levels))
