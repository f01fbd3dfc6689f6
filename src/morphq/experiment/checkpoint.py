"""Checkpoints as plain data: one ``checkpoint.npz`` of arrays and JSON, checked before use.

A checkpoint is the learning state at a pause (:class:`morphq.learn.records.RunState`) with what the
run layer keeps around it (every pause record, the episodes of the finished levels). It is read
back from run directories that people share, so nothing in it can run code or reach compiled
code unchecked:

- **no pickle.** The file is an uncompressed NumPy archive read with ``allow_pickle=False``:
  numeric arrays (``current.<name>`` for the level in progress, ``level<j>.<name>`` for each
  finished level) and one ``meta.json`` member, a ``uint8`` array holding UTF-8 JSON with every
  other field (scalars, pause records, the configuration as a dict, the learning generator's
  ``bit_generator.state`` dict). One file, so it is replaced atomically as a whole.
- **a checksum.** ``meta.json`` holds the SHA-256 of the payload (the JSON without the checksum,
  then every array's name, dtype, shape and bytes in name order); a flipped byte is refused.
- **validated.** Before any array is read, each member's ``.npy`` header is checked against the
  dtype and shape the run's own configuration implies (levels, node counts, the 2N moves), and
  after reading, every index (neighbours, policies) and range (levels, episodes, counters) is
  checked, so that a hostile or damaged file cannot crash a numba kernel.
- **one line.** Every refusal is a :class:`CheckpointError` (a ValueError) whose message names
  the file and the problem.

A checkpoint of the first format (``checkpoint.pkl``, a pickle) is refused without being read.

Examples
--------
>>> from morphq.experiment.checkpoint import CheckpointError
>>> issubclass(CheckpointError, ValueError)
True
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from morphq._version import __version__
from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.checkpoint_build import build_checkpoint
from morphq.experiment.checkpoint_checks import (
    _CURRENT,
    _FINISHED,
    Checkpoint,
    CheckpointError,
    _check_members,
    _expected_members,
    _member_headers,
    _read_array,
    _Reader,
)
from morphq.experiment.config import config_from_dict, config_to_dict

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_NAME",
    "LEGACY_CHECKPOINT_NAME",
    "Checkpoint",
    "CheckpointError",
    "decode_checkpoint",
    "encode_checkpoint",
    "read_checkpoint",
]

#: Version of the checkpoint layout (1 was a pickle, ``checkpoint.pkl``; it is refused).
CHECKPOINT_FORMAT = 2
#: File name of a checkpoint in a run directory.
CHECKPOINT_NAME = "checkpoint.npz"
#: File name of the first, pickled format (never unpickled: refused with a message).
LEGACY_CHECKPOINT_NAME = "checkpoint.pkl"

MAGIC = "morphq-checkpoint"
_META = "meta.json"
#: Largest meta.json accepted (the pause records of a very long run fit many times over).
_MAX_META_BYTES = 256 * 1024 * 1024


# --------------------------------------------------------------------------------------------
# encoding


def _num(x: Any) -> Any:
    """A float for JSON: NaN becomes None (null); infinities are kept out of checkpoints."""
    v = float(x)
    if math.isnan(v):
        return None
    if not math.isfinite(v):
        raise ValueError(f"a checkpoint cannot hold the non-finite value {v}")
    return v


def _record_json(r: Any) -> dict[str, Any]:
    def get(key: str) -> Any:
        return r[key] if isinstance(r, Mapping) else getattr(r, key)

    return {
        "level": int(get("level")),
        "episode": int(get("episode")),
        "policy_change": _num(get("policy_change")),
        "success": _num(get("success")),
        "success_low": _num(get("success_low")),
        "success_high": _num(get("success_high")),
        "q_updates": int(get("q_updates")),
    }


def _success_json(s: Any) -> dict[str, Any]:
    return {
        "success": _num(s.success),
        "low": _num(s.low),
        "high": _num(s.high),
        "trials": int(s.trials),
        "method": str(s.method),
    }


def _digest(meta: Mapping[str, Any], arrays: Mapping[str, NDArray[Any]]) -> str:
    """SHA-256 of the payload: canonical JSON of ``meta``, then each array in name order."""
    h = hashlib.sha256()
    h.update(json.dumps(meta, sort_keys=True, separators=(",", ":")).encode("utf-8"))
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"\n{name}|{a.dtype.str}|{a.shape}\n".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def encode_checkpoint(
    handle: IO[bytes],
    state: Any,
    config: ExperimentConfig,
    seed: int,
    *,
    records: Sequence[Any] = (),
    level_episodes: Mapping[int, int] | None = None,
) -> None:
    """Write a checkpoint of ``state`` (a :class:`~morphq.learn.records.RunState`) to ``handle``.

    Parameters
    ----------
    handle : binary file
        Open for writing (the caller makes the write atomic).
    state : RunState
        The learning core's snapshot at a pause.
    config : ExperimentConfig
        The run's resolved configuration (stored as a dict).
    seed : int
        The run's seed.
    records : sequence of PauseRecord or dict
        Every pause so far.
    level_episodes : mapping of int to int
        Episodes used by each finished level.
    """
    arrays: dict[str, NDArray[Any]] = {}
    for name, dtype in _CURRENT.items():
        arrays[f"current.{name}"] = np.ascontiguousarray(getattr(state, name), dtype=dtype)
    finished = []
    for lev in state.finished:
        j = int(lev.level)
        for name, dtype in _FINISHED.items():
            arrays[f"level{j}.{name}"] = np.ascontiguousarray(getattr(lev, name), dtype=dtype)
        finished.append(
            {
                "level": j,
                "goal_range": _num(lev.goal_range),
                "pseudogoals": int(lev.pseudogoals),
                "episodes": int(lev.episodes),
                "first_success_episode": (
                    None if lev.first_success_episode is None else int(lev.first_success_episode)
                ),
                "success": _num(lev.success),
                "success_low": _num(lev.success_low),
                "success_high": _num(lev.success_high),
                "success_method": str(lev.success_method),
                "policy_change": _num(lev.policy_change),
                "stop_reason": str(lev.stop_reason),
                "q_updates": int(lev.q_updates),
                "aero_evaluations": int(lev.aero_evaluations),
                "wall_time_s": _num(lev.wall_time_s),
                "history": [_record_json(r) for r in lev.history],
            }
        )
    rng_state = json.loads(json.dumps(state.rng_state))  # plain dict of ints and strings
    meta: dict[str, Any] = {
        "magic": MAGIC,
        "format": CHECKPOINT_FORMAT,
        "version": __version__,
        "config": config_to_dict(config),
        "seed": int(seed),
        "records": [_record_json(r) for r in records],
        "level_episodes": {str(int(k)): int(v) for k, v in (level_episodes or {}).items()},
        "state": {
            "level": int(state.level),
            "episodes": int(state.episodes),
            "q_updates": int(state.q_updates),
            "history": [_record_json(r) for r in state.history],
            "first_success_episode": (
                None if state.first_success_episode is None else int(state.first_success_episode)
            ),
            "last_success": _success_json(state.last_success),
            "stop_reason": None if state.stop_reason is None else str(state.stop_reason),
            "aero_evaluations": int(state.aero_evaluations),
            "level_wall_time_s": _num(state.level_wall_time_s),
            "elapsed_s": _num(state.elapsed_s),
            "rng_state": rng_state,
            "version": str(state.version),
        },
        "finished": finished,
    }
    meta["sha256"] = _digest(meta, arrays)
    members = dict(arrays)
    members[_META] = np.frombuffer(json.dumps(meta).encode("utf-8"), dtype=np.uint8)
    np.savez(handle, **members)  # type: ignore[arg-type]


def decode_checkpoint(data: bytes, path: str = "checkpoint.npz") -> Checkpoint:
    """Decode and check the bytes of a checkpoint; ``path`` names it in the error messages.

    Raises
    ------
    CheckpointError
        If the bytes are not a morphq checkpoint of this format and version, fail the checksum,
        or hold anything inconsistent with the configuration they record (missing or extra
        members, another dtype or shape, an index out of range, a level or episode count out
        of range, a malformed generator state).
    """
    rd = _Reader(path)
    if data[:2] == b"\x80\x04" or data[:2] == b"\x80\x05" or data[:1] == b"\x80":
        raise rd.fail(
            "is a pickle (the old checkpoint format, or not a morphq file); it was not loaded, "
            "since unpickling can run code"
        )
    try:
        zf = zipfile.ZipFile(io.BytesIO(data))
    except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
        raise rd.fail(f"is not a NumPy archive (truncated or damaged: {exc})") from None
    with zf:
        headers = _member_headers(rd, zf)
        meta = _read_meta(rd, zf, headers, path)
        stored_sum = meta.get("sha256")
        try:
            config = config_from_dict(rd.get(meta, "config", "meta"))
        except CheckpointError:
            raise
        except (ValueError, TypeError, KeyError, RecursionError) as exc:
            raise rd.fail(f"its configuration is invalid ({exc})") from None
        seed = rd.integer(meta, "seed", "meta", 0)
        levels = config.multiresolution.levels
        st = rd.get(meta, "state", "meta")
        level = rd.integer(st, "level", "state", 1, levels)
        finished_meta = rd.items(meta, "finished", "meta")
        if len(finished_meta) != level - 1:
            raise rd.fail(
                f"the run is at level {level} but {len(finished_meta)} finished level(s) are "
                f"stored (expected {level - 1})"
            )
        # every member's dtype and shape, from the headers, before any array is read
        expected = _expected_members(config, level)
        _check_members(rd, expected, headers, level, levels)
        arrays = {key: _read_array(rd, zf, key) for key in expected}
    body = {k: v for k, v in meta.items() if k != "sha256"}
    if not isinstance(stored_sum, str) or _digest(body, arrays) != stored_sum:
        raise rd.fail("fails its SHA-256 checksum (the file was changed or damaged)")
    return build_checkpoint(rd, meta, config, seed, level, arrays)


def _read_meta(
    rd: _Reader, zf: zipfile.ZipFile, headers: dict[str, tuple[str, tuple[int, ...]]], path: str
) -> dict[str, Any]:
    """The ``meta.json`` member (removed from ``headers``), refused unless of this format."""
    if _META not in headers:
        raise rd.fail(f"has no {_META} member (not a morphq checkpoint)")
    m_dtype, m_shape = headers.pop(_META)
    if m_dtype != "u1" or len(m_shape) != 1 or m_shape[0] > _MAX_META_BYTES:
        raise rd.fail(f"its {_META} member is not a byte string of at most 256 MiB")
    raw = _read_array(rd, zf, _META).tobytes()
    try:
        meta = json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise rd.fail(f"its {_META} is not valid JSON ({type(exc).__name__})") from None
    if not isinstance(meta, dict) or meta.get("magic") != MAGIC:
        raise rd.fail("is not a morphq checkpoint (no magic string)")
    fmt, version = meta.get("format"), meta.get("version")
    if fmt != CHECKPOINT_FORMAT or version != __version__:
        raise CheckpointError(
            f"checkpoint {path!r} was written by morphq {version} (checkpoint format "
            f"{fmt}); this is morphq {__version__} (format {CHECKPOINT_FORMAT}), which "
            "cannot resume it reproducibly: resume with that version, or start a new run"
        )
    return meta


def read_checkpoint(path: str | Path, max_bytes: int = 4 * 1024**3) -> Checkpoint:
    """Read and check the checkpoint file at ``path`` (see :func:`decode_checkpoint`).

    Raises
    ------
    FileNotFoundError
        If there is no file.
    CheckpointError
        If it is not a valid checkpoint (named in the message), larger than ``max_bytes``,
        or the old pickled format (which is never unpickled).
    """
    p = Path(path)
    if p.name == LEGACY_CHECKPOINT_NAME:
        raise CheckpointError(
            f"checkpoint {str(p)!r} is in the old pickle format of morphq 0.x, which this "
            "version refuses to load (unpickling a shared file can run code); start the run "
            "again, or finish it with the morphq version that wrote it"
        )
    if not p.is_file():
        raise FileNotFoundError(f"no checkpoint at {str(p)!r}: nothing to resume")
    size = p.stat().st_size
    if size > max_bytes:
        raise CheckpointError(f"checkpoint {str(p)!r} is {size} bytes, over the {max_bytes} limit")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise CheckpointError(f"checkpoint {str(p)!r} cannot be read: {exc.strerror}") from None
    return decode_checkpoint(data, str(p))
