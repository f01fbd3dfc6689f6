"""A goal set's directory in the run store: claimed, recorded, summarised, read back checked.

Used by :func:`morphq.experiment.goalset.learn_goals` (docs/results.md, "Goal sets"):

- :func:`open_goal_set` claims the directory for this process (one set at a time), records the
  set's configuration and seed (``goal_set.json``, beside ``config.toml``) and refuses a
  directory holding another set, or anything else, unless ``force``, which removes what the
  other left (every ``goal_<k>`` directory, its summary and record);
- :func:`goal_entry`, :func:`set_summary`, :func:`add_totals` and :func:`write_summary` make the
  set's ``summary.json`` (one entry per goal, the set's totals);
- :func:`read_goal_set` reads the summary back for ``control``, ``fly`` and ``export``, and
  cross-checks every entry against the directory it points to (the entry of goal k must name
  ``goal_<k>``, whose own run is of that goal's requirement and the set's configuration and
  seed), so that an edited summary cannot make a controller use another goal's tables.
"""

from __future__ import annotations

import json
import re
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import config_to_dict
from morphq.experiment.goalset_targets import (
    CONDITIONS_KIND,
    GOAL_SET_KIND,
    goal_dir_name,
    reachable_ranges,
)
from morphq.experiment.store.lock import RunLock

__all__ = [
    "MAX_GOALS",
    "RECORD_NAME",
    "add_totals",
    "conditions_record",
    "discard_unstarted",
    "distinct_from_summary",
    "goal_entry",
    "on_demand_goals",
    "open_goal_set",
    "open_recorded",
    "read_goal_set",
    "record",
    "recorded_refinement",
    "refuse_skipped",
    "set_summary",
    "unfinished",
    "write_summary",
]

#: The record of the set a directory holds, written before any goal is learned.
RECORD_NAME = "goal_set.json"
#: Most goals in one set (a range of 0.01 steps over cl in [-2, 3] has 501).
MAX_GOALS = 10_000


def goal_entry(
    index: int, req: dict[str, float], summary: dict[str, Any], evals: int, distinct: int
) -> dict[str, Any]:
    """The set summary's entry of goal ``index`` from its run's summary."""
    return {
        "index": index,
        "requirement": req,
        "dir": goal_dir_name(index),
        "levels": [
            {
                k: lv.get(k)
                for k in (
                    "level", "nodes", "goal_range", "pseudogoals", "episodes", "success",
                    "policy_change", "stop_reason",
                )
            }
            for lv in summary["levels"]
        ],
        "end_to_end_success": summary.get("end_to_end_success"),
        "end_to_end_last_level": summary.get("end_to_end_last_level"),
        "total_episodes": summary.get("total_episodes"),
        "aero_evaluations": evals,
        "distinct_nodes": distinct,
        "wall_time_s": summary.get("wall_time_s"),
    }  # fmt: skip


def add_totals(
    summary: dict[str, Any],
    config: ExperimentConfig,
    goals: list[dict[str, Any]],
    level1_evals: int,
    n_workers: int,
    t0: float,
) -> None:
    """The evaluation totals, workers, time, version, config and files of the set's summary."""
    summary["aero_evaluations"] = level1_evals + sum(int(g["aero_evaluations"]) for g in goals)
    summary["level1_evaluations"] = level1_evals
    summary["separate_runs_aero_evaluations"] = sum(int(g["distinct_nodes"]) for g in goals)
    summary["region_placement_aero_evaluations"] = len(goals) * sum(config.grid.nodes)
    summary["jobs"] = n_workers
    summary["wall_time_s"] = time.perf_counter() - t0
    summary["version"] = _version()
    summary["config"] = config_to_dict(config)
    summary["files"] = {"config": "config.toml", "goals": [g["dir"] for g in goals]}


def _version() -> str:
    from morphq._version import __version__

    return __version__


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    """Write a summary (NaN as null) atomically."""
    from morphq._output import atomic_write
    from morphq.experiment.store.layout import json_safe

    with atomic_write(path) as handle:
        handle.write((json.dumps(json_safe(summary), indent=2) + "\n").encode("utf-8"))


def set_summary(
    config: ExperimentConfig,
    seed: int,
    requirements: Sequence[dict[str, float]],
    goals: list[dict[str, Any]],
    level1: dict[str, Any],
    skipped: list[dict[str, float]],
) -> dict[str, Any]:
    """The goal set's summary.json up to its evaluation totals (filled in by :func:`learn_goals`)."""
    e2e = [g["end_to_end_success"] for g in goals if g["end_to_end_success"] is not None]
    names = list(requirements[0])
    return {
        "schema_version": 1,
        "kind": GOAL_SET_KIND,
        "name": config.name,
        "seed": int(seed),
        "state": list(config.problem.state),
        "requirement": names,
        "goals": goals,
        "n_goals": len(goals),
        "learned_range": {
            k: [min(r[k] for r in requirements), max(r[k] for r in requirements)] for k in names
        },
        "reachable": reachable_ranges(level1),
        "skipped": skipped,
        "final_goal_range": config.goal_ranges()[-1],
        "end_to_end_min": min(e2e) if e2e else None,
        "end_to_end_mean": float(np.mean(e2e)) if e2e else None,
        "goals_with_full_success": sum(1 for v in e2e if v >= 1.0),
    }


def distinct_from_summary(summary: dict[str, Any]) -> int:
    """Distinct nodes of one goal's run, from its summary (recorded, or the sum of its levels)."""
    value = summary.get("distinct_nodes")
    if isinstance(value, int):
        return value
    return int(sum(int(lv.get("nodes", 0)) for lv in summary.get("levels", [])))


def record(config: ExperimentConfig, seed: int) -> dict[str, Any]:
    """A goal set's record (``goal_set.json``): its kind, seed and configuration."""
    return {"kind": GOAL_SET_KIND, "seed": int(seed), "config": config_to_dict(config)}


def conditions_record(
    config: ExperimentConfig, seed: int, incidences: Sequence[float]
) -> dict[str, Any]:
    """The record of goal sets at several incidences (``--alpha``): the set's configuration,
    seed and incidences (degrees)."""
    return {
        "kind": CONDITIONS_KIND,
        "seed": int(seed),
        "incidences": [float(a) for a in incidences],
        "config": config_to_dict(config),
    }


#: What each kind of recorded directory is called in a refusal.
_KIND_NAMES = {GOAL_SET_KIND: "goal set", CONDITIONS_KIND: "run of goal sets at incidences"}


def _recorded(run_dir: Path) -> dict[str, Any] | None:
    """The set recorded in ``run_dir`` (its record, or a finished set's summary), else None."""
    for name in (RECORD_NAME, "summary.json"):
        path = run_dir / name
        if path.is_file():
            try:
                doc = json.loads(path.read_text(encoding="utf-8"))
            except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError):
                continue
            if isinstance(doc, dict) and doc.get("kind") in _KIND_NAMES:
                keys = ("kind", "seed", "config", "incidences")
                out = {k: doc.get(k) for k in keys if k in doc or k != "incidences"}
                out["config"] = _current_form(out["config"])
                return out
    return None


def unfinished(run_dir: str | Path) -> str | None:
    """Why ``run_dir`` holds no finished goal set (or run of goal sets at incidences), and how
    to finish it; None if it holds no record of one (:func:`open_recorded`).

    An interrupted ``morphq learn --goals ... [--alpha ...] --out DIR`` leaves its record
    (``goal_set.json``) and ``config.toml`` but no summary.json; the same command resumes it,
    and so does ``morphq learn --config DIR/config.toml`` with the recorded seed (and
    incidences), which this names with what is finished.
    """
    run = Path(run_dir)
    if (run / "summary.json").is_file():
        return None
    recorded = _recorded(run)
    if recorded is None:
        return None
    seed = recorded.get("seed")
    config = run / "config.toml"
    command = f"morphq learn --config {config} --seed {seed}"
    if recorded["kind"] == CONDITIONS_KIND:
        alphas = [float(a) for a in recorded.get("incidences") or []]
        done = [a for a in alphas if (run / f"alpha_{a:g}" / "summary.json").is_file()]
        todo = [f"{a:g}" for a in alphas if a not in done]
        what = (
            f"an unfinished run of goal sets at incidences (morphq learn --alpha; "
            f"{len(done)} of {len(alphas)} finished, alpha {', '.join(todo)} not)"
        )
        command += f" --alpha {','.join(f'{a:g}' for a in alphas)}"
    else:
        goals = [p for p in run.glob("goal_*") if (p / "summary.json").is_file()]
        what = f"an unfinished goal set (morphq learn --goals; {len(goals)} goal(s) finished)"
    return (
        f"{str(run)!r} holds {what}, no summary.json: finish it with the command that "
        f"started it (it resumes, keeping what is finished), or `{command} --out {run}`"
    )


def _current_form(config: Any) -> Any:
    """A recorded configuration as this version writes it (every key): an older record
    (schema 1 left keys at their defaults out) then compares equal to the same set; one that
    does not read back is returned as it is."""
    from morphq.experiment.config import config_from_dict

    if not isinstance(config, dict):
        return config
    try:
        return config_to_dict(config_from_dict(config))
    except (ValueError, TypeError, KeyError, RecursionError):
        return config


def _set_files(run_dir: Path) -> list[Path]:
    """What a goal set, a run of goal sets at incidences, or a single run left in ``run_dir``."""
    from morphq.experiment.store.write import run_files

    names = {RECORD_NAME, "summary.json", "config.toml", "history.csv"}
    out = [p for p in run_dir.iterdir() if p.name in names and not p.is_dir()]
    out += [
        p
        for p in run_dir.iterdir()
        if p.is_dir() and re.fullmatch(r"goal_\d{3,}|alpha_[-+.\deE]+", p.name)
    ]
    return sorted(set(out) | set(run_files(run_dir)))


def on_demand_goals(
    run_dir: str | Path, config: ExperimentConfig, seed: int
) -> list[dict[str, float]]:
    """The goals learned on demand into ``run_dir`` beyond the set ``config`` (else ``[]``).

    ``morphq control``/``fly`` append a goal to a set's record (:func:`morphq.experiment.
    goalset.add_goal`); a rerun of the set's own command finds its configuration there with
    more goals after its own, which it keeps (instead of taking the set for another one).
    """
    recorded = _recorded(Path(run_dir))
    mine = record(config, seed)
    if recorded is None or recorded.get("kind") != GOAL_SET_KIND or recorded == mine:
        return []
    if recorded.get("seed") != mine["seed"] or not isinstance(recorded.get("config"), dict):
        return []
    theirs = json.loads(json.dumps(recorded["config"]))
    goal, own = theirs.get("goal"), mine["config"]["goal"]
    if not isinstance(goal, dict):
        return []
    n = len(own.get("targets", []))
    firsts, seconds = list(goal.get("targets", [])), list(goal.get("second_targets", []))
    if len(firsts) <= n or firsts[:n] != own.get("targets", []):
        return []
    if seconds[:n] != own.get("second_targets", []) or len(seconds) not in (0, len(firsts)):
        return []
    goal["targets"], goal["second_targets"] = firsts[:n], seconds[:n]
    if theirs != mine["config"]:
        return []  # another configuration besides its goals
    names = [config.goal.coefficient] + (
        [config.goal.second_coefficient] if config.goal.second_coefficient else []
    )
    extra = []
    for k in range(n, len(firsts)):
        values = [firsts[k]] + ([seconds[k]] if len(names) > 1 else [])
        if any(isinstance(v, bool) or not isinstance(v, int | float) for v in values):
            return []
        extra.append({c: float(v) for c, v in zip(names, values, strict=True)})
    return extra


def open_goal_set(
    run_dir: str | Path, config: ExperimentConfig, seed: int, *, force: bool = False
) -> RunLock:
    """Claim ``run_dir`` for this goal set, record it, and return the lock (held to the end).

    A directory that holds this very set (same configuration and seed, finished or not) is
    kept: its finished goals are reused. One that holds another set, or other files, is refused
    unless ``force``, which removes what is there first (so that every goal is learned again).

    Raises
    ------
    ValueError
        If another process holds the directory (:class:`~morphq.experiment.store.lock.
        DirectoryBusyError`), or it holds something else and ``force`` is false (one line,
        naming what and how to proceed).
    """
    return open_recorded(run_dir, record(config, seed), config, force=force)


def open_recorded(
    run_dir: str | Path,
    mine: dict[str, Any],
    config: ExperimentConfig,
    *,
    force: bool = False,
    what: str = "--out",
) -> RunLock:
    """Claim ``run_dir`` for the set recorded as ``mine`` (:func:`record`,
    :func:`conditions_record`), write its record and ``config.toml``, return the lock.

    The one implementation behind :func:`open_goal_set` and a run of goal sets at several
    incidences: a directory recording the same set is kept (resumed); another set, or other
    files, is refused unless ``force``, which removes what the other left first.
    """
    import shutil

    from morphq._output import directory_records
    from morphq.experiment.store.lock import LOCK_NAME, claim
    from morphq.experiment.store.write import write_config

    p = Path(run_dir)
    lock = claim(p, what)
    try:
        if "study.json" in directory_records(p):  # --force would keep it: a study and a set
            raise ValueError(
                f"{what}: {str(p)!r} holds a study (study.json), not a goal set; a goal set is "
                f"not written into it, with or without --force: choose another {what}"
            )
        entries = [e for e in p.iterdir() if e.name != LOCK_NAME]
        recorded = _recorded(p)
        same = recorded is not None and recorded == mine
        if entries and (force or not same):
            if not force:
                raise ValueError(
                    f"{what}: {str(p)!r} holds {_other(recorded, mine, entries)}; choose another "
                    f"{what}, or pass --force to replace it"
                )
            for stale in _set_files(p):
                if stale.is_dir() and not stale.is_symlink():
                    shutil.rmtree(stale)
                else:
                    stale.unlink()
        write_config(p, config)
        write_summary(p / RECORD_NAME, mine)
    except BaseException:
        lock.release()
        raise
    return lock


def discard_unstarted(lock: RunLock) -> None:
    """After a failed start: remove the directory :func:`open_recorded` created, if it holds
    nothing but its record and ``config.toml`` (nothing learned); release the lock."""
    import contextlib

    from morphq.experiment.store.lock import LOCK_NAME

    p = lock.directory
    made = {RECORD_NAME, "config.toml", LOCK_NAME}
    if lock.created and lock.held and all(e.name in made for e in p.iterdir()):
        for name in (RECORD_NAME, "config.toml"):
            with contextlib.suppress(FileNotFoundError):
                (p / name).unlink()
        lock.release()
        with contextlib.suppress(OSError):
            p.rmdir()
    lock.release()


def _other(recorded: dict[str, Any] | None, mine: dict[str, Any], entries: list[Path]) -> str:
    """What a directory holds instead of the set ``mine``, for a refusal."""
    if recorded is None:
        names = ", ".join(sorted(e.name for e in entries)[:4])
        return f"files that are not this {_KIND_NAMES[mine['kind']]} ({names})"
    kind = _KIND_NAMES.get(str(recorded.get("kind")), "set")
    if recorded.get("kind") != mine["kind"]:
        return f"a {kind} (seed {recorded.get('seed')}), not a {_KIND_NAMES[mine['kind']]}"
    if recorded.get("config") != mine["config"]:
        return f"another {kind} (seed {recorded.get('seed')}, another configuration or goals)"
    if recorded.get("incidences") != mine.get("incidences"):
        return f"another {kind} (seed {recorded.get('seed')}, other incidences)"
    return f"another {kind} (seed {recorded.get('seed')})"


def _problem(summary: Any) -> str:
    if not isinstance(summary, dict):
        return "it is not a JSON object"
    goals = summary.get("goals")
    if not isinstance(goals, list) or not goals:
        return "it lists no goal"
    if len(goals) > MAX_GOALS:
        return f"it lists {len(goals)} goals (at most {MAX_GOALS})"
    if not isinstance(summary.get("config"), dict):
        return "it has no configuration"
    if isinstance(summary.get("seed"), bool) or not isinstance(summary.get("seed"), int):
        return "it has no integer seed"
    return ""


def read_goal_set(
    run_dir: str | Path,
) -> tuple[dict[str, Any], ExperimentConfig, list[dict[str, float]]]:
    """A finished goal set's summary, configuration and requirements, each entry cross-checked.

    Every entry k must name the directory ``goal_<k>`` and the k-th requirement of the set's
    configuration, and that directory must hold a finished run of exactly that goal (the set's
    configuration with the goal's target, the set's seed) with its ``coefficients.npz``. The
    goals' arrays are not read here (a controller reads each when it is first used, through the
    checked reader :func:`morphq.experiment.store.read.read_run`).

    Raises
    ------
    ValueError
        One line naming the summary and the first entry that does not match.
    """
    from morphq.experiment.config import config_from_dict
    from morphq.experiment.goalset_targets import COEFFICIENTS_NAME, check_refined, goal_config
    from morphq.experiment.store.read import read_summary, reusable_summary

    run = Path(run_dir)
    path = run / "summary.json"
    summary = read_summary(path)
    bad = _problem(summary)
    if bad:
        raise ValueError(f"{str(path)!r} is not a goal set's summary: {bad}")
    try:
        config = config_from_dict(summary["config"], base=ExperimentConfig())
    except (ValueError, TypeError, KeyError, RecursionError) as exc:
        reason = " ".join(str(exc).split())
        raise ValueError(f"{str(path)!r} holds an invalid configuration: {reason}") from None
    wanted = config.goal.requirements()
    if len(wanted) != len(summary["goals"]):
        raise ValueError(
            f"{str(path)!r} lists {len(summary['goals'])} goals, its configuration "
            f"{len(wanted)}; the summary was edited or damaged"
        )
    reqs: list[dict[str, float]] = []
    for k, entry in enumerate(summary["goals"]):
        name = entry.get("dir") if isinstance(entry, dict) else None
        if not isinstance(name, str) or re.fullmatch(r"goal_\d{3,}", name) is None:
            raise ValueError(
                f"{str(path)!r} lists a goal directory {name!r}; goal directories are named "
                "goal_<k> (three digits or more)"
            )
        if name != goal_dir_name(k):
            raise ValueError(
                f"{str(path)!r}: goal {k} points at {name!r}, not {goal_dir_name(k)!r}; the "
                "summary was edited or damaged"
            )
        req = entry.get("requirement")
        want = wanted[k]
        got = _requirement(req, list(want))
        if got is None or any(abs(got[c] - want[c]) > 1e-12 for c in want):
            raise ValueError(
                f"{str(path)!r}: goal {k}'s requirement {req!r} is not the configuration's "
                f"{want!r}; the summary was edited or damaged"
            )
        goal_dir = run / name
        if not (goal_dir / "summary.json").is_file():
            raise FileNotFoundError(
                f"{str(goal_dir)!r} (listed in {str(path)!r}) holds no finished run"
            )
        try:  # a goal learned on demand at a tighter goal region records it (add_goal)
            cfg = goal_config(config, want, check_refined(entry.get("refined")))
        except ValueError as exc:
            raise ValueError(f"{str(path)!r}: goal {k}: {exc}") from None
        if reusable_summary(goal_dir, cfg, summary["seed"], needs=[COEFFICIENTS_NAME]) is None:
            raise ValueError(
                f"{str(goal_dir)!r} does not hold goal {k} ({want}) of this set (another "
                f"configuration, goal or seed, or no {COEFFICIENTS_NAME}); the set was edited "
                "or damaged"
            )
        reqs.append(dict(want))
    summary["skipped"] = _checked_skipped(summary.get("skipped"), list(wanted[0]), path)
    return summary, config, reqs


def recorded_refinement(goal_dir: Path) -> dict[str, Any] | None:
    """What a goal learned on demand changed of its set's configuration, as its own
    summary.json records it (``"refined"``, checked); None if nothing (or nothing valid)."""
    from morphq.experiment.goalset_targets import check_refined

    try:
        doc = json.loads((goal_dir / "summary.json").read_text(encoding="utf-8"))
        refined = check_refined(doc.get("refined") if isinstance(doc, dict) else None)
    except (OSError, ValueError, RecursionError):
        return None
    return refined or None


def _requirement(req: Any, names: Sequence[str]) -> dict[str, float] | None:
    """``req`` read from a summary as a requirement on exactly ``names`` (finite numbers)."""
    import math

    if not isinstance(req, dict) or set(req) != set(names):
        return None
    for c in names:
        v = req[c]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            return None
    return {c: float(req[c]) for c in names}


def _checked_skipped(skipped: Any, names: list[str], path: Path) -> list[dict[str, float]]:
    """The requirements ``--skip-unreachable`` left out, as listed in a summary, checked."""
    if skipped is None:
        return []
    out = [_requirement(req, names) for req in skipped] if isinstance(skipped, list) else [None]
    if len(out) > MAX_GOALS or any(req is None for req in out):
        raise ValueError(
            f"{str(path)!r}: its skipped goals must be a list of requirements on "
            f"{', '.join(names)}; the summary was edited or damaged"
        )
    return [req for req in out if req is not None]


def refuse_skipped(
    skipped: Sequence[dict[str, float]],
    requirement: dict[str, float],
    tolerance: float,
    reachable: Any = None,
) -> None:
    """Refuse a requirement that ``--skip-unreachable`` left out of the set when it was learned
    (each coefficient within ``tolerance`` of a skipped goal), saying so.

    Raises
    ------
    ValueError
        One line: the skipped goal, why it was left out, and the box's range of each
        coefficient (``reachable``, the summary's) where known.
    """
    for goal in skipped:
        if set(goal) != set(requirement):
            continue
        if all(abs(float(requirement[c]) - goal[c]) <= tolerance for c in goal):
            what = ", ".join(f"{c} = {v:g}" for c, v in goal.items())
            ranges = ""
            if isinstance(reachable, dict):
                ranges = "; the box reaches " + ", ".join(
                    f"{c} in [{float(reachable[c][0]):g}, {float(reachable[c][1]):g}]"
                    for c in goal
                    if isinstance(reachable.get(c), list) and len(reachable[c]) == 2
                )
            raise ValueError(
                f"goal {what} was skipped as unreachable when this set was learned "
                f"(--skip-unreachable: no shape of the box meets it within +-{tolerance:g} "
                f"on each coefficient{ranges}); command a requirement the set learned"
            )
