"""NACA 5-digit sections against XFOIL (docs/aero.md, "NACA 5-digit sections"; issue 13).

Run (needs xfoil)::

    python experiments/naca5_validation.py
    python experiments/naca5_validation.py --write-reference tests/data   # the tests' data

1. Geometry: morphq's mean line and thickness against XFOIL's own ``NACA LPQTT`` buffer
   airfoil (XFOIL generates the standard 2P0TT sections only; it lays the thickness off
   vertically, so its mean line is (z_upper + z_lower) / 2 at each of its stations).
2. Coefficients at 0 and 4 deg: the doublet and vortex methods on morphq's 160 nodes, XFOIL
   inviscid on the same nodes, and XFOIL inviscid on its own geometry (160 panels, ``PANE``).
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from morphq.aero.naca import naca4_thickness
from morphq.aero.naca5 import naca5_camber, naca5_coordinates, parse_naca5
from morphq.aero.panels import solve_doublet
from morphq.aero.vortex import solve_vortex
from morphq.aero.xfoil import run_xfoil

SECTIONS = (
    "21012",
    "22012",
    "23012",
    "23015",
    "23021",
    "24012",
    "25012",
    "43012",
    "22112",
    "23112",
    "24112",
    "25112",
)
ALPHAS = np.array([0.0, 4.0])


def xfoil_naca(designation: str, buffer: bool) -> np.ndarray | None:
    """XFOIL's own NACA section in morphq's order: its buffer points, or its 160 panel nodes.

    None for the sections XFOIL does not generate (it takes only 210xx-250xx).
    """
    if designation[:3] not in ("210", "220", "230", "240", "250"):
        return None
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "a.dat"
        script = f"NACA {designation}\n" + ("PCOP\n" if buffer else "") + "PSAV a.dat\n\nQUIT\n"
        subprocess.run(["xfoil"], input=script, text=True, cwd=tmp, capture_output=True, timeout=60)
        if not out.exists():
            return None
        return np.loadtxt(out)[::-1].copy()  # XFOIL: counter-clockwise from the upper TE


def geometry_table() -> None:
    print("| section | XFOIL buffer points | mean line, max error | thickness, max error |")
    print("| --- | --- | --- | --- |")
    for d in SECTIONS:
        b = xfoil_naca(d, buffer=True)
        if b is None:
            continue
        k = int(np.argmin(b[:, 0]))
        lower, upper = b[: k + 1][::-1], b[k:]
        x = upper[:, 0]
        zc, _ = naca5_camber(x, d)
        thick = naca4_thickness(x, parse_naca5(d).thickness_pct / 100.0)
        e_c = np.abs(0.5 * (upper[:, 1] + lower[:, 1]) - zc).max()
        e_t = np.abs(0.5 * (upper[:, 1] - lower[:, 1]) - thick).max()
        print(f"| NACA {d} | {len(x) * 2 - 1} | {e_c:.1e} | {e_t:.1e} |")


def coefficient_table() -> None:
    print()
    print(
        "| section | alpha | cl doublet | cl vortex | cl XFOIL, same nodes | "
        "cl XFOIL, own geometry | cm doublet | cm vortex | cm XFOIL, same nodes |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for d in SECTIONS:
        x = naca5_coordinates(d, panels=160)
        dbl, vtx = solve_doublet(x, ALPHAS), solve_vortex(x, ALPHAS)
        same = run_xfoil([(x, ALPHAS)])[0]
        own_nodes = xfoil_naca(d, buffer=False)
        own = run_xfoil([(own_nodes, ALPHAS)])[0] if own_nodes is not None else None
        for k, a in enumerate(ALPHAS):
            own_cl = f"{own.cl[k]:.4f}" if own is not None else "(not in XFOIL)"
            print(
                f"| NACA {d} | {a:g} | {dbl.cl[k]:.4f} | {vtx.cl[k]:.4f} | {same.cl[k]:.4f} | "
                f"{own_cl} | {dbl.cm[k]:.4f} | {vtx.cm[k]:.4f} | {same.cm[k]:.4f} |"
            )


def write_reference(folder: Path) -> None:
    """XFOIL's NACA 23012 buffer points and XFOIL inviscid on morphq's 160 nodes, for the tests."""
    buffer = xfoil_naca("23012", buffer=True)
    assert buffer is not None
    np.savetxt(folder / "xfoil699_naca23012_buffer.dat", buffer, fmt="%.9e")
    rows = ["section,alpha,cl,cm"]
    for d in SECTIONS:
        polar = run_xfoil([(naca5_coordinates(d, panels=160), ALPHAS)])[0]
        rows += [f"{d},{a:g},{polar.cl[k]:.4f},{polar.cm[k]:.4f}" for k, a in enumerate(ALPHAS)]
    (folder / "xfoil699_naca5_inviscid_160.csv").write_text("\n".join(rows) + "\n")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write-reference", type=Path, metavar="FOLDER")
    args = parser.parse_args()
    if args.write_reference is not None:
        write_reference(args.write_reference)
    else:
        geometry_table()
        coefficient_table()
