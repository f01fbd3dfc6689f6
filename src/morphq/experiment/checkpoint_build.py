"""A checked checkpoint's fields as the learning core's objects: LevelResult, RunState, Checkpoint.

:func:`build_checkpoint` is the last step of :func:`morphq.experiment.checkpoint.decode_checkpoint`:
the arrays have passed their header checks and the checksum; here every JSON field is read
through the typed reader of :mod:`morphq.experiment.checkpoint_checks` (which names the file and
the field in every refusal), the arrays' values are checked against the configuration, and the
finished levels (:func:`finished_level`), the level in progress (:func:`current_state`) and the
per-level episode counts are assembled.
"""

from __future__ import annotations

from typing import Any

from numpy.typing import NDArray

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.checkpoint_checks import (
    _CURRENT,
    _FINISHED,
    _STOP_REASONS,
    _SUCCESS_METHODS,
    Checkpoint,
    _check_arrays,
    _Reader,
    _records,
    _rng_state,
    _success,
)
from morphq.learn.records import LevelResult, RunState

__all__ = ["build_checkpoint", "current_state", "finished_level"]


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
    a = {name: arrays[f"level{j}.{name}"] for name in _FINISHED}
    _check_arrays(rd, f"level{j}", a, config)
    budget = config.level_learning(j).episodes
    history = _records(rd, rd.items(f, "history", w), f"{w}.history", levels)
    if any(r.level != j for r in history):
        raise rd.fail(f"{w}.history holds pauses of another level")
    reason = rd.text(f, "stop_reason", w, _STOP_REASONS)
    if reason == "no_pseudogoals" and j < level:
        raise rd.fail(f"level {j} stopped with no pseudogoals, yet level {level} is stored")
    return LevelResult(
        level=j,
        region=a["region"],
        nodes=a["nodes"],
        values=a["values"],
        neighbors=a["neighbors"],
        q=a["q"],
        goal=a["goal"],
        goal_range=rd.number(f, "goal_range", w, 0.0),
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
        noted=a["noted"],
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
    cur = {name: arrays[f"current.{name}"] for name in _CURRENT}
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
        region=cur["region"],
        nodes=cur["nodes"],
        values=cur["values"],
        neighbors=cur["neighbors"],
        q=cur["q"],
        noted=cur["noted"],
        policy=cur["policy"],
        episodes=episodes,
        q_updates=rd.integer(st, "q_updates", "state", 0),
        history=history,
        first_success_episode=rd.opt_int(st, "first_success_episode", "state", 0, budget),
        last_success=_success(rd, rd.get(st, "last_success", "state"), "state.last_success"),
        stop_reason=stop,
        aero_evaluations=rd.integer(st, "aero_evaluations", "state", 0),
        level_wall_time_s=rd.number(st, "level_wall_time_s", "state", 0.0),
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
