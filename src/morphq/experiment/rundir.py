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

This module writes the files and checks output directories. The atomic write is
:mod:`morphq.experiment.atomic`, saving and loading ``checkpoint.npz``
:mod:`morphq.experiment.runcheckpoint`, the file names and the conversion of results to plain
data :mod:`morphq.experiment.runsummary`, the writer a command uses
:mod:`morphq.experiment.runwriter`, reading a run back :mod:`morphq.experiment.runload` (all
re-exported here); the checkpoint format is :mod:`morphq.experiment.checkpoint`. No numerics.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import re
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import tomli_w

from morphq._version import __version__
from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.atomic import atomic_write, write_text
from morphq.experiment.checkpoint import (
    CHECKPOINT_FORMAT,
    CHECKPOINT_NAME,
    LEGACY_CHECKPOINT_NAME,
    Checkpoint,
    CheckpointError,
)
from morphq.experiment.config import config_to_dict
from morphq.experiment.runcheckpoint import config_diff, load_checkpoint, save_checkpoint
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
    from morphq.learn.records import ExperimentResult, LevelResult

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_NAME",
    "CONFIG_NAME",
    "HISTORY_COLUMNS",
    "HISTORY_NAME",
    "LEGACY_CHECKPOINT_NAME",
    "LEVEL_ARRAYS",
    "SCHEMA_VERSION",
    "STAGING_NAME",
    "SUMMARY_NAME",
    "Checkpoint",
    "CheckpointError",
    "atomic_write",
    "check_out_dir",
    "config_diff",
    "default_run_dir",
    "history_rows",
    "interrupted_write",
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
# writing


def write_config(run_dir: str | Path, config: ExperimentConfig) -> Path:
    """Write the resolved configuration (every key) to ``run_dir/config.toml``."""
    path = Path(run_dir) / CONFIG_NAME
    header = (
        f"# Resolved configuration of a morphq {__version__} learning run "
        "(every key; load it with `morphq learn --config` or morphq.experiment.config.load_config).\n"
    )
    write_text(path, header + tomli_w.dumps(config_to_dict(config)))
    return path


def write_summary(run_dir: str | Path, result: ExperimentResult) -> Path:
    """Write ``run_dir/summary.json`` (see :func:`summary_dict`); return its path."""
    path = Path(run_dir) / SUMMARY_NAME
    text = json.dumps(summary_dict(result), indent=2, allow_nan=False) + "\n"
    write_text(path, text)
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
    write_text(path, buffer.getvalue())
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


#: The hidden folder of a run directory where :func:`write_run` writes the files before moving
#: them into place (left over only by a process killed while writing; removed by the next write).
STAGING_NAME = ".writing"


def write_run(
    run_dir: str | Path, result: ExperimentResult, *, remove_checkpoint: bool = True
) -> dict[str, Path]:
    """Write a finished run: config, every level, history, then summary.json last.

    The files are written into ``run_dir/.writing`` first and then renamed into place, summary.json
    last, so a process killed while writing leaves at most a hidden staging folder, not a run
    directory with some of the run's files. The checkpoint, if any, is removed after
    summary.json is in place (``remove_checkpoint``). Returns the written paths by kind
    (``config``, ``history``, ``summary``, ``level_<j>``).
    """
    import shutil

    run = Path(run_dir)
    run.mkdir(parents=True, exist_ok=True)
    stage = run / STAGING_NAME
    if stage.is_dir() and not stage.is_symlink():
        shutil.rmtree(stage)
    stage.mkdir()
    staged: dict[str, Path] = {"config": write_config(stage, result.config)}
    records: list[Any] = []
    for level in result.levels:
        staged[f"level_{int(level.level)}"] = write_level(stage, level)
        records.extend(level.history)
    episodes = {int(level.level): int(level.episodes) for level in result.levels}
    staged["history"] = write_history(stage, records, episodes)
    staged["summary"] = write_summary(stage, result)
    # stale level files of an earlier, longer attempt would be misread as part of this run
    written = {int(level.level) for level in result.levels}
    for stale in run.iterdir():
        m = _LEVEL_FILE.match(stale.name)
        if m and int(m.group(1)) not in written:
            stale.unlink()
    paths: dict[str, Path] = {}
    for kind in [k for k in staged if k != "summary"] + ["summary"]:  # the summary last
        paths[kind] = run / staged[kind].name
        staged[kind].replace(paths[kind])
    stage.rmdir()
    if remove_checkpoint:
        with contextlib.suppress(FileNotFoundError):
            (run / CHECKPOINT_NAME).unlink()
    return paths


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


def interrupted_write(run_dir: str | Path) -> bool:
    """Whether ``run_dir`` holds only the leftovers of a :func:`write_run` that was cut short.

    :func:`write_run` writes summary.json last, so run files with neither summary.json nor a
    checkpoint are neither a finished run nor a resumable one: nothing in them can be read back
    (:func:`morphq.experiment.runload.load_run` refuses them), and writing the run again loses
    nothing.
    """
    names = {p.name for p in run_files(run_dir)}
    return bool(names) and not names & {SUMMARY_NAME, CHECKPOINT_NAME, LEGACY_CHECKPOINT_NAME}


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
