"""``morphq aero --coords``: the file's frame is the frame, as in XFOIL and NeuralFoil (issue 20).

E387 as AeroSandbox writes it has its chord line at 0.134 deg to the x axis. XFOIL's ``LOAD``
measures alpha from the x axis (CL 0.8822 at 4 deg, stored in tests/data/README.md); morphq
rotated the file onto its chord line before issue 20 and printed 0.8671.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from morphq.cli import main

E387 = Path(__file__).resolve().parents[1] / "data" / "e387_aerosandbox.dat"

#: XFOIL 6.99 LOAD of the file, inviscid (tests/data/README.md): alpha -> (CL, CM)
XFOIL_E387 = {4.0: (0.8822, -0.0882), 0.0: (0.4157, -0.0837)}


def xfoil_polar_lines(commands: str, work: Path) -> list[str]:
    """XFOIL run by hand in ``work`` (graphics off, the no-FPE preload): its ``p.txt`` lines."""
    import subprocess

    from morphq.aero.xfoil import find_xfoil, nofpe_library

    env = {"LD_PRELOAD": str(nofpe_library()), "PATH": "/usr/bin:/bin"}
    subprocess.run(
        [find_xfoil()], input=f"PLOP\nG F\n\n{commands}\nQUIT\n", text=True, cwd=work,
        env=env, capture_output=True, check=False, timeout=60,
    )  # fmt: skip
    return (work / "p.txt").read_text().strip().splitlines()


def _json(capsys: pytest.CaptureFixture[str], *args: str) -> dict[str, object]:
    assert main(["aero", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)  # type: ignore[no-any-return]


def _rows(data: dict[str, object]) -> list[dict[str, float]]:
    return data["results"]  # type: ignore[return-value]


def test_e387_vortex_matches_xfoil_load_in_the_file_frame(
    capsys: pytest.CaptureFixture[str],
) -> None:
    data = _json(capsys, "--coords", str(E387), "--alpha", "4", "--alpha", "0", "--no-repanel")
    for row in _rows(data):
        cl, cm = XFOIL_E387[row["alpha"]]
        # XFOIL's CL integrates Cp: cl_pressure is its counterpart (4 decimals printed)
        assert row["cl_pressure"] == pytest.approx(cl, abs=2e-4)
        assert row["cl"] == pytest.approx(cl, rel=2e-3)  # from the circulation
        assert row["cm"] == pytest.approx(cm, abs=2e-4)
    assert data["frame"] == "file"
    assert data["chord_angle"] == pytest.approx(0.1341, abs=1e-3)


def test_the_text_says_where_the_chord_line_is(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["aero", "--coords", str(E387), "--alpha", "4"]) == 0
    out = capsys.readouterr().out
    assert "chord line is at +0.134 deg (nose up)" in out and "--rotate-to-chord" in out


def test_rotate_to_chord_measures_alpha_from_the_chord_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    own = _json(capsys, "--coords", str(E387), "--alpha", "3.865869", "--no-repanel")
    rot = _json(capsys, "--coords", str(E387), "--alpha", "4", "--no-repanel", "--rotate-to-chord")
    assert rot["frame"] == "chord line"
    # the same flow: 4 deg from the chord line (nose up 0.134 deg from the x axis) is
    # 3.866 deg from the x axis
    # (and scaled from the file's chord, 0.99956, to 1)
    chord = 0.9995627390014096
    assert _rows(rot)[0]["cl"] == pytest.approx(_rows(own)[0]["cl"] / chord, rel=1e-6)
    assert _rows(rot)[0]["cl"] == pytest.approx(0.8671, abs=5e-4)  # what main printed


def test_a_unit_chord_file_on_its_x_axis_says_nothing_of_a_frame(
    capsys: pytest.CaptureFixture[str],
) -> None:
    clarky = E387.parent / "airfoils" / "clarky.dat"
    assert main(["aero", "--coords", str(clarky), "--alpha", "2"]) == 0
    assert "frame:" not in capsys.readouterr().out
    assert "chord_angle" not in _json(capsys, "--coords", str(clarky))


def test_neuralfoil_model_agrees_with_neuralfoil_called_directly(
    capsys: pytest.CaptureFixture[str],
) -> None:
    nf = pytest.importorskip("neuralfoil")
    asb = pytest.importorskip("aerosandbox")
    coords = np.loadtxt(E387, skiprows=1)
    ref = nf.get_aero_from_airfoil(
        asb.Airfoil(name="e387", coordinates=coords), alpha=4.0, Re=5e5, model_size="xlarge"
    )
    row = _rows(
        _json(
            capsys, "--coords", str(E387), "--alpha", "4", "--no-repanel",
            "--model", "neuralfoil", "--re", "5e5",
        )
    )[0]  # fmt: skip
    assert row["cl"] == pytest.approx(float(np.ravel(ref["CL"])[0]), rel=1e-6)
    assert row["cm"] == pytest.approx(float(np.ravel(ref["CM"])[0]), rel=1e-5, abs=1e-7)
    assert row["cd"] == pytest.approx(float(np.ravel(ref["CD"])[0]), rel=1e-6)


@pytest.mark.xfoil
def test_xfoil_model_is_xfoil_loading_the_file_itself(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    shutil.copy(E387, tmp_path / "e387.dat")
    last = xfoil_polar_lines("LOAD e387.dat\nOPER\nPACC\np.txt\n\nALFA 4\n", tmp_path)[-1].split()
    cl, cm = float(last[1]), float(last[4])
    assert (cl, cm) == XFOIL_E387[4.0]
    row = _rows(
        _json(capsys, "--coords", str(E387), "--alpha", "4", "--no-repanel", "--model", "xfoil")
    )[0]
    assert (row["cl"], row["cm"]) == pytest.approx((cl, cm), abs=1e-9)


def test_naca_style_xfoil_matches_xfoil_naca_pane(capsys: pytest.CaptureFixture[str]) -> None:
    # XFOIL 6.99 `NACA 2412` + `PANE`, ALFA 4: CL 0.7376, CM -0.0616
    # (tests/data/xfoil699_naca_pane_inviscid.csv); main's standard geometry gives 0.7439
    data = _json(capsys, "--naca", "2412", "--naca-style", "xfoil", "--model", "vortex",
                 "--alpha", "4")  # fmt: skip
    row = _rows(data)[0]
    assert row["cl"] == pytest.approx(0.7376, rel=1e-3)
    assert row["cm"] == pytest.approx(-0.0616, abs=1e-3)
    assert data["panels"] == 159 and "XFOIL's own NACA geometry" in str(data["geometry"])


def test_xfoil_model_says_which_geometry_it_was_given(
    capsys: pytest.CaptureFixture[str],
) -> None:
    pytest.importorskip("morphq.aero.xfoil")
    if shutil.which("xfoil") is None:
        pytest.skip("xfoil is not installed")
    assert main(["aero", "--naca", "2412", "--model", "xfoil", "--alpha", "4"]) == 0
    out = capsys.readouterr().out
    assert "xfoil was given: morphq's NACA nodes (NACA's definition" in out
    assert main(["aero", "--naca", "23012", "--naca-style", "xfoil", "--model", "xfoil"]) == 0
    assert "xfoil was given: XFOIL's own NACA geometry" in capsys.readouterr().out


def test_naca_style_xfoil_refuses_what_xfoil_does_not_build(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["aero", "--naca", "23112", "--naca-style", "xfoil"]) == 2
    assert "XFOIL's NACA command builds" in capsys.readouterr().err
    assert main(["aero", "--coords", str(E387), "--naca-style", "xfoil"]) == 2
    assert "--naca-style applies to NACA sections" in capsys.readouterr().err
