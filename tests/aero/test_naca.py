"""NACA 4-digit geometry against the section's defining numbers (Abbott & von Doenhoff 1959)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphq.aero.naca import naca4_camber, naca4_coordinates, naca4_nodes, naca4_thickness


def _signed_area(nodes: np.ndarray) -> float:
    x, z = nodes[:, 0], nodes[:, 1]
    return 0.5 * float(np.sum(x * np.roll(z, -1) - np.roll(x, -1) * z))


def test_thickness_polynomial_at_known_stations() -> None:
    # y_t at x = 0.3 for t = 12 %: 5 * 0.12 * (0.2969 sqrt(.3) - .126 * .3 - .3516 * .09
    # + .2843 * .027 - .1015 * .0081), computed by hand = 0.060035...
    by_hand = 0.6 * (
        0.2969 * np.sqrt(0.3) - 0.126 * 0.3 - 0.3516 * 0.09 + 0.2843 * 0.027 - 0.1015 * 0.0081
    )
    assert naca4_thickness(0.3, 0.12) == pytest.approx(by_hand, rel=1e-14)
    # the trailing-edge gap: open 2 * 5t * 0.0021, closed zero
    assert 2 * naca4_thickness(1.0, 0.12) == pytest.approx(0.12 * 0.021, rel=1e-12)
    assert naca4_thickness(1.0, 0.12, closed_trailing_edge=True) == pytest.approx(0.0, abs=1e-15)


def test_camber_line_maximum_at_stated_station() -> None:
    x = np.linspace(0, 1, 100001)
    zc, slope = naca4_camber(x, 0.02, 0.4)
    assert zc.max() == pytest.approx(0.02, rel=1e-9)
    assert x[np.argmax(zc)] == pytest.approx(0.4, abs=1e-5)
    # slope is the derivative of zc (central differences)
    assert np.allclose(np.gradient(zc, x)[1:-1], slope[1:-1], atol=1e-6)


def test_uncambered_ignores_camber_position() -> None:
    a = naca4_coordinates(12, 0, 20)
    b = naca4_coordinates(12, 0, 80)
    np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("closed", [False, True])
def test_node_order_clockwise_from_lower_te(closed: bool) -> None:
    nodes = naca4_coordinates(12, 2, 40, panels=160, closed_trailing_edge=closed)
    assert nodes.shape == (161, 2)
    assert nodes[0, 1] <= 1e-15 and nodes[-1, 1] >= -1e-15  # lower TE first, upper TE last
    np.testing.assert_allclose(nodes[80], [0.0, 0.0], atol=1e-15)  # leading edge
    assert _signed_area(nodes) < 0  # clockwise
    if closed:
        np.testing.assert_allclose(nodes[0], nodes[-1], atol=1e-14)


def test_maximum_thickness_and_camber_of_sections() -> None:
    # sample finely: the thickness peaks near 30 % chord; with the published (rounded)
    # coefficients the polynomial's maximum is 1.00029 t at x = 0.2998 (found on a
    # 10^6-point grid), so t is matched to 3e-4
    nodes = naca4_coordinates(12, 0, 40, panels=2000)
    assert 2 * nodes[:, 1].max() == pytest.approx(0.12 * 1.000288, rel=2e-6)
    assert nodes[np.argmax(nodes[:, 1]), 0] == pytest.approx(0.30, abs=0.01)
    # cambered: midpoint of upper and lower at the same station index is the mean line
    nodes = naca4_coordinates(12, 4, 40, panels=2000)
    low, up = nodes[:1001][::-1], nodes[1000:]
    mid = 0.5 * (low + up)
    zc, _ = naca4_camber(mid[:, 0], 0.04, 0.4)
    np.testing.assert_allclose(mid[:, 1], zc, atol=2e-5)


@pytest.mark.parametrize("panels", [21, 160, 161])
def test_panel_count(panels: int) -> None:
    assert naca4_coordinates(10, 2, 40, panels=panels).shape == (panels + 1, 2)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((0, 2, 40), r"thickness must be in \[0.01, 40\], got 0"),
        ((41, 2, 40), r"thickness must be in \[0.01, 40\], got 41"),
        ((12, -1, 40), r"camber must be in \[0, 9.5\], got -1"),
        ((12, 2, 5), r"camber_pos must be in \[10, 90\], got 5"),
        ((float("nan"), 2, 40), r"thickness must be a finite number in \[0.01, 40\], got nan"),
        ((12, 2, float("inf")), r"camber_pos must be a finite number in \[10, 90\], got inf"),
    ],
)
def test_bad_parameters(args: tuple[float, float, float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        naca4_coordinates(*args)


def test_too_few_panels() -> None:
    with pytest.raises(ValueError, match=r"panels must be an integer in \[20, 2000\], got 10"):
        naca4_coordinates(12, 0, 40, panels=10)


@settings(max_examples=40, deadline=None)
@given(
    t=st.floats(1, 40),
    m=st.floats(0, 9.5),
    p=st.floats(10, 90),
    panels=st.integers(20, 300),
)
def test_polygon_is_simple_and_clockwise(t: float, m: float, p: float, panels: int) -> None:
    nodes = naca4_nodes(np.array([[t, m, p]]) / 100, panels)[0]
    assert _signed_area(nodes) < 0
    # no two non-adjacent edges intersect (brute force)
    a, b = nodes[:-1], nodes[1:]

    def orient(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (
            r[..., 0] - p[..., 0]
        )

    A, B = a[:, None], b[:, None]
    C, D = a[None, :], b[None, :]
    cross = (orient(A, B, C) * orient(A, B, D) < 0) & (orient(C, D, A) * orient(C, D, B) < 0)
    assert not cross.any()


def _inside(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Even-odd ray casting (towards +x) of points against a closed polygon."""
    a, b = poly, np.roll(poly, -1, axis=0)
    px, pz = pts[:, None, 0], pts[:, None, 1]
    straddle = (a[None, :, 1] > pz) != (b[None, :, 1] > pz)
    with np.errstate(divide="ignore", invalid="ignore"):
        x_cross = a[None, :, 0] + (pz - a[None, :, 1]) * (b[None, :, 0] - a[None, :, 0]) / (
            b[None, :, 1] - a[None, :, 1]
        )
    return np.asarray((straddle & (x_cross > px)).sum(axis=1) % 2 == 1)


@settings(max_examples=30, deadline=None)
@given(t=st.floats(2, 40), m=st.floats(0, 9.5), p=st.floats(10, 90))
def test_panel_normals_point_outward(t: float, m: float, p: float) -> None:
    # n = (-t_z, t_x) for the clockwise order (morphq.aero.panels): a small step along it from
    # each panel midpoint leaves the body, a step against it enters
    nodes = naca4_nodes(np.array([[t, m, p]]) / 100, 80, closed_trailing_edge=True)[0]
    d = np.diff(nodes, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    normal = np.column_stack([-d[:, 1], d[:, 0]]) / length[:, None]
    mid = 0.5 * (nodes[:-1] + nodes[1:])
    step = 1e-3 * length[:, None]
    assert not _inside(nodes[:-1], mid + step * normal).any()
    assert _inside(nodes[:-1], mid - step * normal).all()
