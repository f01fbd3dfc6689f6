"""docs/aero.md, "Repanelling": a repanelled file against the generator's own nodes.

    python experiments/repanel_accuracy.py [--panels 160]

Six NACA 4-digit sections, each given as a 60-panel and a 300-panel "file" (the generator's
cosine nodes), repanelled to --panels panels (morphq.aero.repanel, curvature weights 0, 1, 2,
4) and solved at -4, 2 and 8 deg by the doublet method (error against its 2000-panel analytic
solution) and, when xfoil is installed, by XFOIL inviscid (against its 360-panel analytic
solution). The line "analytic" is the generator's cosine nodes at --panels panels.
"""

from __future__ import annotations

import argparse
import shutil

import numpy as np

from morphq.aero.naca import naca4_coordinates
from morphq.aero.panels import solve_doublet
from morphq.aero.repanel import repanel

SECTIONS = [(12, 2, 40), (18, 5, 40), (10, 0, 40), (15, 4, 20), (12, 0, 40), (14, 3, 60)]
ALPHAS = np.array([-4.0, 2.0, 8.0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--panels", type=int, default=160)
    n = ap.parse_args().panels
    have_xfoil = shutil.which("xfoil") is not None
    d_ref = [solve_doublet(naca4_coordinates(*s, panels=2000), ALPHAS) for s in SECTIONS]
    if have_xfoil:
        from morphq.aero.xfoil import run_xfoil

        x_ref = run_xfoil([(naca4_coordinates(*s, panels=360), ALPHAS) for s in SECTIONS])

    def stats(nodes: list[np.ndarray]) -> str:
        sols = [solve_doublet(x, ALPHAS) for x in nodes]
        e = np.concatenate([a.cl - r.cl for a, r in zip(sols, d_ref, strict=True)])
        m = np.concatenate([a.cm - r.cm for a, r in zip(sols, d_ref, strict=True)])
        out = f"{np.mean(np.abs(e)):.4f} | {np.max(np.abs(e)):.4f} | {np.max(np.abs(m)):.4f}"
        if have_xfoil:
            xs = run_xfoil([(x, ALPHAS) for x in nodes])
            e = np.concatenate([a.cl - r.cl for a, r in zip(xs, x_ref, strict=True)])
            m = np.concatenate([a.cm - r.cm for a, r in zip(xs, x_ref, strict=True)])
            out += (
                f" | {np.mean(np.abs(e)):.5f} | {np.max(np.abs(e)):.4f} | {np.max(np.abs(m)):.4f}"
            )
        return out

    head = f"| nodes ({n} panels) | doublet mean abs dcl | max abs dcl | max abs dcm |"
    print(head + (" XFOIL mean abs dcl | max abs dcl | max abs dcm |" if have_xfoil else ""))
    print("|---|" + "---:|" * (6 if have_xfoil else 3))
    print(f"| analytic cosine | {stats([naca4_coordinates(*s, panels=n) for s in SECTIONS])} |")
    for source in (60, 300):
        for w in (0.0, 1.0, 2.0, 4.0):
            nodes = [
                repanel(naca4_coordinates(*s, panels=source), n, curvature_weight=w)
                for s in SECTIONS
            ]
            print(f"| repanelled from {source}, w = {w:g} | {stats(nodes)} |")


if __name__ == "__main__":
    main()
