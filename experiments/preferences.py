"""Preferences over random commands: the preferred shape's cd, |cm| and travel against the plain
controller's.

For ``--commands`` random (start, requirement) commands (the draws of experiments/commands.py),
morph with the plain controller (learning on demand, into a scratch copy ``--work``) and with
each preference (``min-cd`` at ``--re`` from NeuralFoil on an inviscid run, ``min-abs-cm``,
``min-travel``; ``min-cd`` and ``min-abs-cm`` also with ``prefer_route="band"``); report, over
the commands whose plain path reached its requirement, the
median and worst (largest) cd, |cm| and travel of the preferred shape beside the plain one's.
cd is evaluated again on the final shapes by a fresh NeuralFoil model (not the controller's
cost cache). Prints the table of docs/control.md ("Preferences") and writes it as JSON.

``--prefer-refine min-cd[,min-abs-cm,...]`` adds a row per preference named, with
``prefer_refine=True`` (a goal with 4x the nodes along the band learned into the run where none
is near yet), flown on a second scratch copy (``--work`` + ``.refine``) so that the rows above
are those without it; it prints the refined copy's plain controller and unrefined preference (the same plain paths as
the refined one's: refined goals learned earlier serve later plain commands too), the moves,
the evaluations added and the wall and CPU time of each refined command, and how often the
refined preferred shape is better, as good or worse than the unrefined one of the same command
on the same copy and on the first.

Usage::

    python experiments/preferences.py runs/coarse0.1 --commands 200 --seed 10000 \\
        --work /tmp/prefer --re 1e6 [--prefer-refine min-cd]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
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
from morphq.learn.control.prefer import off_band, path_travel

sys.path.insert(0, str(Path(__file__).resolve().parent))
from peers import draws

#: The preferences also flown with ``prefer_route="band"`` (min-travel never leaves the band).
BAND_ROUTE = ("min-cd", "min-abs-cm")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("run_dir")
    p.add_argument("--commands", type=int, default=200)
    p.add_argument("--seed", type=int, default=10000)
    p.add_argument("--work", required=True)
    p.add_argument("--re", type=float, default=1e6)
    p.add_argument("--out", default=None)
    p.add_argument("--prefer-refine", default="", metavar="PREFS")
    args = p.parse_args(argv)
    refine = [k for k in args.prefer_refine.split(",") if k]
    work = Path(args.work)
    ctl = _copy(args.run_dir, work)
    ctl2 = _copy(args.run_dir, Path(f"{work}.refine")) if refine else None
    nf = make_model(dataclasses.replace(ctl.config.aero, model="neuralfoil", reynolds=args.re))
    rows: dict[str, list[Any]] = {"plain": [], "min-cd": [], "min-abs-cm": [], "min-travel": []}
    for pref in BAND_ROUTE:
        rows[f"{pref} (route band)"] = []
    if refine:
        rows["plain (refine copy)"] = []
        for k in refine:
            rows[f"{k} (refine copy)"] = []
            rows[f"{k} refined"] = []
    costs: dict[str, list[tuple[int, float, float]]] = {k: [] for k in refine}
    # better, as good, worse than unrefined: on the same copy, and against the first copy's
    versus = {(k, w): [0, 0, 0] for k in refine for w in ("same", "first")}
    for x, req in draws(ctl, args.commands, args.seed):
        plain = control(ctl, x, req, learn=True)
        if not plain.reached:
            continue
        paths = {"plain": plain}
        for pref in ("min-cd", "min-abs-cm", "min-travel"):
            paths[pref] = control(ctl, x, req, learn=True, prefer=pref, reynolds=args.re)
        for pref in BAND_ROUTE:  # the way within the band (--prefer-route band)
            paths[f"{pref} (route band)"] = control(
                ctl, x, req, learn=True, prefer=pref, reynolds=args.re, prefer_route="band"
            )
        if ctl2 is not None:
            paths["plain (refine copy)"] = control(ctl2, x, req, learn=True)
            for pref in refine:
                # the same command unrefined on the same copy (the same plain path)
                same = control(ctl2, x, req, learn=True, prefer=pref, reynolds=args.re)
                paths[f"{pref} (refine copy)"] = same
                t0, c0 = time.perf_counter(), time.process_time()
                q = control(ctl2, x, req, learn=True, prefer=pref, reynolds=args.re,
                            prefer_refine=True)  # fmt: skip
                wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                band = (q.preference or {}).get("refined") or {}
                entry = band.get("learned_on_demand")
                evals = -1 if entry is None else int(entry["aero_evaluations"])
                costs[pref].append((evals, wall, cpu))
                paths[f"{pref} refined"] = q
        ends = np.array([q.states[-1] for q in paths.values()])
        cd = nf.coefficients(full_parameters(ends, ctl.config.problem)).cd
        got = {}
        for (name, q), c in zip(paths.items(), cd, strict=True):
            assert q.reached
            left = off_band(ctl.meets(q.cl, q.cm, q.requirement, q.tolerances))
            got[name] = (float(c), abs(float(q.cm[-1])), path_travel(ctl, q.states), q.moves, left)
            rows[name].append(got[name])
        metric = {"min-cd": 0, "min-abs-cm": 1, "min-travel": 2}
        for pref in refine:
            a = got[f"{pref} refined"][metric[pref]]
            for w, name in (("same", f"{pref} (refine copy)"), ("first", pref)):
                b = got[name][metric[pref]]
                versus[pref, w][0 if a < b - 1e-12 else 1 if a <= b + 1e-12 else 2] += 1
    out: dict[str, Any] = {"commands": args.commands, "reached": len(rows["plain"]), "re": args.re}
    print(
        f"{args.run_dir}: {len(rows['plain'])} of {args.commands} commands reached "
        f"(seed {args.seed}); cd from NeuralFoil at Re {args.re:g}"
    )
    print(f"{'shape':<24} {'cd median':>10} {'cd worst':>9} {'|cm| med':>9} {'|cm| worst':>10} "
          f"{'travel med':>10} {'travel worst':>12} {'moves med':>9} {'leave band':>10} "
          f"{'most off':>8}")  # fmt: skip
    for name, r in rows.items():
        a = np.array(r)
        out[name] = {
            "cd_median": float(np.median(a[:, 0])), "cd_worst": float(a[:, 0].max()),
            "abs_cm_median": float(np.median(a[:, 1])), "abs_cm_worst": float(a[:, 1].max()),
            "travel_median": float(np.median(a[:, 2])), "travel_worst": float(a[:, 2].max()),
            "moves_median": float(np.median(a[:, 3])),
            "off_band_paths": int(np.sum(a[:, 4] > 0)), "off_band_worst": int(a[:, 4].max()),
        }  # fmt: skip
        s = out[name]
        print(
            f"{name:<24} {s['cd_median']:>10.5f} {s['cd_worst']:>9.5f} {s['abs_cm_median']:>9.4f} "
            f"{s['abs_cm_worst']:>10.4f} {s['travel_median']:>10.3f} {s['travel_worst']:>12.3f} "
            f"{s['moves_median']:>9.0f} {s['off_band_paths']:>10d} {s['off_band_worst']:>8d}"
        )
    for pref in refine:
        c = np.array(costs[pref])
        learned = c[c[:, 0] >= 0]
        tally = ("better", "as good", "worse")
        out[f"{pref} refined"].update(
            learned=len(learned),
            evaluations_per_command_median=float(np.median(np.maximum(c[:, 0], 0))),
            evaluations_per_learned=[
                float(np.median(learned[:, 0])), float(np.mean(learned[:, 0])),
                float(learned[:, 0].max()),
            ] if len(learned) else [0.0, 0.0, 0.0],
            evaluations_total=int(learned[:, 0].sum()),
            wall_per_command_s=[float(np.median(c[:, 1])), float(c[:, 1].max())],
            wall_per_learned_s=float(np.median(learned[:, 1])) if len(learned) else 0.0,
            cpu_per_command_s=float(np.median(c[:, 2])),
            cpu_per_learned_s=float(np.median(learned[:, 2])) if len(learned) else 0.0,
            against_unrefined_same_copy=dict(zip(tally, versus[pref, "same"], strict=True)),
            against_unrefined_first_copy=dict(zip(tally, versus[pref, "first"], strict=True)),
        )  # fmt: skip
        s = out[f"{pref} refined"]
        e = s["evaluations_per_learned"]
        print(
            f"{pref} refined: {s['learned']} goals learned along the band, evaluations per "
            f"learned goal median {e[0]:.0f}, mean {e[1]:.0f}, max {e[2]:.0f} (total "
            f"{s['evaluations_total']}; per command median "
            f"{s['evaluations_per_command_median']:.0f}); wall per command median "
            f"{s['wall_per_command_s'][0]:.2f} s (max {s['wall_per_command_s'][1]:.1f} s; per "
            f"learned goal {s['wall_per_learned_s']:.2f} s), CPU per command median "
            f"{s['cpu_per_command_s']:.2f} s (per learned goal {s['cpu_per_learned_s']:.2f} s)"
        )
        for w in ("same", "first"):
            what = "the same copy's" if w == "same" else "the first copy's"
            print(
                f"  against {what} unrefined {pref}: "
                + ", ".join(f"{k} {v}" for k, v in zip(tally, versus[pref, w], strict=True))
            )
    out["load_average"] = os.getloadavg()
    print(f"load average {' '.join(f'{v:.2f}' for v in out['load_average'])}")
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    return 0


def _copy(run_dir: str, work: Path) -> MorphController:
    """A scratch copy of the goal set (learning on demand writes into it), read."""
    if work.exists():
        shutil.rmtree(work)
    shutil.copytree(run_dir, work)
    return MorphController.from_run(work)


if __name__ == "__main__":
    sys.exit(main())
