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

__all__ = ["LEVEL_FIGURES", "RUN_FIGURES", "aggregate", "format_table"]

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


def aggregate(summaries: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Median and spread over runs of every figure in :data:`LEVEL_FIGURES` and :data:`RUN_FIGURES`.

    A level that some runs did not reach, or a first-success episode that never came, counts
    as missing (``missing`` in its entry) rather than as a number. Runs that failed (see
    :func:`run_one`) are left out of every figure and listed under ``failed``.
    """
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
        f"wall time per run (s)  {_fmt(t['wall_time_s'], 2)}",
    ]
    return "\n".join(lines)


def _cell(v: Any) -> str:
    if v is None or _isnan(v):
        return ""
    if isinstance(v, float):
        return f"{v:.10g}"
    return str(v)
