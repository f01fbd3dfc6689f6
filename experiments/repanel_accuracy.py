"""docs/aero.md, "Repanelling": a repanelled file against the generator's own nodes.

    python experiments/repanel_accuracy.py [--panels 160]

Six NACA 4-digit sections, each given as a 60-panel and a 300-panel "file" (the generator's
cosine nodes), repanelled to --panels panels (morphq.aero.repanel, curvature weights 0, 2, 4,
6) and solved with the doublet method at -4, 2 and 8 deg; the error is against the 2000-panel
analytic solution. The line "analytic" is the generator's cosine nodes at --panels panels.
"""

from __future__ import annotations

import argparse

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
    ref = {s: solve_doublet(naca4_coordinates(*s, panels=2000), ALPHAS) for s in SECTIONS}

    def stats(nodes_of: dict) -> str:
        e = np.concatenate([solve_doublet(nodes_of[s], ALPHAS).cl - ref[s].cl for s in SECTIONS])
        m = np.concatenate([solve_doublet(nodes_of[s], ALPHAS).cm - ref[s].cm for s in SECTIONS])
        return f"{np.mean(np.abs(e)):.4f} | {np.max(np.abs(e)):.4f} | {np.max(np.abs(m)):.4f}"

    print(f"| nodes ({n} panels) | mean abs dcl | max abs dcl | max abs dcm |")
    print("|---|---:|---:|---:|")
    print(f"| analytic cosine | {stats({s: naca4_coordinates(*s, panels=n) for s in SECTIONS})} |")
    for source in (60, 300):
        for w in (0.0, 2.0, 4.0, 6.0):
            nodes = {
                s: repanel(naca4_coordinates(*s, panels=source), n, curvature_weight=w)
                for s in SECTIONS
            }
            print(f"| repanelled from {source}, w = {w:g} | {stats(nodes)} |")


if __name__ == "__main__":
    main()
