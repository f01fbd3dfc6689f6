"""Tuning trials as records: costs, feasibility, the result of a tuning run, its table.

What :func:`morphq.experiment.studies.tuning.tune_nodes` computes from each trial's summaries and
stores with Optuna: the cost (:func:`objective_weights`, :data:`OBJECTIVES`), the per-seed
figures and feasibility (a failed seed makes its trial infeasible), :class:`TrialRecord`,
:class:`TuningSettings` (what a study searches), :class:`TuningResult` (those settings with
the trials and the best) and :func:`format_trials`; the ``--bounds`` parser and the checks of
the bounds and knobs.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from morphq._validate import check_int, check_range
from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import config_to_dict, with_overrides
from morphq.learn.config import MAX_NODES

if TYPE_CHECKING:
    import optuna

__all__ = [
    "COST_FIGURES",
    "OBJECTIVES",
    "TrialRecord",
    "TuningResult",
    "TuningSettings",
    "check_bounds",
    "check_knobs",
    "cost_ceiling",
    "format_trials",
    "objective_weights",
    "parse_bounds",
    "trial_constraints",
    "trial_cost",
    "trial_record",
]

#: Whole-run summary figures a cost may weigh (deterministic ones only: no wall time).
COST_FIGURES: tuple[str, ...] = (
    "total_episodes",
    "aero_evaluations",
    "total_nodes",
    "total_state_action_pairs",
    "q_updates",
)

#: Named objectives and their weights on :data:`COST_FIGURES`.
OBJECTIVES: dict[str, dict[str, float]] = {
    "episodes+evaluations": {"total_episodes": 1.0, "aero_evaluations": 1.0},
    "episodes": {"total_episodes": 1.0},
    "evaluations": {"aero_evaluations": 1.0},
}


def objective_weights(objective: str | Mapping[str, float]) -> dict[str, float]:
    """The weights ``{figure: w}`` of an objective name or mapping (see the module docstring).

    Raises
    ------
    ValueError
        For an unknown name or figure, a non-finite or negative weight, or all weights zero.
    """
    if isinstance(objective, str):
        if objective not in OBJECTIVES:
            raise ValueError(
                f"objective must be one of {', '.join(OBJECTIVES)} or a mapping "
                f"{{figure: weight}}, got {objective!r}"
            )
        return dict(OBJECTIVES[objective])
    if not isinstance(objective, Mapping):
        raise TypeError(
            f"objective must be a name or a mapping {{figure: weight}}, got "
            f"{type(objective).__name__}"
        )
    weights: dict[str, float] = {}
    for key, w in objective.items():
        if key not in COST_FIGURES:
            raise ValueError(
                f"objective figures must be among {', '.join(COST_FIGURES)}, got {key!r}"
            )
        weights[key] = check_range(f"objective weight of {key}", w, 0.0, None)
    if not weights or all(w == 0.0 for w in weights.values()):
        raise ValueError(f"objective needs at least one positive weight, got {dict(objective)}")
    return weights


def parse_bounds(text: str) -> tuple[tuple[int, int], ...]:
    """Parse ``"50:400,100:800,200:3000"`` into ``((50, 400), (100, 800), (200, 3000))``.

    Raises
    ------
    ValueError
        If an item is not ``lo:hi`` with integers ``2 <= lo <= hi``.
    """
    out: list[tuple[int, int]] = []
    for item in text.split(","):
        lo_s, sep, hi_s = item.strip().partition(":")
        try:
            if not sep:
                raise ValueError
            lo, hi = int(lo_s), int(hi_s)
        except ValueError:
            raise ValueError(
                f"bounds must be lo:hi node counts per level, separated by commas "
                f"(e.g. 50:400,100:800,200:3000), got {text!r}"
            ) from None
        out.append((lo, hi))
    return check_bounds(out)


#: Settings that cannot be knobs: the nodes are tuned anyway, the level count fixes the bounds.
_NOT_KNOBS = ("grid.nodes", "multiresolution.levels")


def check_knobs(
    config: ExperimentConfig, knobs: Mapping[str, Sequence[float]] | None
) -> dict[str, tuple[float, float]]:
    """Validate ``{"section.key": (lo, hi)}``: scalar numeric settings, bounds valid for them."""
    out: dict[str, tuple[float, float]] = {}
    for key, pair in (knobs or {}).items():
        section, dot, sub = str(key).partition(".")
        value = getattr(getattr(config, section, None), sub, None) if dot else None
        if key in _NOT_KNOBS or isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(
                f"knobs must be scalar numeric settings section.key other than "
                f"{' and '.join(_NOT_KNOBS)}, got {key!r} (value {value!r})"
            )
        if len(pair) != 2:
            raise ValueError(f"knob {key} bounds must be (lo, hi), got {pair!r}")
        if isinstance(value, int):
            lo: float = check_int(f"knob {key} (lo)", pair[0])
            hi: float = check_int(f"knob {key} (hi)", pair[1])
        else:
            lo = check_range(f"knob {key} (lo)", pair[0])
            hi = check_range(f"knob {key} (hi)", pair[1])
        if hi < lo:
            raise ValueError(f"knob {key} bounds must have lo <= hi, got {lo}:{hi}")
        for v in (lo, hi):
            with_overrides(config, [f"{key}={v!r}"])  # out of the setting's range: its error
        out[str(key)] = (lo, hi)
    return out


def check_bounds(
    bounds: Sequence[Sequence[int]], levels: int | None = None
) -> tuple[tuple[int, int], ...]:
    checked: list[tuple[int, int]] = []
    for j, pair in enumerate(bounds):
        if len(pair) != 2:
            raise ValueError(f"bounds of level {j + 1} must be (lo, hi), got {pair!r}")
        lo = check_int(f"bounds of level {j + 1} (lo)", pair[0], 2, MAX_NODES)
        hi = check_int(f"bounds of level {j + 1} (hi)", pair[1], 2, MAX_NODES)
        if hi < lo:
            raise ValueError(f"bounds of level {j + 1} must have lo <= hi, got {lo}:{hi}")
        checked.append((lo, hi))
    if not checked:
        raise ValueError("bounds must give (lo, hi) for every level, got none")
    if levels is not None and len(checked) != levels:
        raise ValueError(
            f"bounds must give one (lo, hi) per level: the configuration has {levels} "
            f"levels, got {len(checked)}"
        )
    return tuple(checked)


@dataclass(frozen=True)
class TrialRecord:
    """One tuning trial: the nodes it tried, its cost and why it is (in)feasible.

    ``costs``, ``end_to_end`` and ``stop_reasons`` are per seed, in the order of the seeds;
    ``cost``, ``episodes`` and ``evaluations`` are medians over seeds.
    """

    number: int
    nodes: tuple[int, ...]
    knobs: tuple[tuple[str, float | int], ...]
    cost: float
    feasible: bool
    costs: tuple[float, ...]
    end_to_end: tuple[float | None, ...]
    stop_reasons: tuple[tuple[str, ...], ...]
    episodes: float
    evaluations: float
    success_shortfall: float
    unconverged_fraction: float

    def as_dict(self) -> dict[str, Any]:
        """The record as plain JSON-serialisable values."""
        return {
            "number": self.number,
            "nodes": list(self.nodes),
            "knobs": dict(self.knobs),
            "cost": self.cost,
            "feasible": self.feasible,
            "episodes": self.episodes,
            "evaluations": self.evaluations,
            "success_shortfall": self.success_shortfall,
            "unconverged_fraction": self.unconverged_fraction,
            "costs": list(self.costs),
            "end_to_end": list(self.end_to_end),
            "stop_reasons": [list(r) for r in self.stop_reasons],
        }


@dataclass(frozen=True)
class TuningSettings:
    """What a tuning study searches and how it judges a trial (checked by :func:`tune_nodes`).

    The configuration tuned, the seeds every trial runs, the node bounds per level, the knobs
    searched beside the nodes, the cost's weights on :data:`COST_FIGURES`, the least end-to-end
    success of a feasible trial, the sampler's seed, and the study's name and storage. A
    :class:`TuningResult` records the settings it ran with.
    """

    config: ExperimentConfig
    seeds: tuple[int, ...]
    bounds: tuple[tuple[int, int], ...]
    knobs: dict[str, tuple[float, float]]
    weights: dict[str, float]
    min_success: float
    sampler_seed: int
    study_name: str
    storage: str | None

    def settings(self) -> dict[str, Any]:
        """This record's :class:`TuningSettings` fields by name, the values themselves (not
        copies): ``TuningResult(**settings.settings(), trials=..., ...)``."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(TuningSettings)}

    def spec(self) -> dict[str, Any]:
        """What the study tunes, stored with it and checked on resume."""
        return {
            "config": config_to_dict(self.config),
            "seeds": list(self.seeds),
            "bounds": [list(b) for b in self.bounds],
            "knobs": {k: list(v) for k, v in self.knobs.items()},
            "objective": self.weights,
            "min_success": self.min_success,
            "sampler_seed": self.sampler_seed,
        }


@dataclass(frozen=True)
class TuningResult(TuningSettings):
    """The outcome of :func:`tune_nodes`: its settings, every trial, and the best one.

    ``trials`` holds every complete trial of the study (including those of earlier sessions
    on the same storage), in trial-number order. ``best_*`` are None when no trial is
    feasible.
    """

    trials: tuple[TrialRecord, ...]
    best_number: int | None
    best_nodes: tuple[int, ...] | None
    best_knobs: dict[str, float | int] | None
    best_cost: float | None
    best_config: ExperimentConfig | None

    def as_dict(self) -> dict[str, Any]:
        """Everything as plain JSON-serialisable values (the content of tuning.json)."""
        return {
            "study_name": self.study_name,
            "storage": self.storage,
            "seeds": list(self.seeds),
            "bounds": [list(b) for b in self.bounds],
            "knobs": {k: list(v) for k, v in self.knobs.items()},
            "objective": dict(self.weights),
            "min_success": self.min_success,
            "sampler_seed": self.sampler_seed,
            "config": config_to_dict(self.config),
            "best": None
            if self.best_number is None
            else {
                "number": self.best_number,
                "nodes": list(self.best_nodes or ()),
                "knobs": dict(self.best_knobs or {}),
                "cost": self.best_cost,
            },
            "trials": [t.as_dict() for t in self.trials],
        }


def trial_cost(
    summaries: Sequence[Mapping[str, Any]],
    levels: int,
    weights: Mapping[str, float],
    ceiling: float = 0.0,
) -> dict[str, Any]:
    """Per-seed cost, end-to-end success and stop reasons of one trial's summaries.

    A seed whose run failed (``"failed"`` in its summary, see :func:`morphq.study.run_one`)
    counts as the worst case: every level unconverged, end-to-end success 0 (so the trial is
    infeasible) and the cost of the successful seeds' worst (or of the figures' ceilings
    ``ceilings`` when every seed failed).
    """
    ok = [s for s in summaries if "failed" not in s]
    ok_costs = [float(sum(w * float(s[k]) for k, w in weights.items())) for s in ok]
    worst = max(ok_costs) if ok_costs else float(ceiling)
    costs = []
    i = 0
    for s in summaries:
        if "failed" in s:
            costs.append(worst)
        else:
            costs.append(ok_costs[i])
            i += 1
    summaries = [
        s
        if "failed" not in s
        else {
            **s,
            "end_to_end_success": 0.0,
            "total_episodes": math.nan,
            "aero_evaluations": math.nan,
            "levels": [{"stop_reason": "failed"}] * levels,
        }
        for s in summaries
    ]
    e2e = [s.get("end_to_end_success") for s in summaries]
    reasons = [[str(lv.get("stop_reason")) for lv in s["levels"]] for s in summaries]
    unconverged = sum(levels - sum(1 for r in rs[:levels] if r == "converged") for rs in reasons)
    return {
        "costs": costs,
        "end_to_end": [None if v is None else float(v) for v in e2e],
        "stop_reasons": reasons,
        "episodes": [float(s["total_episodes"]) for s in summaries],
        "evaluations": [float(s["aero_evaluations"]) for s in summaries],
        "unconverged_fraction": unconverged / (levels * len(summaries)),
        "failed": [
            {"seed": s.get("seed"), "error": str(s["failed"])} for s in summaries if "failed" in s
        ],
    }


def cost_ceiling(config: ExperimentConfig, weights: Mapping[str, float]) -> float:
    """The cost of the largest figures a run of ``config`` can report (a failed seed's cost)."""
    nodes = float(sum(config.grid.nodes))
    budget = float(config.episode_budget())
    steps = max(config.level_learning(j).max_steps for j in range(1, len(config.grid.nodes) + 1))
    top = {
        "total_episodes": budget,
        "aero_evaluations": nodes,
        "total_nodes": nodes,
        "total_state_action_pairs": 2.0 * config.problem.ndim * nodes,
        "q_updates": budget * steps,
    }
    return float(sum(w * top.get(k, 0.0) for k, w in weights.items()))


def trial_constraints(trial: optuna.trial.FrozenTrial) -> tuple[float, float]:
    """Optuna constraint values of a trial (feasible when both are <= 0)."""
    return (
        float(trial.user_attrs["success_shortfall"]),
        float(trial.user_attrs["unconverged_fraction"]),
    )


def trial_record(trial: optuna.trial.FrozenTrial) -> TrialRecord:
    ua = trial.user_attrs
    shortfall = float(ua["success_shortfall"])
    unconverged = float(ua["unconverged_fraction"])
    return TrialRecord(
        number=int(trial.number),
        nodes=tuple(int(n) for n in ua["nodes"]),
        knobs=tuple((str(k), v) for k, v in ua.get("knobs", {}).items()),
        cost=float(trial.values[0]),
        feasible=shortfall <= 0.0 and unconverged <= 0.0,
        costs=tuple(float(c) for c in ua["costs"]),
        end_to_end=tuple(None if v is None else float(v) for v in ua["end_to_end"]),
        stop_reasons=tuple(tuple(str(r) for r in rs) for rs in ua["stop_reasons"]),
        episodes=float(np.median(ua["episodes"])),
        evaluations=float(np.median(ua["evaluations"])),
        success_shortfall=shortfall,
        unconverged_fraction=unconverged,
    )


def format_trials(result: TuningResult) -> str:
    """A plain-text table of the trials, the best marked with ``*``."""
    names = list(result.knobs)
    lines = [
        f"{'trial':>5}  {'nodes':<22}  {'cost':>9}  {'episodes':>9}  {'evaluations':>11}  "
        f"{'worst e2e':>9}  {'unconverged':>11}  feasible" + "".join(f"  {k:>12}" for k in names)
    ]
    for r in result.trials:
        e2e = [v for v in r.end_to_end if v is not None]
        worst = f"{100 * min(e2e):.1f} %" if len(e2e) == len(r.end_to_end) else "-"
        mark = "*" if r.number == result.best_number else " "
        values = dict(r.knobs)
        knob_cells = "".join(f"  {float(values.get(k, math.nan)):>12.6g}" for k in names)
        lines.append(
            f"{r.number:>4}{mark}  {list(r.nodes)!s:<22}  {r.cost:>9.0f}  {r.episodes:>9.0f}  "
            f"{r.evaluations:>11.0f}  {worst:>9}  {100 * r.unconverged_fraction:>9.1f} %  "
            + (
                f"{'yes' if r.feasible else 'no':<8}{knob_cells}"
                if names
                else ("yes" if r.feasible else "no")
            )
        )
    return "\n".join(lines)
