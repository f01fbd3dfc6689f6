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
   most :data:`MAX_GAP` of the chord; and *simple*: no two of its edges (including the one
   across the trailing-edge gap) cross.
3. It is put in morphq's order, clockwise from the lower trailing edge (the reverse of the
   Selig order), see :mod:`morphq.aero.naca`.
4. Unless it already has unit chord along +x (a point at (0, 0) and the trailing-edge
   midpoint at (1, 0), both within 1e-4, as in UIUC files), it is normalised: the leading edge
   is the point farthest from the trailing-edge midpoint; the contour is translated, rotated
   and scaled so that this chord runs from (0, 0) to (1, 0). Incidence is then measured from
   that chord line.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.aero.naca import MAX_PANELS, MIN_PANELS

__all__ = ["MAX_GAP", "Airfoil", "normalise_contour", "parse_coordinates", "read_coordinates"]

#: Largest trailing-edge gap accepted, as a fraction of the chord.
MAX_GAP = 0.02

_TOL = 1e-4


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
        Whether the points were translated/rotated/scaled to unit chord.
    """

    name: str
    nodes: NDArray[np.float64]
    format: str
    normalised: bool

    @property
    def panels(self) -> int:
        """Number of panels (points - 1)."""
        return int(self.nodes.shape[0] - 1)


def read_coordinates(path: str | Path) -> Airfoil:
    """Read a Selig or Lednicer coordinate file.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        If it is malformed, has too few points, is open or self-intersecting (the message
        names the file and the line or the measured value).
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"coordinate file {str(p)!r} not found")
    text = p.read_text(encoding="utf-8", errors="replace")
    return parse_coordinates(text, source=str(p))


def _numbers(line: str) -> list[float] | None:
    parts = line.replace(",", " ").split()
    try:
        values = [float(v) for v in parts]
    except ValueError:
        return None
    return values


def parse_coordinates(text: str, source: str = "coordinates") -> Airfoil:
    """Parse the text of a Selig or Lednicer coordinate file (see the module docstring).

    Parameters
    ----------
    text : str
        The file's contents.
    source : str
        Name used in error messages.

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
    nodes, normalised = normalise_contour(pts, source=source, lines=line_of)
    return Airfoil(name=name or Path(source).name, nodes=nodes, format=fmt, normalised=normalised)


def _segments_cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Matrix of proper crossings between segments a[i]-b[i] and a[j]-b[j]."""

    def orient(
        p: NDArray[np.float64], q: NDArray[np.float64], r: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
            r[..., 0] - p[..., 0]
        )

    pa, pb = a[:, None], b[:, None]
    qa, qb = a[None, :], b[None, :]
    d1, d2 = orient(pa, pb, qa), orient(pa, pb, qb)
    d3, d4 = orient(qa, qb, pa), orient(qa, qb, pb)
    return np.asarray((d1 * d2 < 0) & (d3 * d4 < 0))


def normalise_contour(
    points: ArrayLike, source: str = "coordinates", lines: list[int] | None = None
) -> tuple[NDArray[np.float64], bool]:
    """Check a contour and return it in morphq's order with unit chord.

    Parameters
    ----------
    points : array_like, shape (N, 2)
        The contour from one trailing edge round the leading edge to the other, either way.
    source : str
        Name used in error messages.
    lines : list of int or None
        Line number of each point, for error messages.

    Returns
    -------
    nodes : ndarray, shape (N, 2)
        Clockwise from the lower trailing edge, unit chord along +x.
    normalised : bool
        Whether it had to be translated/rotated/scaled.

    Raises
    ------
    ValueError
        Too few or too many points, repeated consecutive points, an open contour (gap above
        :data:`MAX_GAP` chords), a self-intersecting one, or one without area.
    """
    pts = np.asarray(points, dtype=np.float64)
    where = lines if lines is not None else list(range(1, len(pts) + 1))
    n = pts.shape[0]
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise ValueError(f"{source}: points must have shape (N, 2), got {pts.shape}")
    if not MIN_PANELS + 1 <= n <= MAX_PANELS + 1:
        raise ValueError(
            f"{source} has {n} points; panels (points - 1) must be in "
            f"[{MIN_PANELS}, {MAX_PANELS}], got {n - 1}"
        )
    step = np.hypot(*np.diff(pts, axis=0).T)
    if np.any(step == 0):
        k = int(np.flatnonzero(step == 0)[0])
        raise ValueError(f"{source} line {where[k + 1]}: repeats the point of the line before")
    te_mid = 0.5 * (pts[0] + pts[-1])
    dist = np.hypot(*(pts - te_mid).T)
    le = int(np.argmax(dist))
    chord = float(dist[le])
    gap = float(np.hypot(*(pts[-1] - pts[0])))
    if chord == 0 or gap > MAX_GAP * chord:
        raise ValueError(
            f"{source} is open: its first and last points (lines {where[0]} and {where[-1]}) "
            f"are {gap / chord if chord else np.inf:.3g} chords apart, at most {MAX_GAP:g} "
            "allowed (the contour must run from the trailing edge round the leading edge "
            "back to the trailing edge)"
        )
    # simple polygon: no crossing between non-adjacent edges, the TE-gap edge included
    closed = np.concatenate([pts, pts[:1]])
    cross = _segments_cross(closed[:-1], closed[1:])
    idx = np.arange(n)
    adjacent = (np.abs(idx[:, None] - idx[None, :]) <= 1) | (
        np.abs(idx[:, None] - idx[None, :]) == n - 1
    )
    cross &= ~adjacent
    if cross.any():
        i, j = (int(v) for v in np.argwhere(cross)[0])
        raise ValueError(
            f"{source} is self-intersecting: the edge from line {where[i]} crosses the edge "
            f"from line {where[j]}"
        )
    x, z = pts[:, 0], pts[:, 1]
    area = 0.5 * float(np.sum(x * np.roll(z, -1) - np.roll(x, -1) * z))
    if abs(area) < 1e-9 * chord**2:
        raise ValueError(f"{source} encloses no area")
    nodes = pts[::-1].copy() if area > 0 else pts.copy()  # clockwise
    has_origin = np.min(np.hypot(*nodes.T)) < _TOL
    if has_origin and np.allclose(te_mid, [1.0, 0.0], atol=_TOL, rtol=0):
        return nodes, False
    lead = pts[le]
    axis = (te_mid - lead) / chord
    rot = np.array([[axis[0], axis[1]], [-axis[1], axis[0]]])
    return ((nodes - lead) @ rot.T) / chord, True
