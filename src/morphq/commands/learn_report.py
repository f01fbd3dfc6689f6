"""What ``morphq learn`` prints: the per-level table, the exact-success lines, the goal-set table.

Plain functions of a run's (or a goal set's) summary.json content, re-exported by
:mod:`morphq.commands.learn`.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = [
    "LOW_SUCCESS",
    "budget_note",
    "exact_lines",
    "fmt_share",
    "goal_set_table",
    "levels_table",
    "low_success_note",
]


def fmt_share(x: Any, spec: str = ".1%") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, spec)


def levels_table(summary: dict[str, Any]) -> str:
    """The per-level results table printed at the end of a run."""
    head = (
        f"{'level':>5} {'nodes':>6} {'goal range':>10} {'pseudo':>6} {'episodes':>8} "
        f"{'first>=thr':>10} {'success':>8} {'delta_pi':>8}  stop reason"
    )
    lines = [head]
    airfoil = "aero" in summary.get("config", {})  # else a user's objective over a box
    evaluations, starts = ("aerodynamic", "shapes") if airfoil else ("objective", "states")
    for lv in summary["levels"]:
        first = lv.get("first_success_episode")
        lines.append(
            f"{lv['level']:>5} {lv['nodes']:>6} {lv['goal_range']:>10.4g} "
            f"{lv.get('pseudogoals', '-'):>6} {lv['episodes']:>8} "
            f"{first if first is not None else '-':>10} {fmt_share(lv['success']):>8} "
            f"{fmt_share(lv['policy_change'], '.2%'):>8}  {lv['stop_reason']}"
        )
    lines.append(
        f"total: {summary['total_nodes']} nodes, "
        f"{summary.get('total_state_action_pairs', '-')} state-action pairs, "
        f"{summary['total_episodes']} of {summary['episode_budget']} episodes, "
        f"{summary.get('aero_evaluations', '-')} {evaluations} evaluations; "
        f"end-to-end success {fmt_share(summary['end_to_end_success'], '.2%')} "
        f"(95 % interval [{fmt_share(summary.get('end_to_end_low'), '.2%')}, "
        f"{fmt_share(summary.get('end_to_end_high'), '.2%')}] over "
        f"{summary.get('end_to_end_trials', '-')} {starts}, "
        f"{fmt_share(summary.get('end_to_end_last_level'), '.2%')} through the last level's policy); "
        f"{fmt_share(summary.get('wall_time_s'), '.2f')} s"
    )
    lines.extend(exact_lines(summary))
    return "\n".join(lines)


def exact_lines(summary: dict[str, Any]) -> list[str]:
    """The exact end-to-end figure, its failures and the refinement (summary.json keys)."""
    exact = summary.get("end_to_end_exact")
    if exact is None:
        return []
    ver = summary.get("verification") or {}
    lines = [
        f"exact end-to-end success {fmt_share(exact, '.2%')} (every level-1 start weighted by its "
        f"share of D; {fmt_share(summary.get('end_to_end_exact_last_level'), '.2%')} through the "
        f"last level's policy)"
    ]
    shares = {k: v for k, v in (ver.get("failure_share") or {}).items() if v}
    if shares:
        where = []
        for f in (ver.get("failures") or [])[:3]:
            vals = ", ".join(f"{v:.4g}" for v in f.get("values", []))
            where.append(
                f"level {f['level']} nodes {f['nodes']} ({summary['goal']['coefficient']} {vals}): "
                f"{f['kind']} {fmt_share(f['share'], '.2%')}"
            )
        lines.append(
            "  fails: "
            + ", ".join(f"{k} {fmt_share(v, '.2%')}" for k, v in shares.items())
            + ("; largest: " + "; ".join(where) if where else "")
        )
    misses = ver.get("optimum_misses") or []
    if any(misses):
        lines.append(
            "  value iteration: the optimal policy itself fails from "
            + ", ".join(f"{m} non-goal nodes of level {j}" for j, m in enumerate(misses, 1) if m)
            + " (the graph misses the goal there; refinement adds nodes, a discount per seed "
            "would not generalise)"
        )
    ref = summary.get("refinement")
    if ref:
        hist = ref.get("end_to_end_history") or []
        lines.append(
            f"  refinement: {ref['nodes_added']} nodes added in "
            f"{len({r['round'] for r in ref['rounds']})} rounds, {ref['episodes']} episodes, "
            f"exact end to end {' -> '.join(fmt_share(h, '.2%') for h in hist)} "
            f"(stopped: {ref['stop_reason']})"
        )
    return lines


#: Below this exact (or, in older runs, sampled) end-to-end success a run says so.
LOW_SUCCESS = 0.98


def low_success_note(summary: dict[str, Any]) -> str | None:
    """One line when the run's end-to-end success is below 98 %, naming what fixes it."""
    value = summary.get("end_to_end_exact", summary.get("end_to_end_success"))
    if value is None or not math.isfinite(value) or value >= LOW_SUCCESS:
        return None
    refine = (summary.get("config") or {}).get("refine") or {}
    name = summary.get("name", "?")
    if refine.get("enabled"):
        fix = (
            "failure-driven refinement stopped short "
            f"({(summary.get('refinement') or {}).get('stop_reason', '?')}): raise "
            "refine.max_nodes / refine.max_rounds (--set)"
        )
    elif summary.get("state") == ["thickness", "camber"] and summary["goal"]["coefficient"] == "cl":
        fix = "--config tuned reaches it (failure-driven refinement, docs/reproduction.md)"
    else:
        fix = "--set refine.enabled=true adds nodes where the controller fails"
    return (
        f"note: the controller reaches the goal from only {value:.2%} of D "
        f"(configuration {name!r}, below {LOW_SUCCESS:.0%}); {fix}"
    )


def budget_note(summary: dict[str, Any]) -> str | None:
    """One line when the last level stopped on its episode budget: why, and where to read more.

    With the paper's settings (configuration ``paper``) that is expected, not a failure: a
    step size of 0.01 updates each level-3 pair too few times in 5000 episodes
    (docs/reproduction.md, "Why the paper's settings fall short here").
    """
    levels = summary.get("levels") or []
    if not levels or levels[-1].get("stop_reason") != "budget":
        return None
    last = levels[-1]
    head = (
        f"note: level {last['level']} stopped on its budget ({last['episodes']} episodes, "
        f"Monte Carlo success {fmt_share(last.get('success'))})"
    )
    rate = ((summary.get("config") or {}).get("learning") or {}).get("learning_rate")
    if summary.get("name") == "paper" and rate is not None and rate < 0.1:
        return (
            f"{head}, as it does with the paper's settings: step size {rate:g} updates each "
            "pair too few times in the budget; the end-to-end success above is the whole "
            "controller's, which enters the last level near the goal (docs/reproduction.md, "
            '"Why the paper\'s settings fall short here"; --config tuned converges)'
        )
    return f"{head}: raise learning.episodes or see docs/reproduction.md on level budgets"


def goal_set_table(summary: dict[str, Any]) -> str:
    """The table printed at the end of ``morphq learn --goals``: one row per goal, totals."""
    names = summary["requirement"]
    head = " ".join(f"{k:>8}" for k in names)
    n_levels = max(len(g["levels"]) for g in summary["goals"])
    eps = " ".join(f"{'ep l' + str(j + 1):>6}" for j in range(n_levels))
    lines = [f"{head} {eps} {'end-to-end':>10} {'new evals':>9}  flag"]
    for g in summary["goals"]:
        budget = bool(g["levels"]) and g["levels"][-1].get("stop_reason") == "budget"
        vals = " ".join(f"{g['requirement'][k]:>8.4g}" for k in names)
        ep = " ".join(
            f"{g['levels'][j]['episodes'] if j < len(g['levels']) else '-':>6}"
            for j in range(n_levels)
        )
        lines.append(
            f"{vals} {ep} {fmt_share(g['end_to_end_success'], '.2%'):>10} {g['aero_evaluations']:>9}"
            + ("  last level out of budget" if budget else "")
        )
    lines.append(
        f"{summary['n_goals']} goals; end-to-end success min {fmt_share(summary['end_to_end_min'], '.2%')}, "
        f"mean {fmt_share(summary['end_to_end_mean'], '.2%')}, 100 % for "
        f"{summary['goals_with_full_success']} goals; final goal range "
        f"+-{summary['final_goal_range']:g}"
    )
    reused = sum(1 for g in summary["goals"] if g.get("reused"))
    lines.append(
        f"aerodynamic evaluations: {summary['aero_evaluations']} for the set (shared cache), "
        f"{summary['separate_runs_aero_evaluations']} for {summary['n_goals']} separate runs "
        f"of the same nodes, {summary['region_placement_aero_evaluations']} for separate runs "
        f"with the paper's node placement; {summary['wall_time_s']:.1f} s"
        f"{' this time (' + str(reused) + ' goal(s) reused)' if reused else ''}, "
        f"{summary['jobs']} worker(s)"
    )
    return "\n".join(lines)
