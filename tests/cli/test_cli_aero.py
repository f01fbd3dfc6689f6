"""``morphq aero`` through morphq.cli.main, and once as ``python -m morphq aero``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from morphq.aero.naca import naca4_coordinates
from morphq.aero.panels import solve_doublet
from morphq.aero.vortex import solve_vortex
from morphq.cli import main
from morphq.commands.aero_args import parse_alpha

DATA = Path(__file__).resolve().parents[1] / "data"


def _json(capsys: pytest.CaptureFixture[str], *args: str) -> dict[str, object]:
    assert main(["aero", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)  # type: ignore[no-any-return]


def test_table_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["aero", "--thickness", "12", "--camber", "2", "--camber-pos", "40"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "NACA 4-digit t=12% m=2% p=40%: doublet, 160 panels, inviscid"
    assert out[1].split() == ["alpha", "cl", "cl_pressure", "cm"]
    ref = solve_doublet(naca4_coordinates(12, 2, 40), 2.0)  # default alpha: 2 deg
    values = [float(v) for v in out[2].split()]
    assert values == pytest.approx([2.0, ref.cl[0], ref.cl_pressure[0], ref.cm[0]], abs=5e-5)


def test_json_keys_and_values(capsys: pytest.CaptureFixture[str]) -> None:
    data = _json(capsys, "--thickness", "12", "--camber", "2", "--alpha", "-4:8:4", "--alpha", "1")
    assert set(data) == {"model", "panels", "results"}
    assert data["model"] == "doublet" and data["panels"] == 160
    results = data["results"]
    assert isinstance(results, list)
    assert [r["alpha"] for r in results] == [-4.0, 0.0, 4.0, 8.0, 1.0]
    assert all(set(r) == {"alpha", "cl", "cl_pressure", "cm"} for r in results)
    ref = solve_doublet(naca4_coordinates(12, 2, 40), [-4.0, 0.0, 4.0, 8.0, 1.0])
    np.testing.assert_allclose([r["cl"] for r in results], ref.cl, rtol=1e-12)
    np.testing.assert_allclose([r["cm"] for r in results], ref.cm, rtol=1e-10)


def test_panels_closed_te_and_coords(capsys: pytest.CaptureFixture[str]) -> None:
    data = _json(capsys, "--thickness", "10", "--panels", "80", "--closed-te", "--alpha", "3")
    ref = solve_doublet(naca4_coordinates(10, 0, 40, panels=80, closed_trailing_edge=True), 3.0)
    assert data["panels"] == 80
    assert data["results"][0]["cl"] == pytest.approx(ref.cl[0], rel=1e-12)  # type: ignore[index]
    coords = str(DATA / "naca2412_60_lednicer.dat")
    data = _json(capsys, "--coords", coords, "--alpha", "3", "--model", "doublet", "--no-repanel")
    assert data["panels"] == 60 and data["repanelled"] is False
    ref = solve_doublet(naca4_coordinates(12, 2, 40, panels=60), 3.0)
    assert data["results"][0]["cl"] == pytest.approx(ref.cl[0], abs=5e-5)  # type: ignore[index]
    # --coords defaults to the vortex method (issue 9)
    data = _json(capsys, "--coords", coords, "--alpha", "3", "--no-repanel")
    vortex = solve_vortex(naca4_coordinates(12, 2, 40, panels=60), 3.0)
    assert data["model"] == "vortex"
    assert data["results"][0]["cl"] == pytest.approx(vortex.cl[0], abs=5e-5)  # type: ignore[index]


def test_plot_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "cp.png"
    assert (
        main(["aero", "--thickness", "12", "--alpha", "0", "--alpha", "4", "--plot", str(out)]) == 0
    )
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"wrote {out}" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--thickness", "45"], "--thickness must be in [0.01, 40], got 45"),
        (["--thickness", "12", "--camber", "10"], "--camber must be in [0, 9.5], got 10"),
        (
            ["--thickness", "12", "--camber", "2", "--camber-pos", "95"],
            "--camber-pos must be in [10, 90], got 95",
        ),
        (["--thickness", "nan"], "--thickness must be a finite number in [0.01, 40], got nan"),
        (["--thickness", "12", "--alpha", "45"], "--alpha must be in [-30, 30], got 45"),
        (
            ["--thickness", "12", "--alpha", "2:x"],
            "--alpha takes a number or START:STOP[:STEP], got '2:x'",
        ),
        (
            ["--thickness", "12", "--alpha", "8:-4:2"],
            "STEP must be nonzero and go from START towards STOP",
        ),
        (
            ["--thickness", "12", "--panels", "10"],
            "--panels must be an integer in [20, 2000], got 10",
        ),
        (["--thickness", "12", "--reynolds", "1e6"], "needs --model 'xfoil'"),
        (["--camber", "2"], "give --thickness or --naca DIGITS (a NACA section) or --coords FILE"),
        (["--coords", "nope.dat"], "coordinate file 'nope.dat' not found"),
        (["--coords", "x.dat", "--thickness", "12"], "--thickness cannot be used with --coords"),
    ],
)
def test_errors_are_one_line_exit_2(
    args: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["aero", *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith("morphq aero: error: ") and message in err


def test_bad_coordinate_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.dat"
    bad.write_text("name\n1.0 0.0\n0.5 oops\n")
    assert main(["aero", "--coords", str(bad)]) == 2
    assert "line 3: expected two numbers 'x y', got '0.5 oops'" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("spec", "expected"),
    [
        ("2", [2.0]),
        ("-4:8:4", [-4.0, 0.0, 4.0, 8.0]),
        ("0:1:0.25", [0.0, 0.25, 0.5, 0.75, 1.0]),
        ("3:0", [3.0, 2.0, 1.0, 0.0]),
        ("1:2", [1.0, 2.0]),
        ("0:1:0.3", [0.0, 0.3, 0.6, 0.9]),
    ],
)
def test_parse_alpha(spec: str, expected: list[float]) -> None:
    assert parse_alpha(spec) == pytest.approx(expected)


def test_parse_alpha_limits() -> None:
    with pytest.raises(ValueError, match="at most 1000"):
        parse_alpha("-30:30:0.01")
    with pytest.raises(ValueError, match="STEP must be nonzero"):
        parse_alpha("0:1:0")


@pytest.mark.xfoil
def test_xfoil_viscous_json_has_cd(capsys: pytest.CaptureFixture[str]) -> None:
    data = _json(
        capsys,
        "--thickness",
        "12",
        "--camber",
        "2",
        "--alpha",
        "2",
        "--model",
        "xfoil",
        "--reynolds",
        "1e6",
    )
    assert data["model"] == "xfoil"
    (row,) = data["results"]  # type: ignore[misc]
    assert set(row) == {"alpha", "cl", "cl_pressure", "cm", "cd", "cdp", "top_xtr", "bot_xtr"}
    assert 0.004 < row["cd"] < 0.01 and 0.4 < row["cl"] < 0.5
    assert 0 < row["cdp"] < row["cd"] and 0 < row["top_xtr"] <= 1 and 0 < row["bot_xtr"] <= 1


def test_python_dash_m_subprocess() -> None:
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "morphq",
            "aero",
            "--thickness",
            "12",
            "--alpha",
            "-4:4:4",
            "--json",
        ],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    cl = [r["cl"] for r in data["results"]]
    assert cl[1] == pytest.approx(0.0, abs=1e-12) and cl[0] == pytest.approx(-cl[2], rel=1e-10)
    bad = subprocess.run(
        [sys.executable, "-m", "morphq", "aero", "--thickness", "0"],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert bad.returncode == 2
    assert bad.stderr == "morphq aero: error: --thickness must be in [0.01, 40], got 0\n"


def test_naca_digits_are_the_section(capsys: pytest.CaptureFixture[str]) -> None:
    from morphq.commands.aero_args import parse_naca

    assert parse_naca("2412") == (12.0, 2.0, 40.0)
    assert parse_naca("NACA 4415") == (15.0, 4.0, 40.0)
    assert parse_naca("0012") == (12.0, 0.0, 40.0)
    assert parse_naca("6409") == (9.0, 6.0, 40.0)
    assert main(["aero", "--naca", "4315", "--alpha", "3", "--json"]) == 0
    by_digits = json.loads(capsys.readouterr().out)
    ref = solve_doublet(naca4_coordinates(15, 4, 30), 3.0)
    assert by_digits["results"][0]["cl"] == pytest.approx(ref.cl[0], rel=1e-12)
    for bad, match in [
        ("26012", "LPQTT: L = 1-9 (design cl 0.15 L), P = 1-5"),
        ("21112", "'21112' is not defined"),
        ("241", "digits of a NACA 4-digit (e.g. 2412) or 5-digit (e.g. 23012"),
        ("24x2", "digits of a NACA 4-digit (e.g. 2412) or 5-digit (e.g. 23012"),
        ("2012", "camber position digit"),
    ]:
        assert main(["aero", "--naca", bad]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and match in err
    assert main(["aero", "--naca", "2412", "--thickness", "12"]) == 2
    assert "--naca cannot be used with --thickness" in capsys.readouterr().err


def test_csv_polar_on_stdout_and_to_a_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["aero", "--naca", "2412", "--alpha", "-4:8:4", "--csv"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "alpha,cl,cl_pressure,cm" and len(lines) == 5
    ref = solve_doublet(naca4_coordinates(12, 2, 40), [-4.0, 0.0, 4.0, 8.0])
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    np.testing.assert_array_equal(rows[:, 0], [-4, 0, 4, 8])
    np.testing.assert_allclose(rows[:, 1], ref.cl, rtol=1e-12)
    np.testing.assert_allclose(rows[:, 3], ref.cm, rtol=1e-10)
    out = tmp_path / "polar.csv"
    png = tmp_path / "cl.png"
    argv = ["aero", "--naca", "2412", "--alpha", "-4:8:4", "--csv", str(out)]
    assert main([*argv, "--plot-polar", str(png)]) == 0
    captured = capsys.readouterr()
    assert captured.out.startswith("NACA 2412: doublet")  # the table still prints, named
    assert f"wrote {out}" in captured.err and f"wrote {png}" in captured.err
    assert out.read_text().splitlines() == lines
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["aero", "--naca", "2412", "--csv", str(tmp_path / "no" / "p.csv")]) == 2
    assert "--csv: the directory" in capsys.readouterr().err
    assert main(["aero", "--naca", "2412", "--csv", "--json"]) == 2
    assert "--csv and --json" in capsys.readouterr().err


def test_naca_five_digits(capsys: pytest.CaptureFixture[str]) -> None:
    from morphq.aero.naca5 import naca5_coordinates

    assert main(["aero", "--naca", "23012", "--alpha", "0", "--alpha", "4"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "NACA 23012: doublet, 160 panels, inviscid"
    ref = solve_doublet(naca5_coordinates("23012"), [0.0, 4.0])
    assert float(out[3].split()[1]) == pytest.approx(ref.cl[1], abs=5e-5)
    argv = ["--naca", "NACA 23112", "--model", "vortex", "--panels", "120", "--closed-te"]
    data = _json(capsys, *argv, "--alpha", "4")
    x = naca5_coordinates("23112", panels=120, closed_trailing_edge=True)
    assert data["panels"] == 120
    assert data["results"][0]["cl"] == pytest.approx(solve_vortex(x, 4.0).cl[0], rel=1e-12)  # type: ignore[index]


def test_bad_naca_five_digits_is_one_line_exit_2() -> None:
    bad = subprocess.run(
        [sys.executable, "-m", "morphq", "aero", "--naca", "26012"],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.count("\n") == 1
    assert bad.stderr.startswith("morphq aero: error: --naca: NACA 5-digit designation '26012'")
    assert "P = 1-5" in bad.stderr and "e.g. 23012, 23112" in bad.stderr


@pytest.mark.parametrize("option", ["--plot", "--plot-polar"])
@pytest.mark.parametrize(
    ("target", "says"),
    [
        ("/dev/full", "is a device"),
        ("{tmp}/x.bogus", "unknown format"),
        ("{tmp}", "is a directory"),
    ],
)
def test_a_bad_figure_target_names_its_own_option(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], option: str, target: str, says: str
) -> None:
    """Each figure option's errors name that option, in one line, exit 2."""
    if target == "/dev/full" and not Path("/dev/full").exists():
        pytest.skip("no /dev/full")
    path = target.format(tmp=tmp_path)
    assert main(["aero", "--naca", "2412", option, path]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and err.startswith(f"morphq aero: error: {option}: ")
    assert says in err


def test_angles_without_an_answer_exit_1_naming_them(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A model that gives no cl at some angles (viscous XFOIL that did not converge: NaN) ran
    but did not give what was asked: exit 1 and one line naming the angles, the polar still
    printed and written (it was exit 0 with a silent nan row)."""
    import dataclasses

    import morphq.aero.polar

    real = morphq.aero.polar.section_polar

    def unconverged(*args: object, **kwargs: object) -> object:
        polar = real(*args, **kwargs)  # type: ignore[arg-type]
        cl = polar.cl.copy()
        cl[polar.alpha == 4.0] = np.nan  # as XFOIL's session reports such a point
        return dataclasses.replace(polar, cl=cl)

    monkeypatch.setattr(morphq.aero.polar, "section_polar", unconverged)
    out = tmp_path / "polar.csv"
    assert main(["aero", "--naca", "2412", "--alpha", "0:8:4", "--csv", str(out)]) == 1
    captured = capsys.readouterr()
    said = [ln for ln in captured.err.splitlines() if not ln.startswith("wrote ")]
    assert len(said) == 1 and "no answer at 1 of 3 angle(s) (alpha 4;" in said[0], said
    assert "nan" in captured.out and len(out.read_text().splitlines()) == 4
    monkeypatch.setattr(morphq.aero.polar, "section_polar", real)
    assert main(["aero", "--naca", "2412", "--alpha", "0:8:4"]) == 0
    assert capsys.readouterr().err == ""


def test_an_output_that_is_the_coords_file_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--csv FILE`` (or a figure) naming the ``--coords`` file replaced the coordinates
    with the polar: refused in one line, the file kept."""
    src = Path(__file__).resolve().parents[1] / "data" / "airfoils" / "clarky.dat"
    coords = tmp_path / "clarky.dat"
    coords.write_bytes(src.read_bytes())
    same_png = tmp_path / "clarky.png"
    same_png.write_bytes(src.read_bytes())  # a coordinate file may have any name
    for argv in (
        ["--coords", str(coords), "--csv", str(coords)],
        ["--coords", str(coords), "--csv", str(tmp_path / "." / "clarky.dat")],
        ["--coords", str(same_png), "--plot", str(same_png)],
        ["--coords", str(same_png), "--plot-polar", str(same_png)],
    ):
        assert main(["aero", *argv]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "is the --coords file itself" in err, err
    assert coords.read_bytes() == src.read_bytes() == same_png.read_bytes()
