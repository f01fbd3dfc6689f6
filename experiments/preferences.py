"""Preferences over random commands: the preferred shape's cd, |cm| and travel against the plain
controller's.

For ``--commands`` random (start, requirement) commands (the draws of experiments/commands.py),
morph with the plain controller (learning on demand, into a scratch copy ``--work``) and with
each preference (``min-cd`` at ``--re`` from NeuralFoil on an inviscid run, ``min-abs-cm``,
``min-travel``); report, over the commands whose plain path reached its requirement, the
median and worst (largest) cd, |cm| and travel of the preferred shape beside the plain one's.
cd is evaluated again on the final shapes by a fresh NeuralFoil model (not the controller's
cost cache). Prints the table of docs/control.md ("Preferences") and writes it as JSON.

Usage::

    python experiments/preferences.py runs/coarse0.1 --commands 200 --seed 10000 \\
        --work /tmp/prefer --re 1e6
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import sys
from pathlib import Path
from typing import Any

import numpy as np

from morphq.aero import make_model
from morphq.airfoil.problem import full_parameters
from morphq.experiment.control import MorphController
from morphq.learn.control.flight import control
from morphq.learn.control.prefer import path_travel

sys.path.insert(0, str(Path(__file__).resolve().parent))
from peers import draws


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("run_dir")
    p.add_argument("--commands", type=int, default=200)
    p.add_argument("--seed", type=int, default=10000)
    p.add_argument("--work", required=True)
    p.add_argument("--re", type=float, default=1e6)
    p.add_argument("--out", default=None)
    args = p.parse_args(argv)
    work = Path(args.work)
    if work.exists():
        shutil.rmtree(work)
    shutil.copytree(args.run_dir, work)
    ctl = MorphController.from_run(work)
    nf = make_model(dataclasses.replace(ctl.config.aero, model="neuralfoil", reynolds=args.re))
    rows: dict[str, list[Any]] = {"plain": [], "min-cd": [], "min-abs-cm": [], "min-travel": []}
    for x, req in draws(ctl, args.commands, args.seed):
        plain = control(ctl, x, req, learn=True)
        if not plain.reached:
            continue
        paths = {"plain": plain}
        for pref in ("min-cd", "min-abs-cm", "min-travel"):
            paths[pref] = control(ctl, x, req, learn=True, prefer=pref, reynolds=args.re)
        ends = np.array([q.states[-1] for q in paths.values()])
        cd = nf.coefficients(full_parameters(ends, ctl.config.problem)).cd
        for (name, q), c in zip(paths.items(), cd, strict=True):
            assert q.reached
            rows[name].append((float(c), abs(float(q.cm[-1])), path_travel(ctl, q.states), q.moves))
    out: dict[str, Any] = {"commands": args.commands, "reached": len(rows["plain"]), "re": args.re}
    print(
        f"{args.run_dir}: {len(rows['plain'])} of {args.commands} commands reached "
        f"(seed {args.seed}); cd from NeuralFoil at Re {args.re:g}"
    )
    print(f"{'shape':<11} {'cd median':>10} {'cd worst':>9} {'|cm| med':>9} {'|cm| worst':>10} "
          f"{'travel med':>10} {'travel worst':>12} {'moves med':>9}")  # fmt: skip
    for name, r in rows.items():
        a = np.array(r)
        out[name] = {
            "cd_median": float(np.median(a[:, 0])), "cd_worst": float(a[:, 0].max()),
            "abs_cm_median": float(np.median(a[:, 1])), "abs_cm_worst": float(a[:, 1].max()),
            "travel_median": float(np.median(a[:, 2])), "travel_worst": float(a[:, 2].max()),
            "moves_median": float(np.median(a[:, 3])),
        }  # fmt: skip
        s = out[name]
        print(
            f"{name:<11} {s['cd_median']:>10.5f} {s['cd_worst']:>9.5f} {s['abs_cm_median']:>9.4f} "
            f"{s['abs_cm_worst']:>10.4f} {s['travel_median']:>10.3f} {s['travel_worst']:>12.3f} "
            f"{s['moves_median']:>9.0f}"
        )
    if args.out:
        Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
