"""The NumPy stand-ins for SciPy on the ``--coords`` path against SciPy itself: the not-a-knot
cubic spline, the Gaussian filter, the k-d tree's candidate pairs, the leading-edge search."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import CubicSpline as ScipySpline
from scipy.ndimage import gaussian_filter1d as scipy_gaussian
from scipy.optimize import minimize_scalar
from scipy.spatial import cKDTree

from morphq.aero.contour_checks import _candidate_pairs
from morphq.aero.naca import naca4_coordinates
from morphq.aero.repanel import _leading_edge
from morphq.aero.spline import CubicSpline, gaussian_filter1d


@pytest.mark.parametrize("points", [4, 5, 6, 40, 400])
def test_spline_is_scipys_not_a_knot_spline(points: int) -> None:
    rng = np.random.default_rng(points)
    s = np.cumsum(rng.uniform(0.01, 1.0, points))
    y = rng.normal(size=(points, 2))
    ref, ours = ScipySpline(s, y, axis=0, bc_type="not-a-knot"), CubicSpline(s, y)
    t = np.linspace(s[0] - 0.2, s[-1] + 0.2, 2001)  # the ends' cubics extended, as SciPy's
    for nu in (0, 1, 2):
        scale = max(1.0, float(np.abs(ref(t, nu)).max()))
        np.testing.assert_allclose(ours(t, nu), ref(t, nu), rtol=0, atol=1e-13 * scale)
    np.testing.assert_allclose(ours(s), y, rtol=0, atol=1e-13)


def test_spline_refuses_too_few_or_unordered_points() -> None:
    with pytest.raises(ValueError, match="n \\+ 1 >= 4 strictly increasing"):
        CubicSpline([0.0, 1.0, 2.0], np.zeros((3, 2)))
    with pytest.raises(ValueError, match="strictly increasing"):
        CubicSpline([0.0, 1.0, 1.0, 2.0], np.zeros((4, 2)))
    with pytest.raises(ValueError, match="nu must be 0, 1 or 2"):
        CubicSpline([0.0, 1.0, 2.0, 3.0], np.zeros((4, 2)))(0.5, nu=3)


@pytest.mark.parametrize("sigma", [0.7, 1.0, 3.3, 40.0, 900.0])
def test_gaussian_filter_is_scipys_nearest_mode(sigma: float) -> None:
    f = np.random.default_rng(1).normal(size=500)
    np.testing.assert_allclose(
        gaussian_filter1d(f, sigma), scipy_gaussian(f, sigma, mode="nearest"), atol=2e-15
    )


def _kd_tree_pairs(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    length = np.hypot(*(b - a).T)
    mid = 0.5 * (a + b)
    hits = cKDTree(mid).query_ball_point(mid, r=length * (1.0 + 1e-9) + 1e-15)
    pairs = {(min(i, j), max(i, j)) for i, h in enumerate(hits) for j in h if i != j}
    return np.array(sorted(pairs), dtype=np.intp).reshape(-1, 2)


@pytest.mark.parametrize("segments", [2, 10, 200, 2000])
def test_candidate_pairs_are_the_kd_trees(segments: int) -> None:
    rng = np.random.default_rng(segments)
    for scale in (0.01, 1.0, 100.0):  # random walks: long and short edges, many crossings
        p = (
            np.cumsum(
                rng.normal(size=(segments + 1, 2)) * rng.uniform(0.1, 1.0, (segments + 1, 1)),
                axis=0,
            )
            * scale
            / np.sqrt(segments)
        )
        np.testing.assert_array_equal(
            _candidate_pairs(p[:-1], p[1:]), _kd_tree_pairs(p[:-1], p[1:])
        )
    contour = naca4_coordinates(12, 2, 40, panels=160)  # a real contour: short edges
    got = _candidate_pairs(contour[:-1], contour[1:])
    np.testing.assert_array_equal(got, _kd_tree_pairs(contour[:-1], contour[1:]))


def test_leading_edge_off_a_node_is_scipys_bounded_minimum() -> None:
    x = naca4_coordinates(12, 2, 40, panels=60) + np.array([1e-4, -2e-4])  # nose off the origin
    step = np.hypot(*np.diff(x, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(step)])
    spline = CubicSpline(s, x)
    k = int(np.argmin(np.hypot(*x.T)))
    ref = minimize_scalar(
        lambda t: float(np.hypot(*spline(t)[0])),
        bounds=(s[k - 1], s[k + 1]),
        method="bounded",
        options={"xatol": 1e-13 * s[-1]},
    )
    t = _leading_edge(spline, s, x)
    assert s[k - 1] < t < s[k + 1]
    assert t == pytest.approx(ref.x, abs=1e-7 * s[-1])
    assert np.hypot(*spline(t)[0]) <= ref.fun + 1e-15
