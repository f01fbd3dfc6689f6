"""The validation tables of the two inviscid panel methods (docs/aero.md, issue 9).

Run::

    python experiments/vortex_validation.py                 # all tables (needs xfoil for table 2)
    python experiments/vortex_validation.py --exact         # exact solutions only (~10 s)
    python experiments/vortex_validation.py --write-reference tests/data/xfoil699_airfoils_inviscid.csv

1. Exact conformal-map solutions (Joukowski with cusped trailing edges, Karman-Trefftz),
   both methods on the same nodes, 50-800 panels: cl and cm errors, Cp rms error.
2. The coordinate files of tests/data/airfoils (Clark Y, RAE 2822, S1223, NACA 4412 and
   23012), each on its own nodes, against XFOIL 6.99 inviscid on the same nodes.
3. NACA sections from morphq's generator: the two methods side by side as the panels double.
4. The doublet method's error against the trailing-edge angle (Karman-Trefftz sections, 160
   panels), which sets morphq.aero.validity.DOUBLET_MIN_TE_ANGLE_DEG.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "aero"))

from conformal import CASES, karman_trefftz  # noqa: E402

from morphq.aero.coords import read_coordinates  # noqa: E402
from morphq.aero.naca import naca4_coordinates  # noqa: E402
from morphq.aero.panels import solve_doublet  # noqa: E402
from morphq.aero.vortex import solve_vortex, trailing_edge_angle_deg  # noqa: E402

FILES = ("clarky", "rae2822", "s1223", "naca4412", "naca23012")
ALPHAS = np.array([-4.0, -2.0, 0.0, 2.0, 4.0, 6.0, 8.0])


def exact_tables(alpha: float = 4.0) -> None:
    print(f"## Exact solutions, alpha = {alpha:g} deg to the chord line\n")
    print(
        "| case | panels | cl exact | vortex cl error | doublet cl error | cm exact | "
        "vortex cm error | doublet cm error | vortex Cp rms error |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for label, x0, y0, tau in CASES:
        for panels in (50, 100, 200, 400, 800):
            e = karman_trefftz(panels, alpha, x0, y0, tau)
            v = solve_vortex(e.nodes, e.incidence_deg)
            d = solve_doublet(e.nodes, e.incidence_deg)
            rms = float(np.sqrt(np.mean((v.cp[0] - e.cp)[1:-1] ** 2)))
            print(
                f"| {label} | {panels} | {e.cl:.5f} | {100 * (v.cl[0] / e.cl - 1):+.3f} % | "
                f"{100 * (d.cl[0] / e.cl - 1):+.2f} % | {e.cm:.5f} | {v.cm[0] - e.cm:+.5f} | "
                f"{d.cm[0] - e.cm:+.4f} | {rms:.4f} |"
            )
    print()


def file_nodes() -> dict[str, np.ndarray]:
    out = {}
    for name in FILES:
        airfoil = read_coordinates(ROOT / "tests" / "data" / "airfoils" / f"{name}.dat")
        out[airfoil.name] = airfoil.nodes
    return out


def xfoil_reference() -> dict[str, tuple[np.ndarray, np.ndarray]]:
    from morphq.aero.xfoil import run_xfoil

    nodes = file_nodes()
    polars = run_xfoil([(x, ALPHAS) for x in nodes.values()], reynolds=0.0)
    return {name: (p.cl, p.cm) for name, p in zip(nodes, polars, strict=True)}


def file_table(reference: dict[str, tuple[np.ndarray, np.ndarray]]) -> None:
    print("## Coordinate files against XFOIL 6.99 inviscid (same nodes)\n")
    print(
        "| file | panels | TE gap | TE angle | alpha | XFOIL cl | vortex cl | doublet cl | "
        "XFOIL cm | vortex cm | doublet cm |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    worst_v = worst_d = 0.0
    for name, x in file_nodes().items():
        cl_x, cm_x = reference[name]
        v = solve_vortex(x, ALPHAS)
        d = solve_doublet(x, ALPHAS)
        gap = float(np.hypot(*(x[0] - x[-1])))
        for k, a in enumerate(ALPHAS):
            print(
                f"| {name} | {x.shape[0] - 1} | {gap:.4f} | {trailing_edge_angle_deg(x):.1f} | "
                f"{a:g} | {cl_x[k]:.4f} | {v.cl[k]:.4f} | {d.cl[k]:.4f} | {cm_x[k]:.4f} | "
                f"{v.cm[k]:.4f} | {d.cm[k]:.4f} |"
            )
        tol = np.maximum(0.01 * np.abs(cl_x), 0.005)
        worst_v = max(worst_v, float((np.abs(v.cl - cl_x) / tol).max()))
        worst_d = max(worst_d, float((np.abs(d.cl - cl_x) / tol).max()))
    print(
        f"\nworst |dcl| / max(1 %, 0.005): vortex {worst_v:.2f}, doublet {worst_d:.2f} "
        "(<= 1 agrees)\n"
    )


def convergence_table() -> None:
    print("## NACA sections (morphq's generator), alpha = 4 deg: panel convergence\n")
    print("| section | trailing edge | panels | vortex cl | vortex cm | doublet cl | doublet cm |")
    print("|---|---|---:|---:|---:|---:|---:|")
    for t, m, p in ((12.0, 0.0, 40.0), (12.0, 4.0, 40.0), (6.0, 4.0, 40.0)):
        for closed in (False, True):
            for panels in (40, 80, 160, 320, 640, 1280):
                x = naca4_coordinates(t, m, p, panels=panels, closed_trailing_edge=closed)
                v = solve_vortex(x, 4.0)
                d = solve_doublet(x, 4.0)
                label = f"NACA {m:g}{p / 10 if m else 0:g}{t:02g}"
                edge = "closed" if closed else "open (standard)"
                print(
                    f"| {label} | {edge} | {panels} | {v.cl[0]:.5f} | {v.cm[0]:.5f} | "
                    f"{d.cl[0]:.5f} | {d.cm[0]:.5f} |"
                )
    print()


def threshold_table() -> None:
    print("## Doublet cl error against the trailing-edge angle (160 panels, alpha = 4 deg)\n")
    print(
        "| tau (deg) | measured TE angle (deg) | cambered 4.4 % | cambered 2.2 %, thin | symmetric |"
    )
    print("|---:|---:|---:|---:|---:|")
    for tau in (0.0, 2.5, 5.0, 7.5, 10.0, 12.5, 15.0, 20.0, 25.0):
        errs = []
        for x0, y0 in ((-0.1, 0.1), (-0.05, 0.05), (-0.1, 0.0)):
            e = karman_trefftz(160, 4.0, x0, y0, tau)
            d = solve_doublet(e.nodes, e.incidence_deg)
            errs.append(f"{100 * (d.cl[0] / e.cl - 1):+.2f} %")
        angle = trailing_edge_angle_deg(karman_trefftz(160, 4.0, -0.1, 0.1, tau).nodes)
        print(f"| {tau:g} | {angle:.1f} | " + " | ".join(errs) + " |")
    print()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--exact", action="store_true", help="only the exact-solution table")
    parser.add_argument("--write-reference", metavar="CSV", help="write XFOIL's values to CSV")
    args = parser.parse_args(argv)
    if args.write_reference:
        ref = xfoil_reference()
        with open(args.write_reference, "w", encoding="utf-8") as f:
            f.write("airfoil,alpha,cl,cm\n")
            for name, (cl, cm) in ref.items():
                for a, c, mom in zip(ALPHAS, cl, cm, strict=True):
                    f.write(f"{name},{a:g},{c:.4f},{mom:.4f}\n")
        print(f"wrote {args.write_reference}", file=sys.stderr)
        return 0
    exact_tables()
    if args.exact:
        return 0
    threshold_table()
    convergence_table()
    file_table(xfoil_reference())
    return 0


if __name__ == "__main__":
    sys.exit(main())
