"""The checks of a checkpoint read back: every field, dtype, shape, index and range.

Used by :func:`morphq.experiment.checkpoint.decode_checkpoint` (the format is described
there): a typed reader of the decoded JSON (:class:`_Reader`) that names the file and the field
in every refusal, the ``.npy`` headers checked before any array is read, then the values
(finite, inside the domain and the level's region, neighbour and policy indices in range), the
level and episode counts against the configuration, and the generator state.
:mod:`morphq.experiment.checkpoint_build` turns what passed into the learning core's
:class:`~morphq.learn.records.RunState`.
"""

from __future__ import annotations

import io
import math
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from morphq.airfoil.config import ExperimentConfig
from morphq.learn.records import PauseRecord
from morphq.learn.stopping import SuccessEstimate

__all__ = ["Checkpoint", "CheckpointError"]

#: Arrays of the level in progress: name -> (dtype, shape in terms of n nodes, N dims).
_CURRENT: dict[str, str] = {
    "region": "f8",
    "nodes": "f8",
    "values": "f8",
    "neighbors": "i8",
    "q": "f8",
    "noted": "b1",
    "policy": "i8",
}
#: Arrays of a finished level.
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
        from morphq.grid.points import lattice_counts

        lower, upper = config.problem.lower, config.problem.upper
        return int(np.prod(lattice_counts(n, lower, upper)))
    return n


def _member_headers(rd: _Reader, zf: zipfile.ZipFile) -> dict[str, tuple[str, tuple[int, ...]]]:
    """dtype and shape of every ``.npy`` member, read from the headers only."""
    out: dict[str, tuple[str, tuple[int, ...]]] = {}
    for info in zf.infolist():
        name = info.filename
        if not name.endswith(".npy") or info.is_dir():
            raise rd.fail(f"unexpected member {name!r} in the archive")
        key = name[: -len(".npy")]
        if key in out:
            raise rd.fail(f"member {name!r} appears twice")
        if info.compress_type != zipfile.ZIP_STORED:
            raise rd.fail(f"member {name!r} is compressed (morphq writes uncompressed archives)")
        try:
            with zf.open(info) as f:
                version = np.lib.format.read_magic(f)
                if version == (1, 0):
                    shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
                elif version == (2, 0):
                    shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
                else:
                    raise ValueError(f"npy format version {version}")
        except (ValueError, OSError, EOFError, zipfile.BadZipFile, SyntaxError) as exc:
            raise rd.fail(f"member {name!r} has no valid array header ({exc})") from None
        if fortran or dtype.hasobject or dtype.kind not in "biuf":
            raise rd.fail(f"member {name!r} is not a plain numeric array (dtype {dtype.str})")
        if dtype.byteorder == ">":
            raise rd.fail(f"member {name!r} is big-endian")
        out[key] = (dtype.str.lstrip("<|="), tuple(int(s) for s in shape))
    return out


def _read_array(rd: _Reader, zf: zipfile.ZipFile, key: str) -> NDArray[Any]:
    try:
        with zf.open(key + ".npy") as f:
            data = f.read()
        arr = np.load(io.BytesIO(data), allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
        raise rd.fail(f"member {key!r} cannot be read ({exc})") from None
    return np.ascontiguousarray(arr)


def _dtype_str(kind: str) -> str:
    return np.dtype(kind).str.lstrip("<|=")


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


def _expected_members(
    config: ExperimentConfig, level: int
) -> dict[str, tuple[str, tuple[int, ...]]]:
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
            expected[f"{prefix}.{name}"] = (_dtype_str(kind), shapes[name])
    return expected


def _check_members(
    rd: _Reader,
    expected: dict[str, tuple[str, tuple[int, ...]]],
    headers: dict[str, tuple[str, tuple[int, ...]]],
    level: int,
    levels: int,
) -> None:
    """Refuse missing or extra members, and members of another dtype or shape (headers only)."""
    missing = sorted(set(expected) - set(headers))
    extra = sorted(set(headers) - set(expected))
    if missing or extra:
        what = []
        if missing:
            what.append("lacks " + ", ".join(missing[:4]) + (" ..." if len(missing) > 4 else ""))
        if extra:
            what.append("has unexpected " + ", ".join(extra[:4]))
        raise rd.fail(f"for level {level} of {levels} it " + " and ".join(what))
    for key, (dtype, shape) in expected.items():
        got = headers[key]
        if got != (dtype, shape):
            raise rd.fail(
                f"array {key} has dtype {got[0]} and shape {got[1]}, expected {dtype} and "
                f"{shape} for this configuration"
            )
