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
``checkpoint.npz``
    the learning state at the last pause (plain arrays and JSON with a checksum, no pickle:
    :mod:`morphq.experiment.checkpoint`), present while the run is unfinished (it is removed once
    ``summary.json`` is written); :func:`load_checkpoint` refuses one written by another morphq
    version or for another configuration or seed.

Every file is written atomically: to a temporary file in the same directory, then moved over the
target with :func:`os.replace`, so a reader (or a resumed run after a kill) sees either the old
or the new file, never a torn one. A run directory is therefore always either complete
(``summary.json``) or resumable (``checkpoint.npz``), or holds nothing but ``config.toml``.

This module writes the files and checks output directories. The file names and the conversion
of results to plain data are in :mod:`morphq.experiment.runsummary`, the writer a command
uses in :mod:`morphq.experiment.runwriter`, reading a run back in
:mod:`morphq.experiment.runload` (all re-exported here), the checkpoint format in
:mod:`morphq.experiment.checkpoint`. No numerics.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import re
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np
import tomli_w

from morphq._version import __version__
from morphq.experiment.checkpoint import (
    CHECKPOINT_FORMAT,
    CHECKPOINT_NAME,
    LEGACY_CHECKPOINT_NAME,
    Checkpoint,
    CheckpointError,
    encode_checkpoint,
    read_checkpoint,
)
from morphq.experiment.config import ExperimentConfig, config_to_dict
from morphq.experiment.runlock import LOCK_NAME
from morphq.experiment.runsummary import (
    _LEVEL_FILE,
    CONFIG_NAME,
    HISTORY_COLUMNS,
    HISTORY_NAME,
    LEVEL_ARRAYS,
    SCHEMA_VERSION,
    SUMMARY_NAME,
    _fields,
    _format_cell,
    history_rows,
    json_safe,
    level_name,
    summary_dict,
)

if TYPE_CHECKING:  # pragma: no cover
    from morphq.learn.records import ExperimentResult, LevelResult, RunState

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_NAME",
    "CONFIG_NAME",
    "HISTORY_COLUMNS",
    "HISTORY_NAME",
    "LEGACY_CHECKPOINT_NAME",
    "LEVEL_ARRAYS",
    "SCHEMA_VERSION",
    "SUMMARY_NAME",
    "Checkpoint",
    "CheckpointError",
    "atomic_write",
    "check_out_dir",
    "default_run_dir",
    "history_rows",
    "json_safe",
    "level_name",
    "load_checkpoint",
    "run_files",
    "save_checkpoint",
    "summary_dict",
    "write_config",
    "write_history",
    "write_level",
    "write_run",
    "write_summary",
]


#: Names defined in the modules split off this one, re-exported (imported on first use).
_MOVED = {
    "RunWriter": "morphq.experiment.runwriter",
    "LevelData": "morphq.experiment.runload",
    "RunData": "morphq.experiment.runload",
    "load_run": "morphq.experiment.runload",
    "read_history": "morphq.experiment.runload",
}


def __getattr__(name: str) -> Any:
    """``RunWriter``, ``LevelData``, ``RunData``, ``load_run``, ``read_history`` (moved)."""
    if name in _MOVED:
        import importlib

        return getattr(importlib.import_module(_MOVED[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
    """Save ``state`` atomically to ``run_dir/checkpoint.npz``, with the version and config.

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
    The format (plain arrays and JSON with a SHA-256 checksum, no pickle) is described in
    :mod:`morphq.checkpoint` and docs/results.md.
    """
    path = Path(run_dir) / CHECKPOINT_NAME
    with atomic_write(path, fsync=fsync) as handle:
        encode_checkpoint(
            handle, state, config, seed, records=records, level_episodes=level_episodes
        )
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
        ``checkpoint.npz`` or the run directory holding it.
    config : ExperimentConfig or None
        If given, the checkpoint must be for exactly this configuration.
    seed : int or None
        If given, the checkpoint must be for this seed.

    Raises
    ------
    FileNotFoundError
        If there is no checkpoint.
    CheckpointError
        (a ValueError) If the file is not a valid morphq checkpoint (see
        :func:`morphq.checkpoint.decode_checkpoint`), is of the old pickled format (never
        unpickled), or is for another configuration or seed.
    """
    p = Path(path)
    if p.is_dir():
        if not (p / CHECKPOINT_NAME).is_file() and (p / LEGACY_CHECKPOINT_NAME).is_file():
            p = p / LEGACY_CHECKPOINT_NAME
        else:
            p = p / CHECKPOINT_NAME
    checkpoint = read_checkpoint(p)  # every check of the file itself, no pickle
    if config is not None:
        diff = _config_diff(config_to_dict(config), config_to_dict(checkpoint.config))
        if diff:
            raise CheckpointError(
                f"checkpoint {str(p)!r} is for a different configuration: " + "; ".join(diff)
            )
    if seed is not None and int(seed) != checkpoint.seed:
        raise CheckpointError(
            f"checkpoint {str(p)!r} is for seed {checkpoint.seed}, not the requested seed {seed}"
        )
    return checkpoint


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
    names = {SUMMARY_NAME, HISTORY_NAME, CONFIG_NAME, CHECKPOINT_NAME, LEGACY_CHECKPOINT_NAME}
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
    entries = sorted(e.name for e in p.iterdir() if e.name != LOCK_NAME)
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
