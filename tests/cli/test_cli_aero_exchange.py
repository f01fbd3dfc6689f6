"""AeroSandbox in and out (issue 21's AeroSandbox bullet): ``--airfoil NAME`` from AeroSandbox's
bundled UIUC database, and Selig files that XFOIL, AeroSandbox and morphq load back
(``morphq export RUN --shapes DIR``, ``morphq control ... --write-dat FILE``)."""

from __future__ import annotations

import csv
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from morphq.aero.coords import parse_coordinates, read_coordinates
from morphq.aero.exchange import selig_text, uiuc_airfoil, write_selig
from morphq.aero.naca import naca4_coordinates
from morphq.aero.vortex import solve_vortex
from morphq.cli import main

E387 = Path(__file__).resolve().parents[1] / "data" / "e387_aerosandbox.dat"


def test_airfoil_by_uiuc_name_is_the_bundled_file(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("aerosandbox")
    a = uiuc_airfoil("E387")
    np.testing.assert_array_equal(a.nodes, read_coordinates(E387).nodes)
    assert main(["aero", "--airfoil", "e387", "--alpha", "4", "--no-repanel", "--json"]) == 0
    row = json.loads(capsys.readouterr().out)["results"][0]
    assert row["cl_pressure"] == pytest.approx(0.8822, abs=2e-4)  # XFOIL LOAD


def test_unknown_uiuc_name_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("aerosandbox")
    assert main(["aero", "--airfoil", "e38", "--alpha", "4"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no section 'e38'" in err[0] and "e387" in err[0]
    assert main(["aero", "--airfoil", "e387", "--coords", str(E387)]) == 2


def test_missing_aerosandbox_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda n, *a: None if n == "aerosandbox" else real(n, *a)
    )
    assert main(["aero", "--airfoil", "e387"]) == 2
    assert "aerosandbox is not installed" in capsys.readouterr().err


def test_selig_text_reads_back_exactly_enough(tmp_path: Path) -> None:
    nodes = naca4_coordinates(12, 2, 40, panels=80)
    path = write_selig(tmp_path / "a.dat", nodes, "NACA 2412")
    back = read_coordinates(path)
    assert back.name == "NACA 2412" and back.format == "selig" and not back.normalised
    np.testing.assert_allclose(back.nodes, nodes, atol=1e-10, rtol=0)
    first = [float(v) for v in selig_text(nodes).splitlines()[1].split()]
    assert first == pytest.approx(list(nodes[-1]), abs=1e-10) and first[1] > 0  # upper TE first


def test_aerosandbox_loads_the_written_file(tmp_path: Path) -> None:
    asb = pytest.importorskip("aerosandbox")
    nodes = naca4_coordinates(12, 2, 40, panels=80)
    path = write_selig(tmp_path / "a.dat", nodes, "NACA 2412")
    air = asb.Airfoil(name="x", coordinates=str(path))
    np.testing.assert_allclose(air.coordinates, nodes[::-1], atol=1e-10)


@pytest.mark.xfoil
def test_xfoil_loads_the_written_file(tmp_path: Path) -> None:
    from morphq.aero.xfoil import find_xfoil, nofpe_library

    nodes = naca4_coordinates(12, 2, 40, panels=120)
    write_selig(tmp_path / "a.dat", nodes, "NACA 2412 from morphq")
    env = {"LD_PRELOAD": str(nofpe_library()), "PATH": "/usr/bin:/bin"}
    script = "PLOP\nG F\n\nLOAD a.dat\nOPER\nPACC\np.txt\n\nALFA 4\n\nQUIT\n"
    subprocess.run(
        [find_xfoil()], input=script, text=True, cwd=tmp_path, env=env,
        capture_output=True, check=False, timeout=60,
    )  # fmt: skip
    cl = float((tmp_path / "p.txt").read_text().strip().splitlines()[-1].split()[1])
    assert cl == pytest.approx(float(solve_vortex(nodes, 4.0).cl_pressure[0]), abs=2e-4)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from plotting_runs import make_run

    return make_run(tmp_path_factory.mktemp("exch"), "exch")


def test_export_shapes_writes_the_goal_nodes(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "shapes"
    assert (
        main(["export", str(run_dir), "--shapes", str(out), "--out", str(tmp_path / "c.json")]) == 0
    )
    assert "shape(s) in" in capsys.readouterr().out
    with (out / "index.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert rows and all((out / r["file"]).is_file() for r in rows)
    r = rows[0]
    shape = read_coordinates(out / r["file"])
    assert f"t={float(r['thickness']):.3f}%" in shape.name
    # the file is the shape that was solved: the doublet cl of its nodes is the stored cl
    from morphq.aero.panels import solve_doublet

    cl = solve_doublet(shape.nodes, float(r["incidence"])).cl[0]
    assert cl == pytest.approx(float(r["cl"]), abs=1e-9)
    assert main(["export", str(run_dir), "--shapes", str(tmp_path / "c.json")]) == 2


def test_control_write_dat(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from morphq.experiment.control import MorphController

    ctl = MorphController.from_run(run_dir)
    start = ",".join(
        f"{n}={0.5 * (lo + hi):g}"
        for n, lo, hi in zip(ctl.state_names, ctl.lower, ctl.upper, strict=True)
    )
    goal = f"{ctl.names[0]}={ctl.goals[0].requirement[ctl.names[0]]:g}"
    dat = tmp_path / "final.dat"
    main(["control", str(run_dir), "--start", start, "--goal", goal, "--write-dat", str(dat)])
    assert "wrote" in capsys.readouterr().err
    text = dat.read_text()
    assert parse_coordinates(text, source="final.dat").name.startswith("morphq t=")


def test_an_aerosandbox_airfoil_object_is_taken(capsys: pytest.CaptureFixture[str]) -> None:
    asb = pytest.importorskip("aerosandbox")
    from morphq.aero.config import AeroConfig
    from morphq.aero.exchange import from_aerosandbox
    from morphq.aero.polar import section_polar

    air = from_aerosandbox(asb.Airfoil(name="e387", coordinates=np.loadtxt(E387, skiprows=1)))
    np.testing.assert_array_equal(air.nodes, read_coordinates(E387).nodes)
    assert air.chord_angle == pytest.approx(0.134, abs=1e-3)
    polar = section_polar([4.0], AeroConfig(model="vortex"), nodes=air.nodes)
    assert float(polar.cl[0]) > 0.5
    with pytest.raises(ValueError, match="has no coordinates"):
        from_aerosandbox(object())
