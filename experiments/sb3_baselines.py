"""Stable-Baselines3 agents beside morphq's own learner, on one level's node graph.

For each seed and level, morphq learns the run (``run_experiment(load_config(config), seed)``)
and the SB3 agents (PPO, sb3-contrib's MaskablePPO, DQN) learn the same level through the
registered Gymnasium env ``morphq/<Config>-L<j>-v0`` (the same nodes, neighbour table, eq. (10)
rewards, pseudogoals and step limit). Every agent is scored the same way: its greedy
(deterministic) policy rolled out once from every non-goal node of the level, a success being
a pseudogoal within ``learning.max_steps`` moves (a boundary move leaves the state unchanged,
so a deterministic policy that picks one fails). morphq's score is the same rollout of its
learned Q table (:func:`morphq.learn.qlearning.rollout_outcomes`).

Same number of environment steps: morphq's steps on a level are its Q updates (one per move);
each SB3 agent is scored when it has taken exactly that many steps, and again at the end of
its own budget (``--steps``). DQN learns from ``reward_scale=100`` (eq. (10) rewards are
~0.01, too small for its defaults); PPO normalises advantages and uses the raw rewards.

Not in CI (torch is large). Needs ``pip install torch==2.13.0 stable-baselines3 sb3-contrib``.
Results are kept as one JSON file per (level, agent, seed) under ``--out`` and reused; the
Markdown table of docs/extending.md is printed at the end.

Example
-------
    python experiments/sb3_baselines.py --out /tmp/sb3 --seeds 0-2 --levels 1,3 \\
        --steps 30000,60000
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium

import morphq.integrations.gym  # noqa: F401 - registers the ids, fork-safe numba first
from morphq.experiment.config import load_config
from morphq.integrations.gym_registry import env_id, learned_run, make_level_env
from morphq.learn.qlearning import rollout_outcomes
from morphq.learn.qlearning_python import SUCCESS, Agent

AGENTS = ("ppo", "maskable_ppo", "dqn")


def parse_seeds(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


def greedy_success(actions: np.ndarray, env: Any) -> float:
    """Fraction of non-goal starts whose rollout of the node -> action table reaches a goal."""
    mdp = env.mdp
    ok = 0
    starts = mdp.nongoal
    for s in starts:
        node = int(s)
        for _ in range(env.max_steps):
            nxt = int(mdp.neighbors[node, actions[node]])
            if nxt < 0:
                break
            node = nxt
            if mdp.goal[node]:
                ok += 1
                break
    return ok / starts.size


def policy_table(model: Any, env: Any, masked: bool) -> np.ndarray:
    """The deterministic action of every node (the policy is a function of the observation)."""
    obs = env.nodes.astype(np.float64)
    if masked:
        masks = env.mdp.neighbors >= 0
        actions, _ = model.predict(obs, deterministic=True, action_masks=masks)
    else:
        actions, _ = model.predict(obs, deterministic=True)
    return np.asarray(actions, dtype=np.int64).reshape(-1)


def morphq_score(config_name: str, seed: int, level: int) -> dict[str, Any]:
    cfg = load_config(config_name)
    result = learned_run(cfg, seed)
    lev = result.levels[level - 1]
    starts = np.flatnonzero(~lev.goal).astype(np.int64)
    outcome, _, _ = rollout_outcomes(
        Agent(lev.q, lev.noted, lev.neighbors, lev.goal),
        starts,
        cfg.level_learning(level).max_steps,
    )
    return {
        "steps": int(lev.q_updates),
        "success": float(np.mean(outcome == SUCCESS)),
        "wall_s": float(lev.wall_time_s),
    }


def sb3_score(
    agent: str, config_name: str, seed: int, level: int, budget: int, marks: list[int]
) -> dict[str, Any]:
    import torch
    from stable_baselines3 import DQN, PPO
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)
    reward_scale = 100.0 if agent == "dqn" else 1.0
    env = gymnasium.make(env_id(config_name, level), seed=seed, reward_scale=reward_scale)
    masked = agent == "maskable_ppo"
    if masked:
        from sb3_contrib import MaskablePPO

        model: Any = MaskablePPO("MlpPolicy", env, seed=seed, verbose=0, device="cpu")
    elif agent == "ppo":
        model = PPO("MlpPolicy", env, seed=seed, verbose=0, device="cpu")
    else:
        model = DQN("MlpPolicy", env, seed=seed, verbose=0, device="cpu")
    scores: dict[int, float] = {}
    eval_env = make_level_env(config_name, level, seed=seed)

    class Marks(BaseCallback):
        def _on_step(self) -> bool:
            for m in marks:
                if m not in scores and self.num_timesteps >= m:
                    scores[m] = greedy_success(policy_table(self.model, eval_env, masked), eval_env)
            return True

    t0 = time.perf_counter()
    model.learn(total_timesteps=budget, callback=Marks())
    wall = time.perf_counter() - t0
    scores[budget] = greedy_success(policy_table(model, eval_env, masked), eval_env)
    return {"scores": {str(k): v for k, v in scores.items()}, "wall_s": wall, "budget": budget}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--config", default="paper")
    ap.add_argument("--seeds", default="0-2")
    ap.add_argument("--levels", default="1,3")
    ap.add_argument("--steps", default="30000,60000", help="SB3 budget per level, in order")
    ap.add_argument("--agents", default=",".join(AGENTS))
    ap.add_argument(
        "--table-only", action="store_true", help="print the table of the results kept so far"
    )
    args = ap.parse_args(argv)
    seeds = parse_seeds(args.seeds)
    levels = [int(v) for v in args.levels.split(",")]
    budgets = [int(v) for v in args.steps.split(",")]
    if len(budgets) != len(levels):
        print("--steps needs one budget per level", file=sys.stderr)
        return 2
    agents = args.agents.split(",")
    args.out.mkdir(parents=True, exist_ok=True)
    rows: dict[tuple[int, str], list[Any]] = {}
    for level, budget in zip(levels, budgets, strict=True):
        for seed in seeds:
            own = morphq_score(args.config, seed, level)
            rows.setdefault((level, "morphq"), []).append(own)
            for agent in agents:
                path = args.out / f"{args.config}-L{level}-{agent}-seed{seed}-{budget}.json"
                if path.is_file():
                    res = json.loads(path.read_text())
                elif args.table_only:
                    continue
                else:
                    res = sb3_score(agent, args.config, seed, level, budget, [own["steps"]])
                    res["morphq_steps"] = own["steps"]
                    tmp = path.with_suffix(".tmp")
                    tmp.write_text(json.dumps(res))
                    tmp.replace(path)
                rows.setdefault((level, agent), []).append(res)
                at = res["scores"].get(str(own["steps"]), float("nan"))
                print(
                    f"level {level} seed {seed} {agent}: {at:.1%} at morphq's {own['steps']} "
                    f"steps, {res['scores'][str(budget)]:.1%} at {budget} "
                    f"({res['wall_s']:.0f} s); morphq {own['success']:.1%}",
                    flush=True,
                )

    def stat(values: list[float], pct: bool = True) -> str:
        values = [v for v in values if v == v]  # NaN: morphq's steps beyond the budget
        if not values:
            return "-"
        mean, worst = statistics.fmean(values), min(values)
        return f"{mean:.1%} (worst {worst:.1%})" if pct else f"{mean:.1f}"

    print(f"\n{args.config}, seeds {args.seeds}: greedy success from every non-goal node\n")
    print(
        "| level | agent | steps | success at morphq's steps | success at the budget "
        "| wall s | seeds |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for level, budget in zip(levels, budgets, strict=True):
        own = rows[(level, "morphq")]
        steps = f"{statistics.fmean(r['steps'] for r in own):.0f} (mean)"
        print(
            f"| {level} | morphq (tabular Q) | {steps} | {stat([r['success'] for r in own])} "
            f"| - | {stat([r['wall_s'] for r in own], False)} | {len(own)} |"
        )
        for agent in agents:
            res = rows.get((level, agent), [])
            if not res:
                continue
            at = [r["scores"].get(str(r["morphq_steps"]), float("nan")) for r in res]
            end = [r["scores"][str(budget)] for r in res]
            print(
                f"| {level} | {agent} | {budget} | {stat(at)} | {stat(end)} | "
                f"{stat([r['wall_s'] for r in res], False)} | {len(res)} |"
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
