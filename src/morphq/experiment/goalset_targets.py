"""What a goal set is: its goals, their directories, and whether the box reaches them.

The goals of ``morphq learn --goals`` (:func:`parse_goal_range`, :func:`goal_set_config`), the
configuration of each (:func:`goal_config`), the reachability check on the level-1 nodes that
every goal shares (:func:`check_reachable`) and the files of a goal-set run directory
(:data:`GOAL_SET_KIND`, :func:`goal_dir_name`, :func:`node_coefficients`). Learning the set is
:func:`morphq.experiment.goalset.learn_goals`, which re-exports these names.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from morphq._validate import check_distinct, parse_number
from morphq.airfoil.config import ExperimentConfig

__all__ = [
    "COEFFICIENTS_NAME",
    "CONDITIONS_KIND",
    "GOAL_SET_KIND",
    "REFINED_KEYS",
    "check_reachable",
    "check_refined",
    "goal_config",
    "goal_dir_name",
    "goal_set_config",
    "level1_coefficients",
    "node_coefficients",
    "parse_goal_range",
    "reachable_mask",
    "reachable_ranges",
]

GOAL_SET_KIND = "goal_set"
#: The ``kind`` of a run directory holding goal sets learned at several incidences.
CONDITIONS_KIND = "flight_conditions"
COEFFICIENTS_NAME = "coefficients.npz"


def goal_dir_name(index: int) -> str:
    """Directory of goal ``index`` (from 0) in a goal-set run: ``goal_<k>`` (3 digits)."""
    return f"goal_{index:03d}"


def parse_goal_range(text: str, *, option: str = "--goals") -> tuple[float, ...]:
    """Parse ``"0.3:0.9:0.01"`` (start:stop:step, stop included) or ``"0.3,0.45,0.6"``.

    Values are rounded to 10 decimals so that ``0.3 + 7 * 0.01`` is 0.37.

    Raises
    ------
    ValueError
        For a malformed item, a step <= 0, stop < start, or more than 10000 goals.
    """
    out: list[float] = []
    for item in str(text).split(","):
        part = item.strip()
        try:
            if ":" in part:
                bits = part.split(":")
                if len(bits) != 3:
                    raise ValueError
                a, b, step = (parse_number(x) for x in bits)
                if not (math.isfinite(a) and math.isfinite(b) and step > 0 and b >= a):
                    raise ValueError
                count = math.floor((b - a) / step + 1e-9) + 1
                if count > 10_000:
                    raise ValueError(f"{option}: {part!r} gives {count} goals, at most 10000")
                out.extend(round(a + k * step, 10) for k in range(count))
            else:
                v = parse_number(part)
                if not math.isfinite(v):
                    raise ValueError
                out.append(v)
        except ValueError as exc:
            if str(exc).startswith(option):
                raise
            raise ValueError(
                f"{option} takes start:stop:step (stop included, step > 0) or values separated "
                f"by commas, e.g. 0.3:0.9:0.01, got {text!r}"
            ) from None
    return check_distinct(out, f"{option} must not repeat a goal, got {text!r}")


def goal_set_config(
    config: ExperimentConfig,
    targets: Sequence[float],
    second_targets: Sequence[float] = (),
    *,
    placement: str = "domain",
) -> ExperimentConfig:
    """``config`` with the goal set ``targets`` (and ``second_targets``) and the node placement."""
    goal = dataclasses.replace(
        config.goal, targets=tuple(targets), second_targets=tuple(second_targets)
    )
    grid = config.grid
    if placement != grid.placement and grid.method != "lattice":
        grid = dataclasses.replace(grid, placement=placement)  # type: ignore[arg-type]
    return dataclasses.replace(config, goal=goal, grid=grid)


def goal_config(
    config: ExperimentConfig,
    requirement: dict[str, float],
    refined: dict[str, Any] | None = None,
) -> ExperimentConfig:
    """The single-goal configuration of one requirement of a goal set.

    ``refined`` (:func:`check_refined`) is what a goal learned on demand at tolerances tighter
    than the set's goal region changes: ``initial_range`` (its gr_1, and so every level's goal
    range), ``second_weight`` (its weight of the second coefficient) and ``finer_nodes`` (a
    factor on the node count of every level after the first, which all goals share).
    """
    goal = config.goal
    kwargs: dict[str, Any] = {"target": requirement[goal.coefficient], "targets": ()}
    kwargs["second_targets"] = ()
    if goal.second_coefficient:
        kwargs["second_target"] = requirement[goal.second_coefficient]
    refined = check_refined(refined)
    for key in ("initial_range", "second_weight"):
        if key in refined:
            kwargs[key] = refined[key]
    out = dataclasses.replace(config, goal=dataclasses.replace(goal, **kwargs))
    if "finer_nodes" in refined:
        k = refined["finer_nodes"]
        nodes = (out.grid.nodes[0], *(k * n for n in out.grid.nodes[1:]))
        out = dataclasses.replace(out, grid=dataclasses.replace(out.grid, nodes=nodes))
    return out


#: What a goal learned on demand may change of the set's configuration (:func:`goal_config`).
REFINED_KEYS = ("initial_range", "second_weight", "finer_nodes")


def check_refined(refined: Any) -> dict[str, Any]:
    """A goal's refinement (``{"initial_range": gr, "second_weight": w, "finer_nodes": k}``,
    any of them), checked: as recorded in summary.json it is read from disk.

    Raises
    ------
    ValueError
        For anything but a mapping of those keys to a number > 0 (``finer_nodes``: an
        integer from 2 to 64).
    """
    if refined is None:
        return {}
    if not isinstance(refined, dict) or any(k not in REFINED_KEYS for k in refined):
        raise ValueError(
            f"a goal's refinement is a mapping of {', '.join(REFINED_KEYS)}, got {refined!r}"
        )
    out: dict[str, Any] = {}
    for key in ("initial_range", "second_weight"):
        if key in refined:
            w = refined[key]
            if isinstance(w, bool) or not isinstance(w, (int, float)) or not (0 < w < math.inf):
                raise ValueError(f"refined {key} must be a number > 0, got {w!r}")
            out[key] = float(w)
    if "finer_nodes" in refined:
        n = refined["finer_nodes"]
        if isinstance(n, bool) or not isinstance(n, int) or not (2 <= n <= 64):
            raise ValueError(f"refined finer_nodes must be an integer from 2 to 64, got {n!r}")
        out["finer_nodes"] = n
    return out


def level1_coefficients(config: ExperimentConfig, aero: Any, seed: int) -> dict[str, Any]:
    """cl and cm on the level-1 nodes and D's corners (the nodes are the same for every goal)."""
    from morphq.airfoil.problem import full_parameters
    from morphq.learn.level import first_level_nodes

    lower = np.asarray(config.problem.lower, dtype=np.float64)
    upper = np.asarray(config.problem.upper, dtype=np.float64)
    nodes = first_level_nodes(config, seed)
    corners = np.array(np.meshgrid(*zip(lower, upper, strict=True))).reshape(lower.size, -1).T
    c_nodes = aero.coefficients(full_parameters(nodes, config.problem))
    c_corners = aero.coefficients(full_parameters(corners, config.problem))
    return {
        "nodes": nodes,
        "cl": np.asarray(c_nodes.cl),
        "cm": np.asarray(c_nodes.cm),
        "cl_all": np.concatenate([c_nodes.cl, c_corners.cl]),
        "cm_all": np.concatenate([c_nodes.cm, c_corners.cm]),
    }


def reachable_ranges(level1: dict[str, Any]) -> dict[str, list[float]]:
    """Range of cl and cm over the box, from the level-1 nodes and D's corners."""
    return {
        name: [float(np.min(level1[f"{name}_all"])), float(np.max(level1[f"{name}_all"]))]
        for name in ("cl", "cm")
    }


def reachable_mask(
    config: ExperimentConfig, requirements: Sequence[dict[str, float]], level1: dict[str, Any]
) -> list[bool]:
    """Whether the box can meet each requirement, judged on the level-1 nodes and D's corners.

    A requirement is kept when (a) some level-1 node lies within gr_1 of it in the learner's
    distance (what learning needs: a level-1 pseudogoal), and (b) for a requirement on two
    coefficients, each coefficient's own range over the box holds it: among the level-1
    nodes and corners whose *other* coefficient lies within gr_1 of its required value, the
    coefficient spans the required value (widened by the final goal range, the default
    tolerance of ``morphq control``). The weighted distance alone would admit a cm error of
    gr_1 / w (0.1 for gr_1 = 0.025, w = 0.25), far outside the tolerance a pair is judged at.
    """
    from morphq.airfoil.requirements import requirement_distance

    goal = config.goal
    gr1 = float(goal.initial_range)
    tol = float(config.goal_ranges()[-1])
    out = []
    for req in requirements:
        d = requirement_distance(
            level1["cl"], level1["cm"], req, first=goal.coefficient, weight=goal.second_weight
        )
        ok = bool(np.any(d <= gr1))
        if ok and len(req) > 1:
            ok = all(_spans(level1, req, name, gr1, tol) for name in req)
        out.append(ok)
    return out


def _spans(
    level1: dict[str, Any], req: dict[str, float], name: str, gr1: float, tol: float
) -> bool:
    """Whether coefficient ``name`` spans its required value where the others are met."""
    near = np.ones(np.shape(level1[f"{name}_all"]), dtype=bool)
    for other, value in req.items():
        if other != name:
            near &= np.abs(np.asarray(level1[f"{other}_all"]) - value) <= gr1
    if not near.any():
        return False
    c = np.asarray(level1[f"{name}_all"])[near]
    return bool(c.min() - tol <= req[name] <= c.max() + tol)


def check_reachable(
    config: ExperimentConfig, requirements: Sequence[dict[str, float]], level1: dict[str, Any]
) -> None:
    """Refuse a goal that the box cannot meet (before anything is learned; :func:`reachable_mask`).

    Raises
    ------
    ValueError
        Naming the first such goal, the range of its coefficient(s) over the box and the goal
        range gr_1 the learner needs a level-1 node within.
    """
    goal = config.goal
    ranges = reachable_ranges(level1)
    mask = reachable_mask(config, requirements, level1)
    bad = [req for req, ok in zip(requirements, mask, strict=True) if not ok]
    if bad:
        names = list(bad[0])
        what = ", ".join(f"{k} = {v:g}" for k, v in bad[0].items())
        spans = "; ".join(f"{k} spans [{ranges[k][0]:.3f}, {ranges[k][1]:.3f}]" for k in names)
        pair = (
            f", or no shape whose {names[0]} is within it has {names[1]} near the required value"
            if len(names) > 1
            else ""
        )
        raise ValueError(
            f"{len(bad)} of {len(requirements)} goal(s) out of reach of the box, first: {what}: "
            f"no level-1 node lies within goal.initial_range = {goal.initial_range:g} of it"
            f"{pair} ({spans} over D, from the level-1 nodes and D's corners)"
        )


def node_coefficients(
    goal_dir: str | Path, levels: int | Sequence[int]
) -> list[dict[str, NDArray[np.float64]]]:
    """cl and cm at every node of each level of one goal, from its ``coefficients.npz``.

    ``levels`` is the number of levels, or each level's node count: then every array's header
    is checked against it before anything is loaded
    (:func:`morphq.experiment.store.npz.read_archive`).
    """
    from morphq.experiment.store.npz import read_archive

    counts = [-1] * levels if isinstance(levels, int) else [int(n) for n in levels]
    expected = {
        f"{c}_{j}": ("*", (n,)) for j, n in enumerate(counts, start=1) for c in ("cl", "cm")
    }
    data = read_archive(Path(goal_dir) / COEFFICIENTS_NAME, expected, extra_ok=True)
    return [
        {
            "cl": np.asarray(data[f"cl_{j}"], dtype=np.float64),
            "cm": np.asarray(data[f"cm_{j}"], dtype=np.float64),
        }
        for j in range(1, len(counts) + 1)
    ]
