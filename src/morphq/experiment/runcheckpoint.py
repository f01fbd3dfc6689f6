"""A run directory's ``checkpoint.npz``: saved atomically, loaded only for its own run.

:func:`save_checkpoint` writes the learning state at a pause with the morphq version, the
configuration and the seed (the format, plain arrays and JSON with a checksum and no pickle, is
:mod:`morphq.experiment.checkpoint`); :func:`load_checkpoint` reads one back and refuses a
checkpoint of another version, configuration or seed, naming the keys that differ
(:func:`config_diff`). Both are re-exported by :mod:`morphq.experiment.rundir`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.atomic import atomic_write
from morphq.experiment.checkpoint import (
    CHECKPOINT_NAME,
    LEGACY_CHECKPOINT_NAME,
    Checkpoint,
    CheckpointError,
    encode_checkpoint,
    read_checkpoint,
)
from morphq.experiment.config import config_to_dict

if TYPE_CHECKING:  # pragma: no cover
    from morphq.learn.records import RunState

__all__ = ["config_diff", "load_checkpoint", "save_checkpoint"]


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


def config_diff(a: dict[str, Any], b: dict[str, Any], prefix: str = "") -> list[str]:
    """The keys where the configuration dicts ``a`` (requested) and ``b`` (recorded) differ.

    One line per differing leaf, dotted (``"learning.discount = 0.9 in the checkpoint, 0.8
    requested"``), sorted by key.
    """
    keys = sorted(set(a) | set(b))
    out: list[str] = []
    for key in keys:
        name = f"{prefix}{key}"
        va, vb = a.get(key), b.get(key)
        if isinstance(va, dict) and isinstance(vb, dict):
            out.extend(config_diff(va, vb, f"{name}."))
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
        diff = config_diff(config_to_dict(config), config_to_dict(checkpoint.config))
        if diff:
            raise CheckpointError(
                f"checkpoint {str(p)!r} is for a different configuration: " + "; ".join(diff)
            )
    if seed is not None and int(seed) != checkpoint.seed:
        raise CheckpointError(
            f"checkpoint {str(p)!r} is for seed {checkpoint.seed}, not the requested seed {seed}"
        )
    return checkpoint
