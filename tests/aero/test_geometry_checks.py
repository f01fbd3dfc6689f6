"""Coordinate files that are not a simple closed contour, or have a degenerate scale, are refused.

Each bad class is built from a good NACA contour, checked to be refused with a message that
names the problem, and (where the old checks let it through) shown to give garbage from the
doublet solver, so that the refusal is needed. Good but extreme shapes (cusped trailing edges
at 2000 panels, very thin sections) must still pass.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from morphq.aero.coords import normalise_contour, parse_coordinates
from morphq.aero.naca import naca4_coordinates
from morphq.aero.panels import solve_doublet
from morphq.cli import main

BASE = naca4_coordinates(12, 2, 40, panels=80)


def _selig(nodes: np.ndarray) -> str:
    return "test\n" + "".join(f"{x:.17g} {z:.17g}\n" for x, z in nodes[::-1])


def joukowski(n: int, eps: float = 0.1, beta: float = 0.1) -> np.ndarray:
    """A cusped, cambered Joukowski section: n panels uniform in the circle's angle."""
    c = complex(-eps, beta)
    radius = abs(1 - c)
    theta = np.angle(1 - c) - 2 * np.pi * np.arange(n + 1) / n
    z = c + radius * np.exp(1j * theta)
    w = z + 1 / z
    return np.column_stack([w.real, w.imag])


BAD = {
    "listed twice": (np.concatenate([BASE, BASE[1:]]), r"touches itself: .* are 0 of their"),
    "repeated non-consecutive point": (
        np.insert(BASE, 20, BASE[60], axis=0),
        r"touches itself: the edge from line 20 to 21 and the edge from line 61",
    ),
    "spike out and back": (
        np.insert(BASE, 61, [BASE[60] + [0, 0.3], BASE[60]], axis=0),
        "touches itself",
    ),
    "spike to a far point": (
        np.insert(BASE, 60, [[0.5, 0.5]], axis=0),
        r"line \d+: a spike, the contour turns by 174.7 deg",
    ),
    "spike beside the surface": (
        np.insert(BASE, 60, [BASE[60] + [0, 0.3]], axis=0),
        r"a spike, the contour turns by 172.4 deg",
    ),
    "scaled by 1e-200": (
        BASE * 1e-200,
        r"chord of 1e-200 .* outside the accepted \[1e-06, 1e\+06\]",
    ),
    "scaled by 1e160": (BASE * 1e160, r"chord of 1e\+160 .*degenerate scale"),
    "scaled by 1e308": (BASE * 1.5e308, r"chord of 1.5e\+308"),
    "nearly repeated point": (
        np.insert(BASE, 10, BASE[10] + 1e-13, axis=0),
        "repeats the point of the line before",
    ),
    "crossing": (
        BASE[[*range(0, 30), 50, *range(31, 50), 30, *range(51, 81)]],
        "self-intersecting",
    ),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_contour_is_refused(case: str) -> None:
    points, match = BAD[case]
    with pytest.raises(ValueError, match=match):
        normalise_contour(points, source="f.dat")


@pytest.mark.parametrize(
    "case", ["listed twice", "repeated non-consecutive point", "spike out and back"]
)
def test_these_contours_give_garbage_from_the_solver(case: str) -> None:
    # why they must be refused: the solver's two lifts disagree by over 10 % (good: 1 %)
    good = solve_doublet(BASE, 2.0)
    assert good.cl[0] == pytest.approx(good.cl_pressure[0], rel=0.01)
    sol = solve_doublet(BAD[case][0], 2.0)
    assert abs(sol.cl[0] - sol.cl_pressure[0]) > 0.05 or not np.isfinite(sol.cl_pressure[0])


def test_scaled_file_is_refused_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for scale in (1e-200, 1e160):
        f = tmp_path / "scaled.dat"
        f.write_text(_selig(BASE * scale))
        assert main(["aero", "--coords", str(f)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "degenerate scale" in err[0], err


def test_moderate_scales_are_normalised() -> None:
    # a file in millimetres or in micrometres of chord is fine
    for scale in (1e-5, 1e3, 1e5):
        c = normalise_contour(BASE[::-1] * scale)
        assert c.normalised
        np.testing.assert_allclose(c.nodes, BASE, atol=1e-12)


@pytest.mark.parametrize("panels", [100, 800, 2000])
def test_cusped_trailing_edge_passes(panels: int) -> None:
    # the two surfaces of a cusp meet faster than the panels shrink: not "touching"
    nodes = normalise_contour(joukowski(panels)).nodes
    assert nodes.shape == (panels + 1, 2)


@pytest.mark.parametrize("panels", [20, 160, 2000])
@pytest.mark.parametrize(("t", "m"), [(0.1, 0), (0.1, 9.5), (1, 0), (40, 9.5)])
def test_thin_and_thick_naca_pass(panels: int, t: float, m: float) -> None:
    normalise_contour(naca4_coordinates(t, m, 40, panels=panels))


def test_a_bump_is_not_a_spike() -> None:
    # a 3 %-chord bump on one point is a (strange) shape, not an error
    normalise_contour(np.insert(BASE, 60, [BASE[60] + [0, 0.03]], axis=0))


def test_file_with_too_few_points() -> None:
    text = _selig(naca4_coordinates(12, 0, 40, panels=20)[::2])
    with pytest.raises(ValueError, match=r"has 11 points; panels .* \[20, 2000\], got 10"):
        parse_coordinates(text, source="f.dat")


def test_checks_hold_with_very_uneven_edges() -> None:
    # two long straight edges across the middle of each surface, thousands of tiny ones
    # elsewhere: still accepted, and a point of the lower surface put on the upper long edge
    # is still found touching it
    fine = naca4_coordinates(12, 2, 40, panels=2000)
    uneven = fine[np.r_[0:300, 700:1300, 1700:2001]]
    normalise_contour(uneven)
    a, b = uneven[899], uneven[900]  # the upper long edge
    bad = np.insert(uneven, 100, 0.5 * (a + b), axis=0)
    with pytest.raises(ValueError, match=r"touches itself|self-intersecting"):
        normalise_contour(bad)
