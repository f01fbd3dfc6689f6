"""NACA 5-digit sections against independent references: XFOIL's own geometry and its inviscid
solution on the same nodes (tests/data, see its README), and thin-airfoil theory."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from morphq.aero.naca import naca4_coordinates, naca4_thickness
from morphq.aero.naca5 import MEAN_LINES, naca5_camber, naca5_coordinates, parse_naca5
from morphq.aero.panels import solve_doublet
from morphq.aero.vortex import solve_vortex

DATA = Path(__file__).resolve().parents[1] / "data"


def _reference() -> dict[str, list[tuple[float, float, float]]]:
    out: dict[str, list[tuple[float, float, float]]] = {}
    with (DATA / "xfoil699_naca5_inviscid_160.csv").open() as fh:
        for row in csv.DictReader(fh):
            out.setdefault(row["section"], []).append(
                (float(row["alpha"]), float(row["cl"]), float(row["cm"]))
            )
    return out


def _mean_line_of(buffer: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stations, mean line and half-thickness of XFOIL's buffer (thickness laid off vertically)."""
    k = int(np.argmin(buffer[:, 0]))
    lower, upper = buffer[: k + 1][::-1], buffer[k:]
    np.testing.assert_allclose(lower[:, 0], upper[:, 0], rtol=0, atol=1e-12)
    return upper[:, 0], 0.5 * (upper[:, 1] + lower[:, 1]), 0.5 * (upper[:, 1] - lower[:, 1])


def test_mean_line_and_thickness_match_xfoils_naca_23012() -> None:
    x, zc_xfoil, yt_xfoil = _mean_line_of(np.loadtxt(DATA / "xfoil699_naca23012_buffer.dat"))
    zc, _ = naca5_camber(x, "23012")
    # XFOIL prints 7 significant digits; the camber is 0.018 at most
    np.testing.assert_allclose(zc, zc_xfoil, rtol=0, atol=2e-8)
    np.testing.assert_allclose(naca4_thickness(x, 0.12), yt_xfoil, rtol=0, atol=2e-8)
    assert zc.max() > 0.018


@pytest.mark.xfoil
@pytest.mark.parametrize("designation", ["21012", "22015", "23018", "24009", "25012"])
def test_mean_line_matches_the_installed_xfoil(designation: str, tmp_path: Path) -> None:
    import subprocess

    script = f"NACA {designation}\nPCOP\nPSAV a.dat\n\nQUIT\n"
    subprocess.run(["xfoil"], input=script, text=True, cwd=tmp_path, capture_output=True)
    x, zc_xfoil, yt_xfoil = _mean_line_of(np.loadtxt(tmp_path / "a.dat")[::-1])
    sec = parse_naca5(designation)
    np.testing.assert_allclose(naca5_camber(x, sec)[0], zc_xfoil, rtol=0, atol=5e-8)
    thickness = naca4_thickness(x, sec.thickness_pct / 100)
    np.testing.assert_allclose(thickness, yt_xfoil, rtol=0, atol=5e-8)


def _thin_airfoil(designation: str) -> tuple[float, float]:
    """Ideal lift coefficient pi A1 and cm about c/4, pi/4 (A2 - A1), by quadrature of the slope."""
    sec = parse_naca5(designation)
    m = MEAN_LINES[(sec.camber_digit, int(sec.reflex))][0]
    th_m = float(np.arccos(1 - 2 * m))  # the slope's kink

    def coefficient(n: int) -> float:
        def f(th: float) -> float:
            return float(naca5_camber(0.5 * (1 - np.cos(th)), sec)[1]) * np.cos(n * th)

        return 2 / np.pi * (quad(f, 0, th_m)[0] + quad(f, th_m, np.pi)[0])

    a1, a2 = coefficient(1), coefficient(2)
    return np.pi * a1, np.pi / 4 * (a2 - a1)


@pytest.mark.parametrize("first", ["2", "4"])
@pytest.mark.parametrize("mean_line", sorted(MEAN_LINES))
def test_thin_airfoil_theory_design_lift_and_reflexed_moment(
    first: str, mean_line: tuple[int, int]
) -> None:
    designation = f"{first}{mean_line[0]}{mean_line[1]}12"
    cl_ideal, cm = _thin_airfoil(designation)
    design = 0.15 * int(first)
    # the published constants are rounded: the ideal cl is within 2.8 % of the design value
    # (0.3084 for the 210 line), 0.5 % for 230-250
    assert cl_ideal == pytest.approx(design, rel=0.03)
    if mean_line[1] == 1:  # reflexed: designed for no moment about c/4
        assert abs(cm) < 0.0015 * int(first) / 2
    else:
        assert cm < -0.003 * int(first) / 2


def test_coordinates() -> None:
    x = naca5_coordinates("23012", panels=160)
    assert x.shape == (161, 2)
    np.testing.assert_array_equal(x[80], [0.0, 0.0])  # leading edge
    np.testing.assert_allclose(0.5 * (x[0] + x[-1]), [1.0, 0.0], atol=1e-15)
    # the thickness is the 4-digit one: the same gap, and the same nodes without camber
    gap = np.hypot(*(x[-1] - x[0]))  # laid off perpendicular to the mean line
    np.testing.assert_allclose(gap, 2 * naca4_thickness(1.0, 0.12), rtol=1e-12)
    flat = naca4_coordinates(12, 0, 40, panels=60, closed_trailing_edge=True)
    closed = naca5_coordinates("23012", panels=60, closed_trailing_edge=True)
    assert np.hypot(*(closed[0] - closed[-1])) < 1e-15
    np.testing.assert_allclose(np.ptp(closed[:, 1]), np.ptp(flat[:, 1]), rtol=0.05)
    assert naca5_coordinates("NACA 23112", panels=40).shape == (41, 2)


@pytest.mark.parametrize(
    ("solve", "tol_cl", "tol_cm"),
    # the measured agreement on the NACA 4-digit sections (docs/aero.md): doublet within
    # 0.4 %, vortex within 0.1 %; cm within 0.0002
    [(solve_doublet, 0.004, 2e-4), (solve_vortex, 0.001, 2e-4)],
    ids=["doublet", "vortex"],
)
def test_both_methods_against_xfoil_on_the_same_nodes(
    solve: object, tol_cl: float, tol_cm: float
) -> None:
    ref = _reference()
    assert len(ref) == 12
    for designation, rows in ref.items():
        alphas = [a for a, _, _ in rows]
        sol = solve(naca5_coordinates(designation, panels=160), alphas)  # type: ignore[operator]
        for k, (_, cl, cm) in enumerate(rows):
            assert sol.cl[k] == pytest.approx(cl, rel=tol_cl, abs=1e-3), designation
            assert sol.cm[k] == pytest.approx(cm, abs=tol_cm), designation


@pytest.mark.xfoil
def test_the_installed_xfoil_still_gives_the_reference() -> None:
    from morphq.aero.xfoil import run_xfoil

    ref = _reference()
    for designation in ("23012", "43012", "23112"):
        rows = ref[designation]
        polar = run_xfoil([(naca5_coordinates(designation), [a for a, _, _ in rows])])[0]
        np.testing.assert_allclose(polar.cl, [cl for _, cl, _ in rows], atol=1.5e-4)
        np.testing.assert_allclose(polar.cm, [cm for _, _, cm in rows], atol=1.5e-4)


@pytest.mark.parametrize(
    "bad", ["26012", "21112", "23212", "23000", "03012", "23041", "2301", "230125", "2301x", ""]
)
def test_bad_designations_name_what_is_allowed(bad: str) -> None:
    with pytest.raises(ValueError, match=r"LPQTT: L = 1-9 .* Q = 0 \(standard\) or 1"):
        parse_naca5(bad)


def test_parse() -> None:
    sec = parse_naca5(" NACA 43112 ")
    assert (sec.designation, sec.camber_digit, sec.reflex, sec.thickness_pct) == (
        "43112",
        3,
        True,
        12.0,
    )
    assert sec.design_cl == pytest.approx(0.6) and sec.name == "NACA 43112"
