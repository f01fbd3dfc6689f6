"""Why the paper's settings fall short here: value iteration and greedy-rollout failures.

Reads the run directories of a study (``<study>/seed<N>/``, written by ``morphq study``) and
prints Markdown tables for docs/reproduction.md:

1. The optimum itself: Q* by value iteration (:func:`morphq.learn.value_iteration.value_iteration`) on each
   level's real graph and rewards, for several discounts, and the exact success of its greedy
   policy from every non-goal node of the level (step limit of the run's config), with the
   failures classified (2-cycles straddling the goal band, longer cycles, boundary moves, step
   limit without a cycle).
2. What was learned: for each run, the exact success of the learned greedy policy from every
   non-goal node (what the Monte Carlo test estimates) and from the *entry nodes* only (the
   level-j nodes the hierarchical controller hands over to, starting from every level-1 node),
   the same failure classes, and the share of greedy actions equal to Q*'s.
3. Why learning is slow with the paper's step size: Q updates per (non-goal) state-action
   pair and the fraction ``(1 - lr)**k`` of an initial error left after k updates.
4. The carry-over: the initial Q of the last level rebuilt from the previous level's learned
   Q (idw, scaled, zero) compared with that level's Q*: ratio of median magnitudes, greedy
   agreement and greedy success of the initial table.

Boundaries: the level files do not store the noted-boundary table, so rollouts here treat
every boundary as noted (an agent that has met them all; with epsilon = 1 over hundreds of
episodes nearly every boundary of a visited node is met).

Usage::

    python experiments/reproduce_analysis.py /tmp/repro/paper [--gammas 0.5,0.7,0.8,0.9,0.95]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections import Counter
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from morphq.experiment.results import load_result
from morphq.grid.nearest import nearest_nodes
from morphq.learn.mdp import make_mdp
from morphq.learn.qlearning import greedy_policy, rollout_outcomes
from morphq.learn.qlearning_python import Agent
from morphq.learn.records import ExperimentResult, LevelResult
from morphq.learn.refine import carry_over, spacing_ratio
from morphq.learn.value_iteration import value_iteration


def classify(
    pi: NDArray[np.int64],
    neighbors: NDArray[np.int64],
    goal: NDArray[np.bool_],
    values: NDArray[np.float64],
    target: float,
    goal_range: float,
    starts: NDArray[np.int64],
    max_steps: int,
) -> tuple[Counter[str], Counter[tuple[int, ...]]]:
    """Outcome class of the greedy walk of ``pi`` from each start, and the cycles met."""
    kinds: Counter[str] = Counter()
    cycles: Counter[tuple[int, ...]] = Counter()
    for s0 in starts:
        s = int(s0)
        seen: dict[int, int] = {}
        path: list[int] = []
        kind = "step limit"
        for _ in range(max_steps + 1):
            if goal[s]:
                kind = "success"
                break
            if s in seen:
                cyc = tuple(path[seen[s] :])
                lo, hi = values[list(cyc)].min(), values[list(cyc)].max()
                straddle = lo < target - goal_range and hi > target + goal_range
                if len(cyc) == 2:
                    kind = "2-cycle straddling the band" if straddle else "2-cycle, one side"
                else:
                    kind = "longer cycle"
                cycles[tuple(sorted(cyc))] += 1
                break
            if len(path) == max_steps:
                break
            seen[s] = len(path)
            path.append(s)
            a = int(pi[s])
            if a < 0 or neighbors[s, a] < 0:
                kind = "boundary move"
                break
            s = int(neighbors[s, a])
        kinds[kind] += 1
    return kinds, cycles


def q_star(level: LevelResult, target: float, gamma: float) -> NDArray[np.float64]:
    mdp = make_mdp(level.values, level.neighbors, target, level.goal_range)
    q = value_iteration(mdp, gamma, tol=1e-13, max_iter=10**6)
    return np.ascontiguousarray(np.where(level.neighbors < 0, -np.inf, q))


def success(
    level: LevelResult, q: NDArray[np.float64], starts: NDArray[np.int64], steps: int
) -> float:
    if starts.size == 0:
        return float("nan")
    noted = np.ascontiguousarray(level.neighbors < 0)
    q = np.ascontiguousarray(np.where(np.isfinite(q), q, -1e300))
    out, _, _ = rollout_outcomes(Agent(q, noted, level.neighbors, level.goal), starts, steps)
    return float(np.mean(out == 1))


def policy(level: LevelResult, q: NDArray[np.float64]) -> NDArray[np.int64]:
    q = np.ascontiguousarray(np.where(np.isfinite(q), q, -1e300))
    return greedy_policy(q, np.ascontiguousarray(level.neighbors < 0))


def entry_nodes(run: ExperimentResult) -> list[NDArray[np.int64]]:
    """For each level, the distinct nodes the hierarchical controller enters it at."""
    lo, hi = run.domain
    entries = [np.arange(run.levels[0].nodes.shape[0], dtype=np.int64)]
    for a, b in zip(run.levels[:-1], run.levels[1:], strict=True):
        noted = np.ascontiguousarray(a.neighbors < 0)
        out, _, end = rollout_outcomes(
            Agent(np.ascontiguousarray(a.q), noted, a.neighbors, a.goal),
            entries[-1],
            run.config.level_learning(a.level).max_steps,
        )
        ends = end[out == 1]
        nxt = np.asarray(nearest_nodes(b.nodes, a.nodes[ends], lo, hi), dtype=np.int64)
        entries.append(np.unique(nxt.reshape(-1)))
    return entries


def fmt_kinds(kinds: Counter[str]) -> str:
    bad = {k: v for k, v in kinds.items() if k != "success"}
    return ", ".join(f"{k} {v}" for k, v in sorted(bad.items())) or "none"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("study", help="study directory holding seed<N>/ run directories")
    ap.add_argument("--gammas", default="0.5,0.7,0.8,0.9,0.95,0.97,0.99")
    args = ap.parse_args(argv)
    runs = [
        load_result(p)
        for p in sorted(Path(args.study).glob("seed*"), key=lambda p: int(p.name[4:]))
    ]
    if not runs:
        print(f"no seed<N> run directories in {args.study}", file=sys.stderr)
        return 2
    gammas = [float(g) for g in args.gammas.split(",")]
    cfg = runs[0].config
    g = cfg.goal.target

    # learning settings of each level (a per-level list is resolved; scalars apply to all)
    def steps_of(level: int) -> int:
        return cfg.level_learning(level).max_steps

    def gamma_of(level: int) -> float:
        return cfg.level_learning(level).discount

    def lr_of(level: int) -> float:
        return cfg.level_learning(level).learning_rate

    def shown(value: object) -> str:
        return f"{value:g}" if isinstance(value, float) else str(list(value))  # type: ignore[call-overload]

    gamma0_text = shown(cfg.learning.discount)
    lr_text = shown(cfg.learning.learning_rate)
    same = all(
        np.array_equal(r.levels[j].nodes, runs[0].levels[j].nodes)
        for r in runs
        for j in range(min(len(r.levels), len(runs[0].levels)))
    )
    print(
        f"study {args.study}: {len(runs)} runs, config {cfg.name!r}, "
        f"level graphs identical across seeds: {same}\n"
    )

    # 1. value iteration on the real graphs
    print("### 1. Value iteration: greedy success of Q* from every non-goal node\n")
    print("| level | nodes | pseudogoals | " + " | ".join(f"gamma {x:g}" for x in gammas) + " |")
    print("|---|---|---|" + "---|" * len(gammas))
    first = runs[0]
    for lev in first.levels:
        nongoal = np.flatnonzero(~lev.goal).astype(np.int64)
        cells = []
        for gm in gammas:
            qs = q_star(lev, g, gm)
            cells.append(f"{100 * success(lev, qs, nongoal, steps_of(lev.level)):.2f} %")
        print(
            f"| {lev.level} | {lev.nodes.shape[0]} | {int(lev.goal.sum())} | "
            + " | ".join(cells)
            + " |"
        )
    print()
    for lev in first.levels:
        nongoal = np.flatnonzero(~lev.goal).astype(np.int64)
        for gm in gammas:
            qs = q_star(lev, g, gm)
            kinds, cycles = classify(
                policy(lev, qs),
                lev.neighbors,
                lev.goal,
                lev.values,
                g,
                lev.goal_range,
                nongoal,
                steps_of(lev.level),
            )
            if sum(v for k, v in kinds.items() if k != "success"):
                ex = ", ".join(
                    "("
                    + "; ".join(
                        f"t {lev.nodes[i, 0]:.2f} m {lev.nodes[i, 1]:.4f} cl {lev.values[i]:.4f}"
                        for i in c
                    )
                    + f") x{n}"
                    for c, n in cycles.most_common(2)
                )
                print(
                    f"- level {lev.level}, gamma {gm:g}: failing starts: {fmt_kinds(kinds)}; cycles: {ex} "
                    f"(band {g - lev.goal_range:.4f}-{g + lev.goal_range:.4f})"
                )
    print()

    # 2. learned Q per seed
    print(
        f"### 2. Learned greedy policies (exact, all non-goal nodes vs entry nodes; Q* at gamma {gamma0_text})\n"
    )
    print(
        "| seed | level | stop | exact success, all non-goal starts | failures (all starts) | entry nodes | success from entry nodes | same action as Q* |"
    )
    print("|---|---|---|---|---|---|---|---|")
    qstars = {lev.level: q_star(lev, g, gamma_of(lev.level)) for lev in first.levels}
    summary_rows: dict[int, list[tuple[float, float]]] = {}
    for run in runs:
        entries = entry_nodes(run)
        for lev, ent in zip(run.levels, entries, strict=True):
            nongoal = np.flatnonzero(~lev.goal).astype(np.int64)
            ent_ng = ent[~lev.goal[ent]]
            pi = policy(lev, lev.q)
            steps = steps_of(lev.level)
            kinds, _ = classify(
                pi, lev.neighbors, lev.goal, lev.values, g, lev.goal_range, nongoal, steps
            )
            s_all = success(lev, lev.q, nongoal, steps)
            s_ent = success(lev, lev.q, ent_ng, steps) if ent_ng.size else 1.0
            agree = (
                float(np.mean(policy(lev, qstars[lev.level])[nongoal] == pi[nongoal]))
                if same
                else float("nan")
            )
            summary_rows.setdefault(lev.level, []).append((s_all, s_ent))
            print(
                f"| {run.seed} | {lev.level} | {lev.stop_reason} | {100 * s_all:.1f} % | "
                f"{fmt_kinds(kinds)} | {ent.size} ({ent_ng.size} non-goal) | {100 * s_ent:.1f} % | {100 * agree:.0f} % |"
            )
    print()
    for j, rows in summary_rows.items():
        arr = np.array(rows)
        print(
            f"- level {j}: success from all non-goal starts median {100 * np.median(arr[:, 0]):.1f} % "
            f"[{100 * arr[:, 0].min():.1f}, {100 * arr[:, 0].max():.1f}]; from entry nodes median "
            f"{100 * np.median(arr[:, 1]):.1f} % [{100 * arr[:, 1].min():.1f}, {100 * arr[:, 1].max():.1f}]"
        )
    # distance to the goal of failing uniform starts vs entry nodes, last level
    lev = first.levels[-1]
    ent = entry_nodes(first)[-1]
    nongoal = np.flatnonzero(~lev.goal).astype(np.int64)
    noted = np.ascontiguousarray(lev.neighbors < 0)
    out, _, _ = rollout_outcomes(
        Agent(np.ascontiguousarray(lev.q), noted, lev.neighbors, lev.goal),
        nongoal,
        steps_of(lev.level),
    )
    fail = nongoal[out != 1]
    d = np.abs(lev.values - g)
    if fail.size:
        print(
            f"- seed {first.seed}, level {lev.level}: |cl - g| of failing starts median {np.median(d[fail]):.4f} "
            f"[{d[fail].min():.4f}, {d[fail].max():.4f}]; of entry nodes median {np.median(d[ent]):.4f} "
            f"[{d[ent].min():.4f}, {d[ent].max():.4f}]; of all non-goal nodes median {np.median(d[nongoal]):.4f}"
        )
    print()

    # 3. updates per state-action pair
    print(f"### 3. Q updates per non-goal state-action pair (learning rate {lr_text})\n")
    print(
        "| level | pairs | updates per pair, median [min, max] | (1 - lr)^k left of an initial error |"
    )
    print("|---|---|---|---|")
    for j, lev in enumerate(first.levels):
        pairs = int(np.count_nonzero((lev.neighbors >= 0) & ~lev.goal[:, None]))
        k = np.array([r.levels[j].q_updates / pairs for r in runs if j < len(r.levels)])
        print(
            f"| {lev.level} | {pairs} | {np.median(k):.1f} [{k.min():.1f}, {k.max():.1f}] | "
            f"{(1 - lr_of(lev.level)) ** np.median(k):.2f} |"
        )
    print()

    # 4. carry-over into the last level
    if len(first.levels) >= 2:
        a, b = first.levels[-2], first.levels[-1]
        gamma0, steps = gamma_of(b.level), steps_of(b.level)
        lo, hi = first.domain
        ratio = spacing_ratio(a.nodes.shape[0], a.region, b.nodes.shape[0], b.region)
        print(
            f"### 4. Carry-over into level {b.level} (seed {first.seed}; spacing ratio new/old {ratio:.3f})\n"
        )
        print(
            f"| scheme | median abs(Q0) / median abs(Q*) at gamma {gamma0:g} | same greedy action as Q* | greedy success of Q0 |"
        )
        print("|---|---|---|---|")
        ng = np.flatnonzero(~b.goal).astype(np.int64)
        valid = (b.neighbors >= 0) & ~b.goal[:, None]
        qs = qstars[b.level] if same else q_star(b, g, gamma0)
        pis = policy(b, qs)
        for scheme in ("idw", "scaled", "zero"):
            q0 = carry_over(
                scheme,
                a,
                b.nodes,
                lo,
                hi,
                k=first.config.multiresolution.idw_neighbors,
                ratio=ratio,
            )
            mag = np.median(np.abs(q0[valid])) / np.median(np.abs(qs[valid]))
            agree = np.mean(policy(b, q0)[ng] == pis[ng])
            print(
                f"| {scheme} | {mag:.2f} | {100 * agree:.0f} % | {100 * success(b, q0, ng, steps):.1f} % |"
            )
        print()
        print(
            f"### 5. Carry-over of a *converged* level {a.level} (its Q*) into level {b.level}, "
            f"against level {b.level}'s Q*\n"
        )
        print(
            "| gamma | scheme | max Q0 / max Q* | pairs with Q0 > Q* + 1e-4 | greedy success of Q0 |"
        )
        print("|---|---|---|---|---|")
        for gm in sorted({0.7, 0.9, gamma0}):
            qa = np.where(np.isfinite(q_star(a, g, gm)), q_star(a, g, gm), 0.0)
            qb = q_star(b, g, gm)
            for scheme in ("idw", "scaled", "zero"):
                q0 = carry_over(
                    scheme,
                    dataclasses.replace(a, q=qa),
                    b.nodes,
                    lo,
                    hi,
                    k=first.config.multiresolution.idw_neighbors,
                    ratio=ratio,
                )
                over = np.mean(q0[valid] > qb[valid] + 1e-4)
                mx = q0[valid].max() / qb[valid].max()
                print(
                    f"| {gm:g} | {scheme} | {mx:.2f} | {100 * over:.0f} % | "
                    f"{100 * success(b, q0, ng, steps):.1f} % |"
                )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
