"""docs/beyond.md, section 3: the same learning against XFOIL, inviscid and viscous.

    python experiments/beyond_aero_models.py [--seeds 10] [--jobs 2] [--out DIR]

Needs Debian's ``xfoil``. Prints (1) the cl = 0.3 ridge (camber at which cl = 0.3, at
thickness 10, 12, 18 %) of the doublet model, XFOIL inviscid and XFOIL viscous (Re = 1e6);
(2) tuned over the seeds with each model as the environment (aero.model, aero.reynolds); (3)
the cl that each model gives on the final (level-3) pseudogoals learned against the doublet
model, i.e. how far off a doublet-learned shape is in the other models.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from beyond_common import HEADER, parser, row, run_cases, save, spread, versions
from morphq.aero import make_model
from morphq.aero.config import AeroConfig
from morphq.experiment.config import load_config, with_overrides

MODELS = {
    "doublet": [],
    "xfoil inviscid": ["aero.model=xfoil"],
    "xfoil viscous Re 1e6": ["aero.model=xfoil", "aero.reynolds=1e6"],
}


def ridge(model: object, thickness: float, target: float = 0.3) -> float:
    """Camber (% chord) at which cl = target, at 2 deg and camber position 40 %."""

    def f(m: float) -> float:
        c = model.coefficients(np.array([[thickness, m, 40.0, 2.0]]))  # type: ignore[attr-defined]
        return float(c.cl[0]) - target

    return float(brentq(f, 0.0, 2.0, xtol=1e-5))


def main() -> None:
    args = parser(__doc__.splitlines()[0]).parse_args()
    seeds = list(range(args.seeds))
    tuned = load_config("tuned")
    print(f"# {versions()}; seeds 0-{seeds[-1]}; base: tuned\n")
    configs = {k: with_overrides(tuned, v) for k, v in MODELS.items()}
    models = {k: make_model(c.aero) for k, c in configs.items()}

    print("## The cl = 0.3 ridge (camber %, 2 deg, p = 40 %)\n")
    print("| model | t = 10 % | t = 12 % | t = 18 % | cl at (12, 0.5) |")
    print("|---|---|---|---|---|")
    for k, mdl in models.items():
        r = [ridge(mdl, t) for t in (10.0, 12.0, 18.0)]
        cl = float(mdl.coefficients(np.array([[12.0, 0.5, 40.0, 2.0]])).cl[0])
        print(f"| {k} | {r[0]:.4f} | {r[1]:.4f} | {r[2]:.4f} | {cl:.4f} |")

    res = run_cases(configs, seeds, args.jobs)
    print("\n## tuned with each model as the environment\n")
    print(HEADER.replace("| case |", "| model |"))
    for label, runs in res.items():
        print(row(label, runs))
    print(
        "\n| model | level-3 region, camber % (median lower, upper) | level-3 pseudogoals: camber % |"
    )
    print("|---|---|---|")
    for label, runs in res.items():
        ok = [r for r in runs if "error" not in r]
        if not ok:
            print(f"| {label} | failed | |")
            continue
        lo = spread([r["regions"][-1][0][1] for r in ok], 3)
        hi = spread([r["regions"][-1][1][1] for r in ok], 3)
        cam = [p[1] for r in ok for p in r["last_goal_nodes"]]
        print(f"| {label} | {lo}, {hi} | {np.median(cam):.3f} [{min(cam):.3f}, {max(cam):.3f}] |")

    print("\n## cl of the doublet-learned final pseudogoals in each model (all seeds pooled)\n")
    goals = np.array([p for r in res["doublet"] if "error" not in r for p in r["last_goal_nodes"]])
    full = np.column_stack([goals, np.full(len(goals), 40.0), np.full(len(goals), 2.0)])
    print(f"{len(goals)} shapes (the doublet's final band: cl = 0.3 +- 0.001)\n")
    print("| model | cl median [min, max] | NaN |")
    print("|---|---|---|")
    for k in MODELS:
        cl = make_model(configs[k].aero if k != "doublet" else AeroConfig()).coefficients(full).cl
        nan = int(np.isnan(cl).sum())
        print(f"| {k} | {spread(list(cl), 4)} | {nan} |")
    path = save(args.out, "beyond_aero_models", {"runs": res})
    print(f"\nraw results: {path}")


if __name__ == "__main__":
    main()
