"""Tests of morphq.grid.points: generators, scaling, lattice, regions, spacing and diagnostics."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphq.grid.box import check_box, denormalize, normalize
from morphq.grid.coverage import coverage, discrepancy, min_spacing
from morphq.grid.lattice import lattice_counts, lattice_nodes
from morphq.grid.points import METHODS, sample_nodes, unit_nodes
from morphq.grid.regions import equivalent_full_domain_nodes, node_spacing, region_around


def radical_inverse(i: int, base: int) -> Fraction:
    """Van der Corput radical inverse of i in the given base, exactly (independent reference)."""
    out, scale = Fraction(0), Fraction(1, base)
    while i:
        i, digit = divmod(i, base)
        out += digit * scale
        scale /= base
    return out


# --------------------------------------------------------------------------- Halton


def test_halton_first_points_exact() -> None:
    # Index offset: row r of sample_nodes(..., skip=0) is sequence point r, starting at 0 (the
    # origin corner). Base 2: 0, 1/2, 1/4, 3/4; base 3: 0, 1/3, 2/3, 1/9.
    pts = sample_nodes("halton", 4, [0, 0], [1, 1])
    assert pts[:, 0].tolist() == [0.0, 0.5, 0.25, 0.75]
    np.testing.assert_allclose(pts[:, 1], [0, 1 / 3, 2 / 3, 1 / 9], rtol=0, atol=1e-15)


@pytest.mark.parametrize("ndim", [1, 2, 4, 6])
@pytest.mark.parametrize(("skip", "n"), [(0, 5000), (181, 359), (12345, 3000)])
def test_halton_is_scipys_bit_for_bit(ndim: int, skip: int, n: int) -> None:
    """Our radical inverse (no scipy.stats import) against scipy.stats.qmc.Halton."""
    from scipy.stats import qmc

    engine = qmc.Halton(ndim, scramble=False)
    if skip:
        engine.fast_forward(skip)
    np.testing.assert_array_equal(unit_nodes("halton", n, ndim, skip=skip), engine.random(n))


def test_halton_bases_are_the_first_primes() -> None:
    pts = unit_nodes("halton", 40, 6, skip=3)
    for col, base in enumerate((2, 3, 5, 7, 11, 13)):
        want = [float(radical_inverse(3 + r, base)) for r in range(40)]
        # 1e-15: scipy accumulates digit * base**-j in floating point
        np.testing.assert_allclose(pts[:, col], want, rtol=0, atol=1e-15)


def test_halton_starts_at_the_lower_corner() -> None:
    lower = np.array([10.0, 0.0, -2.0])
    pts = sample_nodes("halton", 5, lower, [18, 5, 2])
    assert pts[0].tolist() == lower.tolist()
    assert sample_nodes("halton", 5, lower, [18, 5, 2], seed=99).tolist() == pts.tolist()


@settings(max_examples=40, deadline=None)
@given(
    method=st.sampled_from(["halton", "scrambled_halton", "sobol", "random"]),
    n=st.integers(2, 60),
    m=st.integers(2, 60),
    ndim=st.integers(1, 6),
    seed=st.integers(0, 2**31),
)
def test_property_extension_equals_longer_set(
    method: str, n: int, m: int, ndim: int, seed: int
) -> None:
    lower, upper = -np.ones(ndim), np.arange(1, ndim + 1, dtype=float)
    first = sample_nodes(method, n, lower, upper, seed=seed)  # type: ignore[arg-type]
    more = sample_nodes(method, m, lower, upper, seed=seed, skip=n)  # type: ignore[arg-type]
    both = sample_nodes(method, n + m, lower, upper, seed=seed)  # type: ignore[arg-type]
    np.testing.assert_array_equal(np.concatenate([first, more]), both)


@settings(max_examples=40, deadline=None)
@given(
    method=st.sampled_from(METHODS),
    n=st.integers(2, 300),
    ndim=st.integers(1, 6),
    seed=st.integers(0, 2**31),
    lo=st.floats(-1e3, 1e3),
    width=st.floats(1e-3, 1e3),
)
def test_property_nodes_in_box_and_reproducible(
    method: str, n: int, ndim: int, seed: int, lo: float, width: float
) -> None:
    lower = lo + np.arange(ndim)
    upper = lower + width * np.linspace(1, 2, ndim)
    pts = sample_nodes(method, n, lower, upper, seed=seed)  # type: ignore[arg-type]
    assert pts.dtype == np.float64 and pts.ndim == 2 and pts.shape[1] == ndim
    if method != "lattice":
        assert pts.shape[0] == n
    assert np.all(pts >= lower) and np.all(pts <= upper)
    again = sample_nodes(method, n, lower, upper, seed=seed)  # type: ignore[arg-type]
    np.testing.assert_array_equal(pts, again)


def test_seeds_matter_for_randomised_methods_only() -> None:
    for method in ("scrambled_halton", "sobol", "random"):
        a = sample_nodes(method, 20, [0, 0], [1, 1], seed=1)  # type: ignore[arg-type]
        b = sample_nodes(method, 20, [0, 0], [1, 1], seed=2)  # type: ignore[arg-type]
        assert not np.array_equal(a, b)
    rng = np.random.default_rng(5)
    np.testing.assert_array_equal(
        sample_nodes("random", 10, [0], [1], seed=rng), np.random.default_rng(5).random((10, 1))
    )


# --------------------------------------------------------------------------- scaling


@settings(max_examples=60, deadline=None)
@given(
    ndim=st.integers(1, 6),
    seed=st.integers(0, 2**31),
    lo=st.floats(-1e4, 1e4),
    width=st.floats(1e-4, 1e4),
)
def test_property_scaling_round_trips(ndim: int, seed: int, lo: float, width: float) -> None:
    rng = np.random.default_rng(seed)
    lower = lo + rng.random(ndim)
    upper = lower + width * (0.5 + rng.random(ndim))
    u = rng.random((30, ndim))
    x = denormalize(u, lower, upper)
    assert np.all(x >= lower) and np.all(x <= upper)
    # relative error: a few ulps of the larger of |lower| and the extent, over the extent
    scale = np.maximum(np.abs(lower), upper - lower) / (upper - lower)
    assert np.all(np.abs(normalize(x, lower, upper) - u) <= 8e-16 * (1 + scale))
    z = normalize(x, lower, upper)
    np.testing.assert_allclose(denormalize(z, lower, upper), x, rtol=1e-15, atol=0)


# --------------------------------------------------------------------------- lattice


def test_lattice_counts_closest() -> None:
    assert lattice_counts(181, [10, 0], [18, 5]) == (13, 13)  # 169 vs 196
    assert lattice_counts(2003, [0, 0], [1, 1]) == (45, 45)  # 2025
    assert lattice_counts(20000, np.zeros(4), np.ones(4)) == (12, 12, 12, 12)  # 20736
    assert lattice_counts(2, np.zeros(3), np.ones(3)) == (2, 2, 2)  # at least 2 per axis
    assert lattice_counts(6, [0], [1]) == (6,)
    assert lattice_counts(30, [0, 0], [1, 1]) == (5, 5)  # 25 and 36: 30-25=5 < 6
    assert lattice_counts(12, [0, 0], [1, 1]) == (3, 3)  # 9 and 16: 3 < 4
    # brute force over m for many n and N
    for ndim in (1, 2, 3, 4):
        for n in range(2, 400, 7):
            (m,) = set(lattice_counts(n, np.zeros(ndim), np.ones(ndim)))
            best = min(range(2, 400), key=lambda c: (abs(c**ndim - n), -c))
            assert m == best


def test_lattice_nodes_spacing_and_faces() -> None:
    pts = lattice_nodes((3, 5), [10, 0], [18, 5])
    assert pts.shape == (15, 2)
    assert sorted(set(pts[:, 0])) == [10.0, 14.0, 18.0]
    assert sorted(set(pts[:, 1])) == [0.0, 1.25, 2.5, 3.75, 5.0]
    assert pts[1].tolist() == [10.0, 1.25]  # C order: last axis fastest
    via_sample = sample_nodes("lattice", 181, [10, 0], [18, 5])
    np.testing.assert_array_equal(via_sample, lattice_nodes((13, 13), [10, 0], [18, 5]))
    with pytest.raises(ValueError, match="skip must be 0 for the lattice"):
        sample_nodes("lattice", 10, [0], [1], skip=3)
    with pytest.raises(ValueError, match=r"counts\[1\] must be an integer >= 2, got 1"):
        lattice_nodes((3, 1), [0, 0], [1, 1])


# --------------------------------------------------------------------------- regions, spacing


def test_node_spacing() -> None:
    np.testing.assert_allclose(node_spacing(100, [10, 0], [18, 5]), [0.8, 0.5])
    np.testing.assert_allclose(node_spacing(1000, np.zeros(3), [1, 2, 3]), [0.1, 0.2, 0.3])


def test_region_around() -> None:
    pts = np.array([[12.0, 1.0], [13.0, 2.0], [12.5, 4.9]])
    region = region_around(pts, [10, 0], [18, 5], [0.5, 0.2])
    np.testing.assert_allclose(region, [[11.5, 0.8], [13.5, 5.0]])  # top clipped to D
    region = region_around(pts, [10, 0], [18, 5], 3.0)
    np.testing.assert_allclose(region, [[10.0, 0.0], [16.0, 5.0]])
    with pytest.raises(ValueError, match="zero width along axis 0"):
        region_around(pts[:1], [10, 0], [18, 5], 0.0)
    with pytest.raises(ValueError, match="margin must be >= 0"):
        region_around(pts, [10, 0], [18, 5], -1.0)
    with pytest.raises(ValueError, match="lie in the domain"):
        region_around(pts + 10, [10, 0], [18, 5], 1.0)


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**31), ndim=st.integers(1, 5), m=st.integers(1, 20))
def test_property_region_inside_domain_and_contains_points(seed: int, ndim: int, m: int) -> None:
    rng = np.random.default_rng(seed)
    lower, upper = -rng.random(ndim), 1 + rng.random(ndim)
    pts = lower + rng.random((m, ndim)) * (upper - lower)
    margin = rng.random(ndim) * 0.3 + 1e-3
    lo, hi = region_around(pts, lower, upper, margin)
    assert np.all(lo >= lower) and np.all(hi <= upper)
    assert np.all(pts >= lo) and np.all(pts <= hi)


def test_equivalent_full_domain_nodes() -> None:
    # 2003 nodes in a region 1/10 of D's area -> 20030 over D
    domain = np.array([[10.0, 0.0], [18.0, 5.0]])
    region = np.array([[12.0, 2.0], [14.0, 3.0]])  # area 2 of 40 -> factor 20
    assert equivalent_full_domain_nodes(2003, region, domain) == pytest.approx(40060.0)
    with pytest.raises(ValueError, match="region must lie inside the domain"):
        equivalent_full_domain_nodes(10, [[9.0, 0.0], [11.0, 1.0]], domain)


# --------------------------------------------------------------------------- diagnostics


def test_discrepancy_is_scale_free_and_orders_methods() -> None:
    h = sample_nodes("halton", 256, [10, 0], [18, 5])
    unit = normalize(h, [10, 0], [18, 5])
    from scipy.stats import qmc

    assert discrepancy(h, [10, 0], [18, 5]) == pytest.approx(qmc.discrepancy(unit), rel=1e-12)
    r = sample_nodes("random", 256, [10, 0], [18, 5], seed=0)
    assert discrepancy(h, [10, 0], [18, 5]) < discrepancy(r, [10, 0], [18, 5])


def test_min_spacing_and_coverage_against_distance_matrix() -> None:
    pts = sample_nodes("sobol", 100, [10, 0, 0], [18, 5, 1], seed=4)
    z = (pts - [10, 0, 0]) / np.array([8, 5, 1])
    d = np.sqrt(((z[:, None] - z[None]) ** 2).sum(-1))
    np.fill_diagonal(d, np.inf)
    np.testing.assert_allclose(min_spacing(pts, [10, 0, 0], [18, 5, 1]), d.min(1), rtol=1e-12)
    cov = coverage(pts, [10, 0, 0], [18, 5, 1])
    assert cov.n == 100 and cov.ndim == 3 and cov.duplicates == 0
    assert cov.min_spacing == pytest.approx(d.min(), rel=1e-12)
    assert cov.mean_spacing == pytest.approx(d.min(1).mean(), rel=1e-12)
    assert cov.ideal_spacing == pytest.approx(100 ** (-1 / 3))
    assert set(cov.as_dict()) >= {"discrepancy", "min_spacing", "duplicates"}
    dup = coverage(np.concatenate([pts, pts[:3]]), [10, 0, 0], [18, 5, 1])
    assert dup.duplicates == 3 and dup.min_spacing == 0.0
    assert math.isnan(coverage(pts, [10, 0, 0], [18, 5, 1], discrepancy_max_n=50).discrepancy)


# --------------------------------------------------------------------------- bad input


def test_bad_input_messages() -> None:
    with pytest.raises(ValueError, match="method must be one of"):
        sample_nodes("grid", 10, [0], [1])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"n must be an integer >= 2, got 1"):
        sample_nodes("halton", 1, [0], [1])
    with pytest.raises(TypeError, match="n must be an integer"):
        sample_nodes("halton", 2.5, [0], [1])  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"lower\[0\] = 2 >= upper\[0\] = 1"):
        sample_nodes("halton", 10, [2, 0], [1, 1])
    with pytest.raises(ValueError, match="lower must contain only finite numbers"):
        sample_nodes("halton", 10, [np.nan, 0], [1, 1])
    with pytest.raises(ValueError, match="same length, got 2 and 3"):
        sample_nodes("halton", 10, [0, 0], [1, 1, 1])
    with pytest.raises(ValueError, match="skip must be an integer >= 0, got -1"):
        sample_nodes("halton", 10, [0], [1], skip=-1)
    with pytest.raises(TypeError, match="seed must be an int"):
        sample_nodes("random", 10, [0], [1], seed="x")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="one value per axis \\(3\\), got 2"):
        check_box([0, 0], [1, 1], ndim=3)
    with pytest.raises(ValueError, match="points must have one column per axis"):
        normalize(np.zeros((3, 2)), [0, 0, 0], [1, 1, 1])
