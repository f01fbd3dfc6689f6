"""Three- and four-parameter states: is it the graph or the learning? (docs/dimensions.md)

Reads the run directories of studies (``<study>/seed<N>/``, written by ``morphq study`` or
``experiments/dimensions_studies.py``) and prints, for each study, one Markdown row per level of
its first run:

- nodes, pseudogoals and goal range gr_j;
- the region R_j: its width per state axis as a fraction of D's (first run), and its volume
  fraction (median over the runs);
- **reachable**: the share of non-goal nodes from which some pseudogoal can be reached at all
  on the directional-neighbour graph (a backwards breadth-first search from the pseudogoals,
  any number of steps): what the graph itself allows;
- **Q\\* success**: the exact greedy success, from every non-goal node and within the step
  limit, of the optimal action values by value iteration (:func:`morphq.learn.value_iteration.value_iteration`)
  on the level's real graph and rewards, for several discounts: what the best policy of
  Q-learning's objective allows;
- **learned**: the exact greedy success of the learned Q of every run, median [min, max] over
  the runs, from every non-goal node and from the entry nodes only (the nodes the
  hierarchical controller enters the level at).

With a randomised generator (scrambled Halton) every run has its own node sets, and every
column is a median [min, max] over the runs' graphs; with one graph for all runs the graph
columns come from it. Boundaries are treated as noted (as in experiments/reproduce_analysis.py).

Usage::

    python experiments/dimensions_analysis.py /tmp/dim/s/q4 /tmp/dim/s/four_params \
        [--gammas 0.7,0.9,0.97,0.99]
"""

from __future__ import annotations

import argparse
import sys
from collections import deque
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from morphq.experiment.results import load_result
from morphq.grid.nearest import nearest_nodes
from morphq.learn.mdp import make_mdp
from morphq.learn.qlearning import rollout_outcomes
from morphq.learn.qlearning_python import Agent
from morphq.learn.records import ExperimentResult, LevelResult
from morphq.learn.value_iteration import value_iteration


def reachable(neighbors: NDArray[np.int64], goal: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """Nodes from which a pseudogoal can be reached by some sequence of existing moves."""
    n = neighbors.shape[0]
    src, _ = np.nonzero((neighbors >= 0) & ~goal[:, None])
    dst = neighbors[(neighbors >= 0) & ~goal[:, None]]
    preds: list[list[int]] = [[] for _ in range(n)]
    for a, b in zip(src.tolist(), dst.tolist(), strict=True):
        preds[b].append(a)
    seen = goal.copy()
    queue = deque(np.flatnonzero(goal).tolist())
    while queue:
        b = queue.popleft()
        for a in preds[b]:
            if not seen[a]:
                seen[a] = True
                queue.append(a)
    return seen


def exact_success(
    level: LevelResult, q: NDArray[np.float64], starts: NDArray[np.int64], steps: int
) -> float:
    """Greedy success of ``q`` from ``starts`` (every boundary noted)."""
    if starts.size == 0:
        return float("nan")
    noted = np.ascontiguousarray(level.neighbors < 0)
    q = np.ascontiguousarray(np.where(np.isfinite(q), q, -1e300))
    out, _, _ = rollout_outcomes(Agent(q, noted, level.neighbors, level.goal), starts, steps)
    return float(np.mean(out == 1))


def q_star(level: LevelResult, target: float, gamma: float) -> NDArray[np.float64]:
    mdp = make_mdp(level.values, level.neighbors, target, level.goal_range)
    q = value_iteration(mdp, gamma, tol=1e-12, max_iter=10**6)
    return np.where(level.neighbors < 0, -np.inf, q)


def entry_nodes(run: ExperimentResult) -> list[NDArray[np.int64]]:
    """For each level, the distinct nodes the hierarchical controller enters it at."""
    lo, hi = run.domain
    entries = [np.arange(run.levels[0].nodes.shape[0], dtype=np.int64)]
    for a, b in zip(run.levels[:-1], run.levels[1:], strict=True):
        out, _, end = rollout_outcomes(
            Agent(
                np.ascontiguousarray(a.q),
                np.ascontiguousarray(a.neighbors < 0),
                a.neighbors,
                a.goal,
            ),
            entries[-1],
            run.config.level_learning(a.level).max_steps,
        )
        ends = end[out == 1]
        if ends.size == 0:
            entries.append(np.zeros(0, dtype=np.int64))
            continue
        nxt = np.asarray(nearest_nodes(b.nodes, a.nodes[ends], lo, hi), dtype=np.int64)
        entries.append(np.unique(nxt.reshape(-1)))
    return entries


def _mmm(values: list[float]) -> str:
    arr = np.asarray(values, dtype=float)
    arr = arr[np.isfinite(arr)]
    if arr.size == 0:
        return "-"
    med, lo, hi = 100 * np.median(arr), 100 * arr.min(), 100 * arr.max()
    return f"{med:.1f}" if lo == hi else f"{med:.1f} [{lo:.1f}, {hi:.1f}]"


def analyse(study: Path, gammas: list[float]) -> None:
    dirs = sorted(study.glob("seed*"), key=lambda p: int(p.name[4:]))
    runs = [load_result(p) for p in dirs]
    if not runs:
        print(f"no seed<N> run directories in {study}", file=sys.stderr)
        return
    first = runs[0]
    cfg = first.config
    g = cfg.goal.target
    lo, hi = first.domain
    width = hi - lo
    same_graphs = all(
        len(r.levels) == len(first.levels)
        and all(
            np.array_equal(a.nodes, b.nodes) for a, b in zip(r.levels, first.levels, strict=False)
        )
        for r in runs[1:]
    )
    print(
        f"\n#### {study.name}: {len(runs)} runs, state {list(cfg.problem.state)}, "
        f"nodes {list(cfg.grid.nodes)}, grid {cfg.grid.method}, learning rate "
        f"{cfg.learning.learning_rate}, discount {cfg.learning.discount}, carry-over "
        f"{cfg.multiresolution.carry_over}, margin {cfg.multiresolution.margin}; "
        f"{'one graph for all runs' if same_graphs else 'a graph per run'}\n"
    )
    print(
        "| level | nodes | pseudogoals | gr_j | region width / D per axis | region volume / D | "
        "reachable | "
        + " | ".join(f"Q* success, gamma {x:g}" for x in gammas)
        + " | learned, all non-goal starts | learned, entry nodes |"
    )
    print("|---|---|---|---|---|---|---|" + "---|" * len(gammas) + "---|---|")
    entries = [entry_nodes(r) for r in runs]
    for j, lev in enumerate(first.levels):
        steps = cfg.level_learning(lev.level).max_steps
        frac = (lev.region[1] - lev.region[0]) / width
        cols: dict[str, list[float]] = {k: [] for k in ("pg", "vol", "reach", "all", "ent")}
        vi: list[list[float]] = [[] for _ in gammas]
        for run, ent in zip(runs, entries, strict=True):
            if j >= len(run.levels):
                continue
            rl = run.levels[j]
            ng = np.flatnonzero(~rl.goal).astype(np.int64)
            cols["pg"].append(float(rl.goal.sum()))
            cols["vol"].append(float(np.prod((rl.region[1] - rl.region[0]) / width)))
            if not rl.goal.any():  # no pseudogoal: nothing can succeed
                for k in ("reach", "all", "ent"):
                    cols[k].append(0.0)
                for lst in vi:
                    lst.append(0.0)
                continue
            if same_graphs and run is not first:
                pass  # one graph: the graph columns come from the first run only
            else:
                cols["reach"].append(float(np.mean(reachable(rl.neighbors, rl.goal)[ng])))
                for lst, gm in zip(vi, gammas, strict=True):
                    lst.append(exact_success(rl, q_star(rl, g, gm), ng, steps))
            cols["all"].append(exact_success(rl, rl.q, ng, steps))
            e = ent[j][~rl.goal[ent[j]]]
            cols["ent"].append(exact_success(rl, rl.q, e, steps) if e.size else 1.0)
        pg = np.asarray(cols["pg"])
        vol = np.asarray(cols["vol"])
        pg_text = (
            f"{np.median(pg):.0f}"
            if pg.min() == pg.max()
            else f"{np.median(pg):.0f} [{pg.min():.0f}, {pg.max():.0f}]"
        )
        print(
            f"| {lev.level} | {lev.nodes.shape[0]} | {pg_text} | {lev.goal_range:.4g} | "
            + ", ".join(f"{f:.2f}" for f in frac)
            + f" | {np.median(vol):.3f} | {_mmm(cols['reach'])} % | "
            + " | ".join(f"{_mmm(lst)} %" for lst in vi)
            + f" | {_mmm(cols['all'])} % | {_mmm(cols['ent'])} % |"
        )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("studies", nargs="+", help="study directories holding seed<N>/ runs")
    ap.add_argument("--gammas", default="0.7,0.9,0.97,0.99")
    args = ap.parse_args(argv)
    gammas = [float(x) for x in args.gammas.split(",")]
    for study in args.studies:
        analyse(Path(study), gammas)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
