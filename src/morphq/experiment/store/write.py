"""The run directory written: one learning run's files, claimed, staged and renamed into place.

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
    the learning state at the last pause (:mod:`morphq.experiment.store.checkpoint`), present
    while the run is unfinished (it is removed once ``summary.json`` is written).

Every file is written atomically (:func:`morphq._output.atomic_write`), so a
reader (or a resumed run after a kill) sees either the old or the new file, never a torn one. A
run directory is therefore always either complete (``summary.json``) or resumable
(``checkpoint.npz``), or holds nothing but ``config.toml``.

:class:`RunWriter` is what a command uses: it claims the directory for its process
(:func:`morphq.experiment.store.lock.claim`), refuses a directory holding another run unless
``force`` (:func:`check_out_dir`), creates it only when the run starts, checkpoints at every
pause, writes each level as it finishes, and writes the finished run with :func:`write_run`;
after a failed start it removes what it made. The file names and the results as plain data are
:mod:`morphq.experiment.store.layout`; reading a run back is :mod:`morphq.experiment.store.read`.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import re
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import tomli_w

from morphq._output import atomic_write, check_out_path, directory_records, write_text
from morphq._version import __version__
from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import config_to_dict
from morphq.experiment.store.checkpoint import (
    CHECKPOINT_NAME,
    LEGACY_CHECKPOINT_NAME,
    save_checkpoint,
)
from morphq.experiment.store.layout import (
    CONFIG_NAME,
    HISTORY_COLUMNS,
    HISTORY_NAME,
    LEVEL_FILE,
    SUMMARY_NAME,
    TEMP_FILE,
    format_cell,
    history_rows,
    level_name,
    result_fields,
    summary_dict,
)
from morphq.experiment.store.lock import LOCK_NAME, RunLock, claim

if TYPE_CHECKING:  # pragma: no cover
    from morphq.learn.records import ExperimentResult, LevelResult, RunState

__all__ = [
    "STAGING_NAME",
    "RunWriter",
    "check_out_dir",
    "default_run_dir",
    "interrupted_write",
    "run_files",
    "write_config",
    "write_history",
    "write_level",
    "write_run",
    "write_summary",
]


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


def write_summary(
    run_dir: str | Path, result: ExperimentResult, extra: Mapping[str, Any] | None = None
) -> Path:
    """Write ``run_dir/summary.json`` (see :func:`summary_dict`, plus the fields ``extra``)."""
    path = Path(run_dir) / SUMMARY_NAME
    doc = summary_dict(result)
    doc.update(extra or {})
    text = json.dumps(doc, indent=2, allow_nan=False) + "\n"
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
        writer.writerow([format_cell(row[c]) for c in HISTORY_COLUMNS])
    write_text(path, buffer.getvalue())
    return path


def write_level(run_dir: str | Path, result: LevelResult) -> Path:
    """Write level ``result.level``'s arrays to ``run_dir/level_<j>.npz`` (uncompressed)."""
    path = Path(run_dir) / level_name(int(result.level))
    arrays: dict[str, Any] = {
        "nodes": np.ascontiguousarray(result.nodes, dtype=np.float64),
        "values": np.ascontiguousarray(result.values, dtype=np.float64),
        "neighbors": np.ascontiguousarray(result.neighbors, dtype=np.int64),
        "q": np.ascontiguousarray(result.q, dtype=np.float64),
        "goal": np.ascontiguousarray(result.goal, dtype=bool),
        "region": np.ascontiguousarray(result.region, dtype=np.float64),
    }
    for name, value in result_fields(result).items():  # further arrays of the result, e.g. noted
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
    run_dir: str | Path,
    result: ExperimentResult,
    *,
    remove_checkpoint: bool = True,
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Path]:
    """Write a finished run: config, every level, history, then summary.json last.

    The files are written into ``run_dir/.writing`` first and then renamed into place, summary.json
    last, so a process killed while writing leaves at most a hidden staging folder, not a run
    directory with some of the run's files. The checkpoint, if any, is removed after
    summary.json is in place (``remove_checkpoint``). ``extra`` fields are added to
    summary.json (a goal's ``distinct_nodes``). Returns the written paths by kind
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
    staged["summary"] = write_summary(stage, result, extra)
    # stale level files of an earlier, longer attempt would be misread as part of this run
    written = {int(level.level) for level in result.levels}
    for stale in run.iterdir():
        m = LEVEL_FILE.match(stale.name)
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
        if p.is_file() and (p.name in names or LEVEL_FILE.match(p.name) is not None)
    )


def interrupted_write(run_dir: str | Path) -> bool:
    """Whether ``run_dir`` holds only the leftovers of a :func:`write_run` that was cut short.

    :func:`write_run` writes summary.json last, so run files with neither summary.json nor a
    checkpoint are neither a finished run nor a resumable one: nothing in them can be read back
    (:func:`morphq.experiment.store.read.read_run` refuses them), and writing the run again loses
    nothing.
    """
    names = {p.name for p in run_files(run_dir)}
    return bool(names) and not names & {SUMMARY_NAME, CHECKPOINT_NAME, LEGACY_CHECKPOINT_NAME}


def check_out_dir(path: str | Path, *, force: bool = False) -> None:
    """Refuse to write a run into ``path`` if that would overwrite something.

    Raises
    ------
    ValueError
        If ``path`` is a file, a directory holding a study or a goal set (with or without
        ``force``), or a directory that is not empty and ``force`` is false.
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"output directory {str(p)!r} exists and is not a directory")
    # another command's directory, which --force (a previous run's files) would not clear:
    # the run beside it would be read as that study or goal set (morphq plot, report, control)
    held = directory_records(p) if p.is_dir() else []
    for record, what in (("study.json", "a study"), ("goal_set.json", "a goal set")):
        if record in held:
            raise ValueError(
                f"output directory {str(p)!r} holds {what} ({record}), not a run; a run is "
                "not written into it, with or without --force: choose another --out"
            )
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


# --------------------------------------------------------------------------------------------
# the writer of one run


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
        self.lock: RunLock | None = None
        check_out_path(self.path, "--resume" if resume else "--out")
        if not resume:
            check_out_dir(self.path, force=force)

    def claim(self) -> None:
        """Create the directory and lock it for this process (a second run exits at once).

        Raises
        ------
        ValueError
            If another process holds the directory (:class:`morphq.runlock.DirectoryBusyError`),
            or, once it is held, it turns out to hold a run after all (a race lost before the
            lock: refused like a non-empty ``--out``).
        """
        if self.lock is not None:
            return
        self.lock = claim(self.path, "--resume" if self.resume else "--out")
        self.created = self.lock.created
        if not self.resume:
            try:
                check_out_dir(self.path, force=self.force)
            except BaseException:
                self.discard()
                raise

    def release(self) -> None:
        """Drop the directory's lock (the process's end drops it too)."""
        if self.lock is not None:
            self.lock.release()
            self.lock = None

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
            if TEMP_FILE.match(torn.name):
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
        paths = write_run(self.path, result)
        self.release()
        return paths

    def discard(self) -> None:
        """Remove what this writer created, if it created the directory (after a failed start)."""
        if not self.created or (self.path / SUMMARY_NAME).is_file():
            self.release()  # never remove a complete run
            return
        for p in run_files(self.path):
            p.unlink()
        self.release()
        with contextlib.suppress(OSError):
            self.path.rmdir()
        self.created = False
        self.opened = False
