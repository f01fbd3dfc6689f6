"""``morphq aero`` with the vortex method: model selection and the doublet method's warning."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from morphq.aero.coords import read_coordinates
from morphq.aero.vortex import solve_vortex
from morphq.cli import main

FILES = Path(__file__).resolve().parents[1] / "data" / "airfoils"


def _run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[dict[str, object], str]:
    assert main(["aero", *args, "--json"]) == 0
    out = capsys.readouterr()
    return json.loads(out.out), out.err


def test_coords_default_to_vortex_and_match_the_library(
    capsys: pytest.CaptureFixture[str],
) -> None:
    data, err = _run(capsys, "--coords", str(FILES / "rae2822.dat"), "--alpha", "2")
    assert data["model"] == "vortex" and err == ""
    ref = solve_vortex(read_coordinates(FILES / "rae2822.dat").repanel(160).nodes, 2.0)
    assert data["results"][0]["cl"] == pytest.approx(ref.cl[0], rel=1e-12)  # type: ignore[index]
    assert data["results"][0]["cm"] == pytest.approx(ref.cm[0], rel=1e-10)  # type: ignore[index]


def test_naca_sections_keep_the_doublet_default_and_take_vortex(
    capsys: pytest.CaptureFixture[str],
) -> None:
    data, _ = _run(capsys, "--thickness", "12", "--camber", "2", "--alpha", "2")
    assert data["model"] == "doublet"
    data, _ = _run(
        capsys, "--thickness", "12", "--camber", "2", "--alpha", "2", "--model", "vortex"
    )
    assert data["model"] == "vortex"
    assert data["results"][0]["cl"] == pytest.approx(0.5028, abs=1e-4)  # type: ignore[index]


@pytest.mark.parametrize("name", ["clarky", "s1223", "rae2822"])
def test_doublet_warns_in_one_line_outside_its_validated_range(
    capsys: pytest.CaptureFixture[str], name: str
) -> None:
    data, err = _run(capsys, "--coords", str(FILES / f"{name}.dat"), "--model", "doublet")
    assert data["model"] == "doublet"  # the answer is still given
    lines = err.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("morphq aero: warning: the doublet method is outside")
    assert "--model vortex" in lines[0]


def test_doublet_is_quiet_where_validated(capsys: pytest.CaptureFixture[str]) -> None:
    # on the file's own 161 cosine-spaced nodes; repanelled to 160 nodes (curvature- and
    # trailing-edge refined) the closed-edge doublet answer drifts 1 % from the vortex one and
    # the warning fires, as it should
    _, err = _run(
        capsys, "--coords", str(FILES / "naca4412.dat"), "--model", "doublet", "--no-repanel"
    )
    assert err == ""


def test_python_api_warns_too() -> None:
    from morphq.aero import AeroAccuracyWarning, section_polar
    from morphq.aero.config import AeroConfig

    nodes = read_coordinates(FILES / "s1223.dat").nodes
    with pytest.warns(AeroAccuracyWarning, match="trailing-edge angle 9.1 deg"):
        section_polar([4.0], AeroConfig(), nodes=nodes)
