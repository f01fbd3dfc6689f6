"""Three- and four-parameter states: the 10-seed studies behind docs/dimensions.md.

Runs each named variant as a study (:func:`morphq.experiment.studies.study.run_study`, one run per seed, run
directories under ``<out>/<variant>/seed<N>``, reused when complete) and prints one Markdown
table row per variant: nodes and pseudogoals per level, episodes per level as
``median [min, max]``, how many runs each level converged in, aerodynamic evaluations, final
goal range, end-to-end success (median and worst seed) and wall time per run.

Usage::

    python experiments/dimensions_studies.py --out /tmp/dim [--seeds 0-9] [--jobs 2] \
        [--only q4,four_params]
    python experiments/dimensions_studies.py --list
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

import morphq
from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import load_config, with_overrides
from morphq.experiment.studies.study import parse_seeds, run_study

S3 = [
    'problem.state=["thickness", "camber", "incidence"]',
    "problem.lower=[10.0, 0.0, 0.0]",
    "problem.upper=[18.0, 5.0, 4.0]",
]
S4 = [
    'problem.state=["thickness", "camber", "camber_pos", "incidence"]',
    "problem.lower=[10.0, 0.0, 20.0, 0.0]",
    "problem.upper=[18.0, 5.0, 60.0, 4.0]",
]
#: the brief's quick 4-D try: paper settings but these learning values
QUICK = [
    "learning.discount=0.9",
    "learning.learning_rate=0.1",
    "multiresolution.carry_over=scaled",
]
TUNED = ["learning.learning_rate=1.0", "learning.discount=0.97", "multiresolution.carry_over=zero"]


SCR = ["grid.method=scrambled_halton"]
G99 = ["learning.discount=0.99"]
M4 = ["multiresolution.levels=4", "multiresolution.shrink=0.3419951893"]


def nodes(*n: int) -> list[str]:
    return [f"grid.nodes={list(n)}"]


#: name -> (base configuration, overrides, what the row asks)
VARIANTS: dict[str, tuple[str, list[str], str]] = {
    # --- 4-D: what limits the quick try
    "q4": ("paper", S4 + nodes(400, 800, 3000) + QUICK, "the quick 4-D try"),
    "q4_lr1": (
        "paper",
        S4 + nodes(400, 800, 3000) + QUICK + ["learning.learning_rate=1.0"],
        "quick try, learning rate 1",
    ),
    "q4_g097": (
        "paper",
        S4 + nodes(400, 800, 3000) + QUICK + ["learning.discount=0.97"],
        "quick try, discount 0.97",
    ),
    "q4_zero": (
        "paper",
        S4 + nodes(400, 800, 3000) + QUICK + ["multiresolution.carry_over=zero"],
        "quick try, carry-over zero",
    ),
    "q4_lr1_g097": (
        "paper",
        S4
        + nodes(400, 800, 3000)
        + QUICK
        + ["learning.learning_rate=1.0", "learning.discount=0.97"],
        "quick try, learning rate 1 and discount 0.97 (scaled carry-over)",
    ),
    "t4_400": ("tuned", S4 + nodes(400, 800, 3000), "tuned learning, the quick try's nodes"),
    # --- 4-D node sweep with the tuned learning values
    "t4_200": ("tuned", S4 + nodes(200, 400, 800), "tuned, 4-D"),
    "t4_300": ("tuned", S4 + nodes(300, 600, 1200), "tuned, 4-D"),
    "t4_400b": ("tuned", S4 + nodes(400, 800, 1600), "tuned, 4-D"),
    "t4_100": ("tuned", S4 + nodes(100, 200, 400), "tuned, 4-D (the 2-D node counts)"),
    # --- 3-D with the tuned learning values
    "t3_100": ("tuned", S3 + nodes(100, 200, 400), "tuned, 3-D (the 2-D node counts)"),
    "t3_150": ("tuned", S3 + nodes(150, 300, 600), "tuned, 3-D"),
    "t3_200": ("tuned", S3 + nodes(200, 400, 800), "tuned, 3-D"),
    "q3": ("paper", S3 + nodes(200, 400, 800) + QUICK, "3-D with the quick try's learning values"),
    # --- node sets that change with the seed (scrambled Halton): robustness to the graph
    "t3_100_scr": (
        "tuned",
        S3 + nodes(100, 200, 400) + ["grid.method=scrambled_halton"],
        "tuned, 3-D, scrambled Halton",
    ),
    "t3_150_scr": (
        "tuned",
        S3 + nodes(150, 300, 600) + ["grid.method=scrambled_halton"],
        "tuned, 3-D, scrambled Halton",
    ),
    "t4_300_scr": (
        "tuned",
        S4 + nodes(300, 600, 1200) + ["grid.method=scrambled_halton"],
        "tuned, 4-D, scrambled Halton",
    ),
    "t4_400_scr": (
        "tuned",
        S4 + nodes(400, 800, 1600) + ["grid.method=scrambled_halton"],
        "tuned, 4-D, scrambled Halton",
    ),
    # --- 4-D: last-level nodes, and the goal-range schedule
    "t4_300_900": ("tuned", S4 + nodes(300, 600, 900), "tuned, 4-D"),
    "t4_300_2000": ("tuned", S4 + nodes(300, 600, 2000), "tuned, 4-D"),
    "t4_gr05": (
        "tuned",
        S4
        + nodes(300, 600, 1200)
        + ["goal.initial_range=0.05", "multiresolution.shrink=0.1414213562"],
        "tuned, 4-D, gr_1 0.05, gf 0.141",
    ),
    "t4_m4": (
        "tuned",
        S4
        + nodes(300, 600, 900, 1200)
        + ["multiresolution.levels=4", "multiresolution.shrink=0.3419951893"],
        "tuned, 4-D, 4 levels, gf 0.342",
    ),
    # --- scrambled Halton (a new node set per seed), larger sets and discount 0.99
    "t4_300_scr_g99": ("tuned", S4 + nodes(300, 600, 1200) + SCR + G99, "4-D"),
    "t4_400_2000_scr": ("tuned", S4 + nodes(400, 800, 2000) + SCR, "4-D"),
    "t4_400_2000_scr_g99": ("tuned", S4 + nodes(400, 800, 2000) + SCR + G99, "4-D"),
    "t4_300_2000_scr_g99": ("tuned", S4 + nodes(300, 600, 2000) + SCR + G99, "4-D"),
    "t4_m4_scr": ("tuned", S4 + nodes(300, 600, 900, 1200) + SCR + M4, "4-D, 4 levels"),
    "t4_m4_scr_g99": ("tuned", S4 + nodes(300, 600, 900, 1200) + SCR + M4 + G99, "4-D, 4 levels"),
    "t3_150_scr_g99": ("tuned", S3 + nodes(150, 300, 600) + SCR + G99, "3-D"),
    "t3_200_scr": ("tuned", S3 + nodes(200, 400, 800) + SCR, "3-D"),
    "t3_200_scr_g99": ("tuned", S3 + nodes(200, 400, 800) + SCR + G99, "3-D"),
    # --- narrower next region: margin 0.5 node spacings
    "t4_300_scr_m05": (
        "tuned",
        S4 + nodes(300, 600, 1200) + SCR + ["multiresolution.margin=0.5"],
        "4-D",
    ),
    "t4_300_scr_m05_g99": (
        "tuned",
        S4 + nodes(300, 600, 1200) + SCR + G99 + ["multiresolution.margin=0.5"],
        "4-D",
    ),
    "t3_150_scr_m05_g99": (
        "tuned",
        S3 + nodes(150, 300, 600) + SCR + G99 + ["multiresolution.margin=0.5"],
        "3-D",
    ),
    "t4_300_1500_scr_g99": ("tuned", S4 + nodes(300, 600, 1500) + SCR + G99, "4-D"),
    "t4_200_2000_scr_g99": ("tuned", S4 + nodes(200, 400, 2000) + SCR + G99, "4-D"),
    "t3_150_900_scr_g99": ("tuned", S3 + nodes(150, 300, 900) + SCR + G99, "3-D"),
    "t3_100_800_scr_g99": ("tuned", S3 + nodes(100, 200, 800) + SCR + G99, "3-D"),
    # --- the shipped settings with fewer nodes (last level, or all levels)
    "four_params_600": ("four_params", nodes(300, 600, 600), "four_params, last level 600"),
    "four_params_900": ("four_params", nodes(300, 600, 900), "four_params, last level 900"),
    "four_params_300": ("four_params", nodes(300, 600, 1200), "four_params, [300, 600, 1200]"),
    "three_params_450": ("three_params", nodes(150, 300, 450), "three_params, last level 450"),
    "three_params_150": ("three_params", nodes(150, 300, 600), "three_params, [150, 300, 600]"),
    "four_params_g995": (
        "four_params",
        [*nodes(300, 600, 1200), "learning.discount=0.995"],
        "four_params, [300, 600, 1200], discount 0.995",
    ),
    "four_params_200_g995": (
        "four_params",
        [*nodes(200, 400, 800), "learning.discount=0.995"],
        "four_params, [200, 400, 800], discount 0.995",
    ),
    "three_params_g995": (
        "three_params",
        [*nodes(150, 300, 600), "learning.discount=0.995"],
        "three_params, [150, 300, 600], discount 0.995",
    ),
    "three_params_100": ("three_params", nodes(100, 200, 400), "three_params, [100, 200, 400]"),
    # --- the shipped configurations
    "three_params": ("three_params", [], "shipped three_params.toml"),
    "four_params": ("four_params", [], "shipped four_params.toml"),
}


def variant_config(name: str) -> ExperimentConfig:
    base, overrides, _ = VARIANTS[name]
    return with_overrides(load_config(base), overrides)


def _mmm(values: list[float], digits: int = 0) -> str:
    arr = np.asarray(values, dtype=float)
    arr = arr[np.isfinite(arr)]
    if arr.size == 0:
        return "-"
    med, lo, hi = np.median(arr), arr.min(), arr.max()
    if lo == hi:
        return f"{med:.{digits}f}"
    return f"{med:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def row(name: str, summaries: tuple[dict[str, Any], ...], config: ExperimentConfig) -> str:
    levels = range(config.multiresolution.levels)
    lv = [[s["levels"][j] for s in summaries if j < len(s["levels"])] for j in levels]
    pg = " / ".join(_mmm([x["pseudogoals"] for x in lev]) for lev in lv)
    ep = " / ".join(_mmm([x["episodes"] for x in lev]) for lev in lv)
    conv = " / ".join(str(sum(x["stop_reason"] == "converged" for x in lev)) for lev in lv)
    e2e = [100 * s["end_to_end_success"] for s in summaries]
    aero = _mmm([s["aero_evaluations"] for s in summaries])
    total = _mmm([s["total_episodes"] for s in summaries])
    wall = _mmm([s["wall_time_s"] for s in summaries], 1)
    return (
        f"| {name} | {list(config.grid.nodes)} | {pg} | {ep} | {total} | {conv} | {aero} | "
        f"+-{config.goal_ranges()[-1]:g} | {np.median(e2e):.1f} % | {min(e2e):.1f} % | {wall} |"
    )


HEADER = (
    "| variant | nodes | pseudogoals per level | episodes per level | total episodes | "
    "converged (runs) per level | aero evaluations | final range | end-to-end median | "
    "worst seed | wall s per run |\n|---|---|---|---|---|---|---|---|---|---|---|"
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/dimensions", help="root of the study directories")
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", default="", help="comma-separated variant names (default: all)")
    ap.add_argument("--list", action="store_true", help="list the variants and exit")
    args = ap.parse_args(argv)
    if args.list:
        for name, (base, overrides, what) in VARIANTS.items():
            print(f"{name}: {what}; --config {base} " + " ".join(f"--set '{o}'" for o in overrides))
        return 0
    names = [n for n in args.only.split(",") if n] or list(VARIANTS)
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        print(f"unknown variants {unknown}; known: {', '.join(VARIANTS)}", file=sys.stderr)
        return 2
    seeds = parse_seeds(args.seeds)
    print(
        f"morphq {morphq.__version__}, numpy {np.__version__}, Python {platform.python_version()}, "
        f"seeds {args.seeds}, jobs {args.jobs}\n"
    )
    print(HEADER)
    for name in names:
        config = variant_config(name)
        t0 = time.perf_counter()
        study = run_study(config, seeds, jobs=args.jobs, out=Path(args.out) / name)
        print(row(name, study.summaries, config), flush=True)
        print(f"  {name}: {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
