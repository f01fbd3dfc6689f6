"""XFOIL's output: its polar and Cp files read, merged and checked for plausibility."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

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
    """

    alpha: NDArray[np.float64]
    cl: NDArray[np.float64]
    cd: NDArray[np.float64]
    cm: NDArray[np.float64]
    cp: NDArray[np.float64] | None = None


def _read_cp(work: Path, k: int, polar: XfoilPolar, n_nodes: int) -> XfoilPolar:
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
    return XfoilPolar(alpha=polar.alpha, cl=polar.cl, cd=polar.cd, cm=polar.cm, cp=cp)


def _read_polar(path: Path, alphas: NDArray[np.float64]) -> XfoilPolar:
    cl = np.full(alphas.shape, np.nan)
    cd = np.full(alphas.shape, np.nan)
    cm = np.full(alphas.shape, np.nan)
    if path.is_file():
        rows = []
        body = False
        for line in path.read_text(errors="replace").splitlines():
            if line.strip().startswith("------"):
                body = True
                continue
            if body and line.strip():
                try:
                    rows.append([float(v) + 0.0 for v in line.split()[:5]])
                except ValueError:
                    continue
        for a, c_l, c_d, _cdp, c_m in rows:
            # XFOIL prints alpha to 3 decimals: match the nearest requested angle
            k = int(np.argmin(np.abs(alphas - a)))
            if abs(alphas[k] - a) <= 6e-4:
                cl[k], cd[k], cm[k] = c_l, c_d, c_m
    return XfoilPolar(alpha=alphas.copy(), cl=cl, cd=cd, cm=cm)


def _merge(first: XfoilPolar, extra: XfoilPolar) -> XfoilPolar:
    """``first`` with its NaN points filled from ``extra`` (same airfoil, fewer angles)."""
    cl, cd, cm = first.cl.copy(), first.cd.copy(), first.cm.copy()
    cp = None if first.cp is None else first.cp.copy()
    for j, a in enumerate(extra.alpha):
        k = int(np.argmin(np.abs(first.alpha - a)))
        if np.isnan(cl[k]):
            cl[k], cd[k], cm[k] = extra.cl[j], extra.cd[j], extra.cm[j]
            if cp is not None and extra.cp is not None:
                cp[k] = extra.cp[j]
    return XfoilPolar(alpha=first.alpha, cl=cl, cd=cd, cm=cm, cp=cp)


def _implausible(polar: XfoilPolar, viscous: bool) -> tuple[XfoilPolar, list[str]]:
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
    cl[bad], cd[bad], cm[bad] = np.nan, np.nan, np.nan
    cp = None if polar.cp is None else polar.cp.copy()
    if cp is not None:
        cp[bad] = np.nan
    return XfoilPolar(alpha=polar.alpha, cl=cl, cd=cd, cm=cm, cp=cp), notes
