"""Random flights through a learned goal set: how often the controller meets each requirement.

For ``--flights`` flights, each from a start shape drawn uniformly in D through ``--segments``
requirements drawn uniformly from the learned range (continuous values, so almost all lie
between learned goals), fly with :func:`morphq.learn.control.flight.fly` and count the requirements met
within the final goal range, with the final search (the controller of ``morphq control``) and
with the learned policies alone (``search=False``, the same draws). Prints the table of
docs/control.md and writes it as JSON with ``--out``.

For a set of (cl, cm) pairs (``morphq learn --goals "cl=...;cm=..."``) the requirements are
drawn from the learned pairs' bounding box and kept only if some learned pair lies within the
pairs' spacing of it (so that the box can meet it); ``--learned-only`` draws learned
requirements only.

Usage::

    python experiments/flights.py runs/goals-2d --flights 1000 --segments 5 --seed 0
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from morphq.experiment.control import MorphController
from morphq.learn.control.flight import fly


def draw_requirements(
    ctl: MorphController, n: int, rng: np.random.Generator, learned_only: bool
) -> list[dict[str, float]]:
    """``n`` requirements from the learned range (pairs: near a learned pair)."""
    targets = ctl.targets
    if learned_only:
        return [dict(ctl.goals[int(i)].requirement) for i in rng.integers(0, len(ctl.goals), n)]
    lo, hi = targets.min(axis=0), targets.max(axis=0)
    if targets.shape[1] == 1:
        return [{ctl.names[0]: float(v)} for v in rng.uniform(lo[0], hi[0], n)]
    spacing = np.array([np.min(np.diff(np.unique(targets[:, k]))) for k in range(2)])
    out: list[dict[str, float]] = []
    while len(out) < n:
        v = rng.uniform(lo, hi)
        if np.any(np.all(np.abs(targets - v) <= spacing / 2 + 1e-12, axis=1)):
            out.append({ctl.names[0]: float(v[0]), ctl.names[1]: float(v[1])})
    return out


def study(
    ctl: MorphController, flights: int, segments: int, seed: int, learned_only: bool = False
) -> dict[str, Any]:
    """Fly the random flights with and without the final search; the figures of the table."""
    rng = np.random.default_rng(seed)
    res: dict[str, list[Any]] = {"search": [], "policy": []}
    t0 = time.perf_counter()
    for _ in range(flights):
        start = ctl.lower + rng.random(ctl.lower.size) * (ctl.upper - ctl.lower)
        schedule = draw_requirements(ctl, segments, rng, learned_only)
        for key, search in (("search", True), ("policy", False)):
            f = fly(ctl, schedule, start, search=search)
            res[key].extend(
                (s.reached, s.moves, s.policy_moves, s.search_moves) for s in f.segments
            )
    wall = time.perf_counter() - t0
    out: dict[str, Any] = {
        "flights": flights,
        "segments": segments,
        "seed": seed,
        "learned_only": learned_only,
        "requirements": flights * segments,
        "goals_learned": len(ctl.goals),
        "tolerance": ctl.tolerance,
        "wall_time_s": wall,
    }
    for key, rows in res.items():
        arr = np.array(rows, dtype=np.float64)
        met = arr[:, 0].astype(bool)
        out[key] = {
            "met": int(met.sum()),
            "met_share": float(met.mean()),
            "median_moves": float(np.median(arr[:, 1])),
            "p90_moves": float(np.percentile(arr[:, 1], 90)),
            "max_moves": int(arr[:, 1].max()),
            "median_moves_met": float(np.median(arr[met, 1])) if met.any() else None,
            "mean_search_moves": float(arr[:, 3].mean()),
            "share_with_search_moves": float(np.mean(arr[:, 3] > 0)),
        }
    return out


def table(r: dict[str, Any], label: str) -> str:
    """The study as the rows of docs/control.md."""
    lines = [
        f"{label}: {r['flights']} flights x {r['segments']} requirements = {r['requirements']}, "
        f"{r['goals_learned']} learned goals, tolerance +-{r['tolerance']:g}, seed {r['seed']}"
        + (" (learned requirements only)" if r["learned_only"] else ""),
        f"{'controller':<28} {'met':>12} {'median moves':>13} {'p90':>5} {'max':>5} "
        f"{'search moves':>13}",
    ]
    for key, name in (("search", "policy + final search"), ("policy", "learned policies alone")):
        s = r[key]
        lines.append(
            f"{name:<28} {100 * s['met_share']:>11.2f}% {s['median_moves']:>13.0f} "
            f"{s['p90_moves']:>5.0f} {s['max_moves']:>5} {s['mean_search_moves']:>13.2f}"
        )
    lines.append(f"({r['wall_time_s']:.1f} s)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("run_dir", help="a goal set (morphq learn --goals)")
    p.add_argument("--flights", type=int, default=1000)
    p.add_argument("--segments", type=int, default=5)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--learned-only", action="store_true")
    p.add_argument("--out", default=None, help="write the figures as JSON")
    args = p.parse_args(argv)
    ctl = MorphController.from_run(args.run_dir)
    r = study(ctl, args.flights, args.segments, args.seed, args.learned_only)
    r["run"] = str(args.run_dir)
    print(table(r, str(args.run_dir)))
    if args.out:
        Path(args.out).write_text(json.dumps(r, indent=2) + "\n")
        print(f"wrote {args.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
