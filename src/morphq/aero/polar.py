"""One airfoil at several angles of attack with its Cp distributions (what ``morphq aero`` shows).

:func:`section_polar` solves a NACA section or given coordinates with any of the models
(doublet, vortex, XFOIL, NeuralFoil); :class:`SectionPolar` holds the result.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array, check_range
from morphq.aero.config import PARAMETER_LIMITS, AeroConfig
from morphq.aero.validity import AeroAccuracyWarning, doublet_geometry_warning

__all__ = ["SectionPolar", "section_polar"]


@dataclass(frozen=True)
class SectionPolar:
    """One airfoil analysed at several angles of attack (what ``morphq aero`` reports).

    Attributes
    ----------
    name : str
        "NACA t/m/p" label, or the coordinate file's name.
    model : str
        "doublet", "vortex", "xfoil" or "neuralfoil".
    panels : int
    reynolds : float
        0 for inviscid.
    nodes : ndarray, shape (n + 1, 2)
        The coordinates solved (clockwise from the lower trailing edge, unit chord).
    alpha : ndarray, shape (k,)
        Angles of attack, degrees.
    cl, cl_pressure, cm : ndarray, shape (k,)
        See :class:`Coefficients`.
    cd : ndarray, shape (k,) or None
        Viscous XFOIL only.
    cp_x : ndarray, shape (m,)
        Chordwise position of each Cp value (doublet: collocation points, m = n; vortex and
        XFOIL: nodes, m = n + 1).
    cp : ndarray, shape (k, m)
        Pressure coefficient along the surface, in node order (m = 0 for NeuralFoil, which
        gives none).
    confidence : ndarray, shape (k,) or None
        NeuralFoil's ``analysis_confidence``; None for the other models.
    cdp : ndarray, shape (k,) or None
        XFOIL's pressure drag CDp (viscous XFOIL only).
    xtr_top, xtr_bottom : ndarray, shape (k,) or None
        Transition points x/c, upper and lower surface (viscous XFOIL and NeuralFoil only).
    """

    name: str
    model: str
    panels: int
    reynolds: float
    nodes: NDArray[np.float64]
    alpha: NDArray[np.float64]
    cl: NDArray[np.float64]
    cl_pressure: NDArray[np.float64]
    cm: NDArray[np.float64]
    cd: NDArray[np.float64] | None
    cp_x: NDArray[np.float64]
    cp: NDArray[np.float64]
    confidence: NDArray[np.float64] | None = None
    cdp: NDArray[np.float64] | None = None
    xtr_top: NDArray[np.float64] | None = None
    xtr_bottom: NDArray[np.float64] | None = None


def section_polar(
    alphas: ArrayLike,
    config: AeroConfig | None = None,
    *,
    section: tuple[float, float, float] | None = None,
    nodes: ArrayLike | None = None,
    name: str | None = None,
) -> SectionPolar:
    """Analyse one airfoil at several angles of attack, with its Cp distributions.

    Parameters
    ----------
    alphas : array_like, shape (k,)
        Angles of attack, degrees, in [-30, 30].
    config : AeroConfig or None
        Model, panel count (NACA only), trailing edge and NACA style (NACA only), Reynolds
        number.
    section : (thickness %, camber %, camber position %) or None
        A NACA 4-digit section (built as ``config.naca_style`` says); or give ``nodes``.
    nodes : array_like, shape (n + 1, 2) or None
        Coordinates (e.g. :func:`morphq.aero.coords.read_coordinates`), clockwise from the
        lower trailing edge with unit chord; they are used as given. With the doublet model,
        an :class:`~morphq.aero.validity.AeroAccuracyWarning` is issued when they are outside
        the range the doublet method has been validated on
        (:func:`morphq.aero.validity.doublet_geometry_warning`).
    name : str or None
        Label for the result.

    Returns
    -------
    SectionPolar

    Raises
    ------
    ValueError
        For parameters out of range, or neither/both of ``section`` and ``nodes``.
    FileNotFoundError
        For the XFOIL model when xfoil is not installed.

    Warns
    -----
    AeroAccuracyWarning
        Doublet model on coordinates outside its validated range.
    """
    cfg = AeroConfig() if config is None else config
    a = _check_alphas(alphas)
    xy, label = _section_nodes(cfg, section, nodes, name)
    unique, back = np.unique(a, return_inverse=True)
    back = back.reshape(-1)
    cl, cl_p, cm, cd, conf, cp_x, cp, extra = _solve_section(cfg, xy, unique)
    if cfg.model not in ("neuralfoil", "xfoil", "vortex") and nodes is not None:
        message = doublet_geometry_warning(xy, unique, cl)
        if message is not None:
            warnings.warn(message, AeroAccuracyWarning, stacklevel=2)
    return SectionPolar(
        name=label,
        model=cfg.model,
        panels=int(xy.shape[0] - 1),
        reynolds=cfg.reynolds,
        nodes=xy,
        alpha=a,
        cl=cl[back],
        cl_pressure=cl_p[back],
        cm=cm[back],
        cd=None if cd is None else cd[back],
        cp_x=cp_x,
        cp=cp[back],
        confidence=None if conf is None else conf[back],
        **{k: v[back] for k, v in extra.items()},
    )


def _check_alphas(alphas: ArrayLike) -> NDArray[np.float64]:
    """The angles of attack (k,), checked: at least one, each finite and in range."""
    a = check_finite_array("alpha", alphas)
    a = np.atleast_1d(a).reshape(-1)
    if a.size == 0:
        raise ValueError("alpha must list at least one angle of attack")
    low, high, _ = PARAMETER_LIMITS["incidence"]
    for value in a:
        check_range("alpha", float(value), low, high)
    return a


def _section_nodes(
    cfg: AeroConfig,
    section: tuple[float, float, float] | None,
    nodes: ArrayLike | None,
    name: str | None,
) -> tuple[NDArray[np.float64], str]:
    """The coordinates to solve and their label, from a NACA section or given nodes."""
    from morphq.aero.naca import check_section_pct, naca4_coordinates

    if (section is None) == (nodes is None):
        raise ValueError("give either a NACA section (thickness, camber, camber_pos) or nodes")
    if section is not None:
        t, m, p = check_section_pct(*section, PARAMETER_LIMITS)
        xy: NDArray[np.float64]
        if cfg.naca_style == "xfoil":
            from morphq.aero.xfoil_naca import xfoil_naca4_nodes

            xy = xfoil_naca4_nodes(np.array([[t, m, p]]) / 100.0, cfg.panels)[0]
        else:
            xy = naca4_coordinates(
                t, m, p, panels=cfg.panels, closed_trailing_edge=cfg.closed_trailing_edge
            )
        label = name or f"NACA 4-digit t={t:g}% m={m:g}%" + (f" p={p:g}%" if m > 0 else "")
    else:
        assert nodes is not None
        xy = check_finite_array("nodes", nodes, ndim=2)
        label = name or "airfoil"
    return xy, label


_Arr = NDArray[np.float64]


def _solve_section(
    cfg: AeroConfig, xy: _Arr, unique: _Arr
) -> tuple[_Arr, _Arr, _Arr, _Arr | None, _Arr | None, _Arr, _Arr, dict[str, _Arr]]:
    """cl, cl_pressure, cm, cd, confidence, cp_x, cp and the viscous extras (XFOIL's cdp,
    xtr_top, xtr_bottom; NeuralFoil's xtr_top, xtr_bottom) of xy at the distinct angles."""
    conf: _Arr | None = None
    extra: dict[str, _Arr] = {}
    cd: _Arr | None
    if cfg.model == "neuralfoil":
        from morphq.aero.neuralfoil import KulfanCache, neuralfoil_nodes

        nf = neuralfoil_nodes(
            [KulfanCache().get(xy)], np.zeros(unique.size, dtype=np.intp), unique, cfg
        )
        cl, cl_p, cm, cd, conf = nf[:, 0], nf[:, 1], nf[:, 2], nf[:, 3], nf[:, 4]
        extra = {"xtr_top": nf[:, 5], "xtr_bottom": nf[:, 6]}
        cp_x, cp = np.zeros(0), np.zeros((unique.size, 0))
    elif cfg.model == "xfoil":
        from morphq.aero.xfoil import run_xfoil

        polar = run_xfoil(
            [(xy, unique)],
            reynolds=cfg.reynolds,
            mach=cfg.mach,
            ncrit=cfg.ncrit,
            xtr=(cfg.xtr_top, cfg.xtr_bottom),
            cp=True,
        )[0]
        assert polar.cp is not None
        cl, cl_p, cm = polar.cl, polar.cl, polar.cm
        cd = polar.cd if cfg.reynolds > 0 else None
        if cfg.reynolds > 0:
            extra = {
                k: v for k, v in polar.columns().items() if k in ("cdp", "xtr_top", "xtr_bottom")
            }
        cp_x, cp = xy[:, 0].copy(), polar.cp
    elif cfg.model == "vortex":
        from morphq.aero.vortex import solve_vortex

        vsol = solve_vortex(xy, unique, mach=cfg.mach)
        cl, cl_p, cm, cd = vsol.cl, vsol.cl_pressure, vsol.cm, None
        cp_x, cp = xy[:, 0].copy(), vsol.cp
    else:
        from morphq.aero.panels import collocation_points, solve_doublet

        sol = solve_doublet(xy, unique)
        cl, cl_p, cm, cd = sol.cl, sol.cl_pressure, sol.cm, None
        cp_x, cp = collocation_points(xy)[:, 0], sol.cp
    return cl, cl_p, cm, cd, conf, cp_x, cp, extra
