"""What the paper reports (Lampton, Valasek & Kumar 2011), for side-by-side comparison.

Table 3 lists the parameters; section 7.1 the figures of its Fig. 5 run. Quotations are from
the paper's text; where the paper gives a bound ("within 800 episodes"), the bound is stored.
"""

from __future__ import annotations

from typing import Any

__all__ = ["PAPER_FIGURES", "PAPER_LEVEL_EPISODES", "TABLE3", "lookup", "table3_rows"]

#: Table 3 of the paper: (parameter, paper's value, configuration key or None).
TABLE3: tuple[tuple[str, str, str | None], ...] = (
    ("gf (region shrink factor)", "0.20", "multiresolution.shrink"),
    ("M (levels)", "3", "multiresolution.levels"),
    ("goal g", "cl = 0.3", "goal.target"),
    ("initial range gr1", "0.025", "goal.initial_range"),
    ("learning rate alpha", "0.01", "learning.learning_rate"),
    ("discount gamma", "0.7", "learning.discount"),
    ("chord", "1 m", None),
    ("angle of attack", "2.0°", "problem.incidence"),
    ("episodes (per level)", "5000", "learning.episodes"),
    ("nodes [v1 v2 v3]", "[181 359 2003]", "grid.nodes"),
)

#: Episodes per level of the paper's Fig. 5 run (800, 800, then 3000 - 1600 = 1400).
PAPER_LEVEL_EPISODES: tuple[int, ...] = (800, 800, 1400)

#: Figures of the paper's section 7.1: (what, paper's value, summary.json key or None).
PAPER_FIGURES: tuple[tuple[str, str, str | None], ...] = (
    ("level 1: first pause at > 98 %", "within 200 episodes", "levels.0.first_success_episode"),
    ("level 1: episodes", "800", "levels.0.episodes"),
    ("level 2: episodes", "within 800", "levels.1.episodes"),
    ("level 3: first pause at > 98 %", "within 1400 episodes", "levels.2.first_success_episode"),
    ("total episodes (of 15000 allowed)", "3000", "total_episodes"),
    ("total nodes", "2543", "total_nodes"),
    (
        "state-action pairs",
        "'less than 3000' (abstract); 2N x 2543 = 10172 by eq. (5)",
        "total_state_action_pairs",
    ),
    ("final goal range", "±0.001", "final_goal_range"),
)


def lookup(doc: dict[str, Any], key: str) -> Any:
    """``doc`` at a dotted key (``levels.0.episodes``); None where absent."""
    cur: Any = doc
    for part in key.split("."):
        if isinstance(cur, list) and part.isdigit() and int(part) < len(cur):
            cur = cur[int(part)]
        elif isinstance(cur, dict) and part in cur:
            cur = cur[part]
        else:
            return None
    return cur


def table3_rows(config: dict[str, Any]) -> list[tuple[str, str, str]]:
    """Table 3 beside a configuration (as a dict): (parameter, paper, this run)."""
    rows = []
    for name, paper, key in TABLE3:
        value = lookup(config, key) if key else None
        if key == "goal.target" and value is not None:
            value = f"{lookup(config, 'goal.coefficient')} = {value:g}"
        elif key == "problem.incidence" and value is not None:
            value = f"{value:g}°"
        rows.append((name, paper, "-" if value is None else _text(value)))
    return rows


def _text(value: Any) -> str:
    if isinstance(value, list):
        return "[" + " ".join(_text(v) for v in value) + "]"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)
