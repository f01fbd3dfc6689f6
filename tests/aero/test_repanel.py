"""Repanelling (morphq.aero.repanel): a resplined file solves like the analytic section.

References: the NACA 4-digit generator's own cosine-spaced nodes at the same panel count, and
the 2000-panel analytic solution (the doublet method's converged value).
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from morphq.aero.coords import parse_coordinates, read_coordinates
from morphq.aero.naca import naca4_coordinates, naca4_thickness
from morphq.aero.panels import solve_doublet
from morphq.aero.repanel import repanel
from morphq.cli import main

DATA = Path(__file__).parent.parent / "data"
ALPHAS = np.array([-4.0, 2.0, 8.0])


def _selig(nodes: np.ndarray, digits: int = 6) -> str:
    return "file\n" + "".join(f"{x:.{digits}f} {z:.{digits}f}\n" for x, z in nodes[::-1])


def _uniform_x_naca(t: float, m: float, p: float, n_side: int) -> np.ndarray:
    """A NACA section sampled at evenly spaced x (an unhelpful file): clockwise, LE at 0."""
    fine = naca4_coordinates(t, m, p, panels=2000)
    x = np.linspace(0.0, 1.0, n_side + 1)
    lower, upper = fine[:1001][::-1], fine[1000:]
    lo = np.column_stack([x, np.interp(x, lower[:, 0], lower[:, 1])])
    up = np.column_stack([x, np.interp(x, upper[:, 0], upper[:, 1])])
    return np.concatenate([lo[::-1], up[1:]])


@pytest.mark.parametrize("section", [(12, 2, 40), (18, 5, 40), (10, 0, 40), (14, 3, 60)])
@pytest.mark.parametrize("source_panels", [40, 300])
def test_repanelled_naca_solves_like_the_analytic_nodes(
    section: tuple[float, float, float], source_panels: int
) -> None:
    ref = solve_doublet(naca4_coordinates(*section, panels=2000), ALPHAS)
    analytic = solve_doublet(naca4_coordinates(*section, panels=160), ALPHAS)
    nodes = repanel(naca4_coordinates(*section, panels=source_panels), 160)
    sol = solve_doublet(nodes, ALPHAS)
    # as close to the converged value as the generator's own nodes are at worst (0.0032 over
    # these sections; the doublet's first-order trailing edge decides it)
    err, err_analytic = np.abs(sol.cl - ref.cl), np.abs(analytic.cl - ref.cl)
    assert np.all(err <= np.maximum(1.5 * err_analytic, 0.004)), (err, err_analytic)
    np.testing.assert_allclose(sol.cm, ref.cm, atol=1e-3)


@pytest.mark.xfoil
def test_repanelled_naca_in_xfoil_matches_its_converged_value() -> None:
    from morphq.aero.xfoil import run_xfoil

    sections = [(12, 2, 40), (18, 5, 40), (10, 0, 40), (15, 4, 20), (12, 0, 40), (14, 3, 60)]
    ref = run_xfoil([(naca4_coordinates(*s, panels=360), ALPHAS) for s in sections])
    for source in (40, 300):
        nodes = [repanel(naca4_coordinates(*s, panels=source), 160) for s in sections]
        got = run_xfoil([(n, ALPHAS) for n in nodes])
        for g, r in zip(got, ref, strict=True):
            np.testing.assert_allclose(g.cl, r.cl, atol=3e-4)  # XFOIL prints 4 decimals
            np.testing.assert_allclose(g.cm, r.cm, atol=3e-4)
    # an evenly spaced file: 5 % low in XFOIL as given, right once repanelled
    coarse = _uniform_x_naca(12, 0, 40, 40)
    raw, fixed, conv = run_xfoil(
        [
            (coarse, [4.0]),
            (repanel(coarse, 160), [4.0]),
            (naca4_coordinates(12, 0, 40, panels=360), [4.0]),
        ]
    )
    assert abs(raw.cl[0] - conv.cl[0]) > 0.02
    assert fixed.cl[0] == pytest.approx(conv.cl[0], abs=3e-4)


def test_nodes_lie_on_the_section() -> None:
    nodes = repanel(naca4_coordinates(12, 0, 40, panels=60), 200)
    assert nodes.shape == (201, 2)
    np.testing.assert_array_equal(nodes[100], [0.0, 0.0])  # the leading edge is a node
    x, z = nodes[:, 0], nodes[:, 1]
    # the spline through 61 points stays within 1.5e-4 chord of the exact thickness (the
    # largest error is at the nose, where y ~ sqrt(x))
    err = np.abs(np.abs(z) - naca4_thickness(np.clip(x, 0, 1), 0.12))
    assert err.max() < 1.5e-4 and np.median(err) < 1e-6
    assert np.all(np.diff(x[:101]) < 0) and np.all(np.diff(x[100:]) > 0)


def test_spacing_is_refined_at_both_edges() -> None:
    nodes = repanel(naca4_coordinates(12, 2, 40, panels=400), 160)
    step = np.hypot(*np.diff(nodes, axis=0).T)
    mid = step[40]  # lower surface, mid chord
    assert step[0] < 0.1 * mid and step[-1] < 0.1 * mid  # trailing edge
    assert step[79] < 0.5 * mid and step[80] < 0.5 * mid  # leading edge


def test_a_badly_spaced_file_is_fixed() -> None:
    # 41 points per surface evenly spaced in x: used as given, the trailing edge and the nose
    # are under-resolved (cl 1 % low); repanelled, 0.2 % (a symmetric section: x monotonic)
    coarse = _uniform_x_naca(12, 0, 40, 40)
    ref = solve_doublet(naca4_coordinates(12, 0, 40, panels=2000), 4.0).cl[0]
    raw = solve_doublet(coarse, 4.0).cl[0]
    fixed = solve_doublet(repanel(coarse, 160), 4.0).cl[0]
    assert abs(raw - ref) > 0.008 * ref
    assert abs(fixed - ref) < 0.0025 * ref


def test_repanelling_is_deterministic_and_idempotent_in_cl() -> None:
    a = repanel(naca4_coordinates(15, 4, 40, panels=80), 160)
    np.testing.assert_array_equal(a, repanel(naca4_coordinates(15, 4, 40, panels=80), 160))
    again = repanel(a, 160)
    assert solve_doublet(again, 2.0).cl[0] == pytest.approx(solve_doublet(a, 2.0).cl[0], abs=2e-4)


def test_blunt_trailing_edge_points_are_kept() -> None:
    src = naca4_coordinates(12, 2, 40, panels=60)
    out = repanel(src, 100)
    np.testing.assert_array_equal(out[[0, -1]], src[[0, -1]])


@pytest.mark.parametrize("panels", [19, 2001, 2.5, "x"])
def test_panel_count_out_of_range(panels: object) -> None:
    with pytest.raises((ValueError, TypeError), match="panels must be an integer"):
        repanel(naca4_coordinates(12, panels=60), panels)  # type: ignore[arg-type]


def test_airfoil_repanel_and_cli(capsys: pytest.CaptureFixture[str]) -> None:
    airfoil = read_coordinates(DATA / "naca2412_60_selig.dat")
    assert not airfoil.repanelled and airfoil.panels == 60
    fine = airfoil.repanel(160)
    assert fine.repanelled and fine.panels == 160 and fine.name == airfoil.name
    assert main(["aero", "--coords", str(DATA / "naca2412_60_selig.dat"), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["panels"] == 160 and data["repanelled"] is True
    ref = solve_doublet(naca4_coordinates(12, 2, 40, panels=160), 2.0).cl[0]
    assert data["results"][0]["cl"] == pytest.approx(ref, abs=2e-3)
    args = ["aero", "--coords", str(DATA / "naca2412_60_selig.dat"), "--panels", "240", "--json"]
    assert main(args) == 0
    assert json.loads(capsys.readouterr().out)["panels"] == 240


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["--panels", "10"], r"panels must be an integer in \[20, 2000\], got 10"),
        (["--panels", "5000"], r"panels must be an integer in \[20, 2000\], got 5000"),
        (["--no-repanel", "--panels", "100"], "--panels cannot be used with --no-repanel"),
    ],
)
def test_cli_bad_panel_options(
    args: list[str], match: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["aero", "--coords", str(DATA / "naca2412_60_selig.dat"), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert re.search(match, err[0]), err


def test_no_repanel_needs_coords(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["aero", "--thickness", "12", "--no-repanel"]) == 2
    assert "--no-repanel applies to --coords files only" in capsys.readouterr().err


def test_file_with_lednicer_format_repanels_the_same() -> None:
    a = read_coordinates(DATA / "naca2412_60_selig.dat").repanel(120)
    b = read_coordinates(DATA / "naca2412_60_lednicer.dat").repanel(120)
    np.testing.assert_allclose(a.nodes, b.nodes, atol=1e-12)
    c = parse_coordinates(_selig(naca4_coordinates(12, 2, 40, panels=60)), "x.dat").repanel(120)
    np.testing.assert_allclose(a.nodes, c.nodes, atol=1e-6)
