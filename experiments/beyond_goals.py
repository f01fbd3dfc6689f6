"""docs/beyond.md, section 2: other cl targets and a cm goal on the paper's state box.

    python experiments/beyond_goals.py [--seeds 10] [--jobs 2] [--out DIR]

Prints (1) the range of cl and cm over the paper's box D (thickness 10-18 %, camber 0-5 %,
camber position 40 %, 2 deg) on a 33 x 51 grid of the doublet model, and where each target's
ridge lies at t = 12 %; (2) tuned over 10 seeds for cl = 0.1, 0.3, 0.5, 0.8 and for cm goals,
with tuned's goal range and with gr_1 scaled by the ratio of the cm and cl slopes in camber.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from beyond_common import HEADER, parser, row, run_cases, save, versions
from morphq.aero import make_model
from morphq.experiment.config import load_config, with_overrides

CL_TARGETS = (0.1, 0.3, 0.5, 0.8)
CM_TARGETS = (-0.02, -0.06, -0.10)


def ridge(model: object, coefficient: str, target: float, thickness: float = 12.0) -> float:
    """Camber (% chord) at which the coefficient equals the target at this thickness."""

    def f(m: float) -> float:
        c = model.coefficients(np.array([[thickness, m, 40.0, 2.0]]))  # type: ignore[attr-defined]
        return float(getattr(c, coefficient)[0]) - target

    if f(0.0) * f(5.0) > 0:
        return float("nan")
    return float(brentq(f, 0.0, 5.0, xtol=1e-6))


def main() -> None:
    args = parser(__doc__.splitlines()[0]).parse_args()
    seeds = list(range(args.seeds))
    tuned = load_config("tuned")
    print(f"# {versions()}; seeds 0-{seeds[-1]}; base: tuned\n")

    model = make_model(tuned.aero)
    t, m = np.meshgrid(np.linspace(10, 18, 33), np.linspace(0, 5, 51))
    params = np.column_stack([t.ravel(), m.ravel(), np.full(t.size, 40.0), np.full(t.size, 2.0)])
    c = model.coefficients(params)
    print("## Reachability over D (33 x 51 grid)\n")
    print(f"cl in [{c.cl.min():.4f}, {c.cl.max():.4f}], cm in [{c.cm.min():.4f}, {c.cm.max():.4f}]")
    dcl = np.polyfit(params[:, 1], c.cl, 1)[0]
    dcm = np.polyfit(params[:, 1], c.cm, 1)[0]
    dcl_t = np.polyfit(params[:, 0], c.cl, 1)[0]
    dcm_t = np.polyfit(params[:, 0], c.cm, 1)[0]
    print(f"slopes: dcl/dm = {dcl:.4f} per % camber, dcl/dt = {dcl_t:.4f} per % thickness")
    print(f"        dcm/dm = {dcm:.4f} per % camber, dcm/dt = {dcm_t:.5f} per % thickness")
    ratio = abs(dcm / dcl)
    print(f"|dcm/dm| / |dcl/dm| = {ratio:.3f}\n")
    print("| goal | reachable in D | ridge camber at t = 12 % | ridge camber at t = 10 / 18 % |")
    print("|---|---|---|---|")
    for coef, targets in (("cl", CL_TARGETS), ("cm", CM_TARGETS)):
        vals = getattr(c, coef)
        for g in targets:
            reach = bool(vals.min() - 0.025 <= g <= vals.max() + 0.025)
            r12, r10, r18 = (ridge(model, coef, g, th) for th in (12.0, 10.0, 18.0))
            print(
                f"| {coef} = {g:g} | {'yes' if reach else 'no'} | {r12:.3f} | {r10:.3f} / {r18:.3f} |"
            )

    gr_cm = round(0.025 * ratio, 4)
    cases = {f"cl = {g:g}": with_overrides(tuned, [f"goal.target={g}"]) for g in CL_TARGETS}
    for g in CM_TARGETS:
        cases[f"cm = {g:g}, gr1 = {gr_cm:g}"] = with_overrides(
            tuned, ["goal.coefficient=cm", f"goal.target={g}", f"goal.initial_range={gr_cm}"]
        )
    cases["cm = -0.06, gr1 = 0.025"] = with_overrides(
        tuned, ["goal.coefficient=cm", "goal.target=-0.06"]
    )
    res = run_cases(cases, seeds, args.jobs)
    print(f"\n## tuned on other goals (cm goal range scaled: gr1 = 0.025 x {ratio:.3f})\n")
    print(HEADER.replace("| case |", "| goal |"))
    for label, runs in res.items():
        print(row(label, runs))
    print("\n| goal | level-3 region (camber %) | pseudogoals l1 / l2 / l3 (median) |")
    print("|---|---|---|")
    for label, runs in res.items():
        ok = [r for r in runs if "error" not in r]
        if not ok:
            continue
        reg = ok[0]["regions"][-1]
        pg = " / ".join(
            f"{np.median([r['levels'][j]['pseudogoals'] for r in ok]):g}"
            for j in range(len(ok[0]["levels"]))
        )
        print(f"| {label} | [{reg[0][1]:.3f}, {reg[1][1]:.3f}] (seed 0) | {pg} |")
    fixes = {
        "cl = 0.5, discount 0.99": ["learning.discount=0.99"],
        "cl = 0.5, discount 0.995": ["learning.discount=0.995"],
        "cl = 0.5, scrambled_halton": ["grid.method=scrambled_halton"],
        "cl = 0.5, nodes [100, 200, 800]": ["grid.nodes=[100, 200, 800]"],
        "cl = 0.5, nodes [181, 359, 600]": ["grid.nodes=[181, 359, 600]"],
    }
    fres = run_cases(
        {k: with_overrides(tuned, ["goal.target=0.5", *v]) for k, v in fixes.items()},
        seeds,
        args.jobs,
    )
    print("\n## cl = 0.5: what must change\n")
    print(HEADER.replace("| case |", "| variant |"))
    for label, runs in fres.items():
        print(row(label, runs))
    gres = run_cases(
        {
            f"{k}, discount 0.99": with_overrides(cfg, ["learning.discount=0.99"])
            for k, cfg in cases.items()
            if k != "cl = 0.1"
        },
        seeds,
        args.jobs,
    )
    print("\n## Discount 0.99 on every goal\n")
    print(HEADER.replace("| case |", "| goal |"))
    for label, runs in gres.items():
        print(row(label, runs))
    path = save(args.out, "beyond_goals", {"runs": res, "fixes": fres, "discount_0.99": gres})
    print(f"\nraw results: {path}")


if __name__ == "__main__":
    main()
