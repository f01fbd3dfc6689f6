"""The linear-strength vortex method against exact solutions, XFOIL and its NumPy twin.

References independent of the code under test: the exact conformal-map flows of
``conformal.py`` (Joukowski with cusped trailing edges, Karman-Trefftz), XFOIL 6.99 inviscid
on the same coordinates (stored in tests/data/xfoil699_airfoils_inviscid.csv; the tests marked
``xfoil`` check that the installed program still gives them), and the NumPy reference
implementation of the same equations for the numba kernel. The tables of docs/aero.md:
``python experiments/vortex_validation.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conformal import CASES, karman_trefftz
from hypothesis import example, given, settings
from hypothesis import strategies as st

from morphq.aero.coords import read_coordinates
from morphq.aero.naca import naca4_coordinates, naca4_nodes
from morphq.aero.panels import solve_doublet
from morphq.aero.vortex import (
    solve_vortex,
    solve_vortex_unit_batch,
    trailing_edge_angle_deg,
    vortex_loads,
    vortex_system_numba,
)
from morphq.aero.vortex_numpy import SHARP_GAP, vortex_system

DATA = Path(__file__).resolve().parents[1] / "data"
FILES = ("clarky", "rae2822", "s1223", "naca4412", "naca23012")


def _mixed_batch() -> np.ndarray:
    """Open (blunt) and closed NACA sections and a cusped Joukowski section, 60 panels."""
    open_te = naca4_nodes(np.array([[0.12, 0.02, 0.4], [0.21, 0.06, 0.7]]), 60)
    closed = naca4_nodes(np.array([[0.09, 0.03, 0.3]]), 60, closed_trailing_edge=True)
    cusp = karman_trefftz(60, 4.0, -0.1, 0.1, 0.0).nodes[None]
    return np.concatenate([open_te, closed, cusp])


def test_numba_system_matches_numpy_reference() -> None:
    nodes = _mixed_batch()
    m_np, r_np = vortex_system(nodes)
    m_nb, r_nb = vortex_system_numba(nodes)
    # entries are O(0.1-1); the compiled log and atan2 agree with libm's to a few ulp
    np.testing.assert_allclose(m_nb, m_np, rtol=0, atol=1e-13)
    np.testing.assert_allclose(r_nb, r_np, rtol=0, atol=1e-15)


def test_numba_solve_matches_numpy_reference() -> None:
    nodes = _mixed_batch()
    ref = solve_vortex_unit_batch(nodes, kernel="numpy")
    # the small-batch path (calling thread) and the parallel path (more than PARALLEL_MIN)
    np.testing.assert_allclose(solve_vortex_unit_batch(nodes), ref, rtol=0, atol=1e-10)
    many = np.concatenate([nodes] * 3)
    np.testing.assert_allclose(
        solve_vortex_unit_batch(many), np.concatenate([ref] * 3), rtol=0, atol=1e-10
    )


@pytest.mark.parametrize("mach", [0.0, 0.4])
def test_compiled_loads_match_numpy_twin(mach: float) -> None:
    nodes = np.concatenate([_mixed_batch()] * 6)  # open, closed and cusped, 24 rows
    unit = solve_vortex_unit_batch(nodes)
    alpha = np.deg2rad(np.linspace(-4.0, 10.0, nodes.shape[0]))
    gamma = np.cos(alpha)[:, None] * unit[..., 0] + np.sin(alpha)[:, None] * unit[..., 1]
    compiled = vortex_loads(nodes, gamma, alpha, mach, kernel="numba")
    twin = vortex_loads(nodes, gamma, alpha, mach, kernel="numpy")
    for got, want in zip(compiled, twin, strict=True):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)
    # "auto" takes the compiled loop for this many rows, and a broken loop would show
    np.testing.assert_array_equal(vortex_loads(nodes, gamma, alpha, mach)[0], compiled[0])
    assert np.ptp(compiled[0]) > 1.0


def test_compiled_half_log_matches_numpy() -> None:
    rng = np.random.default_rng(3)
    r2 = np.exp(rng.uniform(-80, 10, 50_000))
    r2[:4] = [1.0, 2.0, np.sqrt(2.0), 0.5]  # the reduction's switch points
    out = np.empty_like(r2)
    from morphq.aero.vortex_kernels import _half_log_into

    _half_log_into(r2, np.empty_like(r2), out, r2.size)
    np.testing.assert_allclose(out, 0.5 * np.log(r2), rtol=4e-16, atol=4e-16)


def test_kutta_condition_and_stream_function_hold() -> None:
    nodes = naca4_coordinates(12, 2, 40, panels=80)
    m, rhs = vortex_system(nodes[None])
    unknowns = np.linalg.solve(m, rhs)[0]
    gamma = solve_vortex_unit_batch(nodes[None], kernel="numpy")[0]
    np.testing.assert_allclose(gamma[-1], -gamma[0], atol=1e-15)  # gamma_n = -gamma_0
    np.testing.assert_allclose(gamma[:-1], unknowns[:-1], atol=1e-15)


@pytest.mark.parametrize(("label", "x0", "y0", "tau"), CASES, ids=[c[0] for c in CASES])
def test_exact_conformal_solutions(label: str, x0: float, y0: float, tau: float) -> None:
    errors, cm_errors = [], []
    for panels in (100, 200, 400):
        e = karman_trefftz(panels, 4.0, x0, y0, tau)
        s = solve_vortex(e.nodes, e.incidence_deg)
        assert s.sharp_trailing_edge
        errors.append(abs(s.cl[0] / e.cl - 1))
        cm_errors.append(abs(s.cm[0] - e.cm))
        # the pressure route gives the same lift
        assert s.cl_pressure[0] == pytest.approx(s.cl[0], rel=5e-4)
        if panels == 200:
            # Cp all along the surface (the trailing-edge node itself left out)
            rms = np.sqrt(np.mean((s.cp[0] - e.cp)[1:-1] ** 2))
            assert rms < 0.01
    # issue 9: within 0.5 % at 200+ panels; measured 0.005-0.014 % at 200
    assert errors[1] < 0.0005 and errors[2] < 0.0002
    # second order: the error falls by ~4 per doubling (measured 3.8-4.1)
    assert errors[0] > 3.3 * errors[1] > 3.3**2 * errors[2]
    assert cm_errors[1] < 5e-4


def test_symmetric_section_symmetry() -> None:
    for closed in (False, True):
        x = naca4_coordinates(12, 0, 40, panels=120, closed_trailing_edge=closed)
        s = solve_vortex(x, [-5.0, 0.0, 5.0])
        np.testing.assert_allclose(s.cl[1], 0.0, atol=1e-12)
        np.testing.assert_allclose(s.cm[1], 0.0, atol=1e-12)
        np.testing.assert_allclose(s.cl[0], -s.cl[2], rtol=1e-12)
        np.testing.assert_allclose(s.cm[0], -s.cm[2], atol=1e-12)


@settings(max_examples=30, deadline=None)
@given(
    t=st.floats(10, 24),
    m=st.floats(0, 6),
    p=st.floats(20, 70),
    alpha=st.floats(-6, 10),
    closed=st.booleans(),
)
@example(t=10.0, m=6.0, p=65.0, alpha=-4.0, closed=False)  # found by CI: 1.01 % at 160 panels
def test_vortex_agrees_with_doublet_on_naca_sections(
    t: float, m: float, p: float, alpha: float, closed: bool
) -> None:
    # where the doublet method is validated against XFOIL (docs/aero.md): 160 panels with the
    # standard open edge, 320 with a closed one and on thin, aft-cambered sections (at 160 the
    # doublet's error reaches ~1.1 % with a closed edge, and up to 1.3 % with an open one on
    # thin sections cambered far aft: t 10, m 6, p 70, -5 deg, where the vortex method is
    # within 0.1 % of XFOIL on the same nodes; outside t <= 14 %, p >= 60 % the two agree to
    # 0.85 of the tolerance at worst on a 0.5 % x 1 % grid); both methods within 1 % (or 0.005
    # near cl = 0) of each other
    aft_thin = t <= 14.0 and p >= 60.0
    panels = 320 if closed or aft_thin else 160
    x = naca4_coordinates(t, m, p, panels=panels, closed_trailing_edge=closed)
    v = solve_vortex(x, alpha)
    d = solve_doublet(x, alpha)
    assert abs(v.cl[0] - d.cl[0]) <= max(0.01 * abs(v.cl[0]), 0.005)
    assert abs(v.cm[0] - d.cm[0]) <= 0.003
    assert abs(v.cl_pressure[0] - v.cl[0]) <= max(0.002 * abs(v.cl[0]), 0.001)


def _naca_with_gap(gap: float, panels: int = 160) -> np.ndarray:
    """NACA 2312 (cosine spacing) whose x^4 thickness coefficient gives this base thickness."""
    t, m, p = 0.12, 0.03, 0.4
    a4 = 0.1036 - gap / (10 * t)  # y_t(1) = 5 t (0.1036 - a4)
    x = 0.5 * (1 - np.cos(np.pi * np.arange(panels // 2 + 1) / (panels // 2)))
    yt = 5 * t * (0.2969 * np.sqrt(x) - 0.126 * x - 0.3516 * x**2 + 0.2843 * x**3 - a4 * x**4)
    zc = np.where(
        x < p, m / p**2 * (2 * p * x - x**2), m / (1 - p) ** 2 * (1 - 2 * p + 2 * p * x - x**2)
    )
    dz = np.where(x < p, 2 * m / p**2 * (p - x), 2 * m / (1 - p) ** 2 * (p - x))
    th = np.arctan(dz)
    up = np.column_stack([x - yt * np.sin(th), zc + yt * np.cos(th)])
    lo = np.column_stack([x + yt * np.sin(th), zc - yt * np.cos(th)])
    return np.concatenate([lo[::-1], up[1:]])


def test_lift_is_continuous_across_the_sharp_gap_threshold() -> None:
    # below SHARP_GAP the edge is closed (bisector row), above it has a base panel: the lift
    # must not jump there. XFOIL 6.99 on these nodes: 0.8708, 0.8712, 0.8712, 0.8709, 0.8720
    gaps = (0.0, 0.5 * SHARP_GAP, 0.9 * SHARP_GAP, 1.1 * SHARP_GAP, 10 * SHARP_GAP)
    cl = np.array([solve_vortex(_naca_with_gap(g), 4.0).cl_pressure[0] for g in gaps])
    xfoil = np.array([0.8708, 0.8712, 0.8712, 0.8709, 0.8720])
    np.testing.assert_allclose(cl, xfoil, atol=6e-4)
    assert np.abs(np.diff(cl[:4])).max() < 3e-4


def test_trailing_edge_angle() -> None:
    # NACA 0012: the surface slope at x = 1 is 5 t (0.2969/2 - 0.126 - 2(0.3516) + 3(0.2843)
    # - 4(0.1015)) = -0.140, a 16.0 deg angle; over the last 2 % of the chord slightly more
    x = naca4_coordinates(12, 0, 40, panels=200)
    assert trailing_edge_angle_deg(x) == pytest.approx(16.0, abs=0.5)
    cusp = karman_trefftz(200, 0.0, -0.1, 0.0, 0.0).nodes
    assert trailing_edge_angle_deg(cusp) < 4.0
    np.testing.assert_allclose(trailing_edge_angle_deg(np.stack([x, cusp]))[0], 16.0, atol=0.5)


def _stored_xfoil() -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    rows = [
        line.split(",")
        for line in (DATA / "xfoil699_airfoils_inviscid.csv").read_text().splitlines()[1:]
    ]
    out: dict[str, list[list[float]]] = {}
    for name, *values in rows:
        out.setdefault(name, []).append([float(v) for v in values])
    return {k: tuple(np.array(v).T) for k, v in out.items()}  # type: ignore[misc]


@pytest.mark.parametrize("name", FILES)
def test_coordinate_files_agree_with_stored_xfoil(name: str) -> None:
    airfoil = read_coordinates(DATA / "airfoils" / f"{name}.dat")
    alpha, cl_x, cm_x = _stored_xfoil()[airfoil.name]
    s = solve_vortex(airfoil.nodes, alpha)
    # issue 9: within 1 % (0.005 near cl = 0), cm within 0.005; measured |dcl| <= 0.0006,
    # |dcm| <= 0.0001 (XFOIL prints 4 decimals)
    assert np.all(np.abs(s.cl - cl_x) <= np.maximum(0.01 * np.abs(cl_x), 0.005))
    assert np.all(np.abs(s.cl_pressure - cl_x) <= 0.001)
    assert np.all(np.abs(s.cm - cm_x) <= 0.001)


@pytest.mark.xfoil
def test_installed_xfoil_reproduces_stored_file_polars() -> None:
    from morphq.aero.xfoil import run_xfoil

    stored = _stored_xfoil()
    airfoils = [read_coordinates(DATA / "airfoils" / f"{n}.dat") for n in FILES]
    polars = run_xfoil([(a.nodes, stored[a.name][0]) for a in airfoils], reynolds=0.0)
    for a, p in zip(airfoils, polars, strict=True):
        np.testing.assert_allclose(p.cl, stored[a.name][1], atol=1.5e-4)
        np.testing.assert_allclose(p.cm, stored[a.name][2], atol=1.5e-4)


@pytest.mark.xfoil
def test_vortex_agrees_with_xfoil_on_a_cusped_section() -> None:
    from morphq.aero.xfoil import run_xfoil

    e = karman_trefftz(160, 4.0, -0.1, 0.1, 0.0)
    polar = run_xfoil([(e.nodes, [e.incidence_deg])], reynolds=0.0)[0]
    s = solve_vortex(e.nodes, e.incidence_deg)
    assert abs(s.cl_pressure[0] - polar.cl[0]) <= 0.002
    assert abs(s.cm[0] - polar.cm[0]) <= 0.001


def test_bad_nodes_are_refused() -> None:
    with pytest.raises(ValueError, match="nodes must have shape"):
        solve_vortex_unit_batch(np.zeros((5, 2)))
    x = naca4_coordinates(12, 2, 40, panels=40)
    with pytest.raises(ValueError, match=r"nodes repeat a point \(geometry 0, nodes 7 and 8\)"):
        solve_vortex(np.insert(x, 8, x[7], axis=0), 2.0)
    x[3, 1] = np.nan
    with pytest.raises(ValueError, match="nodes must be finite"):
        solve_vortex(x, 2.0)


def test_vortex_model_agrees_with_stored_xfoil_naca_grid() -> None:
    # issue 2's 910-point grid (tests/data/README.md): XFOIL's CL integrates the same linear Cp
    # as cl_pressure (measured max |dcl_pressure| 7e-5, XFOIL prints 4 decimals); the lift
    # from the circulation within 0.0012 and cm within 5e-5
    from morphq.aero import make_model
    from morphq.aero.config import AeroConfig

    ref = np.loadtxt(DATA / "xfoil699_naca4_inviscid_160.csv", delimiter=",", skiprows=1)
    c = make_model(AeroConfig(model="vortex")).coefficients(ref[:, :4])
    assert np.abs(c.cl_pressure - ref[:, 4]).max() < 2e-4
    assert np.abs(c.cl - ref[:, 4]).max() < 2e-3
    assert np.abs(c.cm - ref[:, 5]).max() < 2e-4
