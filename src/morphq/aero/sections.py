"""The NACA 4-digit sections the models solve: states grouped by geometry, in either style.

A batch of states (t, m, p, incidence) holds each geometry (t, m, p) once or many times; the
panel methods, XFOIL and NeuralFoil build each distinct geometry once. Its nodes come from
NACA's definition (:mod:`morphq.aero.naca`, ``naca_style="standard"``) or from XFOIL's ``NACA``
command (:mod:`morphq.aero.xfoil_naca`, ``"xfoil"``). This module sits above both, so that
neither geometry module imports the other's caller (:mod:`morphq.aero.xfoil_naca` builds on
:mod:`morphq.aero.naca`, not the other way round).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.aero.naca import naca4_nodes
from morphq.aero.xfoil_naca import xfoil_naca4_nodes

__all__ = ["naca4_geometries", "naca4_groups", "section_nodes_of"]


def section_nodes_of(
    sections: NDArray[np.float64],
    panels: int,
    closed_trailing_edge: bool = False,
    naca_style: str = "standard",
) -> NDArray[np.float64]:
    """Nodes (B, panels + 1, 2) of the sections (B, 3) (t, m, p in fractions of chord).

    ``naca_style``: "standard" (:func:`morphq.aero.naca.naca4_nodes`) or "xfoil"
    (:func:`morphq.aero.xfoil_naca.xfoil_naca4_nodes`; open trailing edge only). Each row's
    nodes are the same whatever else is in the batch.
    """
    if naca_style == "xfoil":
        return xfoil_naca4_nodes(sections, panels)
    return naca4_nodes(sections, panels, closed_trailing_edge)


def naca4_groups(
    rows: ArrayLike, panels: int, closed_trailing_edge: bool = False, naca_style: str = "standard"
) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.float64]]:
    """States grouped by geometry, for the models that solve each geometry once.

    Parameters
    ----------
    rows : array_like, shape (n, 4)
        Validated states (thickness %, camber %, camber position %, incidence deg).
    panels : int
    closed_trailing_edge : bool
    naca_style : str
        "standard" or "xfoil" (:func:`section_nodes_of`).

    Returns
    -------
    rows : ndarray, shape (n, 4)
    which : ndarray, shape (n,)
        The geometry of each row, an index into ``nodes``.
    nodes : ndarray, shape (G, panels + 1, 2)
        The distinct geometries' nodes, in sorted order of (t, m, p).
    """
    r, which, geoms = naca4_geometries(rows)
    if r.shape[0] == 0:
        return r, which, np.zeros((0, panels + 1, 2))
    return r, which, section_nodes_of(geoms / 100.0, panels, closed_trailing_edge, naca_style)


def naca4_geometries(
    rows: ArrayLike,
) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray[np.float64]]:
    """(rows (n, 4), which (n,), geometries (G, 3) in percent, sorted): the grouping of
    :func:`naca4_groups` without the nodes."""
    r = np.asarray(rows, dtype=np.float64).reshape(-1, 4)
    if r.shape[0] == 0:
        return r, np.zeros(0, dtype=np.intp), np.zeros((0, 3))
    geoms, which = np.unique(r[:, :3], axis=0, return_inverse=True)
    return r, which.reshape(-1), geoms
