"""NACA 5-digit sections (the 230xx family and the reflexed 2x1xx), as panel nodes (pure).

A designation ``LPQTT`` reads: design lift coefficient 0.15 L; the maximum camber near
x = 0.05 P (P = 1 .. 5); Q = 0 for the standard mean line, 1 for the reflexed one (zero moment
about the quarter chord by thin-airfoil theory; P = 2 .. 5); TT the thickness in % chord, the
NACA 4-digit thickness distribution (:func:`morphq.aero.naca.naca4_thickness`), laid off
perpendicular to the mean line as for the 4-digit sections.

Mean lines (x in fractions of chord, for the design lift coefficient 0.3, scaled by L / 2):

* standard (Q = 0): z_c = k1/6 (x^3 - 3 m x^2 + m^2 (3 - m) x) for x < m, and
  k1 m^3 / 6 (1 - x) for x >= m (Jacobs & Pinkerton 1935);
* reflexed (Q = 1): z_c = k1/6 ((x - m)^3 - k21 (1 - m)^3 x - m^3 x + m^3) for x < m, and
  k1/6 (k21 (x - m)^3 - k21 (1 - m)^3 x - m^3 x + m^3) for x >= m, k21 = k2/k1
  (Jacobs, Pinkerton & Greenberg 1937).

The constants m, k1, k2/k1 are the published ones (Abbott & von Doenhoff 1959, Sec. 6.5 and
App. II), in :data:`MEAN_LINES`. They are checked in the tests against two independent
references: XFOIL's own ``NACA 230xx`` geometry (the standard series; XFOIL refuses other
5-digit designations) and thin-airfoil theory (the ideal lift coefficient 0.15 L of every mean
line, and the zero moment of the reflexed ones).

References
----------
Jacobs & Pinkerton, "Tests in the variable-density wind tunnel of related airfoils having the
maximum camber unusually far forward", NACA Report 537, 1935.
Jacobs, Pinkerton & Greenberg, "Tests of related forward-camber airfoils in the
variable-density wind tunnel", NACA Report 610, 1937.
Abbott & von Doenhoff, *Theory of Wing Sections*, Dover, 1959.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.aero.naca import check_panels, section_nodes

__all__ = ["MEAN_LINES", "Naca5", "naca5_camber", "naca5_coordinates", "parse_naca5"]

#: (P, Q) -> (m, k1, k2/k1) of the mean line for a design lift coefficient of 0.3.
MEAN_LINES: dict[tuple[int, int], tuple[float, float, float]] = {
    (1, 0): (0.0580, 361.400, 0.0),
    (2, 0): (0.1260, 51.640, 0.0),
    (3, 0): (0.2025, 15.957, 0.0),
    (4, 0): (0.2900, 6.643, 0.0),
    (5, 0): (0.3910, 3.230, 0.0),
    (2, 1): (0.1300, 51.990, 0.000764),
    (3, 1): (0.2170, 15.793, 0.00677),
    (4, 1): (0.3180, 6.520, 0.0303),
    (5, 1): (0.4410, 3.191, 0.1355),
}

_ALLOWED = (
    "5 digits LPQTT: L = 1-9 (design cl 0.15 L), P = 1-5 (maximum camber near 5P % chord), "
    "Q = 0 (standard) or 1 (reflexed, P = 2-5), TT = thickness 01-40 % chord; e.g. 23012, 23112"
)


@dataclass(frozen=True)
class Naca5:
    """A NACA 5-digit designation, read.

    Attributes
    ----------
    designation : str
        The five digits, e.g. "23012".
    design_cl : float
        Design (ideal) lift coefficient, 0.15 L.
    camber_digit : int
        P: the maximum camber lies near 0.05 P of the chord.
    reflex : bool
        Q = 1: the reflexed mean line.
    thickness_pct : float
        Maximum thickness, % chord.
    """

    designation: str
    design_cl: float
    camber_digit: int
    reflex: bool
    thickness_pct: float

    @property
    def name(self) -> str:
        """The section's name, e.g. "NACA 23012"."""
        return f"NACA {self.designation}"


def parse_naca5(digits: str) -> Naca5:
    """Read a NACA 5-digit designation such as "23012" (or "NACA 23012").

    Raises
    ------
    ValueError
        One line naming the designation and what is allowed.
    """
    text = digits.strip() if isinstance(digits, str) else ""
    if text.upper().startswith("NACA"):
        text = text[4:].strip()
    if len(text) != 5 or not text.isdigit():
        raise ValueError(f"NACA 5-digit designation {digits!r}: give {_ALLOWED}")
    ell, p, q, tt = int(text[0]), int(text[1]), int(text[2]), int(text[3:])
    if ell == 0 or not 1 <= tt <= 40 or (p, q) not in MEAN_LINES:
        raise ValueError(f"NACA 5-digit designation {text!r} is not defined: give {_ALLOWED}")
    return Naca5(text, 0.15 * ell, p, q == 1, float(tt))


def naca5_camber(
    x: ArrayLike, section: Naca5 | str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mean line z_c and its slope dz_c/dx of a NACA 5-digit section (module docstring).

    Parameters
    ----------
    x : array_like
        Chord stations, fractions of chord in [0, 1].
    section : Naca5 or str
        The designation.

    Returns
    -------
    zc, slope : ndarray

    Examples
    --------
    >>> zc, slope = naca5_camber([0.0, 0.15, 1.0], "23012")
    >>> [round(float(v), 5) for v in zc]
    [0.0, 0.01839, 0.0]
    """
    sec = parse_naca5(section) if isinstance(section, str) else section
    m, k1, k21 = MEAN_LINES[(sec.camber_digit, int(sec.reflex))]
    scale = sec.design_cl / 0.3
    xa = np.asarray(x, dtype=np.float64)
    front = xa < m
    if sec.reflex:
        zc = np.where(
            front,
            (xa - m) ** 3 - k21 * (1 - m) ** 3 * xa - m**3 * xa + m**3,
            k21 * (xa - m) ** 3 - k21 * (1 - m) ** 3 * xa - m**3 * xa + m**3,
        )
        slope = np.where(front, 3 * (xa - m) ** 2, 3 * k21 * (xa - m) ** 2)
        slope = slope - k21 * (1 - m) ** 3 - m**3
    else:
        zc = np.where(front, xa**3 - 3 * m * xa**2 + m**2 * (3 - m) * xa, m**3 * (1 - xa))
        slope = np.where(front, 3 * xa**2 - 6 * m * xa + m**2 * (3 - m), -(m**3))
    f = scale * k1 / 6.0
    return np.asarray(f * zc, dtype=np.float64), np.asarray(f * slope, dtype=np.float64)


def naca5_coordinates(
    designation: str, *, panels: int = 160, closed_trailing_edge: bool = False
) -> NDArray[np.float64]:
    """Panel nodes of a NACA 5-digit section, its designation checked.

    Parameters
    ----------
    designation : str
        Five digits LPQTT (module docstring), e.g. "23012"; "NACA 23012" is accepted.
    panels : int
        Number of panels, in [20, 2000]; cosine-spaced as the 4-digit sections.
    closed_trailing_edge : bool
        Closed (-0.1036) instead of the standard open (-0.1015) thickness.

    Returns
    -------
    ndarray, shape (panels + 1, 2)
        (x, z), clockwise from the lower trailing edge; the leading edge at (0, 0), the mean
        line ending at (1, 0).

    Raises
    ------
    ValueError
        For a designation that is not one of the defined sections, or a panel count out of
        range.

    Examples
    --------
    >>> naca5_coordinates("23012", panels=40).shape
    (41, 2)
    """
    sec = parse_naca5(designation)
    panels = check_panels(panels)
    t = np.array([[sec.thickness_pct / 100.0]])
    return section_nodes(t, lambda x: naca5_camber(x, sec), panels, closed_trailing_edge)[0]
