"""docs/beyond.md, section 3 (viscous): tuned against viscous XFOIL (Re = 1e6).

    python experiments/beyond_viscous.py [--seeds 10] [--out DIR]

Needs Debian's ``xfoil``. (1) On the paper's box, seed 0: the run stops at level 1 on the
level-1 nodes where viscous XFOIL does not converge (NaN); the error and those nodes are
printed. (2) On the box with camber limited to [0, 2] % (the cl = 0.3 ridge lies at 0.68-0.74 %
camber in viscous XFOIL; the non-converging nodes at > 2.4 %), tuned with each model as the
environment over the seeds (viscous XFOIL fails there too: its non-converged points are
scattered, not confined to high camber). (3) On the paper's box, viscous XFOIL wrapped in
NaNFilled, a declared benchmark-side workaround that gives each non-converged point the
inverse-distance-weighted coefficients of its 4 nearest converged nodes. The runs are serial
and share one model per case (one cache), so XFOIL analyses each node once over all seeds:
with unscrambled Halton every seed has the same nodes. "aero evaluations" is therefore the
seed-0 run's count (later seeds hit the cache), and wall times after seed 0 are cache hits.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any

import numpy as np

from beyond_common import HEADER, parser, row, save, versions
from morphq.aero import make_model
from morphq.airfoil.problem import run_experiment
from morphq.experiment.config import load_config, with_overrides
from morphq.experiment.store.layout import summary_dict
from morphq.grid.coverage import coverage
from morphq.grid.points import sample_nodes


class NaNFilled:
    """A benchmark-side workaround, not physics: an aerodynamic model whose non-converged
    (NaN) points get the inverse-distance-weighted coefficients of the 4 nearest converged
    points of the same call (one level's nodes), in coordinates scaled by the box D.

    It has the two members run_experiment uses (``coefficients``, ``evaluations``) and counts
    the filled points in ``filled``.
    """

    def __init__(self, model: Any, lower: Any, upper: Any) -> None:
        self.model = model
        self.lower = np.asarray(lower, dtype=float)
        self.upper = np.asarray(upper, dtype=float)
        self.filled: dict[tuple[float, float], int] = {}  # (t, m) -> times filled

    @property
    def evaluations(self) -> int:
        return int(self.model.evaluations)

    def coefficients(self, params: Any) -> Any:
        c = self.model.coefficients(params)
        bad = ~np.isfinite(c.cl)
        if not bad.any():
            return c
        x = (np.asarray(params)[:, :2] - self.lower) / (self.upper - self.lower)
        good = np.flatnonzero(~bad)
        new = {k: np.array(getattr(c, k), dtype=float) for k in ("cl", "cl_pressure", "cm")}
        for i in np.flatnonzero(bad):
            d = np.linalg.norm(x[good] - x[i], axis=1)
            near = good[np.argsort(d)[:4]]
            w = 1.0 / np.maximum(d[np.argsort(d)[:4]], 1e-12)
            for v in new.values():
                v[i] = float(np.sum(w * v[near]) / np.sum(w))
            key = (round(float(params[i][0]), 6), round(float(params[i][1]), 6))
            self.filled[key] = self.filled.get(key, 0) + 1
        return dataclasses.replace(c, **new)


MODELS = {
    "doublet": [],
    "xfoil inviscid": ["aero.model=xfoil"],
    "xfoil viscous Re 1e6": ["aero.model=xfoil", "aero.reynolds=1e6"],
}


def main() -> None:
    args = parser(__doc__.splitlines()[0]).parse_args()
    seeds = list(range(args.seeds))
    tuned = load_config("tuned")
    print(f"# {versions()}; seeds 0-{seeds[-1]}; base: tuned; serial\n")

    viscous = with_overrides(tuned, MODELS["xfoil viscous Re 1e6"])
    model = make_model(viscous.aero)
    print("## Paper's box, viscous XFOIL, seed 0\n")
    try:
        run_experiment(viscous, 0, aero=model)
        print("ran without error")
    except ValueError as exc:
        print(f"ValueError: {exc}\n")
    p = viscous.problem
    nodes = sample_nodes("halton", viscous.grid.nodes[0], p.lower, p.upper)
    full = np.column_stack([nodes, np.full(len(nodes), p.camber_pos), np.full(len(nodes), 2.0)])
    cl = model.coefficients(full).cl
    bad = np.flatnonzero(~np.isfinite(cl))
    print(f"level-1 nodes where viscous XFOIL returns NaN ({bad.size} of {len(nodes)}):\n")
    print("| node | thickness % | camber % |")
    print("|---|---|---|")
    for i in bad:
        print(f"| {i} | {nodes[i, 0]:.4f} | {nodes[i, 1]:.4f} |")
    print(f"\nfinite cl on the level-1 nodes spans [{np.nanmin(cl):.4f}, {np.nanmax(cl):.4f}]")

    print("\n## Camber limited to [0, 2] %: tuned with each model as the environment\n")
    res: dict[str, list[dict[str, Any]]] = {}
    print(HEADER.replace("| case |", "| model |"))
    for label, extra in MODELS.items():
        cfg = with_overrides(tuned, [*extra, "problem.upper=[18.0, 2.0]"])
        mdl = make_model(cfg.aero)
        runs = []
        for s in seeds:
            t0 = time.perf_counter()
            try:
                result = run_experiment(cfg, s, aero=mdl)
            except ValueError as exc:
                runs.append({"seed": s, "error": f"ValueError: {exc}"})
                continue
            summary = summary_dict(result)
            summary["wall_time_s"] = time.perf_counter() - t0
            if s != seeds[0] and runs and "aero_evaluations" in runs[0]:
                summary["aero_evaluations"] = runs[0]["aero_evaluations"]
            last = result.levels[-1]
            summary["last_goal_nodes"] = np.asarray(last.nodes)[np.asarray(last.goal)].tolist()
            summary["regions"] = [np.asarray(lv.region).tolist() for lv in result.levels]
            summary["l1_coverage"] = dataclasses.asdict(
                coverage(result.levels[0].nodes, cfg.problem.lower, cfg.problem.upper)
            )
            runs.append(summary)
        res[label] = runs
        print(row(label, runs), flush=True)
    print("\n| model | level-3 region, camber % (seed 0) | level-3 pseudogoals: camber % |")
    print("|---|---|---|")
    for label, runs in res.items():
        ok = [r for r in runs if "error" not in r]
        if not ok:
            print(f"| {label} | failed | |")
            continue
        reg = ok[0]["regions"][-1]
        cam = [q[1] for r in ok for q in r["last_goal_nodes"]]
        print(
            f"| {label} | [{reg[0][1]:.3f}, {reg[1][1]:.3f}] "
            f"| {np.median(cam):.3f} [{min(cam):.3f}, {max(cam):.3f}] |"
        )
    print("\n## Paper's box, viscous XFOIL with non-converged points filled (workaround)\n")
    filled = NaNFilled(make_model(viscous.aero), p.lower, p.upper)
    fruns = []
    for s in seeds:
        t0 = time.perf_counter()
        result = run_experiment(viscous, s, aero=filled)
        summary = summary_dict(result)
        summary["wall_time_s"] = time.perf_counter() - t0
        if fruns:
            summary["aero_evaluations"] = fruns[0]["aero_evaluations"]
        last = result.levels[-1]
        summary["last_goal_nodes"] = np.asarray(last.nodes)[np.asarray(last.goal)].tolist()
        summary["regions"] = [np.asarray(lv.region).tolist() for lv in result.levels]
        fruns.append(summary)
    res["xfoil viscous Re 1e6, NaN filled"] = fruns
    print(HEADER.replace("| case |", "| model |"))
    print(row("xfoil viscous Re 1e6, NaN filled", fruns))
    cam = [q[1] for r in fruns for q in r["last_goal_nodes"]]
    reg = fruns[0]["regions"]
    print(f"\nnon-converged points filled (distinct, all levels, all seeds): {len(filled.filled)}")
    for (t, m), times in sorted(filled.filled.items(), key=lambda kv: kv[0][1]):
        print(f"  t = {t:.4f} %, m = {m:.4f} % (in {times} runs)")
    print(
        f"level-2 region camber (seed 0): [{reg[1][0][1]:.3f}, {reg[1][1][1]:.3f}]; "
        f"level-3: [{reg[-1][0][1]:.3f}, {reg[-1][1][1]:.3f}]"
    )
    print(f"level-3 pseudogoals, camber %: {np.median(cam):.3f} [{min(cam):.3f}, {max(cam):.3f}]")
    path = save(args.out, "beyond_viscous", {"runs": res})
    print(f"\nraw results: {path}")


if __name__ == "__main__":
    main()
