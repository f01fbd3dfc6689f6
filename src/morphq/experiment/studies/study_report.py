"""A study's runs reduced to the median and spread of every figure, and its text table.

:func:`aggregate` reduces the runs' summaries (the content of their summary.json) to the
median, quartiles, min and max of every figure of :data:`LEVEL_FIGURES` and
:data:`RUN_FIGURES`; :func:`format_table` prints it. Pure functions of plain data.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from morphq.experiment.store.layout import summary_dict
from morphq.learn.records import ExperimentResult

__all__ = ["LEVEL_FIGURES", "RUN_FIGURES", "aggregate", "format_table", "table_cell"]

#: Figures per level that :func:`aggregate` summarises, with their summary.json keys.
LEVEL_FIGURES: tuple[str, ...] = (
    "nodes",
    "pseudogoals",
    "episodes",
    "first_success_episode",
    "success",
    "policy_change",
)
#: Whole-run figures that :func:`aggregate` summarises.
RUN_FIGURES: tuple[str, ...] = (
    "total_nodes",
    "total_state_action_pairs",
    "total_episodes",
    "aero_evaluations",
    "q_updates",
    "end_to_end_success",
    "end_to_end_last_level",
    "end_to_end_exact",
    "end_to_end_exact_last_level",
    "wall_time_s",
)


def _stats(values: Sequence[float | None]) -> dict[str, Any]:
    vals = [float(v) for v in values if v is not None and not _isnan(v)]
    missing = len(values) - len(vals)
    if not vals:
        return {"n": 0, "missing": missing, "median": None, "min": None, "max": None}
    arr = np.asarray(vals)
    q1, med, q3 = np.percentile(arr, [25, 50, 75])
    return {
        "n": len(vals),
        "missing": missing,
        "median": float(med),
        "q1": float(q1),
        "q3": float(q3),
        "min": float(arr.min()),
        "max": float(arr.max()),
        "mean": float(arr.mean()),
    }


def _isnan(v: Any) -> bool:
    return isinstance(v, float) and math.isnan(v)


def aggregate(results: Sequence[dict[str, Any] | ExperimentResult[Any]]) -> dict[str, Any]:
    """Median and spread over runs of every figure in :data:`LEVEL_FIGURES` and :data:`RUN_FIGURES`.

    A run is its summary (summary.json's content, as :func:`morphq.experiment.studies.study.run_one`
    returns it) or its :class:`~morphq.learn.records.ExperimentResult`, in memory or loaded from
    its directory (:func:`morphq.experiment.results.load_result`). A level that some runs did
    not reach, or a first-success episode that never came, counts as missing (``missing`` in its
    entry) rather than as a number. Runs that failed are left out of every figure and listed
    under ``failed``.
    """
    summaries = [summary_dict(s) if isinstance(s, ExperimentResult) else s for s in results]
    failed = [{"seed": s.get("seed"), "error": s["failed"]} for s in summaries if "failed" in s]
    summaries = [s for s in summaries if "failed" not in s]
    n_levels = max((len(s["levels"]) for s in summaries), default=0)
    levels = []
    for j in range(n_levels):
        entry: dict[str, Any] = {"level": j + 1}
        for key in LEVEL_FIGURES:
            vals = [s["levels"][j].get(key) if j < len(s["levels"]) else None for s in summaries]
            entry[key] = _stats(vals)
        reasons: dict[str, int] = {}
        for s in summaries:
            if j < len(s["levels"]):
                r = str(s["levels"][j].get("stop_reason"))
                reasons[r] = reasons.get(r, 0) + 1
        entry["stop_reasons"] = reasons
        entry["goal_range"] = summaries[0]["levels"][j]["goal_range"] if summaries else None
        levels.append(entry)
    runs = {key: _stats([s.get(key) for s in summaries]) for key in RUN_FIGURES}
    e2e = [s.get("end_to_end_success") for s in summaries]
    return {
        "runs": len(summaries),
        "seeds": [s.get("seed") for s in summaries],
        "failed": failed,
        "levels": levels,
        "totals": runs,
        "final_goal_range": summaries[0].get("final_goal_range") if summaries else None,
        "end_to_end_min": min((v for v in e2e if v is not None), default=None),
        "exact": _exact_aggregate(summaries),
    }


def _exact_aggregate(summaries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The exact end-to-end figures over runs: worst run, runs below 99 % and 98 %, and per
    failure kind the runs where it occurs and its largest D-share (summary ``verification``)."""
    exact = [(s.get("seed"), s.get("end_to_end_exact")) for s in summaries]
    known = [(seed, v) for seed, v in exact if v is not None]
    kinds: dict[str, dict[str, Any]] = {}
    for s in summaries:
        shares = (s.get("verification") or {}).get("failure_share") or {}
        for kind, share in shares.items():
            if share:
                k = kinds.setdefault(kind, {"runs": 0, "max_share": 0.0})
                k["runs"] += 1
                k["max_share"] = max(k["max_share"], float(share))
    worst = min(known, key=lambda x: x[1], default=(None, None))
    return {
        "runs": len(known),
        "min": worst[1],
        "worst_seed": worst[0],
        "below_99": sum(1 for _, v in known if v < 0.99),
        "below_98": sum(1 for _, v in known if v < 0.98),
        "refined_runs": sum(1 for s in summaries if (s.get("refinement") or {}).get("nodes_added")),
        "failure_kinds": kinds,
    }


def _fmt(entry: dict[str, Any], digits: int = 0, pct: bool = False) -> str:
    if entry.get("median") is None:
        return f"never ({entry['missing']} runs)" if entry.get("missing") else "-"
    scale = 100.0 if pct else 1.0
    f = f"{{:.{digits}f}}"
    med, lo, hi = (f.format(entry[k] * scale) for k in ("median", "min", "max"))
    text = med if lo == hi else f"{med} [{lo}, {hi}]"
    if entry.get("missing"):
        text += f" ({entry['missing']} never)"
    return text + ("%" if pct else "")


def format_table(agg: dict[str, Any]) -> str:
    """A plain-text table of the aggregate: median [min, max] over runs."""
    lines = [f"runs: {agg['runs']}   (median [min, max] over seeds {agg['seeds']})"]
    for f in agg.get("failed", []):
        lines.append(f"failed: seed {f['seed']}: {f['error']}")
    lines.append("")
    lines.append(
        f"{'level':>5}  {'nodes':>14}  {'pseudogoals':>14}  {'episodes':>20}  "
        f"{'first >= threshold':>20}  {'success':>22}  stop reasons"
    )
    for lv in agg["levels"]:
        reasons = ", ".join(f"{k} {v}" for k, v in sorted(lv["stop_reasons"].items()))
        lines.append(
            f"{lv['level']:>5}  {_fmt(lv['nodes']):>14}  {_fmt(lv['pseudogoals']):>14}  "
            f"{_fmt(lv['episodes']):>20}  {_fmt(lv['first_success_episode']):>20}  "
            f"{_fmt(lv['success'], 1, pct=True):>22}  {reasons}"
        )
    t = agg["totals"]
    lines += [
        "",
        f"total nodes            {_fmt(t['total_nodes'])}",
        f"state-action pairs     {_fmt(t['total_state_action_pairs'])}",
        f"total episodes         {_fmt(t['total_episodes'])}",
        f"aero evaluations       {_fmt(t['aero_evaluations'])}",
        f"final goal range       +-{agg['final_goal_range']:g}"
        if agg["final_goal_range"] is not None
        else "final goal range       -",
        f"end-to-end success     {_fmt(t['end_to_end_success'], 1, pct=True)}",
        f"  by the last level    {_fmt(t['end_to_end_last_level'], 1, pct=True)}",
        *_exact_lines(agg),
        f"wall time per run (s)  {_fmt(t['wall_time_s'], 2)}",
    ]
    return "\n".join(lines)


def _exact_lines(agg: dict[str, Any]) -> list[str]:
    t, ex = agg["totals"], agg.get("exact") or {}
    if not ex.get("runs"):
        return []
    kinds = ", ".join(
        f"{k} in {v['runs']} (up to {100 * v['max_share']:.2f}%)"
        for k, v in sorted(ex["failure_kinds"].items())
    )
    worst = (
        f"every seed at 100 % ({ex['runs']} runs)"
        if ex["min"] is not None and ex["min"] >= 1.0
        else f"worst seed {ex['worst_seed']} ({100 * ex['min']:.2f} %)"
    )
    return [
        f"exact end to end       {_fmt(t['end_to_end_exact'], 2, pct=True)}; {worst}; "
        f"{ex['below_99']} runs below 99 %, {ex['below_98']} below 98 %",
        f"  by the last level    {_fmt(t['end_to_end_exact_last_level'], 1, pct=True)}",
        f"  failures             {kinds or 'none'}; {ex['refined_runs']} runs refined",
    ]


def table_cell(v: Any) -> str:
    if v is None or _isnan(v):
        return ""
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)
