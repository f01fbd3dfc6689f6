"""XFOIL's NACA sections (``--naca-style xfoil``): geometry, paneling and coefficients (issue 20).

The reference is XFOIL 6.99's own ``NACA dddd`` + ``PANE``, inviscid, -4 to 10 deg, for 12
sections (tests/data/xfoil699_naca_pane_inviscid.csv, written by
``python experiments/xfoil_parity.py --write-reference ...``); the tests marked ``xfoil``
check the rebuilt nodes against the ones XFOIL saves.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest

from morphq.aero.config import AeroConfig
from morphq.aero.model import make_model
from morphq.aero.naca import naca4_nodes
from morphq.aero.sections import naca4_groups
from morphq.aero.vortex import solve_vortex
from morphq.aero.xfoil_naca import xfoil_naca4_nodes, xfoil_naca_nodes

DATA = Path(__file__).resolve().parents[1] / "data"


def _reference() -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    rows: dict[str, list[list[float]]] = {}
    for line in (DATA / "xfoil699_naca_pane_inviscid.csv").read_text().splitlines()[1:]:
        name, *values = line.split(",")
        rows.setdefault(name, []).append([float(v) for v in values])
    return {k: tuple(np.array(v).T) for k, v in rows.items()}  # type: ignore[misc]


REF = _reference()


@pytest.mark.parametrize("section", sorted(REF))
def test_vortex_on_xfoil_geometry_matches_xfoil_naca_pane(section: str) -> None:
    alpha, cl_x, cm_x = REF[section]
    s = solve_vortex(xfoil_naca_nodes(section), alpha)
    # issue 20: within 0.1 % in cl (XFOIL prints 4 decimals: 1e-4 near cl = 0), 0.001 in cm
    assert np.all(np.abs(s.cl - cl_x) <= np.maximum(1e-3 * np.abs(cl_x), 1e-4))
    assert np.all(np.abs(s.cm - cm_x) <= 1e-3)
    # measured: cl within 0.08 %, cm within 1.5e-4
    assert np.all(np.abs(s.cm - cm_x) <= 2e-4)


def test_the_standard_geometry_is_what_differs() -> None:
    # NACA's definition (thickness normal to the mean line) is 0.9 % above XFOIL on 2412
    alpha, cl_x, _ = REF["2412"]
    standard = solve_vortex(naca4_nodes([[0.12, 0.02, 0.4]], 160)[0], alpha)
    k = int(np.flatnonzero(alpha == 4.0)[0])
    assert standard.cl[k] / cl_x[k] - 1 > 0.008


def test_real_valued_sections_equal_their_designations() -> None:
    np.testing.assert_array_equal(
        xfoil_naca4_nodes([[0.12, 0.02, 0.4]], 159)[0], xfoil_naca_nodes("2412")
    )


def test_the_model_builds_xfoil_sections_on_request() -> None:
    alpha, cl_x, _cm_x = REF["4415"]
    rows = [[15.0, 4.0, 40.0, a] for a in alpha]
    c = make_model(AeroConfig(model="vortex", panels=159, naca_style="xfoil")).coefficients(rows)
    np.testing.assert_allclose(c.cl, cl_x, rtol=1e-3, atol=1e-4)
    d = make_model(AeroConfig(model="vortex", panels=159)).coefficients(rows)
    assert np.all(np.abs(d.cl - cl_x)[alpha > 0] > 0.01)  # the standard geometry: +2 %


def test_standard_style_is_unchanged() -> None:
    rows = np.array([[12.0, 2.0, 40.0, 2.0], [10.0, 0.0, 40.0, 0.0]])
    _, _, nodes = naca4_groups(rows, 160, False, "standard")
    np.testing.assert_array_equal(nodes, naca4_nodes([[0.1, 0.0, 0.4], [0.12, 0.02, 0.4]], 160))


@pytest.mark.parametrize("bad", ["23112", "33012", "26012", "2012x"])
def test_designations_xfoil_does_not_build_are_refused(bad: str) -> None:
    with pytest.raises(ValueError, match="XFOIL's NACA command builds"):
        xfoil_naca_nodes(bad)


def test_closed_trailing_edge_is_refused_with_xfoil_style() -> None:
    with pytest.raises(ValueError, match="XFOIL's open trailing edge"):
        AeroConfig(naca_style="xfoil", closed_trailing_edge=True)


@pytest.mark.xfoil
@pytest.mark.parametrize(("section", "npan"), [("2412", 160), ("23015", 160), ("0012", 120)])
def test_nodes_are_the_ones_xfoil_saves(section: str, npan: int, tmp_path: Path) -> None:
    from morphq.aero.xfoil import find_xfoil, nofpe_library

    script = f"PLOP\nG F\n\nNACA {section}\nPPAR\nN\n{npan}\n\n\nPANE\nSAVE n.dat\n\nQUIT\n"
    env = {"LD_PRELOAD": str(nofpe_library()), "PATH": "/usr/bin:/bin"}
    subprocess.run(
        [find_xfoil()], input=script, text=True, cwd=tmp_path, env=env,
        capture_output=True, check=False, timeout=60,
    )  # fmt: skip
    saved = np.loadtxt(tmp_path / "n.dat", skiprows=1)
    mine = xfoil_naca_nodes(section, npan - 1)[::-1]
    assert saved.shape == mine.shape
    np.testing.assert_allclose(mine, saved, atol=2e-6, rtol=0)  # XFOIL saves 7 digits
