"""Airfoil coordinate files in the Selig and Lednicer formats (as in the UIUC database).

Formats
-------
* **Selig**: a name line, then one ``x y`` pair per line running from the trailing edge over
  the upper surface to the leading edge and back along the lower surface to the trailing edge.
  A file without the name line (XFOIL's "plain" format) is accepted too.
* **Lednicer**: a name line, a line with the numbers of upper and lower points
  (``17.  17.``), then the upper surface from leading to trailing edge and the lower surface
  from leading to trailing edge, usually separated by blank lines.

The format is recognised from the first numeric line: two whole numbers above 1 are
Lednicer's counts. Blank lines are ignored; any other line that is not two numbers is an error.

What is done to the points
--------------------------
1. Consecutive repeated points are an error except the Lednicer leading edge, which both
   surfaces list and which is kept once.
2. The contour must be *closed*: it starts and ends at the trailing edge, whose gap may be at
   most :data:`MAX_GAP` of the chord; *simple*: no two of its edges (including the one
   across the trailing-edge gap) cross, and no two non-adjacent edges touch or overlap
   (closer than :data:`~morphq.aero.contour_checks.TOUCH_TOL` of their length: a contour listed twice, a repeated point),
   except the two surfaces within :data:`~morphq.aero.contour_checks.TE_REGION` of a cusped trailing edge; and free of
   spikes (a point off the curve through its neighbours, or a fold-back). Its chord must be
   in :data:`~morphq.aero.contour_checks.CHORD_RANGE` file units; every check is made after scaling to unit chord, so
   no scale underflows or overflows them.
3. It is put in morphq's order, clockwise from the lower trailing edge (the reverse of the
   Selig order), see :mod:`morphq.aero.naca`.
4. **The file's frame is kept**, as XFOIL keeps it: the angle of attack is measured from the
   file's x axis and cm is taken about (0.25, 0). The leading edge is the point farthest from
   the trailing-edge midpoint and the chord the distance between them; a contour whose chord
   is 1 and whose trailing-edge midpoint is (1, 0), both within :data:`UNIT_TOL`, as in UIUC
   files, is used exactly as written. Any other is translated and scaled (never
   rotated) so that its leading edge is at (0, 0) and its chord is 1: XFOIL's reference
   length is one unit and its moment point (0.25, 0), so a unit-chord file is what its
   coefficients refer to. The chord line's angle to the x axis is kept
   (:attr:`Airfoil.chord_angle`); ``rotate=True`` (``morphq aero --rotate-to-chord``,
   ``aero.rotate_to_chord``) rotates the contour to put the chord line on the x axis instead,
   so that incidence is measured from the chord line.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.aero.contour_checks import CHORD_RANGE, MIN_STEP, check_simple
from morphq.aero.naca import MAX_PANELS, MIN_PANELS

__all__ = [
    "COORDS_MAX_BYTES",
    "COORDS_MAX_LINES",
    "MAX_GAP",
    "UNIT_TOL",
    "Airfoil",
    "Contour",
    "normalise_contour",
    "parse_coordinates",
    "read_coordinates",
]

#: Largest trailing-edge gap accepted, as a fraction of the chord.
MAX_GAP = 0.02
#: Largest coordinate file read (lines, bytes): room for MAX_PANELS + 1 points in the Lednicer
#: layout (two surfaces, a header, blank lines), checked before the file is parsed.
COORDS_MAX_LINES = 2 * (MAX_PANELS + 1) + 20
COORDS_MAX_BYTES = 200 * COORDS_MAX_LINES

#: A contour whose chord is 1 and whose trailing-edge midpoint is (1, 0), both within this
#: tolerance (chords), is used exactly as written, as XFOIL uses it (UIUC files: AeroSandbox's
#: E387 has a chord of 0.99956, AG35 its trailing edge at (1, 0.00125)).
UNIT_TOL = 0.01

_TOL = 1e-4  # the same test, for the chord frame (``rotate=True``), as before


@dataclass(frozen=True)
class Airfoil:
    """An airfoil read from a coordinate file.

    Attributes
    ----------
    name : str
        The file's name line (or the file name when there is none).
    nodes : ndarray, shape (n + 1, 2)
        Unit chord, clockwise from the lower trailing edge (morphq's order).
    format : str
        "selig" or "lednicer".
    normalised : bool
        Whether the points were translated and scaled (and, with ``rotate``, rotated) to
        unit chord.
    repanelled : bool
        Whether ``nodes`` are the file's points (False) or a respline (:meth:`repanel`).
    chord_angle : float
        Angle of the chord line (leading edge to trailing-edge midpoint) to the file's x axis,
        degrees, positive when the trailing edge lies below the leading edge (nose up): the
        incidence from the chord line is ``alpha + chord_angle``.
    rotated : bool
        Whether the contour was rotated to put the chord line on the x axis (``rotate=True``);
        then incidence is measured from the chord line.
    """

    name: str
    nodes: NDArray[np.float64]
    format: str
    normalised: bool
    repanelled: bool = False
    chord_angle: float = 0.0
    rotated: bool = False

    @property
    def panels(self) -> int:
        """Number of panels (points - 1)."""
        return int(self.nodes.shape[0] - 1)

    def repanel(self, panels: int = 160) -> Airfoil:
        """The same airfoil resplined with ``panels`` panels (:func:`morphq.aero.repanel.repanel`).

        Raises
        ------
        ValueError
            If ``panels`` is not an integer in [20, 2000].

        Examples
        --------
        >>> from morphq.aero.naca import naca4_coordinates
        >>> text = "".join(f"{x} {z}\\n" for x, z in naca4_coordinates(12, panels=40)[::-1])
        >>> parse_coordinates(text, source="x.dat").repanel(120).panels
        120
        """
        from morphq.aero.repanel import repanel

        return replace(self, nodes=repanel(self.nodes, panels), repanelled=True)


def read_coordinates(path: str | Path, *, rotate: bool = False) -> Airfoil:
    """Read a Selig or Lednicer coordinate file.

    ``rotate`` puts the chord line on the x axis (module docstring, point 4).

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If it is malformed, has too few points, is open or self-intersecting (the message
        names the file and the line or the measured value).
    """
    from morphq._validate import read_input_text

    p = Path(path)  # size and kind checked before anything is read (issue 17)
    text = read_input_text(
        p, "coordinate file", COORDS_MAX_BYTES, COORDS_MAX_LINES, errors="replace"
    )
    return parse_coordinates(text, source=str(p), rotate=rotate)


def _numbers(line: str) -> list[float] | None:
    parts = line.replace(",", " ").split()
    try:
        values = [float(v) for v in parts]
    except ValueError:
        return None
    return values


def parse_coordinates(text: str, source: str = "coordinates", *, rotate: bool = False) -> Airfoil:
    """Parse the text of a Selig or Lednicer coordinate file (see the module docstring).

    Parameters
    ----------
    text : str
        The file's contents.
    source : str
        Name used in error messages.
    rotate : bool
        Rotate the chord line onto the x axis (module docstring, point 4).

    Returns
    -------
    Airfoil
    """
    lines = text.splitlines()
    rows: list[tuple[int, list[float]]] = []
    name = ""
    for number, raw in enumerate(lines, start=1):
        line = raw.strip()
        if not line:
            continue
        values = _numbers(line)
        if not rows and not name and (values is None or len(values) != 2):
            name = line  # the name line
            continue
        if values is None or len(values) != 2:
            raise ValueError(
                f"{source} line {number}: expected two numbers 'x y', got {line[:60]!r}"
            )
        if not all(np.isfinite(values)):
            raise ValueError(f"{source} line {number}: coordinates must be finite, got {line!r}")
        rows.append((number, values))
    if not rows:
        raise ValueError(f"{source} holds no coordinates")
    first = rows[0][1]
    rest = np.array([v for _, v in rows[1:]]) if len(rows) > 1 else np.zeros((0, 2))
    # Lednicer's counts: two whole numbers above 1 that cannot be coordinates of the rest
    lednicer = all(v > 1 and float(v).is_integer() for v in first) and (
        rest.size == 0 or float(np.abs(rest[:, 0]).max()) < min(first)
    )
    if lednicer:
        n_up, n_low = int(first[0]), int(first[1])
        body = rows[1:]
        if len(body) != n_up + n_low:
            raise ValueError(
                f"{source}: the Lednicer header (line {rows[0][0]}) announces {n_up} upper and "
                f"{n_low} lower points, but the file has {len(body)}"
            )
        upper = np.array([v for _, v in body[:n_up]])
        lower = np.array([v for _, v in body[n_up:]])
        line_of = [n for n, _ in body[:n_up]][::-1] + [n for n, _ in body[n_up:]]
        if n_up and n_low and np.allclose(upper[0], lower[0], atol=1e-12, rtol=0):
            lower = lower[1:]  # the leading edge, listed by both surfaces
            line_of.pop(n_up)
        pts = np.concatenate([upper[::-1], lower])  # Selig order: TE upper -> LE -> TE lower
        fmt = "lednicer"
    else:
        pts = np.array([v for _, v in rows])
        line_of = [n for n, _ in rows]
        fmt = "selig"
    c = normalise_contour(pts, source=source, lines=line_of, rotate=rotate)
    return Airfoil(
        name=name or Path(source).name,
        nodes=c.nodes,
        format=fmt,
        normalised=c.normalised,
        chord_angle=c.chord_angle,
        rotated=c.rotated,
    )


def _check_points(pts: NDArray[np.float64], source: str) -> None:
    """ValueError unless pts is (N, 2), finite, with a panel count morphq accepts."""
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{source}: points must have shape (N, 2), got {pts.shape}")
    n = pts.shape[0]
    if not MIN_PANELS + 1 <= n <= MAX_PANELS + 1:
        raise ValueError(
            f"{source} has {n} points; panels (points - 1) must be in "
            f"[{MIN_PANELS}, {MAX_PANELS}], got {n - 1}"
        )
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"{source}: coordinates must be finite")


@dataclass(frozen=True)
class Contour:
    """A checked contour in morphq's order (:func:`normalise_contour`).

    Attributes
    ----------
    nodes : ndarray, shape (N, 2)
        Clockwise from the lower trailing edge, unit chord.
    normalised : bool
        Whether it was translated and scaled (and rotated, with ``rotate``).
    chord_angle : float
        The chord line's angle to the file's x axis, degrees, nose up positive.
    rotated : bool
        Whether it was rotated to put the chord line on the x axis.
    """

    nodes: NDArray[np.float64]
    normalised: bool
    chord_angle: float
    rotated: bool


def normalise_contour(
    points: ArrayLike,
    source: str = "coordinates",
    lines: list[int] | None = None,
    *,
    rotate: bool = False,
) -> Contour:
    """Check a contour and return it in morphq's order with unit chord, in its own frame.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        The contour from one trailing edge round the leading edge to the other, either way.
    source : str
        Name used in error messages.
    lines : list of int or None
        Line number of each point, for error messages.
    rotate : bool
        Rotate the chord line onto the x axis (incidence from the chord line); by default the
        contour is only translated and scaled, and only when it is not at unit chord already
        (module docstring, point 4).

    Returns
    -------
    Contour

    Raises
    ------
    ValueError
        Too few or too many points; a chord outside :data:`~morphq.aero.contour_checks.CHORD_RANGE`; repeated
        consecutive points; an open contour (gap above :data:`MAX_GAP` chords); one that
        crosses itself, touches itself (non-adjacent edges closer than :data:`~morphq.aero.contour_checks.TOUCH_TOL` of
        their length: a contour listed twice, a repeated point) or spikes (see
        :func:`_spike`); or one without area. All checks are made on
        the contour scaled to unit chord, so the file's scale cannot underflow or overflow
        them.
    """
    pts = np.asarray(points, dtype=np.float64)
    where = lines if lines is not None else list(range(1, len(pts) + 1))
    _check_points(pts, source)
    # scale to O(1) before any arithmetic: differences and products cannot overflow/underflow
    size = float(np.max(np.abs(pts)))
    if size == 0.0:
        raise ValueError(f"{source}: every point is (0, 0)")
    sp = pts / size
    te_mid = 0.5 * sp[0] + 0.5 * sp[-1]
    dist = np.hypot(*(sp - te_mid).T)
    le = int(np.argmax(dist))
    chord = float(dist[le])
    file_chord = chord * size
    low, high = CHORD_RANGE
    if not low <= file_chord <= high:
        raise ValueError(
            f"{source} has a chord of {file_chord:.3g} (file units), outside the accepted "
            f"[{low:g}, {high:g}]: a degenerate scale"
        )
    u = (sp - te_mid) / chord  # unit chord, trailing-edge midpoint at the origin
    step = np.hypot(*np.diff(u, axis=0).T)
    if np.any(step < MIN_STEP):
        k = int(np.flatnonzero(step < MIN_STEP)[0])
        raise ValueError(f"{source} line {where[k + 1]}: repeats the point of the line before")
    gap = float(np.hypot(*(u[-1] - u[0])))
    if gap > MAX_GAP:
        raise ValueError(
            f"{source} is open: its first and last points (lines {where[0]} and {where[-1]}) "
            f"are {gap:.3g} chords apart, at most {MAX_GAP:g} allowed (the contour must run "
            "from the trailing edge round the leading edge back to the trailing edge)"
        )
    check_simple(u, source, where)
    x, z = u[:, 0], u[:, 1]
    area = 0.5 * float(np.sum(x * np.roll(z, -1) - np.roll(x, -1) * z))
    if abs(area) < 1e-9:
        raise ValueError(f"{source} encloses no area ({abs(area):.2g} chords squared)")
    nodes = pts[::-1].copy() if area > 0 else pts.copy()  # clockwise
    su = sp[::-1] if area > 0 else sp
    lead = sp[le]
    axis = (te_mid - lead) / chord
    angle = float(np.degrees(np.arctan2(-axis[1], axis[0]))) + 0.0
    if rotate:
        has_origin = np.min(np.hypot(*nodes.T)) < _TOL
        if has_origin and np.allclose(0.5 * (pts[0] + pts[-1]), [1.0, 0.0], atol=_TOL, rtol=0):
            return Contour(nodes, False, angle, False)
        rot = np.array([[axis[0], axis[1]], [-axis[1], axis[0]]])
        return Contour(((su - lead) @ rot.T) / chord, True, angle, True)
    te_file = te_mid * size
    if abs(file_chord - 1.0) <= UNIT_TOL and np.hypot(te_file[0] - 1.0, te_file[1]) <= UNIT_TOL:
        return Contour(nodes, False, angle, False)
    return Contour((su - lead) / chord, True, angle, False)
