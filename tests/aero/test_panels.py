"""The doublet panel method against theory: symmetry, thin-airfoil theory, the exact
Karman-Trefftz solution, and its NumPy reference twin."""

from __future__ import annotations

import numpy as np
import pytest
from conformal import karman_trefftz
from hypothesis import example, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from morphq.aero.naca import naca4_coordinates, naca4_nodes
from morphq.aero.panels import (
    influence_matrix,
    influence_matrix_numba,
    solve_doublet,
    solve_unit_batch,
    surface_loads,
)


def test_numba_kernel_agrees_with_numpy_reference() -> None:
    rng = np.random.default_rng(1)
    sections = np.column_stack(
        [rng.uniform(0.05, 0.3, 5), rng.uniform(0, 0.08, 5), rng.uniform(0.1, 0.9, 5)]
    )
    for closed in (False, True):
        nodes = naca4_nodes(sections, 60, closed)
        np.testing.assert_allclose(
            influence_matrix_numba(nodes), influence_matrix(nodes), rtol=0, atol=1e-14
        )
        np.testing.assert_allclose(
            solve_unit_batch(nodes, kernel="numba"),
            solve_unit_batch(nodes, kernel="numpy"),
            rtol=0,
            atol=1e-11,
        )


def test_direct_lapack_kernel_agrees_with_numpy_solve_kernel() -> None:
    from morphq.aero.panel_kernels import _solve_kernel_dgesv, _solve_kernel_np, _solve_range

    rng = np.random.default_rng(2)
    sections = rng.uniform([0.05, 0.0, 0.2], [0.3, 0.08, 0.8], size=(13, 3))
    nodes = naca4_nodes(sections, 48)
    # chunk counts that do and do not divide the batch
    np.testing.assert_allclose(
        _solve_kernel_dgesv(nodes, 5), _solve_kernel_np(nodes, 2), atol=1e-13
    )
    serial = np.full((13, 48, 2), np.nan)
    _solve_range(nodes, 0, 13, serial)  # the small-batch path, on the calling thread
    np.testing.assert_array_equal(serial, _solve_kernel_dgesv(nodes, 3))


def test_influence_rows_of_closed_body_sum_to_one() -> None:
    # a closed doublet sheet of unit strength has potential 1 inside it (theta sums to -2 pi);
    # the wake columns cancel in the row sum
    a = influence_matrix(naca4_coordinates(12, 3, 40, panels=80))
    np.testing.assert_allclose(a.sum(axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("closed", [False, True])
def test_symmetric_section_zero_incidence_has_no_lift(closed: bool) -> None:
    s = solve_doublet(naca4_coordinates(15, 0, 40, closed_trailing_edge=closed), 0.0)
    # zero up to rounding: the condition number (~1e3) times a few ulps of the mu's
    assert abs(s.cl[0]) < 1e-11
    assert abs(s.cl_pressure[0]) < 1e-11
    assert abs(s.cm[0]) < 1e-11


@settings(max_examples=20, deadline=None)
@given(t=st.floats(2, 30), alpha=st.floats(0.1, 15))
@example(t=3.625, alpha=1.0)  # found by hypothesis: cm ~ 4e-6, so the check needs an atol
def test_symmetric_section_is_antisymmetric_in_incidence(t: float, alpha: float) -> None:
    s = solve_doublet(naca4_coordinates(t, 0, 40, panels=60), [alpha, -alpha])
    assert s.cl[0] > 0
    np.testing.assert_allclose(s.cl[1], -s.cl[0], rtol=1e-10)
    np.testing.assert_allclose(s.cl_pressure[1], -s.cl_pressure[0], rtol=1e-10)
    np.testing.assert_allclose(s.cm[1], -s.cm[0], rtol=1e-8, atol=1e-12)


@settings(max_examples=20, deadline=None)
@given(t=st.floats(6, 24), m=st.floats(0, 6), p=st.floats(20, 70), alpha=st.floats(-6, 10))
def test_lift_from_circulation_agrees_with_lift_from_pressure(
    t: float, m: float, p: float, alpha: float
) -> None:
    # two independent routes to cl; at 160 panels they differ by discretisation error,
    # observed below 2e-3 over this range (0.5 % of a typical cl)
    s = solve_doublet(naca4_coordinates(t, m, p, panels=160), alpha)
    assert abs(s.cl[0] - s.cl_pressure[0]) < 2e-3


def test_several_incidences_equal_separate_solves() -> None:
    nodes = naca4_coordinates(12, 2, 40)
    both = solve_doublet(nodes, [-3.0, 5.0])
    for k, a in enumerate([-3.0, 5.0]):
        one = solve_doublet(nodes, a, kernel="numpy")
        np.testing.assert_allclose(both.cl[k], one.cl[0], rtol=1e-12)
        np.testing.assert_allclose(both.cp[k], one.cp[0], rtol=1e-9, atol=1e-12)


def test_open_trailing_edge_tends_to_closed_as_gap_closes() -> None:
    closed = naca4_coordinates(12, 2, 40, closed_trailing_edge=True)
    opened = naca4_coordinates(12, 2, 40, closed_trailing_edge=False)
    ref = solve_doublet(closed, 4.0).cl[0]
    diffs = [
        abs(solve_doublet(closed + f * (opened - closed), 4.0).cl[0] - ref)
        for f in (1.0, 0.1, 0.01)
    ]
    # the change is linear in the gap: a ten times smaller gap, a ten times smaller change
    assert diffs[1] < 0.15 * diffs[0]
    assert diffs[2] < 0.15 * diffs[1]
    # the gap (0.25 % chord) changes cl by well under 1 %
    assert diffs[0] < 0.01 * ref


def _thin_airfoil(m: float, p: float) -> tuple[float, float]:
    """Zero-lift angle (rad) and cm_c/4 of the NACA mean line by thin-airfoil theory.

    alpha_0 = -(1/pi) int_0^pi dz/dx (cos th - 1) dth and cm_c/4 = (pi/4)(A_2 - A_1) with
    A_n = (2/pi) int_0^pi dz/dx cos(n th) dth (Anderson, Fundamentals of Aerodynamics, 4.8).
    """

    def slope(th: float) -> float:
        x = 0.5 * (1 - np.cos(th))
        return 2 * m / p**2 * (p - x) if x < p else 2 * m / (1 - p) ** 2 * (p - x)

    thp = float(np.arccos(1 - 2 * p))

    def integral(f: object) -> float:
        return quad(f, 0, thp)[0] + quad(f, thp, np.pi)[0]  # type: ignore[arg-type]

    a0 = -integral(lambda th: slope(th) * (np.cos(th) - 1)) / np.pi
    a1 = 2 / np.pi * integral(lambda th: slope(th) * np.cos(th))
    a2 = 2 / np.pi * integral(lambda th: slope(th) * np.cos(2 * th))
    return a0, np.pi / 4 * (a2 - a1)


@pytest.mark.parametrize(("m", "p"), [(0.02, 0.4), (0.04, 0.25), (0.03, 0.6)])
def test_thin_airfoil_theory_in_the_thin_limit(m: float, p: float) -> None:
    a0_theory, cm_theory = _thin_airfoil(m, p)
    s = solve_doublet(naca4_coordinates(1.0, 100 * m, 100 * p, panels=240), [0.0, 4.0])
    slope = (s.cl[1] - s.cl[0]) / np.deg2rad(4.0)
    a0 = -s.cl[0] / slope
    # slope 2 pi per radian: thickness raises it by about 0.8 t, 1 % here
    assert slope == pytest.approx(2 * np.pi, rel=0.01)
    # zero-lift angle within 1 % (thickness and panel effects, 0.3-0.9 % observed at t = 1 %)
    assert a0 == pytest.approx(a0_theory, rel=0.01)
    # moment about c/4 is independent of incidence in thin-airfoil theory
    assert s.cm == pytest.approx([cm_theory, cm_theory], rel=0.03)


def test_method_md_reference_point() -> None:
    # METHOD.md Sec. 2: cl = 0.3 near m = 0.4-0.5 % for t = 12 %, p = 40 %, alpha = 2 deg
    s = [solve_doublet(naca4_coordinates(12, m, 40), 2.0).cl[0] for m in (0.4, 0.5)]
    assert s[0] < 0.3 < s[1]


@pytest.mark.parametrize(("alpha", "y0"), [(4.0, 0.1), (8.0, 0.05), (4.0, 0.0)])
def test_karman_trefftz_exact_solution(alpha: float, y0: float) -> None:
    # y0 = 0.1 and 0.05 are cambered (about 4.4 % and 2.2 %), y0 = 0 symmetric; x0 = -0.1 gives
    # about 15 % thickness, tau = 10 deg a finite trailing-edge angle
    cl_err, cp_rms, cp_max = [], [], []
    for panels in (100, 200, 400):
        exact = karman_trefftz(panels, alpha, y0=y0)  # tests/aero/conformal.py
        cl_exact, cp_exact = exact.cl, exact.cp_mid
        s = solve_doublet(exact.nodes, exact.incidence_deg)
        cl_err.append(abs(s.cl[0] / cl_exact - 1))
        cp_rms.append(float(np.sqrt(np.mean((s.cp[0] - cp_exact) ** 2))))
        cp_max.append(float(np.abs(s.cp[0] - cp_exact)[3:-3].max()))  # off the TE corner
        # the pressure route converges to the same lift
        assert s.cl_pressure[0] == pytest.approx(s.cl[0], rel=2e-3)
    # error falls as panels are added, close to second order (factor ~3-4 per doubling)
    assert cl_err[0] > 2.5 * cl_err[1] > 2.5**2 * cl_err[2]
    assert cp_rms[0] > 1.5 * cp_rms[1] > 1.5**2 * cp_rms[2]
    assert cp_max[0] > cp_max[1] > cp_max[2]
    # cl within 0.5 % and Cp close along the surface at 400 panels (Cp ranges over ~3 units)
    assert cl_err[2] < 0.005
    assert cp_rms[2] < 0.005
    assert cp_max[2] < 0.02


def test_compiled_atan2_matches_numpy() -> None:
    import numba

    from morphq.aero.panel_kernels import atan2_kernel

    @numba.njit
    def many(y: np.ndarray, x: np.ndarray) -> np.ndarray:
        out = np.empty(y.size)
        for i in range(y.size):
            out[i] = atan2_kernel(y[i], x[i])
        return out

    rng = np.random.default_rng(7)
    y = rng.standard_normal(200_000) * np.exp(rng.uniform(-30, 30, 200_000))
    x = rng.standard_normal(200_000) * np.exp(rng.uniform(-30, 30, 200_000))
    # axes, diagonals and the reduction's switch point a = 0.66
    y[:9] = [0.0, 0.0, 1.0, -1.0, 1.0, -1.0, 0.66, -0.66, 2.0]
    x[:9] = [1.0, -1.0, 0.0, 0.0, 1.0, -1.0, 1.0, -1.0, -1.0]
    np.testing.assert_allclose(many(y, x), np.arctan2(y, x), rtol=0, atol=1e-15)


if __name__ == "__main__":  # the convergence table of docs/aero.md: python tests/test_panels.py
    print("| case | panels | cl exact | cl (circulation) | error | cl (pressure) | Cp rms error |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for alpha, y0 in [(4.0, 0.1), (8.0, 0.05), (4.0, 0.0)]:
        for panels in (50, 100, 200, 400, 800):
            exact = karman_trefftz(panels, alpha, y0=y0)
            cl_exact = exact.cl
            s = solve_doublet(exact.nodes, exact.incidence_deg)
            rms = float(np.sqrt(np.mean((s.cp[0] - exact.cp_mid) ** 2)))
            print(
                f"| a={alpha:g}, y0={y0:g} | {panels} | {cl_exact:.5f} | {s.cl[0]:.5f} | "
                f"{100 * (s.cl[0] / cl_exact - 1):+.3f} % | {s.cl_pressure[0]:.5f} | {rms:.4f} |"
            )


@pytest.mark.parametrize("panels", [21, 40, 160, 300, 1200])
def test_compiled_loads_are_the_numpy_loads_to_the_bit(panels: int) -> None:
    # the paper configuration's loads: the compiled twin must not move a single bit
    # (NumPy's pairwise sums, one and several levels of them above 128 terms)
    rng = np.random.default_rng(panels)
    k = 40 if panels <= 300 else 4
    sec = np.column_stack(
        [rng.uniform(0.06, 0.2, k), rng.uniform(0, 0.06, k), rng.uniform(0.2, 0.6, k)]
    )
    nodes = naca4_nodes(sec, panels, closed_trailing_edge=panels == 40)
    alpha = np.deg2rad(rng.uniform(-8, 12, k))
    unit = solve_unit_batch(nodes)
    mu = np.cos(alpha)[:, None] * unit[..., 0] + np.sin(alpha)[:, None] * unit[..., 1]
    ref = surface_loads(nodes, mu, alpha, kernel="numpy")
    got = surface_loads(nodes, mu, alpha, kernel="numba")
    for a, b in zip(ref, got, strict=True):
        np.testing.assert_array_equal(a, b)
    # and below the "auto" threshold NumPy answers, with the same numbers
    for a, b in zip(ref, surface_loads(nodes[:3], mu[:3], alpha[:3]), strict=True):
        np.testing.assert_array_equal(a[:3], b)


def test_compiled_pairwise_sum_is_numpys_sum_for_every_length() -> None:
    # the recursion must split where NumPy's does: every length up to 4200 (the loads sum
    # n + 2 terms; the widest split tree there is 6 deep), magnitudes over six decades so
    # that a different order shows in the last bits
    from morphq.aero.panel_kernels import _pairwise_sum

    rng = np.random.default_rng(11)
    for n in range(1, 4201):
        a = rng.standard_normal(n) * 10.0 ** rng.uniform(-3, 3, n)
        got, want = _pairwise_sum(a, n), a.sum()
        assert np.float64(got).view(np.uint64) == np.float64(want).view(np.uint64), n
