"""Regenerate the tables of docs/reproduction.md: paper vs ours, the ablation, the physics.

Runs (or reuses, see :func:`morphq.experiment.studies.study.run_study`) one study per configuration under
``--root`` and prints Markdown:

- ``compare``: the paper's reported figures beside the shipped ``paper`` and ``tuned``
  configurations over the seeds (median [min, max]): episodes per level, the episode at which
  each level first passed the success threshold, stop reasons, exact greedy success at the
  stop, nodes, state-action pairs, final goal range, end-to-end success, aerodynamic
  evaluations, wall time, and the nodes a grid of the last level's density over the whole
  domain would need (:func:`morphq.grid.regions.equivalent_full_domain_nodes`).
- ``ablation``: ``tuned``, then ``tuned`` with each key that differs from ``paper`` reverted
  to the paper's value, one at a time.
- ``robustness``: ``tuned`` and neighbouring choices (discount, node counts) on the paper's
  unscrambled Halton nodes (one node set for every seed) and on scrambled Halton nodes (a new
  node set per seed), with the worst value-iteration success of any level over the seeds (is
  the discounted optimum itself good enough on every node set?).
- ``physics``: where the cl = 0.3 ridge lies in the aerodynamic model.

Usage::

    python experiments/reproduce_tables.py --root /tmp/morphq-repro --seeds 0-9 --jobs 2
    python experiments/reproduce_tables.py --only physics
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import config_to_dict, load_config, with_overrides
from morphq.experiment.studies.study import parse_seeds, run_study

PAPER_REPORTED: dict[str, Any] = {
    "episodes": ["800", "within 800", "within 1400 (a)"],
    "first": ["within 200", "within 800 (b)", "within 1400"],
    "total_episodes": "about 3000 of 15000",
    "total_nodes": "2543",
    "pairs": "10172 (c)",
    "full": "over 19000 (86.7 % fewer)",
}


def differing_keys(tuned: ExperimentConfig, paper: ExperimentConfig) -> list[str]:
    """``section.key`` of every value in which ``tuned`` differs from ``paper`` (name aside)."""
    a, b = config_to_dict(tuned), config_to_dict(paper)
    out = []
    for section, table in a.items():
        if section == "name":
            continue
        for key, value in table.items():
            if b[section][key] != value:
                out.append(f"{section}.{key}")
    return out


def toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return repr(value)


def reverted(tuned: ExperimentConfig, paper: ExperimentConfig, key: str) -> ExperimentConfig:
    section, sub = key.split(".")
    value = config_to_dict(paper)[section][sub]
    cfg = with_overrides(tuned, [f"{key}={toml_value(value)}"])
    return dataclasses.replace(cfg, name=f"tuned-without-{key}")


def stat(values: list[float | None], digits: int = 0, pct: bool = False) -> str:
    vals = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    missing = len(values) - len(vals)
    if not vals:
        return f"never ({missing})" if missing else "-"
    s = 100.0 if pct else 1.0
    arr = np.asarray(vals, dtype=float) * s
    med, lo, hi = (f"{x:.{digits}f}" for x in (np.median(arr), arr.min(), arr.max()))
    text = med if lo == hi else f"{med} [{lo}, {hi}]"
    if pct:
        text += " %"
    if missing:
        text += f", never in {missing}"
    return text


def exact_level_success(run_dir: Path) -> list[float]:
    """Exact greedy success from every non-goal node of each level (all boundaries noted)."""
    from morphq.experiment.results import load_result
    from morphq.learn.qlearning import rollout_outcomes
    from morphq.learn.qlearning_python import Agent

    run = load_result(run_dir)
    out = []
    for lev in run.levels:
        ng = np.flatnonzero(~lev.goal).astype(np.int64)
        if ng.size == 0:
            out.append(1.0)
            continue
        o, _, _ = rollout_outcomes(
            Agent(
                np.ascontiguousarray(lev.q),
                np.ascontiguousarray(lev.neighbors < 0),
                lev.neighbors,
                lev.goal,
            ),
            ng,
            run.config.level_learning(lev.level).max_steps,
        )
        out.append(float(np.mean(o == 1)))
    return out


def study(cfg: ExperimentConfig, root: Path, tag: str, seeds: tuple[int, ...], jobs: int) -> Any:
    return run_study(cfg, seeds, jobs=jobs, out=root / tag)


def compare_table(studies: dict[str, Any], root: Path) -> str:
    from morphq.grid.regions import equivalent_full_domain_nodes

    cols = list(studies)
    rows: list[tuple[str, str, list[str]]] = []
    n_levels = max(len(s["levels"]) for st in studies.values() for s in st.summaries)
    per: dict[str, dict[str, Any]] = {}
    for name, st in studies.items():
        sums = st.summaries
        exact = [exact_level_success(root / name / f"seed{s['seed']}") for s in sums]
        full = []
        for s in sums:
            last = s["levels"][-1]
            region = [last["region"]["lower"], last["region"]["upper"]]
            domain = [s["config"]["problem"]["lower"], s["config"]["problem"]["upper"]]
            full.append(equivalent_full_domain_nodes(last["nodes"], region, domain))
        per[name] = {"sums": sums, "exact": exact, "full": full}
    for j in range(n_levels):
        lvl = f"level {j + 1}"
        rows.append(
            (
                f"{lvl}: episodes",
                PAPER_REPORTED["episodes"][j],
                [stat([s["levels"][j]["episodes"] for s in per[c]["sums"]]) for c in cols],
            )
        )
        rows.append(
            (
                f"{lvl}: first episode with success >= 98 %",
                PAPER_REPORTED["first"][j],
                [
                    stat([s["levels"][j]["first_success_episode"] for s in per[c]["sums"]])
                    for c in cols
                ],
            )
        )
        rows.append(
            (
                f"{lvl}: stopped by both criteria",
                "yes",
                [
                    f"{sum(s['levels'][j]['stop_reason'] == 'converged' for s in per[c]['sums'])}"
                    f" of {len(per[c]['sums'])}"
                    for c in cols
                ],
            )
        )
        rows.append(
            (
                f"{lvl}: Monte Carlo success at the stop",
                "> 98 %",
                [stat([s["levels"][j]["success"] for s in per[c]["sums"]], 1, True) for c in cols],
            )
        )
        rows.append(
            (
                f"{lvl}: exact success at the stop (every non-goal node)",
                "-",
                [stat([e[j] for e in per[c]["exact"]], 1, True) for c in cols],
            )
        )
        rows.append(
            (
                f"{lvl}: nodes (pseudogoals)",
                ["181", "359", "2003"][j] if j < 3 else "-",
                [
                    stat([s["levels"][j]["nodes"] for s in per[c]["sums"]])
                    + " ("
                    + stat([s["levels"][j]["pseudogoals"] for s in per[c]["sums"]])
                    + ")"
                    for c in cols
                ],
            )
        )
    rows += [
        (
            "total episodes",
            PAPER_REPORTED["total_episodes"],
            [
                stat([s["total_episodes"] for s in per[c]["sums"]])
                + f" of {per[c]['sums'][0]['episode_budget']}"
                for c in cols
            ],
        ),
        (
            "total nodes",
            PAPER_REPORTED["total_nodes"],
            [stat([s["total_nodes"] for s in per[c]["sums"]]) for c in cols],
        ),
        (
            "state-action pairs",
            PAPER_REPORTED["pairs"],
            [stat([s["total_state_action_pairs"] for s in per[c]["sums"]]) for c in cols],
        ),
        (
            "nodes at the last level's density over all of D",
            PAPER_REPORTED["full"],
            [
                stat(per[c]["full"])
                + " ("
                + stat(
                    [
                        100 * (1 - s["total_nodes"] / f)
                        for s, f in zip(per[c]["sums"], per[c]["full"], strict=True)
                    ],
                    1,
                )
                + " % fewer)"
                for c in cols
            ],
        ),
        (
            "final goal range",
            "+-0.001",
            [f"+-{per[c]['sums'][0]['final_goal_range']:.3g}" for c in cols],
        ),
        (
            "end-to-end success (10000 shapes uniform in D)",
            "not reported",
            [stat([s["end_to_end_success"] for s in per[c]["sums"]], 2, True) for c in cols],
        ),
        (
            "aerodynamic evaluations (distinct nodes)",
            "not reported",
            [stat([s["aero_evaluations"] for s in per[c]["sums"]]) for c in cols],
        ),
        (
            "Q updates",
            "not reported",
            [stat([s["q_updates"] for s in per[c]["sums"]]) for c in cols],
        ),
        (
            "wall time per run, s (in-process, 2 runs in parallel)",
            "not reported",
            [stat([s["wall_time_s"] for s in per[c]["sums"]], 2) for c in cols],
        ),
    ]
    head = "| figure | paper (reported) | " + " | ".join(f"`{c}` (ours)" for c in cols) + " |"
    lines = [head, "|---|---|" + "---|" * len(cols)]
    lines += [f"| {a} | {b} | " + " | ".join(c) + " |" for a, b, c in rows]
    return "\n".join(lines)


def ablation_table(tuned: Any, variants: list[tuple[str, Any]]) -> str:
    lines = [
        "| configuration | total episodes | level 1 | level 2 | level 3 | levels stopped by "
        "both criteria | aero evaluations | end-to-end success | worst seed |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, st in [("`tuned`", tuned), *variants]:
        sums = st.summaries
        n_levels = max(len(s["levels"]) for s in sums)
        lv = [
            stat([s["levels"][j]["episodes"] if j < len(s["levels"]) else None for s in sums])
            for j in range(n_levels)
        ]
        lv += ["-"] * (3 - len(lv))
        conv = "/".join(
            str(
                sum(
                    j < len(s["levels"]) and s["levels"][j]["stop_reason"] == "converged"
                    for s in sums
                )
            )
            for j in range(n_levels)
        )
        worst = min(sums, key=lambda s: s["end_to_end_success"])
        lines.append(
            f"| {label} | {stat([s['total_episodes'] for s in sums])} | {lv[0]} | {lv[1]} | "
            f"{lv[2]} | {conv} (of {len(sums)}) | {stat([s['aero_evaluations'] for s in sums])} | "
            f"{stat([s['end_to_end_success'] for s in sums], 2, True)} | seed {worst['seed']}: "
            f"{100 * worst['end_to_end_success']:.2f} % |"
        )
    return "\n".join(lines)


ROBUSTNESS = (
    ("`tuned`", ()),
    ("discount 0.95", ("learning.discount=0.95",)),
    ("discount 0.99", ("learning.discount=0.99",)),
    ("nodes [80, 160, 400]", ("grid.nodes=[80, 160, 400]",)),
    ("nodes [60, 120, 300]", ("grid.nodes=[60, 120, 300]",)),
    ("nodes [40, 80, 200]", ("grid.nodes=[40, 80, 200]",)),
    ("nodes [120, 240, 500]", ("grid.nodes=[120, 240, 500]",)),
)


def worst_vi_success(run_dir: Path, gamma: float | None = None) -> float:
    """Smallest, over the levels, greedy success of Q* (value iteration) from every non-goal node.

    ``gamma`` None takes each level's own discount from the run's configuration.
    """
    from morphq.experiment.results import load_result
    from morphq.learn.mdp import make_mdp
    from morphq.learn.qlearning import rollout_outcomes
    from morphq.learn.qlearning_python import Agent
    from morphq.learn.value_iteration import value_iteration

    run = load_result(run_dir)
    worst = 1.0
    for lev in run.levels:
        mdp = make_mdp(lev.values, lev.neighbors, run.config.goal.target, lev.goal_range)
        ll = run.config.level_learning(lev.level)
        gm = ll.discount if gamma is None else gamma
        q = value_iteration(mdp, gm, tol=1e-13, max_iter=10**6)
        q = np.ascontiguousarray(np.where(lev.neighbors < 0, -1e300, q))
        if mdp.nongoal.size:
            o, _, _ = rollout_outcomes(
                Agent(q, np.ascontiguousarray(lev.neighbors < 0), mdp.neighbors, mdp.goal),
                mdp.nongoal,
                ll.max_steps,
            )
            worst = min(worst, float(np.mean(o == 1)))
    return worst


def robustness_table(tuned: ExperimentConfig, root: Path, seeds: tuple[int, ...], jobs: int) -> str:
    lines = [
        "| variant of `tuned` | node generator | total episodes | levels stopped by both criteria | "
        "aero evaluations | end-to-end worst seed | worst value-iteration success |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, sets in ROBUSTNESS:
        for method in ("halton", "scrambled_halton"):
            cfg = with_overrides(tuned, [*sets, f"grid.method={method}"])
            tag = "robust-" + "-".join(s.replace(" ", "") for s in sets) + f"-{method}"
            st = study(dataclasses.replace(cfg, name="tuned-variant"), root, tag, seeds, jobs)
            sums = st.summaries
            conv = "/".join(
                str(
                    sum(
                        s["levels"][j]["stop_reason"] == "converged"
                        for s in sums
                        if j < len(s["levels"])
                    )
                )
                for j in range(max(len(s["levels"]) for s in sums))
            )
            vi = min(worst_vi_success(root / tag / f"seed{s['seed']}") for s in sums)
            lines.append(
                f"| {label} | {method} | {stat([s['total_episodes'] for s in sums])} | {conv} "
                f"(of {len(sums)}) | {stat([s['aero_evaluations'] for s in sums])} | "
                f"{100 * min(s['end_to_end_success'] for s in sums):.2f} % | {100 * vi:.1f} % |"
            )
    return "\n".join(lines)


def physics_table() -> str:
    from scipy.optimize import brentq

    from morphq.aero import make_model

    model = make_model()

    def cl(t: float, m: float, alpha: float = 2.0) -> float:
        return float(model.coefficients(np.array([[t, m, 40.0, alpha]])).cl[0])

    lines = [
        "| thickness t (% c) | cl at m = 0 | camber of cl = 0.3 (% c) | dcl/dm (per % c) | "
        "cl at m = 2.4 % | alpha for cl = 0.3 at m = 2.4 % (deg) |",
        "|---|---|---|---|---|---|",
    ]
    for t in (10.0, 12.0, 14.0, 16.0, 18.0):
        m0 = brentq(lambda m, t=t: cl(t, m) - 0.3, 0.0, 3.0, xtol=1e-7)
        slope = (cl(t, m0 + 0.01) - cl(t, m0 - 0.01)) / 0.02
        a0 = brentq(lambda a, t=t: cl(t, 2.4, a) - 0.3, -6.0, 6.0, xtol=1e-7)
        lines.append(
            f"| {t:g} | {cl(t, 0.0):.4f} | {m0:.3f} | {slope:.4f} | {cl(t, 2.4):.4f} | {a0:.2f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--root", default="/tmp/morphq-repro", help="directory of the studies")
    ap.add_argument("--seeds", default="0-9")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", default="compare,ablation,robustness,physics")
    args = ap.parse_args(argv)
    root = Path(args.root)
    seeds = parse_seeds(args.seeds)
    parts = set(args.only.split(","))
    paper, tuned = load_config("paper"), load_config("tuned")
    if parts & {"compare", "ablation"}:
        st_paper = study(paper, root, "paper", seeds, args.jobs)
        st_tuned = study(tuned, root, "tuned", seeds, args.jobs)
    if "compare" in parts:
        print(f"## paper vs ours, seeds {args.seeds}\n")
        print(compare_table({"paper": st_paper, "tuned": st_tuned}, root))
        print()
    if "ablation" in parts:
        keys = differing_keys(tuned, paper)
        print(f"## ablation, seeds {args.seeds} (keys differing from paper: {', '.join(keys)})\n")
        variants = []
        for key in keys:
            cfg = reverted(tuned, paper, key)
            value = toml_value(config_to_dict(paper)[key.split(".")[0]][key.split(".")[1]])
            variants.append(
                (
                    f"`tuned`, {key} = {value} (paper)",
                    study(cfg, root, f"without-{key}", seeds, args.jobs),
                )
            )
        variants.append(("`paper`", st_paper))
        print(ablation_table(st_tuned, variants))
        print()
    if "robustness" in parts:
        print(f"## robustness to the node set, seeds {args.seeds}\n")
        print(robustness_table(tuned, root, seeds, args.jobs))
        print()
    if "physics" in parts:
        print(
            "## where cl = 0.3 lies (doublet panel method, 160 panels, p = 40 %, alpha = 2 deg)\n"
        )
        print(physics_table())
        print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
