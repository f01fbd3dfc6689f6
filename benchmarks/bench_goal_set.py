"""Benchmark of issue 11: a goal set learned at once, and a flight animated.

    python benchmarks/bench_goal_set.py [--repeats 3] [--jobs 2] [--separate]

1. ``morphq learn --config tuned --goals 0.3:0.9:0.01 --jobs N`` as a new process (61 goals),
   median wall time over the repeats; its aerodynamic evaluations (the shared cache) beside
   what 61 separate runs spend: with the same node placement (each goal's distinct nodes) and
   with the paper's placement (61 x 700). With ``--separate`` the 61 separate runs (paper's
   placement, a fresh model each, in this process) are also timed.
2. ``morphq fly RUN --schedule <5 segments> --animate out.gif`` as a new process, median
   wall time, with its frame count.

Prints both sides of every ratio, measured in one run, and the versions.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import matplotlib
import numpy as np

import morphq

SCHEDULE = "segment,cl\ntakeoff,0.85\nclimb,0.62\ncruise,0.355\ndescent,0.47\nlanding,0.8\n"


CPU: list[float] = []  # CPU seconds (user + sys) of each _run's process and its children


def _run(argv: list[str]) -> float:
    """Wall time of ``morphq ARGV`` as a new process; its CPU time is appended to CPU."""
    import resource

    env = dict(os.environ)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "morphq", *argv], check=True, env=env,
                   stdout=subprocess.DEVNULL)  # fmt: skip
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    return wall


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--separate", action="store_true", help="also time 61 separate runs")
    args = p.parse_args()
    print(f"morphq {morphq.__version__}, numpy {np.__version__}, matplotlib "
          f"{matplotlib.__version__}, Python {platform.python_version()}, "
          f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        times = []
        for r in range(args.repeats):
            out = root / f"goals{r}"
            times.append(_run(["learn", "--config", "tuned", "--goals", "0.3:0.9:0.01",
                               "--jobs", str(args.jobs), "--out", str(out), "-q"]))  # fmt: skip
        s = json.loads((root / "goals0" / "summary.json").read_text())
        cpu_learn = statistics.median(CPU[-len(times) :])
        print(f"\n1. 61 goals cl 0.30-0.90, tuned, --jobs {args.jobs}: median "
              f"{statistics.median(times):.1f} s over {args.repeats} (each: "
              f"{', '.join(f'{t:.1f}' for t in times)} s), CPU {cpu_learn:.1f} s")  # fmt: skip
        print(f"   end-to-end success: min {s['end_to_end_min']:.4f}, 100 % for "
              f"{s['goals_with_full_success']} of {s['n_goals']} goals")  # fmt: skip
        shared, separate = s["aero_evaluations"], s["separate_runs_aero_evaluations"]
        paper = s["region_placement_aero_evaluations"]
        print(f"   aerodynamic evaluations: goal set {shared}; 61 separate runs {separate} "
              f"(same placement, {separate / shared:.1f}x), {paper} (paper's placement, "
              f"{paper / shared:.1f}x)")  # fmt: skip
        if args.separate:
            from morphq.airfoil.problem import run_experiment
            from morphq.experiment.config import load_config

            base = load_config("tuned")
            t = time.perf_counter()
            evals = 0
            for g in np.round(np.arange(0.3, 0.905, 0.01), 10):
                c = dataclasses.replace(base, goal=dataclasses.replace(base.goal, target=g))
                evals += run_experiment(c, 0).aero_evaluations
            print(f"   61 separate runs (paper's placement, one process): "
                  f"{time.perf_counter() - t:.1f} s, {evals} evaluations")  # fmt: skip
        sched = root / "flight.csv"
        sched.write_text(SCHEDULE)
        ftimes = []
        for r in range(args.repeats):
            ftimes.append(_run(["fly", str(root / "goals0"), "--schedule", str(sched),
                                "--start", "t=12,m=1", "--animate", str(root / f"o{r}.gif"),
                                "-q"]))  # fmt: skip
        from PIL import Image

        with Image.open(root / "o0.gif") as im:
            frames = im.n_frames
        cpu_fly = statistics.median(CPU[-len(ftimes) :])
        print(f"\n2. morphq fly, 5 segments, --animate out.gif ({frames} frames): median "
              f"{statistics.median(ftimes):.1f} s over {args.repeats} (each: "
              f"{', '.join(f'{t:.1f}' for t in ftimes)} s), CPU {cpu_fly:.1f} s")  # fmt: skip
        print(f"\nload average at the end: {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
