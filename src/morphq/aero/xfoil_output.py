"""XFOIL's output: its polar and Cp files read, merged and checked for plausibility."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

__all__ = ["PLAUSIBLE", "XfoilPolar", "implausible_points", "merge_polars", "read_cp", "read_polar"]

#: Largest plausible |cl|, |cm| and viscous cd; anything beyond, or not finite, is a failure.
PLAUSIBLE = {"cl": 10.0, "cm": 5.0, "cd": 1.0}


@dataclass(frozen=True)
class XfoilPolar:
    """XFOIL's results for one airfoil at several angles of attack.

    Attributes
    ----------
    alpha : ndarray, shape (k,)
        Angles of attack requested, degrees.
    cl, cd, cm : ndarray, shape (k,)
        XFOIL's coefficients (cd is 0 when inviscid); NaN where XFOIL gave no point.
    cp : ndarray, shape (k, n + 1) or None
        Cp at the nodes, in morphq's order (clockwise from the lower trailing edge), when
        asked for (XFOIL's ``CPWR``); NaN rows where XFOIL gave no point.
    cdp : ndarray, shape (k,) or None
        XFOIL's pressure drag ``CDp`` (from the polar file; None when not read).
    xtr_top, xtr_bottom : ndarray, shape (k,) or None
        XFOIL's transition points x/c (``Top_Xtr``, ``Bot_Xtr``; 1 when inviscid).
    """

    alpha: NDArray[np.float64]
    cl: NDArray[np.float64]
    cd: NDArray[np.float64]
    cm: NDArray[np.float64]
    cp: NDArray[np.float64] | None = None
    cdp: NDArray[np.float64] | None = None
    xtr_top: NDArray[np.float64] | None = None
    xtr_bottom: NDArray[np.float64] | None = None

    def columns(self) -> dict[str, NDArray[np.float64]]:
        """The per-angle arrays by name (cp excluded): cl, cd, cm and those read."""
        out = {"cl": self.cl, "cd": self.cd, "cm": self.cm}
        for name in ("cdp", "xtr_top", "xtr_bottom"):
            value = getattr(self, name)
            if value is not None:
                out[name] = value
        return out

    def with_columns(self, **columns: NDArray[np.float64] | None) -> XfoilPolar:
        """A copy with some arrays replaced."""
        from dataclasses import replace

        return replace(self, **columns)  # type: ignore[arg-type]


def read_cp(work: Path, k: int, polar: XfoilPolar, n_nodes: int) -> XfoilPolar:
    """``polar`` with the Cp of its points from the files ``c{k}_{j}.txt`` in ``work``."""
    cp = np.full((polar.alpha.size, n_nodes), np.nan)
    for j in range(polar.alpha.size):
        path = work / f"c{k}_{j}.txt"
        if np.isnan(polar.cl[j]) or not path.is_file():
            continue
        try:
            data = np.loadtxt(path, comments="#", ndmin=2)
        except ValueError:  # unreadable numbers (Fortran's ******): no Cp for this point
            continue
        if data.shape[0] == n_nodes and np.all(np.isfinite(data[:, -1])):
            cp[j] = data[::-1, -1]  # XFOIL's order is the reverse of morphq's
    return polar.with_columns(cp=cp)


def read_polar(path: Path, alphas: NDArray[np.float64]) -> XfoilPolar:
    """XFOIL's polar file at ``path``: the points at the requested ``alphas`` (NaN if absent).

    Columns alpha, CL, CD, CDp, CM, Top_Xtr, Bot_Xtr, as XFOIL 6.99 writes them.
    """
    cols = {k: np.full(alphas.shape, np.nan) for k in ("cl", "cd", "cdp", "cm", "xt", "xb")}
    if path.is_file():
        rows = []
        body = False
        for line in path.read_text(errors="replace").splitlines():
            if line.strip().startswith("------"):
                body = True
                continue
            if body and line.strip():
                try:
                    values = [float(v) + 0.0 for v in line.split()[:7]]
                except ValueError:
                    continue
                if len(values) >= 5:  # older polar files stop after CM
                    rows.append(values + [np.nan] * (7 - len(values)))
        for a, *values in rows:
            # XFOIL prints alpha to 3 decimals: match the nearest requested angle
            k = int(np.argmin(np.abs(alphas - a)))
            if abs(alphas[k] - a) <= 6e-4:
                for name, v in zip(cols, values, strict=True):
                    cols[name][k] = v
    return XfoilPolar(
        alpha=alphas.copy(), cl=cols["cl"], cd=cols["cd"], cm=cols["cm"], cdp=cols["cdp"],
        xtr_top=cols["xt"], xtr_bottom=cols["xb"],
    )  # fmt: skip


def merge_polars(first: XfoilPolar, extra: XfoilPolar) -> XfoilPolar:
    """``first`` with its NaN points filled from ``extra`` (same airfoil, fewer angles)."""
    cols = {k: v.copy() for k, v in first.columns().items()}
    more = extra.columns()
    cp = None if first.cp is None else first.cp.copy()
    for j, a in enumerate(extra.alpha):
        k = int(np.argmin(np.abs(first.alpha - a)))
        if np.isnan(cols["cl"][k]):
            for name, arr in cols.items():
                if name in more:
                    arr[k] = more[name][j]
            if cp is not None and extra.cp is not None:
                cp[k] = extra.cp[j]
    return first.with_columns(cp=cp, **cols)


def implausible_points(polar: XfoilPolar, viscous: bool) -> tuple[XfoilPolar, list[str]]:
    """``polar`` with non-finite or implausible points set to NaN, and a description of each."""
    cl, cd, cm = polar.cl.copy(), polar.cd.copy(), polar.cm.copy()
    given = ~np.isnan(cl)
    with np.errstate(invalid="ignore"):
        bad_cl = given & ~(np.abs(cl) <= PLAUSIBLE["cl"])
        bad_cm = given & ~(np.abs(cm) <= PLAUSIBLE["cm"])
        bad_cd = given & (~((cd > 0) & (cd <= PLAUSIBLE["cd"])) if viscous else ~np.isfinite(cd))
    bad = bad_cl | bad_cm | bad_cd
    notes = []
    for j in np.flatnonzero(bad):
        what = "cl" if bad_cl[j] else "cm" if bad_cm[j] else "cd"
        value = {"cl": cl, "cm": cm, "cd": cd}[what][j]
        notes.append(f"{what} = {value:.4g} at alpha = {polar.alpha[j]:g} deg")
    if not notes:
        return polar, notes
    cols = {k: v.copy() for k, v in polar.columns().items()}
    for arr in cols.values():
        arr[bad] = np.nan
    cp = None if polar.cp is None else polar.cp.copy()
    if cp is not None:
        cp[bad] = np.nan
    return polar.with_columns(cp=cp, **cols), notes
