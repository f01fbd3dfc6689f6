"""Geometry and pressure-distribution figure of an analysed airfoil (``morphq aero --plot``)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from morphq.aero.polar import SectionPolar

__all__ = ["plot_polar", "plot_section"]


def plot_section(polar: SectionPolar, axes: tuple[Axes, Axes] | None = None) -> Figure:
    """Cp along the chord (suction up) above the section's panel geometry.

    Parameters
    ----------
    polar : SectionPolar
        From :func:`morphq.aero.polar.section_polar`; one Cp curve per angle of attack.
    axes : (Axes, Axes) or None
        Where to draw the Cp curves and the geometry; None makes a new figure with both.

    Returns
    -------
    matplotlib.figure.Figure
        Two axes: Cp against x/c (the y axis inverted, so suction is up) with cl and cm in the
        legend, and the nodes (x, z) at equal scale.
    """
    from matplotlib.figure import Figure

    if axes is None:
        fig = Figure(figsize=(7.5, 6.0), layout="constrained")
        ax_cp, ax_geo = fig.subplots(2, 1, sharex=True, height_ratios=(3, 1))
    else:
        ax_cp, ax_geo = axes
        fig = ax_cp.get_figure()  # type: ignore[assignment]
    for k, alpha in enumerate(polar.alpha):
        label = f"alpha = {alpha:g} deg: cl = {polar.cl[k]:.4f}, cm = {polar.cm[k]:.4f}"
        if polar.cd is not None:
            label += f", cd = {polar.cd[k]:.5f}"
        ax_cp.plot(polar.cp_x, polar.cp[k], lw=1.2, label=label)
    ax_cp.invert_yaxis()
    ax_cp.axhline(0.0, color="0.6", lw=0.6)
    ax_cp.set_ylabel("Cp")
    viscous = f", Re = {polar.reynolds:.3g}" if polar.reynolds > 0 else ", inviscid"
    ax_cp.set_title(f"{polar.name} ({polar.model}, {polar.panels} panels{viscous})")
    ax_cp.legend(fontsize="small")
    nodes = np.asarray(polar.nodes)
    ax_geo.plot(nodes[:, 0], nodes[:, 1], "-", color="k", lw=0.8)
    ax_geo.plot(nodes[:, 0], nodes[:, 1], ".", color="C0", ms=2)
    ax_geo.set_aspect("equal", adjustable="datalim")
    ax_geo.set_xlabel("x / c")
    ax_geo.set_ylabel("z / c")
    return fig


def plot_polar(polar: SectionPolar) -> Figure:
    """The lift curve of a section polar: cl (circulation) and cl from Cp against alpha.

    The angles are drawn in increasing order (a polar may list them in any order, or twice).

    Examples
    --------
    >>> from morphq.aero.polar import section_polar
    >>> fig = plot_polar(section_polar([-4, 0, 4, 8], section=(12, 2, 40)))  # doctest: +SKIP
    """
    from matplotlib.figure import Figure

    order = np.argsort(polar.alpha, kind="stable")
    alpha = np.asarray(polar.alpha)[order]
    fig = Figure(figsize=(5.0, 3.6))
    ax = fig.subplots()
    ax.plot(alpha, np.asarray(polar.cl)[order], "o-", color="tab:blue", ms=3, label="cl")
    if polar.model in ("doublet", "vortex"):
        ax.plot(
            alpha,
            np.asarray(polar.cl_pressure)[order],
            "s--",
            color="tab:orange",
            ms=3,
            label="cl from Cp",
        )
    ax.axhline(0.0, color="0.8", lw=0.6, zorder=0)
    ax.axvline(0.0, color="0.8", lw=0.6, zorder=0)
    ax.set_xlabel("angle of attack, deg")
    ax.set_ylabel("lift coefficient")
    viscous = f", Re = {polar.reynolds:.3g}" if polar.reynolds > 0 else ", inviscid"
    ax.set_title(f"{polar.name}: {polar.model}{viscous}", fontsize=9)
    ax.legend(fontsize=8, frameon=False)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig
