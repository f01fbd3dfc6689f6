"""NACA 4-digit sections from real-valued parameters, as cosine-spaced panel nodes (pure).

The learner moves between arbitrary shapes, so the section is defined by real numbers rather
than an integer code: thickness t, maximum camber m and its chordwise location p, all in
fractions of the chord here (the state uses percent; :mod:`morphq.aero.model` converts once).

Node order and orientation
--------------------------
Nodes run **clockwise** (x to the right, towards the trailing edge; z up), as in the programs of
Katz & Plotkin (2001): node 0 is the trailing edge of the lower surface, the nodes run forward
along the lower surface to the leading edge at (0, 0), then back along the upper surface, and
the last node is the trailing edge of the upper surface. ``panels`` panels need ``panels + 1``
nodes; the lower surface has ``panels // 2`` panels and the upper surface the rest. Stations
are cosine-spaced, x_k = (1 - cos(pi k / n)) / 2, which clusters nodes at both edges.

Trailing edge
-------------
The standard thickness polynomial has the coefficient -0.1015 on x**4 and leaves a small gap at
x = 1 (2 y_t(1) = 0.021 t, i.e. 0.25 % of chord for t = 12 %); -0.1036 closes it. The default everywhere in morphq is the **standard, open** trailing edge
(``closed_trailing_edge=False``, :class:`morphq.experiment.config.AeroConfig`).

References
----------
Abbott & von Doenhoff, *Theory of Wing Sections*, Dover, 1959, Sec. 6.4 (the NACA 4-digit
thickness and mean lines, thickness applied perpendicular to the mean line).
Katz & Plotkin, *Low-Speed Aerodynamics*, 2nd ed., CUP, 2001 (node ordering of the panel
programs).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite, check_int, check_range, fmt_interval

__all__ = [
    "MIN_PANELS",
    "naca4_camber",
    "naca4_coordinates",
    "naca4_nodes",
    "naca4_thickness",
    "section_nodes",
]

#: Fewest panels a section may have (also :class:`morphq.experiment.config.AeroConfig`'s lower bound).
MIN_PANELS = 20
#: Most panels (the influence matrix is panels x panels per geometry).
MAX_PANELS = 2000

_THICKNESS_COEFFS = (0.2969, -0.1260, -0.3516, 0.2843)
_TE_OPEN = -0.1015
_TE_CLOSED = -0.1036


def naca4_thickness(
    x: ArrayLike, thickness: ArrayLike, closed_trailing_edge: bool = False
) -> NDArray[np.float64]:
    """Half-thickness y_t of the NACA 4-digit section at chord stations ``x``.

    Parameters
    ----------
    x : array_like
        Chord stations, fractions of chord in [0, 1].
    thickness : array_like
        Maximum thickness t, fraction of chord (0.12 for 12 %); broadcasts against ``x``.
    closed_trailing_edge : bool
        Use -0.1036 (closed) instead of the standard -0.1015 (open) on x**4.

    Returns
    -------
    ndarray
        y_t = 5 t (0.2969 sqrt(x) - 0.1260 x - 0.3516 x^2 + 0.2843 x^3 + a4 x^4),
        fraction of chord (Abbott & von Doenhoff 1959, Sec. 6.4).
    """
    x = np.asarray(x, dtype=np.float64)
    t = np.asarray(thickness, dtype=np.float64)
    a0, a1, a2, a3 = _THICKNESS_COEFFS
    a4 = _TE_CLOSED if closed_trailing_edge else _TE_OPEN
    poly = a0 * np.sqrt(x) + x * (a1 + x * (a2 + x * (a3 + x * a4)))
    return np.asarray(5.0 * t * poly, dtype=np.float64)


def naca4_camber(
    x: ArrayLike, camber: ArrayLike, camber_pos: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mean line z_c and its slope dz_c/dx of the NACA 4-digit section.

    Parameters
    ----------
    x : array_like
        Chord stations, fractions of chord in [0, 1].
    camber : array_like
        Maximum camber m, fraction of chord (0.02 for 2 %).
    camber_pos : array_like
        Chordwise location p of the maximum camber, fraction of chord in (0, 1); ignored where
        ``camber == 0``.

    Returns
    -------
    zc, slope : ndarray
        z_c = m/p^2 (2 p x - x^2) for x < p and m/(1-p)^2 (1 - 2p + 2 p x - x^2) for x >= p;
        the slope is 2m/p^2 (p - x), resp. 2m/(1-p)^2 (p - x).
    """
    x = np.asarray(x, dtype=np.float64)
    m = np.asarray(camber, dtype=np.float64)
    # where m == 0 the mean line is flat whatever p is; use p = 0.5 to avoid 0/0
    p = np.where(m == 0.0, 0.5, np.asarray(camber_pos, dtype=np.float64))
    front = x < p
    k = np.where(front, m / p**2, m / (1.0 - p) ** 2)
    zc = np.where(front, k * (2.0 * p * x - x**2), k * (1.0 - 2.0 * p + 2.0 * p * x - x**2))
    slope = 2.0 * k * (p - x)
    return np.asarray(zc, dtype=np.float64), np.asarray(slope, dtype=np.float64)


def _cosine_stations(n: int) -> NDArray[np.float64]:
    return np.asarray(0.5 * (1.0 - np.cos(np.pi * np.arange(n + 1) / n)), dtype=np.float64)


def naca4_nodes(
    sections: ArrayLike, panels: int = 160, closed_trailing_edge: bool = False
) -> NDArray[np.float64]:
    """Panel nodes of many NACA 4-digit sections at once (vectorised, no checks).

    Parameters
    ----------
    sections : array_like, shape (B, 3)
        Rows (t, m, p) in fractions of chord: thickness, maximum camber, its location.
        The caller has validated them (see :func:`naca4_coordinates` for the checked version).
    panels : int
        Number of panels n; ``n // 2`` on the lower surface, the rest on the upper.
    closed_trailing_edge : bool
        Closed (-0.1036) instead of standard open (-0.1015) trailing edge.

    Returns
    -------
    ndarray, shape (B, n + 1, 2)
        (x, z) nodes clockwise from the lower trailing edge (see the module docstring).
    """
    sec = np.asarray(sections, dtype=np.float64).reshape(-1, 3)
    m = sec[:, 1:2]
    p = sec[:, 2:3]
    return section_nodes(sec[:, 0:1], lambda x: naca4_camber(x, m, p), panels, closed_trailing_edge)


def section_nodes(
    thickness: NDArray[np.float64],
    mean_line: Callable[[NDArray[np.float64]], tuple[NDArray[np.float64], NDArray[np.float64]]],
    panels: int,
    closed_trailing_edge: bool = False,
) -> NDArray[np.float64]:
    """Cosine-spaced nodes of sections with the NACA thickness about a mean line (no checks).

    Parameters
    ----------
    thickness : ndarray, shape (B, 1)
        Maximum thicknesses, fractions of chord.
    mean_line : callable
        ``mean_line(x)`` for stations x of shape (1, k): z_c and dz_c/dx, broadcast to (B, k).
    panels : int
        ``panels // 2`` on the lower surface, the rest on the upper.
    closed_trailing_edge : bool
        Closed (-0.1036) instead of standard open (-0.1015) trailing edge.

    Returns
    -------
    ndarray, shape (B, panels + 1, 2)
        Clockwise from the lower trailing edge; the thickness is laid off perpendicular to the
        mean line (Abbott & von Doenhoff 1959, Sec. 6.4).
    """
    n_low = panels // 2
    n_up = panels - n_low
    x_low = _cosine_stations(n_low)[::-1]  # TE -> LE
    x_up = _cosine_stations(n_up)[1:]  # LE excluded (shared) -> TE

    def surface(x: NDArray[np.float64], sign: float) -> NDArray[np.float64]:
        yt = naca4_thickness(x[None, :], thickness, closed_trailing_edge)
        zc, slope = mean_line(x[None, :])
        theta = np.arctan(slope)
        xs = x[None, :] - sign * yt * np.sin(theta)
        zs = zc + sign * yt * np.cos(theta)
        return np.stack([xs, zs], axis=-1)

    return np.concatenate([surface(x_low, -1.0), surface(x_up, 1.0)], axis=1)


def naca4_coordinates(
    thickness_pct: float,
    camber_pct: float = 0.0,
    camber_pos_pct: float = 40.0,
    *,
    panels: int = 160,
    closed_trailing_edge: bool = False,
) -> NDArray[np.float64]:
    """Panel nodes of one NACA 4-digit section, with its inputs checked.

    Parameters
    ----------
    thickness_pct : float
        Maximum thickness, % chord, in [0.01, 40].
    camber_pct : float
        Maximum camber, % chord, in [0, 9.5].
    camber_pos_pct : float
        Location of maximum camber, % chord, in [10, 90] (ignored when ``camber_pct == 0``).
    panels : int
        Number of panels, in [20, 2000].
    closed_trailing_edge : bool
        Closed (-0.1036) instead of the standard open (-0.1015) trailing edge.

    Returns
    -------
    ndarray, shape (panels + 1, 2)
        (x, z) in fractions of chord, clockwise from the lower trailing edge; the leading edge
        is at (0, 0) and the mean line ends at (1, 0).

    Raises
    ------
    ValueError
        Naming the parameter, its range and the value, for any input out of range.
    """
    from morphq.aero.config import PARAMETER_LIMITS

    row = check_section_pct(thickness_pct, camber_pct, camber_pos_pct, PARAMETER_LIMITS)
    check_panels(panels)
    return naca4_nodes(np.asarray(row)[None, :] / 100.0, panels, closed_trailing_edge)[0]


def check_panels(panels: object) -> int:
    """Return ``panels`` if it is an integer in [MIN_PANELS, MAX_PANELS], else raise."""
    return check_int("panels", panels, MIN_PANELS, MAX_PANELS)


def check_parameter(
    name: str, value: object, limits: dict[str, tuple[float, float, bool]]
) -> float:
    """``value`` as a float if it is finite and within ``limits[name]``, else raise.

    The message names the parameter, the range and the value, also for NaN and infinity
    (``"camber must be a finite number in [0, 9.5], got nan"``).
    """
    low, high, low_open = limits[name]
    x = check_finite_or_nan(name, value)
    if not np.isfinite(x):
        raise ValueError(
            f"{name} must be a finite number in {fmt_interval(low, high, low_open, False)}, got {x}"
        )
    return check_range(name, x, low, high, low_open=low_open)


def check_finite_or_nan(name: str, value: object) -> float:
    """``value`` as a float (NaN and infinities included); TypeError if it is not a number."""
    try:
        return check_finite(name, value)
    except ValueError:
        return float(value)  # type: ignore[arg-type]


def check_section_pct(
    thickness_pct: float,
    camber_pct: float,
    camber_pos_pct: float,
    limits: dict[str, tuple[float, float, bool]],
) -> tuple[float, float, float]:
    """Check one (t, m, p) in percent against ``limits``; p is only range-checked when m > 0."""
    t = check_parameter("thickness", thickness_pct, limits)
    m = check_parameter("camber", camber_pct, limits)
    if m > 0:
        p = check_parameter("camber_pos", camber_pos_pct, limits)
    else:
        p = check_finite_or_nan("camber_pos", camber_pos_pct)
        if not np.isfinite(p):
            raise ValueError(f"camber_pos must be a finite number, got {p}")
    return t, m, p
