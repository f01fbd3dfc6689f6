"""The peer table: morphq against a direct solver per requirement, on the same commands.

"Meet a series of requirements from the current shape": for ``--commands`` random (start,
requirement) commands (the draws of experiments/commands.py, same seed), on the run's own
aerodynamic model:

- **morphq**: :func:`morphq.learn.control.flight.control` with learning on demand (into a
  scratch copy of the run, ``--work``); offline evaluations are the set's (summary.json),
  online evaluations per requirement are the start shape's coefficient plus what learning
  on demand evaluated;
- **SciPy direct**: from the start shape, :func:`scipy.optimize.least_squares` (trust-region
  reflective, finite-difference Jacobian, bounds D, normalised to the unit box) on the
  residual ``c(x) - g`` (for a pair, ``(cl - g_cl, w (cm - g_cm))``), every evaluation an
  online one (distinct shapes per command); the airfoil then moves straight to the solution
  (one move).

Success is every required coefficient within the run's tolerance at the final shape, judged
by the run's model. Travel is the path's length in D normalised to the unit box. Prints the
table of docs/control.md ("Peers") and writes it as JSON.

Usage::

    python experiments/peers.py runs/coarse0.1 --commands 1000 --seed 10000 --work /tmp/peers
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from morphq.aero import make_model
from morphq.airfoil.problem import full_parameters
from morphq.experiment.control import MorphController
from morphq.learn.control.flight import control
from morphq.learn.control.prefer import path_travel

sys.path.insert(0, str(Path(__file__).resolve().parent))
from flights import draw_requirements


def draws(ctl: MorphController, n: int, seed: int) -> list[tuple[np.ndarray, dict[str, float]]]:
    """The commands of experiments/commands.py (same order of draws)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        x = ctl.lower + rng.random(ctl.lower.size) * (ctl.upper - ctl.lower)
        out.append((x, draw_requirements(ctl, 1, rng, False)[0]))
    return out


def run_morphq(ctl: MorphController, commands: list[Any]) -> dict[str, Any]:
    rows = []
    t0 = time.perf_counter()
    for x, req in commands:
        p = control(ctl, x, req, learn=True)
        learned = p.learned_on_demand["aero_evaluations"] if p.learned_on_demand else 0
        rows.append((p.reached, 1 + learned, p.moves, path_travel(ctl, p.states)))
    return figures(rows, time.perf_counter() - t0)


def run_scipy(ctl: MorphController, commands: list[Any]) -> dict[str, Any]:
    span = ctl.upper - ctl.lower
    rows = []
    t0 = time.perf_counter()
    for x, req in commands:
        model = make_model(ctl.config.aero)  # a fresh cache per command: its own evaluations
        weights = {k: (1.0 if k == ctl.first else ctl.weight) for k in req}

        def residual(
            u: np.ndarray, req: dict[str, float] = req, model: Any = model, weights: Any = weights
        ) -> Any:
            state = ctl.lower + np.clip(u, 0.0, 1.0) * span
            c = model.coefficients(full_parameters(state[None, :], ctl.config.problem))
            got = {"cl": float(c.cl[0]), "cm": float(c.cm[0])}
            return np.array([weights[k] * (got[k] - v) for k, v in req.items()])

        u0 = (x - ctl.lower) / span
        sol = least_squares(residual, u0, bounds=(0.0, 1.0), xtol=1e-10, ftol=1e-10)
        end = ctl.lower + np.clip(sol.x, 0.0, 1.0) * span
        cl, cm = ctl.coefficients(end[None, :])
        ok = bool(ctl.meets(cl, cm, req, ctl.tolerances())[0])
        travel = path_travel(ctl, np.vstack([x, end]))
        rows.append((ok, int(model.evaluations), 1, travel))
    return figures(rows, time.perf_counter() - t0)


def figures(rows: list[tuple[bool, int, int, float]], wall: float) -> dict[str, Any]:
    """Success, online evaluations, moves, travel and time of (met, online, moves, travel) rows."""
    a = np.array(rows, dtype=np.float64)
    return {
        "success": float(a[:, 0].mean()),
        "online_evaluations_median": float(np.median(a[:, 1])),
        "online_evaluations_mean": float(a[:, 1].mean()),
        "online_evaluations_max": int(a[:, 1].max()),
        "moves_median": float(np.median(a[:, 2])),
        "travel_median": float(np.median(a[:, 3])),
        "wall_time_per_requirement_ms": 1000 * wall / len(rows),
        "wall_time_s": wall,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("run_dir", help="a goal set (morphq learn --goals)")
    p.add_argument("--commands", type=int, default=1000)
    p.add_argument("--seed", type=int, default=10000)
    p.add_argument("--work", required=True, help="scratch copy of the run (learning on demand)")
    p.add_argument("--out", default=None)
    args = p.parse_args(argv)
    work = Path(args.work)
    if work.exists():
        shutil.rmtree(work)
    shutil.copytree(args.run_dir, work)
    summary = json.loads((work / "summary.json").read_text())
    ctl = MorphController.from_run(work)
    commands = draws(ctl, args.commands, args.seed)
    res = {
        "morphq": run_morphq(ctl, commands),
        "scipy": run_scipy(MorphController.from_run(args.run_dir), commands),
    }
    after = json.loads((work / "summary.json").read_text())
    res["morphq"]["offline_evaluations"] = int(summary["aero_evaluations"])
    res["morphq"]["offline_evaluations_after"] = int(after["aero_evaluations"])
    res["scipy"]["offline_evaluations"] = 0
    print(
        f"{args.run_dir}: {args.commands} commands, seed {args.seed}, tolerance {ctl.tolerance:g}"
    )
    print(
        f"{'method':<14} {'offline ev.':>11} {'online ev./req (median, mean, max)':>36} "
        f"{'success':>8} {'moves':>6} {'travel':>7} {'ms/req':>7}"
    )
    for name, r in res.items():
        print(
            f"{name:<14} {r['offline_evaluations']:>11} "
            f"{r['online_evaluations_median']:>12.0f} {r['online_evaluations_mean']:>11.1f} "
            f"{r['online_evaluations_max']:>11} {100 * r['success']:>7.1f}% "
            f"{r['moves_median']:>6.0f} {r['travel_median']:>7.3f} "
            f"{r['wall_time_per_requirement_ms']:>7.1f}"
        )
    if args.out:
        Path(args.out).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
