"""Random (start, requirement) commands through a goal set: reached, learned on demand, checked.

For ``--commands`` commands, each from a start shape drawn uniformly in D to a requirement drawn
from the learned range (a pair: near a learned pair, as experiments/flights.py draws them), run
:func:`morphq.learn.control.flight.control` with its tolerance per coefficient and, with
``--learn``, learning on demand (a requirement no learned goal's controller reaches is learned
into the run directory: give ``--work`` a scratch copy, the run given is copied there first).
Every final shape is evaluated again, independently of the tables the controller planned on:

- by the run's own aerodynamic model, from scratch (a fresh model: the controller's bookkeeping);
- with ``--verify xfoil`` or ``--verify vortex``, by another solver on the same shape (XFOIL
  inviscid, or morphq's linear-vorticity method), reporting each coefficient's error against the
  requirement and the solver's difference from the run's model.

Prints the table of docs/control.md ("Any value in range") and writes the figures as JSON.

Usage::

    python experiments/commands.py runs/coarse01 --commands 1000 --seed 10000 --learn \\
        --work /tmp/coarse01-work --out coarse01.json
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

from morphq.aero import make_model
from morphq.airfoil.problem import full_parameters
from morphq.experiment.control import MorphController
from morphq.learn.control.flight import control

sys.path.insert(0, str(Path(__file__).resolve().parent))
from flights import draw_requirements


def run_commands(
    ctl: MorphController,
    n: int,
    seed: int,
    *,
    learn: bool,
    tolerance: float | dict[str, float] | None = None,
) -> list[dict[str, Any]]:
    """The ``n`` commands, one record each (reached, errors, moves, learning cost)."""
    rng = np.random.default_rng(seed)
    # every command drawn first, from the set as given (goals learned on demand would change
    # the draw: a pair is drawn near a learned pair, within the learned pairs' spacing)
    draws = []
    for _ in range(n):
        x = ctl.lower + rng.random(ctl.lower.size) * (ctl.upper - ctl.lower)
        draws.append((x, draw_requirements(ctl, 1, rng, False)[0]))
    out = []
    for x, req in draws:
        t0 = time.perf_counter()
        try:
            p = control(ctl, x, req, learn=True if learn else None, tolerance=tolerance)
        except ValueError as exc:  # the command says why (e.g. the box cannot meet a pair)
            out.append({"start": x.tolist(), "requirement": req, "refused": str(exc)})
            continue
        wall = time.perf_counter() - t0
        travel = float(
            np.sum(
                np.linalg.norm(
                    np.diff((p.states - ctl.lower) / (ctl.upper - ctl.lower), axis=0), axis=1
                )
            )
        )
        out.append(
            {
                "start": x.tolist(),
                "requirement": req,
                "reached": bool(p.reached),
                "errors": dict(p.errors),
                "tolerances": dict(p.tolerances),
                "final": p.states[-1].tolist(),
                "moves": p.moves,
                "travel": travel,
                "wall_time_s": wall,
                "learned_on_demand": p.learned_on_demand,
            }
        )
    return out


def verify(ctl: MorphController, records: list[dict[str, Any]], solver: str | None) -> None:
    """Evaluate every final shape again: the run's model from scratch, and ``solver``."""
    from morphq.aero.config import AeroConfig

    done = [r for r in records if "final" in r]
    if not done:
        return
    params = full_parameters(np.array([r["final"] for r in done]), ctl.config.problem)
    models = {"fresh": make_model(ctl.config.aero)}
    if solver:
        cfg = AeroConfig(model=solver, panels=ctl.config.aero.panels)  # type: ignore[arg-type]
        models[solver] = make_model(cfg)
    for name, model in models.items():
        c = model.coefficients(params)
        got = {"cl": np.asarray(c.cl), "cm": np.asarray(c.cm)}
        for i, r in enumerate(done):
            r[f"{name}_errors"] = {k: float(got[k][i] - r["requirement"][k]) for k in r["errors"]}


def summarize(records: list[dict[str, Any]], solver: str | None) -> dict[str, Any]:
    """The figures of the table."""
    done = [r for r in records if "final" in r]
    learned = [r["learned_on_demand"] for r in done if r["learned_on_demand"]]
    reached = [r for r in done if r["reached"]]
    names = list(done[0]["errors"]) if done else []
    out: dict[str, Any] = {
        "commands": len(records),
        "refused": len(records) - len(done),
        "reached": len(reached),
        "reached_share": len(reached) / max(1, len(records)),
        "median_moves": float(np.median([r["moves"] for r in done])) if done else None,
        "max_moves": max((r["moves"] for r in done), default=None),
        "median_wall_time_s": float(np.median([r["wall_time_s"] for r in done])) if done else None,
        "learned_on_demand": len(learned),
        "median_learn_evaluations": float(np.median([e["aero_evaluations"] for e in learned]))
        if learned
        else None,
        "max_learn_evaluations": max((e["aero_evaluations"] for e in learned), default=None),
        "refined_on_demand": sum(1 for e in learned if e.get("refined")),
        "median_learn_goal_nodes": float(np.median([e["distinct_nodes"] for e in learned]))
        if learned
        else None,
        "median_learn_time_s": float(np.median([e["wall_time_s"] for e in learned]))
        if learned
        else None,
        "max_abs_error": {k: max(abs(r["errors"][k]) for r in done) for k in names},
    }
    for name in ("fresh", solver):
        if not name or not done or f"{name}_errors" not in done[0]:
            continue
        ok = [
            all(abs(r[f"{name}_errors"][k]) <= r["tolerances"][k] for k in names) for r in reached
        ]
        out[name] = {
            "reached_confirmed": int(sum(ok)),
            "of_reached": len(reached),
            "max_abs_error_reached": {
                k: max((abs(r[f"{name}_errors"][k]) for r in reached), default=None) for k in names
            },
            "max_model_difference": {
                k: max(abs(r[f"{name}_errors"][k] - r["errors"][k]) for r in done) for k in names
            },
        }
    return out


def table(s: dict[str, Any], label: str) -> str:
    lines = [
        f"{label}: {s['commands']} commands, reached {s['reached']} "
        f"({100 * s['reached_share']:.2f} %), refused {s['refused']}, median moves "
        f"{s['median_moves']}, max {s['max_moves']}, median time {s['median_wall_time_s']:.3f} s",
        f"learned on demand: {s['learned_on_demand']} values ({s['refined_on_demand']} at a "
        f"goal region refined to the stated tolerances), median "
        f"{s['median_learn_evaluations']} evaluations (max {s['max_learn_evaluations']}; of "
        f"{s['median_learn_goal_nodes']} nodes a goal has), median {s['median_learn_time_s']} s "
        "each",
        f"largest |error| (tables): {s['max_abs_error']}",
    ]
    for name in ("fresh", "xfoil", "vortex"):
        if name in s:
            v = s[name]
            lines.append(
                f"{name}: {v['reached_confirmed']} of {v['of_reached']} reached confirmed within "
                f"each tolerance; largest |error| {v['max_abs_error_reached']}; largest "
                f"difference from the run's model {v['max_model_difference']}"
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("run_dir", help="a goal set (morphq learn --goals)")
    p.add_argument("--commands", type=int, default=1000)
    p.add_argument("--seed", type=int, default=10000)
    p.add_argument("--learn", action="store_true", help="learn on demand (into --work)")
    p.add_argument("--work", default=None, help="copy the run here first (needed with --learn)")
    p.add_argument(
        "--tol",
        default=None,
        help="tolerance, e.g. 0.002 or cl=0.002,cm=0.008 (default: the run's)",
    )
    p.add_argument("--verify", choices=("xfoil", "vortex"), default=None)
    p.add_argument("--out", default=None, help="write the figures and records as JSON")
    args = p.parse_args(argv)
    run = Path(args.run_dir)
    if args.learn:
        if not args.work:
            p.error("--learn writes into the run directory: give a scratch copy with --work")
        work = Path(args.work)
        if work.exists():
            shutil.rmtree(work)
        shutil.copytree(run, work)
        run = work
    ctl = MorphController.from_run(run)
    goals_before = len(ctl.goals)
    t0 = time.perf_counter()
    from morphq.commands.control_args import parse_tolerance

    tol = parse_tolerance(args.tol)
    records = run_commands(ctl, args.commands, args.seed, learn=args.learn, tolerance=tol)
    wall = time.perf_counter() - t0
    verify(ctl, records, args.verify)
    s = summarize(records, args.verify)
    s.update(run=str(args.run_dir), seed=args.seed, goals_before=goals_before,
             goals_after=len(ctl.goals), wall_time_s=wall)  # fmt: skip
    print(table(s, str(args.run_dir)))
    print(f"goals {goals_before} -> {len(ctl.goals)}; {wall:.1f} s in all")
    for r in records:  # each command not reached, and why (the final shape's errors)
        if "refused" in r or not r["reached"]:
            why = r.get("refused") or ", ".join(
                f"{k} off by {v:+.4f} (tolerance {r['tolerances'][k]:g})"
                for k, v in r["errors"].items()
            )
            print(f"not reached: {r['requirement']}: {why}")
    if args.out:
        Path(args.out).write_text(json.dumps({"summary": s, "records": records}, indent=1) + "\n")
        print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
