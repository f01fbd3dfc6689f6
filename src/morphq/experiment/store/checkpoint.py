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
>>> from morphq.experiment.store.checkpoint import CheckpointError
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
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
from numpy.typing import NDArray

from morphq._output import atomic_write
from morphq._version import __version__
from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import config_from_dict, config_to_dict
from morphq.experiment.store.npz import (
    ArchiveError,
    Header,
    check_members,
    dtype_code,
    member_headers,
    read_member,
)
from morphq.learn.records import LevelResult, PauseRecord, RunState
from morphq.learn.stopping import SuccessEstimate

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_NAME",
    "LEGACY_CHECKPOINT_NAME",
    "Checkpoint",
    "CheckpointError",
    "config_diff",
    "decode_checkpoint",
    "encode_checkpoint",
    "load_checkpoint",
    "read_checkpoint",
    "save_checkpoint",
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


#: Arrays of the level in progress: field of RunState -> dtype (the shapes: _expected_members).
#: They are stored and read back under their field names.
_CURRENT: dict[str, str] = {
    "region": "f8",
    "nodes": "f8",
    "values": "f8",
    "neighbors": "i8",
    "q": "f8",
    "noted": "b1",
    "policy": "i8",
}
#: Arrays of a finished level: field of LevelResult -> dtype, stored likewise.
_FINISHED: dict[str, str] = {
    "region": "f8",
    "nodes": "f8",
    "values": "f8",
    "neighbors": "i8",
    "q": "f8",
    "goal": "b1",
    "noted": "b1",
}
_STOP_REASONS = ("converged", "budget", "no_pseudogoals", "all_goal")
_SUCCESS_METHODS = ("monte_carlo", "exact", "none")
_RECORD_FIELDS = ("level", "episode", "policy_change", "success", "success_low", "success_high",
                  "q_updates")  # fmt: skip


class CheckpointError(ValueError):
    """A checkpoint that cannot be resumed; the message is one line naming the file."""


@dataclass(frozen=True)
class Checkpoint:
    """A checkpoint read back: the core's RunState and what the run layer stored around it."""

    state: Any  # the learning core's snapshot at the pause (morphq.learn.records.RunState)
    config: ExperimentConfig  # the run's configuration
    seed: int  # the run's seed
    version: str  # morphq version that wrote it
    records: tuple[Any, ...] = ()  # every pause so far (PauseRecord objects)
    level_episodes: dict[int, int] = field(default_factory=dict)  # finished level -> episodes
    extra: dict[str, Any] = field(default_factory=dict)  # reserved (always empty in format 2)


class _Reader:
    """Typed access to the decoded JSON, raising CheckpointError naming the file and field."""

    def __init__(self, path: str) -> None:
        self.path = path

    def fail(self, problem: str) -> CheckpointError:
        return CheckpointError(f"checkpoint {self.path!r}: {problem}; start the run again")

    def get(self, d: Any, key: str, where: str) -> Any:
        if not isinstance(d, dict):
            raise self.fail(f"{where} is not a JSON object")
        if key not in d:
            raise self.fail(f"{where} lacks the field {key!r}")
        return d[key]

    def integer(self, d: Any, key: str, where: str, low: int = 0, high: int | None = None) -> int:
        v = self.get(d, key, where)
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail(f"{where}.{key} must be an integer, got {type(v).__name__}")
        if v < low or (high is not None and v > high):
            allowed = f">= {low}" if high is None else f"in [{low}, {high}]"
            raise self.fail(f"{where}.{key} = {v} is out of range (allowed: {allowed})")
        return v

    def opt_int(self, d: Any, key: str, where: str, low: int = 0, high: int | None = None) -> Any:
        if self.get(d, key, where) is None:
            return None
        return self.integer(d, key, where, low, high)

    def number(
        self, d: Any, key: str, where: str, low: float = -math.inf, high: float = math.inf
    ) -> float:
        """A float (null is NaN), within [low, high] when it is not NaN."""
        v = self.get(d, key, where)
        if v is None:
            return math.nan
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise self.fail(f"{where}.{key} must be a number or null, got {type(v).__name__}")
        x = float(v)
        if not (low <= x <= high):
            raise self.fail(f"{where}.{key} = {x!r} is out of range [{low}, {high}]")
        return x

    def text(self, d: Any, key: str, where: str, choices: Sequence[str] | None = None) -> str:
        v = self.get(d, key, where)
        if not isinstance(v, str):
            raise self.fail(f"{where}.{key} must be a string, got {type(v).__name__}")
        if choices is not None and v not in choices:
            raise self.fail(f"{where}.{key} = {v!r} is not one of {', '.join(choices)}")
        return v

    def items(self, d: Any, key: str, where: str) -> list[Any]:
        v = self.get(d, key, where)
        if not isinstance(v, list):
            raise self.fail(f"{where}.{key} must be a list, got {type(v).__name__}")
        return v


def _records(rd: _Reader, items: list[Any], where: str, levels: int) -> tuple[Any, ...]:
    out = []
    for i, r in enumerate(items):
        w = f"{where}[{i}]"
        out.append(
            PauseRecord(
                level=rd.integer(r, "level", w, 1, levels),
                episode=rd.integer(r, "episode", w, 0),
                policy_change=rd.number(r, "policy_change", w, 0.0, 1.0),
                success=rd.number(r, "success", w, 0.0, 1.0),
                success_low=rd.number(r, "success_low", w, 0.0, 1.0),
                success_high=rd.number(r, "success_high", w, 0.0, 1.0),
                q_updates=rd.integer(r, "q_updates", w, 0),
            )
        )
    return tuple(out)


def _success(rd: _Reader, d: Any, where: str) -> Any:
    return SuccessEstimate(
        rd.number(d, "success", where, 0.0, 1.0),
        rd.number(d, "low", where, 0.0, 1.0),
        rd.number(d, "high", where, 0.0, 1.0),
        rd.integer(d, "trials", where, 0),
        rd.text(d, "method", where, _SUCCESS_METHODS),
    )


def _expected_nodes(config: ExperimentConfig, level: int) -> int:
    n = int(config.grid.nodes[level - 1])
    if config.grid.method == "lattice":
        from morphq.grid.lattice import lattice_counts

        lower, upper = config.problem.lower, config.problem.upper
        return int(np.prod(lattice_counts(n, lower, upper)))
    return n


def _check_arrays(rd: _Reader, prefix: str, a: dict[str, NDArray[Any]], config: Any) -> None:
    """Values of one level's arrays: finite, inside the domain, indices in range."""
    lower = np.asarray(config.problem.lower, dtype=np.float64)
    upper = np.asarray(config.problem.upper, dtype=np.float64)
    n, n_act = a["q"].shape
    for name in ("region", "nodes", "values", "q"):
        if not np.isfinite(a[name]).all():
            raise rd.fail(f"array {prefix}.{name} holds non-finite values")
    region = a["region"]
    if not (
        (region[0] >= lower).all() and (region[1] <= upper).all() and (region[0] < region[1]).all()
    ):
        raise rd.fail(f"array {prefix}.region is not a box inside the domain")
    nodes = a["nodes"]
    if not ((nodes >= region[0]).all() and (nodes <= region[1]).all()):
        raise rd.fail(f"array {prefix}.nodes has nodes outside the level's region")
    nb = a["neighbors"]
    if nb.size and (nb.min() < -1 or nb.max() >= n):
        raise rd.fail(f"array {prefix}.neighbors has indices outside [-1, {n - 1}]")
    if "policy" in a:
        pol = a["policy"]
        if pol.size and (pol.min() < -1 or pol.max() >= n_act):
            raise rd.fail(f"array {prefix}.policy has moves outside [-1, {n_act - 1}]")


def _check_goal_mask(
    rd: _Reader, prefix: str, a: dict[str, NDArray[Any]], target: float, goal_range: float
) -> None:
    """The pseudogoal mask must be what the values imply: ``|c - g| <= gr`` (METHOD.md, eq. 9).

    The checksum has no key (anyone can re-sign an edited file), so consistency is the
    defence: a mask that contradicts the stored values would make a resumed run learn another
    problem than the one it records.
    """
    expected = np.abs(a["values"] - target) <= goal_range
    if not np.array_equal(np.asarray(a["goal"], dtype=bool), expected):
        bad = int(np.count_nonzero(np.asarray(a["goal"], dtype=bool) != expected))
        raise rd.fail(
            f"array {prefix}.goal contradicts the values: {bad} node(s) marked against "
            f"|value - {target:g}| <= {goal_range:g} (the file was edited)"
        )


def _rng_state(rd: _Reader, st: Any) -> dict[str, Any]:
    rs = rd.get(st, "rng_state", "state")
    gen = np.random.default_rng(0)
    expected_name = type(gen.bit_generator).__name__
    if rd.text(rs, "bit_generator", "state.rng_state") != expected_name:
        raise rd.fail(f"state.rng_state is not a {expected_name} state")
    inner = rd.get(rs, "state", "state.rng_state")
    rd.integer(inner, "state", "state.rng_state.state", 0, 2**128 - 1)
    rd.integer(inner, "inc", "state.rng_state.state", 0, 2**128 - 1)
    rd.integer(rs, "has_uint32", "state.rng_state", 0, 1)
    rd.integer(rs, "uinteger", "state.rng_state", 0, 2**32 - 1)
    if set(rs) != {"bit_generator", "state", "has_uint32", "uinteger"} or set(inner) != {
        "state",
        "inc",
    }:
        raise rd.fail("state.rng_state has unexpected fields")
    try:
        gen.bit_generator.state = rs
    except (ValueError, TypeError) as exc:
        raise rd.fail(f"state.rng_state is not a valid generator state ({exc})") from None
    return dict(rs)


def _expected_members(config: ExperimentConfig, level: int) -> dict[str, Header]:
    """Every array member a checkpoint at level ``level`` holds: name -> (dtype, shape)."""
    n_act = 2 * config.problem.ndim
    dim = config.problem.ndim
    expected: dict[str, tuple[str, tuple[int, ...]]] = {}
    for j in range(1, level + 1):
        n = _expected_nodes(config, j)
        shapes = {
            "region": (2, dim),
            "nodes": (n, dim),
            "values": (n,),
            "neighbors": (n, n_act),
            "q": (n, n_act),
            "noted": (n, n_act),
            "policy": (n,),
            "goal": (n,),
        }
        names = _CURRENT if j == level else _FINISHED
        prefix = "current" if j == level else f"level{j}"
        for name, kind in names.items():
            expected[f"{prefix}.{name}"] = (dtype_code(kind), shapes[name])
    return expected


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
            "level_wall_time_s": _num(state.wall_time_s),  # the level's own, so far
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
    except (zipfile.BadZipFile, ValueError, OSError, EOFError, NotImplementedError) as exc:
        raise rd.fail(f"is not a NumPy archive (truncated or damaged: {exc})") from None
    with zf:
        try:
            headers = member_headers(zf, stored_only=True)
        except ArchiveError as exc:
            raise rd.fail(str(exc)) from None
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
        try:
            check_members(expected, headers)
            arrays = {key: read_member(zf, key) for key in expected}
        except ArchiveError as exc:
            raise rd.fail(f"for level {level} of {levels} {exc}") from None
    body = {k: v for k, v in meta.items() if k != "sha256"}
    if not isinstance(stored_sum, str) or _digest(body, arrays) != stored_sum:
        raise rd.fail("fails its SHA-256 checksum (the file was changed or damaged)")
    return build_checkpoint(rd, meta, config, seed, level, arrays)


def _read_meta(
    rd: _Reader, zf: zipfile.ZipFile, headers: dict[str, Header], path: str
) -> dict[str, Any]:
    """The ``meta.json`` member (removed from ``headers``), refused unless of this format."""
    if _META not in headers:
        raise rd.fail(f"has no {_META} member (not a morphq checkpoint)")
    m_dtype, m_shape = headers.pop(_META)
    if m_dtype != "u1" or len(m_shape) != 1 or m_shape[0] > _MAX_META_BYTES:
        raise rd.fail(f"its {_META} member is not a byte string of at most 256 MiB")
    try:
        raw = read_member(zf, _META).tobytes()
    except ArchiveError as exc:
        raise rd.fail(str(exc)) from None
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


# --------------------------------------------------------------------------------------------
# decoded fields as the learning core's objects


def build_checkpoint(
    rd: _Reader,
    meta: dict[str, Any],
    config: ExperimentConfig,
    seed: int,
    level: int,
    arrays: dict[str, NDArray[Any]],
) -> Checkpoint:
    """The checkpoint of ``meta`` and ``arrays``, at level ``level`` of ``config``'s run."""
    levels = config.multiresolution.levels
    finished = [
        finished_level(rd, f, i + 1, arrays, config, level) for i, f in enumerate(meta["finished"])
    ]
    state = current_state(rd, meta["state"], arrays, config, seed, level, finished)
    records = _records(rd, rd.items(meta, "records", "meta"), "records", levels)
    return Checkpoint(
        state=state,
        config=config,
        seed=seed,
        version=str(meta["version"]),
        records=records,
        level_episodes=_level_episodes(rd, meta, config, level),
    )


def finished_level(
    rd: _Reader,
    f: Any,
    j: int,
    arrays: dict[str, NDArray[Any]],
    config: ExperimentConfig,
    level: int,
) -> LevelResult:
    """Finished level ``j`` (``meta["finished"][j - 1]`` and the ``level<j>.*`` arrays)."""
    levels = config.multiresolution.levels
    w = f"finished[{j - 1}]"
    if rd.integer(f, "level", w, 1, levels) != j:
        raise rd.fail(f"{w}.level is not {j}")
    a: dict[str, Any] = {name: arrays[f"level{j}.{name}"] for name in _FINISHED}
    _check_arrays(rd, f"level{j}", a, config)
    budget = config.level_learning(j).episodes
    history = _records(rd, rd.items(f, "history", w), f"{w}.history", levels)
    if any(r.level != j for r in history):
        raise rd.fail(f"{w}.history holds pauses of another level")
    goal_range = rd.number(f, "goal_range", w, 0.0)
    _check_goal_mask(rd, f"level{j}", a, float(config.goal.target), goal_range)
    if rd.integer(f, "pseudogoals", w, 0, int(a["goal"].size)) != int(a["goal"].sum()):
        raise rd.fail(f"{w}.pseudogoals is not the number of pseudogoals in level{j}.goal")
    reason = rd.text(f, "stop_reason", w, _STOP_REASONS)
    if reason == "no_pseudogoals" and j < level:
        raise rd.fail(f"level {j} stopped with no pseudogoals, yet level {level} is stored")
    return LevelResult(
        level=j,
        **a,  # the arrays of _FINISHED, stored under their field names
        goal_range=goal_range,
        pseudogoals=rd.integer(f, "pseudogoals", w, 0, int(a["goal"].size)),
        episodes=rd.integer(f, "episodes", w, 0, budget),
        first_success_episode=rd.opt_int(f, "first_success_episode", w, 0, budget),
        success=rd.number(f, "success", w, 0.0, 1.0),
        success_low=rd.number(f, "success_low", w, 0.0, 1.0),
        success_high=rd.number(f, "success_high", w, 0.0, 1.0),
        success_method=rd.text(f, "success_method", w, _SUCCESS_METHODS),
        policy_change=rd.number(f, "policy_change", w, 0.0, 1.0),
        stop_reason=reason,
        q_updates=rd.integer(f, "q_updates", w, 0),
        aero_evaluations=rd.integer(f, "aero_evaluations", w, 0),
        wall_time_s=rd.number(f, "wall_time_s", w, 0.0),
        history=history,
    )


def current_state(
    rd: _Reader,
    st: Any,
    arrays: dict[str, NDArray[Any]],
    config: ExperimentConfig,
    seed: int,
    level: int,
    finished: list[LevelResult],
) -> RunState:
    """The level in progress (``meta["state"]`` and the ``current.*`` arrays) as a RunState."""
    levels = config.multiresolution.levels
    cur: dict[str, Any] = {name: arrays[f"current.{name}"] for name in _CURRENT}
    _check_arrays(rd, "current", cur, config)
    budget = config.level_learning(level).episodes
    history = _records(rd, rd.items(st, "history", "state"), "state.history", levels)
    if any(r.level != level for r in history):
        raise rd.fail("state.history holds pauses of another level")
    episodes = rd.integer(st, "episodes", "state", 1, budget)
    if any(r.episode > episodes for r in history):
        raise rd.fail("state.history has a pause after the stored episode count")
    stop: str | None = None
    if rd.get(st, "stop_reason", "state") is not None:
        stop = rd.text(st, "stop_reason", "state", _STOP_REASONS)
    return RunState(
        config=config,
        seed=seed,
        level=level,
        finished=tuple(finished),
        **cur,  # the arrays of _CURRENT, stored under their field names
        episodes=episodes,
        q_updates=rd.integer(st, "q_updates", "state", 0),
        history=history,
        first_success_episode=rd.opt_int(st, "first_success_episode", "state", 0, budget),
        last_success=_success(rd, rd.get(st, "last_success", "state"), "state.last_success"),
        stop_reason=stop,
        aero_evaluations=rd.integer(st, "aero_evaluations", "state", 0),
        wall_time_s=rd.number(st, "level_wall_time_s", "state", 0.0),
        elapsed_s=rd.number(st, "elapsed_s", "state", 0.0),
        rng_state=_rng_state(rd, st),
        version=rd.text(st, "version", "state"),
    )


def _level_episodes(
    rd: _Reader, meta: dict[str, Any], config: ExperimentConfig, level: int
) -> dict[int, int]:
    """``meta["level_episodes"]``: the episodes of each finished level, keys 1 .. level - 1."""
    le = rd.get(meta, "level_episodes", "meta")
    if not isinstance(le, dict):
        raise rd.fail("level_episodes is not a JSON object")
    level_episodes: dict[int, int] = {}
    for k in le:
        if not (isinstance(k, str) and k.isdigit() and 1 <= int(k) < level):
            raise rd.fail(f"level_episodes has the key {k!r} (allowed: finished levels)")
        level_episodes[int(k)] = rd.integer(
            le, k, "level_episodes", 0, config.level_learning(int(k)).episodes
        )
    return level_episodes


# --------------------------------------------------------------------------------------------
# a run directory's checkpoint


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


def config_diff(
    a: dict[str, Any], b: dict[str, Any], prefix: str = "", recorded_in: str = "the checkpoint"
) -> list[str]:
    """The keys where the configuration dicts ``a`` (requested) and ``b`` (recorded in
    ``recorded_in``) differ.

    One line per differing leaf, dotted (``"learning.discount = 0.9 in the checkpoint, 0.8
    requested"``), sorted by key.
    """
    keys = sorted(set(a) | set(b))
    out: list[str] = []
    for key in keys:
        name = f"{prefix}{key}"
        va, vb = a.get(key), b.get(key)
        if isinstance(va, dict) and isinstance(vb, dict):
            out.extend(config_diff(va, vb, f"{name}.", recorded_in))
        elif va != vb:
            out.append(f"{name} = {vb!r} in {recorded_in}, {va!r} requested")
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
