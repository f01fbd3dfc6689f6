"""``morphq aero`` read as an XFOIL user reads XFOIL (issue 20): its settings said, its names used.

The reference numbers are XFOIL 6.99's own polar file (``PACC``) for E387 as AeroSandbox writes
it (tests/data/e387_aerosandbox.dat), ``LOAD``ed itself, ``OPER``, ``VPAR`` ``N 5`` and
``XTR 0.1 0.2``, ``VISC 5e5``, ``ITER 200``, ``ALFA 0``, ``ALFA 2``, ``ALFA 4`` (run by hand,
with the no-FPE preload of :mod:`morphq.aero.xfoil`).
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from morphq.cli import main

E387 = Path(__file__).resolve().parents[1] / "data" / "e387_aerosandbox.dat"

#: XFOIL 6.99's PACC rows (alpha, CL, CD, CDp, CM, Top_Xtr, Bot_Xtr): Re 5e5, Ncrit 5,
#: forced transition 0.1 (top), 0.2 (bottom)
XFOIL_FORCED = (
    (0.0, 0.3739, 0.01122, -0.00147, -0.0765, 0.1000, 0.2000),
    (2.0, 0.5939, 0.01182, -0.00076, -0.0763, 0.1000, 0.2000),
    (4.0, 0.8041, 0.01353, 0.00021, -0.0751, 0.0147, 0.2000),
)
FORCED = ["--coords", str(E387), "--no-repanel", "--alpha", "0:4:2", "--model", "xfoil"]
FORCED += ["--re", "5e5", "--ncrit", "5", "--xtr", "0.1,0.2"]


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    assert main(["aero", *args]) == 0
    return capsys.readouterr().out


@pytest.mark.xfoil
def test_xfoil_csv_is_xfoils_polar_file(capsys: pytest.CaptureFixture[str]) -> None:
    rows = list(csv.reader(io.StringIO(_run(capsys, *FORCED, "--csv", "--csv-names", "xfoil"))))
    assert rows[0][:7] == ["alpha", "CL", "CD", "CDp", "CM", "Top_Xtr", "Bot_Xtr"]
    got = np.array([[float(v) for v in r[:7]] for r in rows[1:]])
    np.testing.assert_allclose(got, np.array(XFOIL_FORCED), atol=1e-9)


@pytest.mark.xfoil
def test_csv_names_are_those_of_the_installed_xfoils_polar_file(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    from test_cli_aero_frame import xfoil_polar_lines

    lines = xfoil_polar_lines("NACA 0012\nOPER\nPACC\np.txt\n\nALFA 2\n", tmp_path)
    names = next(ln.split() for ln in lines if ln.split()[:1] == ["alpha"])
    header = _run(capsys, *FORCED, "--alpha", "2", "--csv", "--csv-names", "xfoil").splitlines()[0]
    assert header.split(",")[:7] == names[:7]  # alpha CL CD CDp CM Top_Xtr Bot_Xtr


@pytest.mark.xfoil
def test_the_title_and_json_state_xfoils_transition_settings(
    capsys: pytest.CaptureFixture[str],
) -> None:
    title = _run(capsys, *FORCED).splitlines()[0]
    assert "Re = 5e+05, Ncrit = 5, forced transition x/c 0.1 (top) 0.2 (bottom)" in title
    data = json.loads(_run(capsys, *FORCED, "--json"))
    assert (data["ncrit"], data["xtr_top"], data["xtr_bottom"]) == (5.0, 0.1, 0.2)
    free = json.loads(_run(capsys, *FORCED[:-4], "--alpha", "2", "--json"))
    assert (free["ncrit"], free["xtr_top"], free["xtr_bottom"]) == (9.0, 1.0, 1.0)


def test_inviscid_output_has_no_transition_settings(capsys: pytest.CaptureFixture[str]) -> None:
    data = json.loads(_run(capsys, "--naca", "2412", "--model", "vortex", "--json"))
    assert not {"ncrit", "xtr_top", "xtr_bottom", "compressibility"} & set(data)


def test_vortex_mach_says_karman_tsien(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["--naca", "2412", "--model", "vortex", "--mach", "0.3", "--alpha", "4"]
    assert "M = 0.3 (Karman-Tsien, as XFOIL's MACH)" in _run(capsys, *args).splitlines()[0]
    assert json.loads(_run(capsys, *args, "--json"))["compressibility"] == "karman-tsien"


def test_neuralfoil_mach_is_said_to_be_morphqs_prandtl_glauert(
    capsys: pytest.CaptureFixture[str],
) -> None:
    nf = pytest.importorskip("neuralfoil")
    asb = pytest.importorskip("aerosandbox")
    args = ["--coords", str(E387), "--no-repanel", "--alpha", "4", "--model", "neuralfoil"]
    args += ["--re", "5e5", "--mach", "0.4"]
    title = _run(capsys, *args).splitlines()[0]
    assert "M = 0.4 (Prandtl-Glauert on NeuralFoil's cl and cm by morphq" in title
    assert "NeuralFoil itself takes no Mach number" in title
    data = json.loads(_run(capsys, *args, "--json"))
    assert data["compressibility"] == "prandtl-glauert" and data["mach"] == 0.4
    # NeuralFoil has no Mach input: its incompressible answer, divided by sqrt(1 - M^2)
    ref = nf.get_aero_from_airfoil(
        asb.Airfoil(name="e387", coordinates=np.loadtxt(E387, skiprows=1)),
        alpha=4.0, Re=5e5, model_size="xlarge",
    )  # fmt: skip
    beta = np.sqrt(1 - 0.4**2)
    row = data["results"][0]
    assert row["cl"] == pytest.approx(float(np.ravel(ref["CL"])[0]) / beta, rel=1e-6)
    assert row["cm"] == pytest.approx(float(np.ravel(ref["CM"])[0]) / beta, rel=1e-5)
    assert row["cd"] == pytest.approx(float(np.ravel(ref["CD"])[0]), rel=1e-6)


def test_neuralfoil_takes_xfoils_transition_settings_and_says_so(
    capsys: pytest.CaptureFixture[str],
) -> None:
    nf = pytest.importorskip("neuralfoil")
    args = ["--naca", "2412", "--alpha", "0:4:2", "--model", "neuralfoil", "--re", "1e6"]
    args += ["--ncrit", "5", "--xtr", "0.1,0.2"]
    title = _run(capsys, *args).splitlines()[0]
    assert title == (
        "NACA 2412: neuralfoil, 160 panels, Re = 1e+06, Ncrit = 5, "
        "forced transition x/c 0.1 (top) 0.2 (bottom)"
    )
    rows = list(csv.reader(io.StringIO(_run(capsys, *args, "--csv", "--csv-names", "xfoil"))))
    head = "alpha,CL,CD,CM,Top_Xtr,Bot_Xtr,CL_circulation,confidence"
    assert rows[0] == head.split(",")  # XFOIL's names and order (no CDp), then morphq's
    from morphq.aero.naca import naca4_coordinates

    ref = nf.get_aero_from_coordinates(
        naca4_coordinates(12, 2, 40)[::-1],
        alpha=np.array([0.0, 2.0, 4.0]),
        Re=1e6,
        n_crit=5.0,
        xtr_upper=0.1,
        xtr_lower=0.2,
        model_size="xlarge",
    )
    got = np.array([[float(v) for v in r] for r in rows[1:]])
    want = [ref[k] for k in ("CL", "CD", "CM", "Top_Xtr", "Bot_Xtr")]
    np.testing.assert_allclose(got[:, 1:6], np.column_stack(want), rtol=0, atol=1e-9)
    free = _run(capsys, *args[:-4]).splitlines()[0]
    assert free == "NACA 2412: neuralfoil, 160 panels, Re = 1e+06"  # defaults are not said


@pytest.mark.parametrize(
    ("extra", "flags"),
    [
        (["--model", "vortex", "--ncrit", "5"], "--ncrit sets"),
        (["--model", "doublet", "--xtr", "0.1,0.2"], "--xtr sets"),
        (["--ncrit", "5", "--xtr", "0.3"], "--ncrit and --xtr set"),
        (["--model", "xfoil", "--ncrit", "5"], "--ncrit sets"),
    ],
)
def test_transition_settings_on_an_inviscid_model_name_the_flag(
    extra: list[str], flags: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["aero", "--naca", "2412", *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"morphq aero: error: {flags} the transition of a viscous")
    assert "use --model xfoil or neuralfoil with --re RE > 0" in err[0]
    assert "(got --model " in err[0] and "inviscid)" in err[0]


def test_ncrit_out_of_range_names_the_flag(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["aero", "--naca", "2412", "--model", "xfoil", "--re", "1e6", "--ncrit", "0"]
    assert main(argv) == 2
    assert capsys.readouterr().err.strip() == (
        "morphq aero: error: --ncrit must be in [0.01, 30], got 0"
    )
