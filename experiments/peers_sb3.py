"""The peer table's third row: a goal-conditioned Stable-Baselines3 agent (the goal in the
observation) on the same aerodynamic model and the same commands as experiments/peers.py.

The environment: the state is the shape in D (normalised to the unit box), the observation
``(state, c(state) - goal, goal)`` (per required coefficient, coefficients divided by
``--scale``), the action a continuous move of at most ``--step`` of each axis' range (clipped
to D), the reward the decrease of the distance to the goal (eq. 10 generalised, times 100), an
episode ends when every required coefficient is within the run's tolerance (success) or after
``--max-steps`` moves. Training draws a start uniformly in D and a goal uniformly in the
learned range (pairs: near a learned pair, as experiments/flights.py); PPO with its defaults,
``--budget`` environment steps (every one an aerodynamic evaluation of the model: offline
evaluations, the model's cache dedups repeated shapes). Evaluation: the deterministic policy
from each of the commands of experiments/peers.py (same seed), its online evaluations being its
moves plus the start.

Needs ``pip install torch==2.13.0 stable-baselines3``; not in CI.

Usage::

    python experiments/peers_sb3.py runs/coarse0.1 --commands 1000 --seed 10000 --budget 100000
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium

from morphq.aero import make_model
from morphq.airfoil.problem import full_parameters
from morphq.experiment.control import MorphController
from morphq.learn.control.prefer import path_travel

sys.path.insert(0, str(Path(__file__).resolve().parent))
from flights import draw_requirements
from peers import draws, figures


class GoalEnv(gymnasium.Env):  # type: ignore[misc]
    """Morph a shape to a goal given in the observation (module docstring)."""

    def __init__(self, ctl: MorphController, *, step: float, max_steps: int, scale: float) -> None:
        self.ctl = ctl
        self.model = make_model(ctl.config.aero)
        self.names = ctl.names
        self.tol = ctl.tolerances()
        self.step_size = step
        self.max_steps = max_steps
        self.scale = scale
        n, k = ctl.lower.size, len(self.names)
        self.observation_space = gymnasium.spaces.Box(-np.inf, np.inf, (n + 2 * k,), np.float32)
        self.action_space = gymnasium.spaces.Box(-1.0, 1.0, (n,), np.float32)
        self.rng = np.random.default_rng(0)
        self.u = np.zeros(n)
        self.goal: dict[str, float] = {}
        self.fixed: tuple[np.ndarray, dict[str, float]] | None = None

    def _coeffs(self, u: np.ndarray) -> dict[str, float]:
        x = self.ctl.lower + u * (self.ctl.upper - self.ctl.lower)
        c = self.model.coefficients(full_parameters(x[None, :], self.ctl.config.problem))
        return {"cl": float(c.cl[0]), "cm": float(c.cm[0])}

    def _obs(self) -> Any:
        c = self.c
        err = [(c[k] - self.goal[k]) / self.scale for k in self.names]
        goal = [self.goal[k] / self.scale for k in self.names]
        return np.array([*self.u, *err, *goal], dtype=np.float32)

    def _distance(self) -> float:
        return float(self.ctl.distance([self.c["cl"]], [self.c["cm"]], self.goal)[0])

    def _met(self) -> bool:
        return all(abs(self.c[k] - self.goal[k]) <= self.tol[k] for k in self.names)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> Any:
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        if self.fixed is not None:
            x, self.goal = self.fixed
            self.u = (x - self.ctl.lower) / (self.ctl.upper - self.ctl.lower)
        else:
            self.u = self.rng.random(self.ctl.lower.size)
            self.goal = draw_requirements(self.ctl, 1, self.rng, False)[0]
        self.c = self._coeffs(self.u)
        self.t = 0
        return self._obs(), {}

    def step(self, action: Any) -> Any:
        d0 = self._distance()
        self.u = np.clip(self.u + self.step_size * np.clip(action, -1, 1), 0.0, 1.0)
        self.c = self._coeffs(self.u)
        self.t += 1
        met = self._met()
        reward = 100.0 * (d0 - self._distance())
        return self._obs(), reward, met, self.t >= self.max_steps and not met, {"met": met}


def main(argv: list[str] | None = None) -> int:
    from stable_baselines3 import PPO

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("run_dir")
    p.add_argument("--commands", type=int, default=1000)
    p.add_argument("--seed", type=int, default=10000)
    p.add_argument("--budget", type=int, default=100_000)
    p.add_argument("--step", type=float, default=0.05)
    p.add_argument("--max-steps", type=int, default=60)
    p.add_argument("--scale", type=float, default=0.1)
    p.add_argument("--out", default=None)
    args = p.parse_args(argv)
    ctl = MorphController.from_run(args.run_dir)
    env = GoalEnv(ctl, step=args.step, max_steps=args.max_steps, scale=args.scale)
    t0 = time.perf_counter()
    agent = PPO("MlpPolicy", env, seed=0, verbose=0, device="cpu")
    agent.learn(total_timesteps=args.budget)
    train = time.perf_counter() - t0
    offline = int(env.model.evaluations)
    rows = []
    t1 = time.perf_counter()
    for x, req in draws(ctl, args.commands, args.seed):
        env.fixed = (x, req)
        obs, _ = env.reset()
        states = [x]
        met = env._met()
        while not met and env.t < args.max_steps:
            action, _ = agent.predict(obs, deterministic=True)
            obs, _, met, _, _ = env.step(action)
            states.append(ctl.lower + env.u * (ctl.upper - ctl.lower))
        online = 1 + len(states) - 1  # the start and every move (cache hits aside)
        rows.append((met, online, len(states) - 1, path_travel(ctl, np.array(states))))
    wall = time.perf_counter() - t1
    res = {"budget": args.budget, "offline_evaluations": offline, "training_s": train}
    res.update(figures(rows, wall))
    print(json.dumps(res, indent=2))
    if args.out:
        Path(args.out).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
