"""Exporting a learned controller: a self-contained JSON document, or CSV lookup tables.

``morphq export RUN --format json`` writes everything a controller needs to run outside
morphq (schema ``morphq-controller`` version 1, documented in docs/control.md): the state axes,
the domain D, the fixed parameters, and per learned goal and level the nodes, the neighbour
table (eqs. 2-3), the greedy action of every node (eq. 6), the pseudogoal mask, the node value
the learner compared with the goal, and cl and cm at every node. ``docs/reference_controller.py``
runs it in plain Python (no numpy) and gives the same paths as :func:`morphq.learn.control.flight.control`
(tested). ``--format csv`` writes one lookup table per goal and level, plus ``goals.csv``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from morphq.experiment.control import MorphController

__all__ = ["EXPORT_FORMAT", "EXPORT_VERSION", "action_names", "controller_document", "write_csv"]

EXPORT_FORMAT = "morphq-controller"
EXPORT_VERSION = 1


def action_names(state: tuple[str, ...]) -> list[str]:
    """Names of the 2N actions in column order: ``<axis>-`` (left) then ``<axis>+`` (right)."""
    return [f"{a}{s}" for a in state for s in ("-", "+")]


def _floats(a: Any) -> list[Any]:
    out: list[Any] = np.asarray(a, dtype=np.float64).tolist()
    return out


def controller_document(ctl: MorphController) -> dict[str, Any]:
    """The JSON document of a controller (schema in docs/control.md)."""
    from morphq._version import __version__

    problem = ctl.config.problem
    fixed = {
        p: float(getattr(problem, p))
        for p in ("thickness", "camber", "camber_pos", "incidence")
        if p not in problem.state
    }
    goals = []
    for g in ctl.goals:
        levels = []
        for j, lev in enumerate(g.levels):
            levels.append(
                {
                    "level": j + 1,
                    "goal_range": float(lev.goal_range),
                    "max_steps": int(g.max_steps[j]),
                    "nodes": _floats(lev.nodes),
                    "neighbors": np.asarray(lev.neighbors, dtype=np.int64).tolist(),
                    "greedy": np.asarray(lev.greedy, dtype=np.int64).tolist(),
                    "pseudogoal": np.asarray(lev.goal, dtype=bool).tolist(),
                    "value": _floats(lev.values),
                    "cl": _floats(lev.cl),
                    "cm": _floats(lev.cm),
                }
            )
        goals.append(
            {
                "requirement": dict(g.requirement),
                "target": float(g.target),
                "final_range": float(g.final_range),
                "levels": levels,
            }
        )
    return {
        "format": EXPORT_FORMAT,
        "format_version": EXPORT_VERSION,
        "morphq_version": __version__,
        "state": list(ctl.state_names),
        "actions": action_names(ctl.state_names),
        "domain": {"lower": _floats(ctl.lower), "upper": _floats(ctl.upper)},
        "fixed": fixed,
        "aero": {"model": ctl.config.aero.model, "panels": ctl.config.aero.panels},
        "requirement": list(ctl.names),
        "first": ctl.first,
        "weight": ctl.weight,
        "tolerance": ctl.tolerance,
        "learned_range": {k: list(v) for k, v in ctl.learned_range.items()},
        "goals": goals,
    }


def write_json(ctl: MorphController, path: str | Path, what: str = "--out") -> Path:
    """Write :func:`controller_document` to ``path`` atomically, making its directory if
    missing; if the write fails (a full disk), the directories it made are removed and the
    one OSError names ``what`` and ``path`` (:func:`morphq._output.write_files`)."""
    from morphq._output import write_files
    from morphq.experiment.store.layout import json_safe

    p = Path(path)
    text = json.dumps(json_safe(controller_document(ctl)), allow_nan=False)
    write_files(p.parent, {p.name: text}, what)
    return p


def write_csv(ctl: MorphController, out_dir: str | Path) -> list[Path]:
    """Write ``goals.csv`` and one lookup table ``goal_<k>_level_<j>.csv`` per goal and level.

    A level's table has one row per node: ``node``, the state, ``pseudogoal`` (0/1),
    ``value``, ``cl``, ``cm``, ``greedy_action`` (its name, or empty), ``greedy_next`` (the
    node it leads to, -1 at a boundary or a pseudogoal), and one column per action with the
    neighbour's node index (-1: none). The files are written all or none
    (:func:`morphq._output.write_files`).
    """
    from morphq._output import csv_text, write_files

    names = action_names(ctl.state_names)
    texts: dict[str, str] = {}

    index: list[list[Any]] = [["goal", *ctl.names, "final_range", "levels", "files"]]
    for k, g in enumerate(ctl.goals):
        files = []
        for j, lev in enumerate(g.levels):
            rows: list[list[Any]] = [
                ["node", *ctl.state_names, "pseudogoal", "value", "cl", "cm", "greedy_action",
                 "greedy_next", *names]
            ]  # fmt: skip
            for s in range(lev.nodes.shape[0]):
                a = int(lev.greedy[s])
                nxt = -1 if (a < 0 or lev.goal[s]) else int(lev.neighbors[s, a])
                rows.append(
                    [
                        s,
                        *(f"{v:.17g}" for v in lev.nodes[s]),
                        int(lev.goal[s]),
                        f"{lev.values[s]:.17g}",
                        f"{lev.cl[s]:.17g}",
                        f"{lev.cm[s]:.17g}",
                        names[a] if a >= 0 else "",
                        nxt,
                        *(int(v) for v in lev.neighbors[s]),
                    ]
                )
            name = f"goal_{k:03d}_level_{j + 1}.csv"
            texts[name] = csv_text(rows)
            files.append(name)
        index.append(
            [k, *(g.requirement[n] for n in ctl.names), g.final_range, len(g.levels),
             " ".join(files)]
        )  # fmt: skip
    texts["goals.csv"] = csv_text(index)
    return write_files(out_dir, texts)  # all or none
