"""The run directory's writer: one learning run's files, written as the run goes.

:class:`RunWriter` claims the directory for its process (:func:`morphq.experiment.runlock.claim`),
creates it only when the run starts, checkpoints at every pause and writes the finished run
with :func:`morphq.experiment.rundir.write_run`; after a failed start it removes what it made.
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.rundir import (
    SUMMARY_NAME,
    check_out_dir,
    run_files,
    save_checkpoint,
    write_config,
    write_history,
    write_level,
    write_run,
)
from morphq.experiment.runlock import RunLock, check_out_path, claim
from morphq.experiment.runsummary import _TEMP_FILE

if TYPE_CHECKING:  # pragma: no cover
    from morphq.learn.records import ExperimentResult, LevelResult, RunState

__all__ = ["RunWriter"]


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
