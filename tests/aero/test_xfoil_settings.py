"""XFOIL's settings and outputs: Mach (Karman-Tsien), Ncrit, forced transition, CDp (issue 20).

The Mach reference is XFOIL 6.99's ``NACA 2412`` (its own geometry and paneling), ``MACH``,
inviscid, as printed in its polar file (run once, values below); the vortex method on the same
nodes with its Karman-Tsien correction must give them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from morphq.aero.config import AeroConfig
from morphq.aero.model import make_model
from morphq.aero.polar import section_polar
from morphq.aero.vortex import karman_tsien, solve_vortex
from morphq.aero.xfoil_naca import xfoil_naca_nodes
from morphq.aero.xfoil_output import read_polar
from morphq.aero.xfoil_script import XfoilSettings, session_script
from morphq.cli import main

#: XFOIL 6.99, NACA 2412 (NACA + PANE), inviscid: mach -> alpha -> (CL, CM)
XFOIL_MACH = {
    0.3: {0.0: (0.2709, -0.0587), 4.0: (0.7858, -0.0644)},
    0.5: {0.0: (0.3066, -0.0654), 4.0: (0.8990, -0.0703)},
}


@pytest.mark.parametrize("mach", sorted(XFOIL_MACH))
def test_karman_tsien_vortex_matches_xfoil_mach(mach: float) -> None:
    ref = XFOIL_MACH[mach]
    s = solve_vortex(xfoil_naca_nodes("2412"), sorted(ref), mach=mach)
    for k, a in enumerate(sorted(ref)):
        assert s.cl_pressure[k] == pytest.approx(ref[a][0], abs=2e-4)
        assert s.cm[k] == pytest.approx(ref[a][1], abs=2e-4)
    assert np.array_equal(s.cl, s.cl_pressure)  # compressible: cl is the integrated Cp


def test_karman_tsien_is_the_identity_at_zero_mach_and_grows_suction() -> None:
    cp = np.linspace(-3, 1, 9)
    np.testing.assert_array_equal(karman_tsien(cp, 0.0), cp)
    assert np.all(karman_tsien(cp[cp < 0], 0.4) < cp[cp < 0])


def test_the_model_passes_mach_to_the_vortex_method() -> None:
    cfg = AeroConfig(model="vortex", panels=159, naca_style="xfoil", mach=0.5)
    c = make_model(cfg).coefficients([12.0, 2.0, 40.0, 4.0])
    assert float(c.cl[0]) == pytest.approx(0.8990, abs=2e-4)


def test_session_script_sets_mach_ncrit_and_transition() -> None:
    settings = XfoilSettings(reynolds=1e6, mach=0.3, ncrit=5.0, xtr_top=0.3, xtr_bottom=0.5)
    script, _ = session_script([np.array([2.0]), np.array([2.0])], settings, retry=False)
    lines = script.splitlines()
    first = lines.index("OPER")
    assert lines[first + 1 : first + 7] == [
        "MACH 0.3", "VISC 1e+06", "VPAR", "N 5", "XTR 0.3 0.5", "",
    ]  # fmt: skip
    assert lines.count("MACH 0.3") == 1 and lines.count("VPAR") == 1  # kept by later airfoils
    plain, _ = session_script([np.array([2.0])], XfoilSettings(), retry=False)
    assert "MACH" not in plain and "VPAR" not in plain


def test_read_polar_reads_cdp_and_transition(tmp_path: Path) -> None:
    path = tmp_path / "p.txt"
    path.write_text(
        "  xfoil polar\n"
        "   alpha    CL        CD       CDp       CM     Top_Xtr  Bot_Xtr  Top_Itr  Bot_Itr\n"
        "  ------ -------- --------- --------- -------- -------- -------- -------- --------\n"
        "   2.000   0.4561   0.00833   0.00041  -0.0498   0.3000   0.5000   0.0000   0.0000\n"
    )
    p = read_polar(path, np.array([2.0, 4.0]))
    assert p.cdp is not None and p.xtr_top is not None and p.xtr_bottom is not None
    assert (p.cdp[0], p.xtr_top[0], p.xtr_bottom[0]) == (0.00041, 0.3, 0.5)
    assert np.isnan(p.cdp[1])


def test_transition_settings_need_viscous_xfoil() -> None:
    with pytest.raises(
        ValueError, match=r"need aero.model = 'xfoil' or 'neuralfoil' with aero.reynolds > 0"
    ):
        AeroConfig(model="vortex", ncrit=5.0)
    with pytest.raises(
        ValueError, match=r"need aero.model = 'xfoil' or 'neuralfoil' with aero.reynolds > 0"
    ):
        AeroConfig(model="xfoil", xtr_top=0.2)
    with pytest.raises(ValueError, match=r"aero.xtr_bottom must be in \[0, 1\]"):
        AeroConfig(model="xfoil", reynolds=1e6, xtr_bottom=1.5)


def test_bad_xtr_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["aero", "--naca", "2412", "--model", "xfoil", "--re", "1e6", "--xtr", "a"]) == 2
    assert "--xtr takes TOP[,BOTTOM]" in capsys.readouterr().err


@pytest.mark.xfoil
def test_xfoil_model_with_mach_is_xfoil_mach() -> None:
    cfg = AeroConfig(model="xfoil", panels=159, naca_style="xfoil", mach=0.3)
    polar = section_polar([0.0, 4.0], cfg, section=(12.0, 2.0, 40.0))
    np.testing.assert_allclose(polar.cl, [0.2709, 0.7858], atol=1e-9)
    np.testing.assert_allclose(polar.cm, [-0.0587, -0.0644], atol=1e-9)


@pytest.mark.xfoil
def test_forced_transition_and_ncrit_reach_xfoil(capsys: pytest.CaptureFixture[str]) -> None:
    import json

    base = ["aero", "--naca", "2412", "--model", "xfoil", "--re", "1e6", "--alpha", "2", "--json"]
    assert main(base) == 0
    free = json.loads(capsys.readouterr().out)["results"][0]
    assert main([*base, "--xtr", "0.1,0.2", "--ncrit", "4"]) == 0
    forced = json.loads(capsys.readouterr().out)["results"][0]
    assert forced["top_xtr"] <= 0.1 + 1e-4 and forced["bot_xtr"] <= 0.2 + 1e-4
    assert free["top_xtr"] > 0.3 and forced["cd"] > free["cd"]  # more turbulent skin friction
    assert 0 < forced["cdp"] < forced["cd"]
    assert main([*base[:-1], "--csv", "--csv-names", "xfoil"]) == 0
    header = capsys.readouterr().out.splitlines()[0]
    assert header == "alpha,CL,CD,CDp,CM,Top_Xtr,Bot_Xtr,CL_circulation"
