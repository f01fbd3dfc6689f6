"""docs/aero.md, "NeuralFoil": NeuralFoil against viscous XFOIL on the paper's box.

    python experiments/neuralfoil_vs_xfoil.py [--re 1e6] [--alpha 2] [--csv FILE]

The paper's state box: thickness 10-18 % in steps of 1 %, camber 0-5 % in steps of 0.5 %,
camber position 40 %, incidence 2 deg (99 sections), on morphq's 160-panel NACA nodes (open
trailing edge), which both models see. Viscous XFOIL 6.99 (N_crit 9, free transition, the march
and retry of morphq.aero.xfoil) against NeuralFoil 0.3.3 (xlarge) at the same Reynolds number.
Prints a Markdown table of the differences (overall and by camber), XFOIL's non-converged
points, NeuralFoil's confidence, and the wall time per airfoil of each model measured in this
run (NeuralFoil: with the Kulfan fit, and with the fit cached). Needs xfoil and neuralfoil.
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from morphq.aero import make_model
from morphq.aero.config import AeroConfig


def box(alpha: float) -> np.ndarray:
    """States (t, m, p, alpha) of the paper's box."""
    return np.array(
        [(t, m, 40.0, alpha) for t in np.arange(10, 18.5, 1.0) for m in np.arange(0, 5.25, 0.5)]
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--re", type=float, default=1e6, help="Reynolds number (1e6)")
    ap.add_argument("--alpha", type=float, default=2.0, help="incidence, deg (2)")
    ap.add_argument("--csv", help="also write every point to this file")
    args = ap.parse_args()
    rows = box(args.alpha)
    cfg_nf = AeroConfig(model="neuralfoil", reynolds=args.re)
    cfg_xf = AeroConfig(model="xfoil", reynolds=args.re)

    make_model(cfg_nf).coefficients(rows[:1])  # import and warm up NeuralFoil outside the timing
    t0 = time.perf_counter()
    nf_model = make_model(cfg_nf)
    nf = nf_model.coefficients(rows)
    t_nf = time.perf_counter() - t0
    nf_model.clear_cache()  # states forgotten, Kulfan fits kept
    t0 = time.perf_counter()
    nf_model.coefficients(rows)
    t_nf_cached = time.perf_counter() - t0

    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        xf = make_model(cfg_xf).coefficients(rows)
    t_xf = time.perf_counter() - t0
    assert nf.cd is not None and xf.cd is not None and nf.confidence is not None

    ok = ~np.isnan(xf.cl)
    d_cl, d_cd, d_cm = nf.cl - xf.cl, nf.cd - xf.cd, nf.cm - xf.cm
    rel_cd = d_cd / xf.cd
    n = len(rows)
    print(
        f"NeuralFoil 0.3.3 (xlarge) vs XFOIL 6.99 viscous, Re = {args.re:.3g}, alpha = "
        f"{args.alpha:g} deg, {n} sections (t 10-18 % step 1, m 0-5 % step 0.5, p 40 %), "
        f"160 panels; XFOIL converged on {int(ok.sum())}/{n}"
    )
    print()
    print(
        "| camber (%) | points | mean cl XFOIL | max abs dcl | mean dcl | max abs dcd "
        "| max rel dcd | max abs dcm | min confidence |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")

    def line(label: str, sel: np.ndarray) -> str:
        s = sel & ok
        return (
            f"| {label} | {int(s.sum())}/{int(sel.sum())} | {np.mean(xf.cl[s]):.4f} | "
            f"{np.max(np.abs(d_cl[s])):.4f} | {np.mean(d_cl[s]):+.4f} | "
            f"{np.max(np.abs(d_cd[s])):.5f} | {100 * np.max(np.abs(rel_cd[s])):.1f} % | "
            f"{np.max(np.abs(d_cm[s])):.4f} | {np.min(nf.confidence[sel]):.3f} |"
        )

    for m in np.unique(rows[:, 1]):
        print(line(f"{m:g}", rows[:, 1] == m))
    print(line("all", np.ones(n, dtype=bool)))
    print()
    print(
        f"wall time per airfoil (one alpha), this run: NeuralFoil {1e3 * t_nf / n:.2f} ms with "
        f"the Kulfan fit, {1e3 * t_nf_cached / n:.2f} ms with the fit cached; viscous XFOIL "
        f"{1e3 * t_xf / n:.0f} ms ({t_xf / t_nf_cached:.0f}x the cached NeuralFoil)"
    )
    if not ok.all():
        bad = ", ".join(f"t={t:g} m={m:g}" for t, m in rows[~ok, :2])
        print(
            f"XFOIL did not converge at: {bad}; NeuralFoil there: cl = "
            + ", ".join(f"{v:.3f}" for v in nf.cl[~ok])
        )
    if args.csv:
        header = "thickness,camber,camber_pos,alpha,cl_nf,cd_nf,cm_nf,conf_nf,cl_xf,cd_xf,cm_xf"
        data = np.column_stack([rows, nf.cl, nf.cd, nf.cm, nf.confidence, xf.cl, xf.cd, xf.cm])
        np.savetxt(args.csv, data, delimiter=",", header=header, comments="", fmt="%.6g")


if __name__ == "__main__":
    main()
