"""The checked reader: a complete run directory's files read back, every one checked.

:func:`read_run` reads summary.json, history.csv and every level_<j>.npz, checks each against
the schema and the recorded configuration, and refuses a damaged one with one line naming the
file. Every ``.npy`` header of a level file is checked (dtype and shape, from the run's own
configuration and the node count its summary states) before any array is loaded
(:func:`morphq.experiment.store.npz.read_archive`, never with pickle), and what the summary says
is cross-checked against the files it points to (file names, node and pseudogoal counts).
No learning, no aerodynamics: :func:`morphq.experiment.results.load_result` builds the run's
:class:`~morphq.learn.records.ExperimentResult` from these checked files.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from morphq._output import not_found
from morphq._validate import read_input_text
from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import config_from_dict, config_to_dict
from morphq.experiment.store.checkpoint import CHECKPOINT_NAME
from morphq.experiment.store.layout import HISTORY_NAME, SUMMARY_NAME, level_name
from morphq.experiment.store.npz import ArchiveError, Header, read_archive

__all__ = [
    "MAX_HISTORY_BYTES",
    "MAX_LEVEL_NODES",
    "MAX_SUMMARY_BYTES",
    "RunFiles",
    "level_headers",
    "read_history",
    "read_run",
    "read_summary",
    "reusable_summary",
]


@dataclass(frozen=True)
class RunFiles:
    """The checked files of a run directory, as :func:`read_run` read them (not a result).

    :func:`morphq.experiment.results.load_result` turns them into the one result type,
    :class:`~morphq.learn.records.ExperimentResult`.
    """

    path: Path
    summary: dict[str, Any]  # summary.json as loaded (``levels[j-1]``: level j's entry)
    config: ExperimentConfig  # the resolved configuration
    history: dict[str, NDArray[Any]]  # history.csv: column name -> array (one entry per pause)
    # level_<j>.npz of j = 1, 2, ...: nodes, values, neighbors, q, goal, region, noted and
    # added_round (None when the file has none), checked and in their dtypes
    arrays: tuple[dict[str, Any], ...]


#: Largest summary.json and history.csv read back (a paper run's are a few kB and MB).
MAX_SUMMARY_BYTES = 64 * 1024**2
MAX_HISTORY_BYTES = 512 * 1024**2


def read_summary(path: str | Path) -> Any:
    """A summary.json (of a run, a study or a goal set) as JSON, its size checked first.

    Raises
    ------
    FileNotFoundError
        If it is missing.
    ValueError
        If it is not a regular file, is over :data:`MAX_SUMMARY_BYTES`, or is not UTF-8 JSON.
    """
    text = read_input_text(path, "summary", MAX_SUMMARY_BYTES)
    try:
        return json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise ValueError(f"{str(path)!r} is not valid JSON: {exc}") from None


def read_history(path: str | Path) -> dict[str, NDArray[Any]]:
    """Read history.csv into column arrays (int64 for counts, float64 otherwise; ``nan`` kept)."""
    p = Path(path)
    size = p.stat().st_size
    if size > MAX_HISTORY_BYTES:
        raise ValueError(f"it is {size} bytes; at most {MAX_HISTORY_BYTES} are read")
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


def read_run(path: str | Path) -> RunFiles:
    """Read a complete run directory's files back, every one checked (no learning, no aerodynamics).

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
        raise FileNotFoundError(f"run directory {str(run)!r} {not_found(run)}")
    summary_path = run / SUMMARY_NAME
    if not summary_path.is_file():
        hint = (
            f" (it holds a checkpoint: finish it with `morphq learn --resume {run}`)"
            if (run / CHECKPOINT_NAME).is_file()
            else ""
        )
        raise FileNotFoundError(f"{str(run)!r} holds no finished run: no {SUMMARY_NAME}{hint}")
    summary = read_summary(summary_path)
    if isinstance(summary, dict) and summary.get("kind") == "goal_set":
        raise ValueError(
            f"{str(run)!r} holds a goal set (morphq learn --goals): each goal's run is one of "
            f"its directories goal_000, goal_001, ...; use morphq control or morphq fly on the "
            "set itself"
        )
    bad = _summary_problem(summary)
    if bad:
        raise ValueError(f"{str(summary_path)!r} is not a morphq summary: {bad}")
    try:
        config = config_from_dict(summary["config"])
    except (ValueError, TypeError, KeyError, RecursionError) as exc:
        raise ValueError(f"{str(summary_path)!r} holds an invalid configuration: {exc}") from None
    history_path = run / HISTORY_NAME
    if not history_path.is_file():
        raise FileNotFoundError(f"{str(history_path)!r} not found")
    try:
        history = read_history(history_path)
    except (ValueError, KeyError, TypeError, csv.Error, UnicodeDecodeError) as exc:
        raise ValueError(f"{str(history_path)!r} is not a morphq history: {exc}") from None
    levels = []
    for entry in summary["levels"]:
        j = int(entry["level"])
        npz_path = run / level_name(j)
        if not npz_path.is_file():
            raise FileNotFoundError(f"{str(npz_path)!r} (listed in {SUMMARY_NAME}) not found")
        try:
            level = _read_level(npz_path, j, entry, config)
        except (ValueError, OSError, EOFError, KeyError) as exc:
            reason = " ".join(str(exc).split()) or type(exc).__name__
            raise ValueError(f"{str(npz_path)!r} cannot be read: {reason}") from None
        levels.append(level)
    return RunFiles(path=run, summary=summary, config=config, history=history, arrays=tuple(levels))


def reusable_summary(
    run_dir: str | Path, config: ExperimentConfig, seed: int, *, needs: Iterable[str] = ()
) -> dict[str, Any] | None:
    """The summary of a finished run of exactly ``config`` and ``seed`` in ``run_dir``, or None.

    A study or a goal set reuses such a run instead of learning it again.

    Parameters
    ----------
    run_dir : str or Path
        The run directory.
    config : ExperimentConfig
        The configuration the run must have been learned with (all of it, as summary.json
        records it).
    seed : int
        The seed it must have been learned with.
    needs : iterable of str
        Names of further files the directory must hold (a goal's ``coefficients.npz``).

    Returns
    -------
    dict or None
        The content of ``summary.json``; None if it is missing or unreadable, records another
        configuration or seed, or a file of ``needs`` is missing.
    """
    run = Path(run_dir)
    path = run / SUMMARY_NAME
    if not path.is_file() or not all((run / name).is_file() for name in needs):
        return None
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return None
    if not isinstance(summary, dict):
        return None
    if summary.get("seed") != seed or not _same_config(summary.get("config"), config):
        return None
    return dict(summary)


def _same_config(recorded: Any, config: ExperimentConfig) -> bool:
    """Whether a summary's recorded configuration is ``config``: the same keys and values, or,
    for an older record (schema 1 left keys at their defaults out), the same once read back."""
    want = config_to_dict(config)
    if recorded == want:
        return True
    if not isinstance(recorded, dict):
        return False
    try:
        return bool(config_to_dict(config_from_dict(recorded)) == want)
    except (ValueError, TypeError, KeyError, RecursionError):
        return False


def _summary_problem(summary: Any) -> str:
    """What makes ``summary`` unusable by :func:`read_run` ('' if nothing)."""
    if not isinstance(summary, dict):
        return f"a JSON {type(summary).__name__}, not an object"
    for key, kind in (("config", dict), ("levels", list), ("seed", int)):
        if key not in summary:
            return f"no {key!r} field"
        if not isinstance(summary[key], kind) or isinstance(summary[key], bool):
            return f"{key!r} is not a {kind.__name__}"
    for i, entry in enumerate(summary["levels"]):
        if not isinstance(entry, dict) or not isinstance(entry.get("level"), int):
            return f"levels[{i}] has no integer 'level'"
        if entry["level"] != i + 1:
            return f"levels[{i}] is level {entry['level']}, expected {i + 1}"
    if not summary["levels"]:
        return "no levels"
    return ""


#: Most nodes a level file may hold (a level of the paper has at most a few thousand).
MAX_LEVEL_NODES = 10_000_000


def level_headers(n: int, dim: int) -> tuple[dict[str, Header], dict[str, Header]]:
    """The members a level_<j>.npz of ``n`` nodes in ``dim`` dimensions must and may hold.

    Returns ``(required, optional)``: name -> (dtype code, shape), as
    :func:`morphq.experiment.store.npz.check_members` takes them (``"*"``: any numeric dtype).
    """
    required: dict[str, Header] = {
        "nodes": ("*", (n, dim)),
        "values": ("*", (n,)),
        "neighbors": ("int", (n, 2 * dim)),
        "q": ("*", (n, 2 * dim)),
        "goal": ("*", (n,)),
        "region": ("*", (2, dim)),
    }
    optional: dict[str, Header] = {
        "noted": ("*", (n, 2 * dim)),
        "added_round": ("int", (n,)),
        "level": ("int", ()),
        "goal_range": ("*", ()),
    }
    return required, optional


def _read_level(
    npz_path: Path, j: int, entry: dict[str, Any], config: ExperimentConfig
) -> dict[str, Any]:
    """One level_<j>.npz: every header checked against the configuration and the summary's
    node count before any array is loaded, then the values against the summary."""
    dim = config.problem.ndim
    n = entry.get("nodes")
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_LEVEL_NODES:
        raise ValueError(
            f"{SUMMARY_NAME} gives level {j} {n!r} nodes (allowed: an integer in "
            f"[1, {MAX_LEVEL_NODES}])"
        )
    if entry.get("file", level_name(j)) != level_name(j):
        raise ValueError(f"{SUMMARY_NAME} points level {j} at {entry.get('file')!r}")
    required, optional = level_headers(n, dim)
    try:
        arrays = read_archive(npz_path, required, optional=optional, extra_ok=True)
    except ArchiveError as exc:
        raise ValueError(str(exc)) from None
    nb = arrays["neighbors"]
    if nb.size and (nb.min() < -1 or nb.max() >= n):
        raise ValueError(f"neighbors has indices outside [-1, {n - 1}]")
    for name in ("nodes", "values", "q", "region"):
        if not np.isfinite(arrays[name]).all():
            raise ValueError(f"{name} holds non-finite values")
    if "level" in arrays and int(arrays["level"]) != j:
        raise ValueError(f"it holds level {int(arrays['level'])}, not level {j}")
    goal = np.asarray(arrays["goal"], dtype=bool)
    pseudogoals = entry.get("pseudogoals")
    if isinstance(pseudogoals, int) and int(goal.sum()) != pseudogoals:
        raise ValueError(f"it has {int(goal.sum())} pseudogoals, {SUMMARY_NAME} says {pseudogoals}")
    return {
        "nodes": np.asarray(arrays["nodes"], dtype=np.float64),
        "values": np.asarray(arrays["values"], dtype=np.float64),
        "neighbors": np.asarray(nb, dtype=np.int64),
        "q": np.asarray(arrays["q"], dtype=np.float64),
        "goal": goal,
        "region": np.asarray(arrays["region"], dtype=np.float64),
        "noted": (
            np.asarray(arrays["noted"], dtype=bool) if "noted" in arrays else np.asarray(nb) < 0
        ),
        "added_round": (
            np.asarray(arrays["added_round"], dtype=np.int64) if "added_round" in arrays else None
        ),
    }
