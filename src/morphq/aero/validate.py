"""Compare the doublet panel method with XFOIL (inviscid) on the same coordinates.

Run ``python -m morphq.aero.validate`` (options: ``--panels``, ``--closed-te``, ``--csv FILE``,
``--reference FILE``) to print, as a Markdown table, the comparison over the grid of issue 2:
thickness 10-18 %, camber 0-5 %, camber position 20-60 %, incidence -4 to 8 deg. A point agrees
when |cl_doublet - cl_xfoil| <= max(1 % of |cl_xfoil|, 0.005) (the 0.005 covers cl near zero,
where a relative tolerance means nothing and XFOIL prints cl to four decimals).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from morphq.aero.config import AeroConfig

__all__ = ["Comparison", "compare_with_xfoil", "validation_grid"]

REL_TOL = 0.01
ABS_TOL = 0.005


def validation_grid(
    thickness: Sequence[float] = (10, 12, 14, 16, 18),
    camber: Sequence[float] = (0, 1, 2, 3, 4, 5),
    camber_pos: Sequence[float] = (20, 30, 40, 50, 60),
    incidence: Sequence[float] = (-4, -2, 0, 2, 4, 6, 8),
) -> NDArray[np.float64]:
    """States (t, m, p, alpha) of the comparison grid; uncambered sections appear once (p=40)."""
    rows = []
    for t in thickness:
        for m in camber:
            for p in camber_pos if m > 0 else (40.0,):
                for a in incidence:
                    rows.append((t, m, p, a))
    return np.asarray(rows, dtype=np.float64)


@dataclass(frozen=True)
class Comparison:
    """Doublet and XFOIL inviscid cl over a set of states.

    Attributes
    ----------
    params : ndarray, shape (n, 4)
    cl_doublet, cl_xfoil : ndarray, shape (n,)
    panels : int
    closed_trailing_edge : bool
    """

    params: NDArray[np.float64]
    cl_doublet: NDArray[np.float64]
    cl_xfoil: NDArray[np.float64]
    panels: int
    closed_trailing_edge: bool

    @property
    def error(self) -> NDArray[np.float64]:
        """cl_doublet - cl_xfoil."""
        return np.asarray(self.cl_doublet - self.cl_xfoil)

    @property
    def agrees(self) -> NDArray[np.bool_]:
        """Whether each point is within max(1 % |cl_xfoil|, 0.005)."""
        tol = np.maximum(REL_TOL * np.abs(self.cl_xfoil), ABS_TOL)
        return np.asarray(np.abs(self.error) <= tol)

    def markdown(self) -> str:
        """A Markdown table of the agreement by incidence, plus the overall figures."""
        lines = [
            f"Doublet vs XFOIL 6.99 inviscid, {self.panels} panels, "
            f"{'closed' if self.closed_trailing_edge else 'open (standard)'} trailing edge, "
            f"{len(self.params)} points ({len(np.unique(self.params[:, :3], axis=0))} sections)",
            "",
            "| alpha (deg) | points | mean cl XFOIL | max abs diff | max rel diff (cl>0.1) | agree |",
            "|---:|---:|---:|---:|---:|---:|",
        ]
        for a in np.unique(self.params[:, 3]):
            sel = self.params[:, 3] == a
            lines.append(self._row(f"{a:g}", sel))
        lines.append(self._row("all", np.ones(len(self.params), dtype=bool)))
        return "\n".join(lines)

    def _row(self, label: str, sel: NDArray[np.bool_]) -> str:
        err = np.abs(self.error[sel])
        big = sel & (np.abs(self.cl_xfoil) > 0.1)
        rel = np.abs(self.error[big] / self.cl_xfoil[big])
        rel_txt = f"{100 * rel.max():.2f} %" if rel.size else "-"
        return (
            f"| {label} | {int(sel.sum())} | {np.mean(self.cl_xfoil[sel]):.4f} | "
            f"{err.max():.4f} | {rel_txt} | {int(self.agrees[sel].sum())}/{int(sel.sum())} |"
        )


def compare_with_xfoil(
    params: NDArray[np.float64] | None = None,
    *,
    panels: int = 160,
    closed_trailing_edge: bool = False,
) -> Comparison:
    """Doublet and XFOIL inviscid cl on the same NACA coordinates.

    Raises
    ------
    FileNotFoundError
        If xfoil is not installed.
    """
    from morphq.aero.model import AeroModel

    rows = validation_grid() if params is None else np.asarray(params, dtype=np.float64)
    doublet = AeroModel(AeroConfig(panels=panels, closed_trailing_edge=closed_trailing_edge))
    xfoil = AeroModel(
        AeroConfig(model="xfoil", panels=panels, closed_trailing_edge=closed_trailing_edge)
    )
    return Comparison(
        params=rows,
        cl_doublet=doublet.coefficients(rows).cl,
        cl_xfoil=xfoil.coefficients(rows).cl,
        panels=panels,
        closed_trailing_edge=closed_trailing_edge,
    )


def _write_csv(path: Path, header: str, data: NDArray[np.float64]) -> None:
    """``data`` as CSV under ``header`` (six significant digits), written atomically."""
    from morphq._output import atomic_write

    with atomic_write(path) as handle:
        np.savetxt(handle, data, delimiter=",", header=header, comments="", fmt="%.6g")


def main(argv: Sequence[str] | None = None) -> int:
    """Print the comparison table; exit status 1 if any point disagrees, 2 if an output path
    cannot be written (one line on stderr, checked before any work)."""
    from morphq._output import check_output

    parser = argparse.ArgumentParser(prog="python -m morphq.aero.validate", description=__doc__)
    parser.add_argument("--panels", type=int, default=160)
    parser.add_argument("--closed-te", action="store_true", help="closed trailing edge (-0.1036)")
    parser.add_argument("--csv", metavar="FILE", help="also write every point to FILE")
    parser.add_argument(
        "--reference",
        metavar="FILE",
        help="write XFOIL's cl and cm on the grid to FILE (how tests/data was made) and stop",
    )
    args = parser.parse_args(argv)
    try:
        reference = check_output(args.reference, "--reference") if args.reference else None
        csv = check_output(args.csv, "--csv") if args.csv else None
    except ValueError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
    if reference is not None:
        from morphq.aero.xfoil import xfoil_coefficients

        rows = validation_grid()
        cfg = AeroConfig(model="xfoil", panels=args.panels, closed_trailing_edge=args.closed_te)
        out = xfoil_coefficients(rows, cfg)
        header = "thickness,camber,camber_pos,incidence,cl,cm"
        _write_csv(reference, header, np.column_stack([rows, out[:, 0], out[:, 2]]))
        return 0
    comp = compare_with_xfoil(panels=args.panels, closed_trailing_edge=args.closed_te)
    print(comp.markdown())
    if csv is not None:
        header = "thickness,camber,camber_pos,incidence,cl_doublet,cl_xfoil"
        _write_csv(csv, header, np.column_stack([comp.params, comp.cl_doublet, comp.cl_xfoil]))
    bad = int((~comp.agrees).sum())
    print(f"\n{len(comp.params) - bad}/{len(comp.params)} points agree", file=sys.stderr)
    return 0 if bad == 0 else 1


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
