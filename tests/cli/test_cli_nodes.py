"""Tests of the ``morphq nodes`` command (through morphq.cli.main, in-process)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from morphq.cli import main
from morphq.grid.coverage import coverage
from morphq.grid.neighbors import directional_neighbors
from morphq.grid.points import sample_nodes


def test_default_is_level_one_of_the_paper(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["nodes"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("halton: 181 nodes in [10, 18] x [0, 5] (thickness, camber)")
    assert "discrepancy" in out and "boundary nodes per direction" in out


def test_json_report_matches_the_library(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["nodes", "--method", "sobol", "--n", "64", "--seed", "3"]
    argv += ["--lower", "0", "0", "0", "--upper", "1", "2", "3", "--json"]
    assert main(argv) == 0
    report = json.loads(capsys.readouterr().out)
    pts = sample_nodes("sobol", 64, [0, 0, 0], [1, 2, 3], seed=3)
    want = coverage(pts, [0, 0, 0], [1, 2, 3]).as_dict()
    assert report["coverage"] == pytest.approx(want)
    assert report["n"] == 64 and report["ndim"] == 3 and report["seed"] == 3
    table = directional_neighbors(pts, [0, 0, 0], [1, 2, 3])
    assert list(report["boundary_nodes"].values()) == (table < 0).sum(axis=0).tolist()
    assert list(report["boundary_nodes"]) == ["-x0", "+x0", "-x1", "+x1", "-x2", "+x2"]


def test_out_file_round_trip(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sub" / "level.npz"
    assert main(["nodes", "--n", "40", "--skip", "7", "--out", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    with np.load(out) as data:
        want = sample_nodes("halton", 40, [10, 0], [18, 5], skip=7)
        np.testing.assert_array_equal(data["points"], want)
        np.testing.assert_array_equal(
            data["neighbors"], directional_neighbors(want, [10, 0], [18, 5])
        )
        assert data["lower"].tolist() == [10, 0] and data["upper"].tolist() == [18, 5]
        prov = json.loads(str(data["provenance"]))
    assert prov["method"] == "halton" and prov["skip"] == 7 and prov["seed"] is None


def test_config_overrides_give_the_defaults(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["nodes", "--set", "grid.nodes=[50, 60, 70]", "--set", "grid.method=sobol"]
    assert main([*argv, "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert (report["method"], report["n"], report["seed"]) == ("sobol", 50, 0)
    assert report["axes"] == ["thickness", "camber"] and report["upper"] == [18.0, 5.0]


def test_lattice_reports_the_count_made(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["nodes", "--method", "lattice", "--n", "181"]) == 0
    assert "169 nodes (the lattice closest to 181)" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--n", "1"], r"--n must be an integer in \[2, 1000000\], got 1"),
        (["--lower", "0", "1", "--upper", "1", "1"], r"--lower\[1\] = 1 >= --upper\[1\] = 1"),
        (["--lower", "0"], "--lower and --upper must be given together"),
        (["--lower", "0", "0", "--upper", "1"], "same length"),
        (
            ["--out", "x.txt"],
            r"--out: 'x.txt' has unknown format '.txt'; the formats written are .npz",
        ),
        (["--method", "lattice", "--skip", "2"], "skip must be 0 for the lattice"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["nodes", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("morphq nodes: error: ")
    assert re.search(message, err)


def test_the_neighbour_table_time_is_the_tables_own(tmp_path: Path) -> None:
    """Compiling (an empty numba cache) or loading the kernel is not booked as the table's
    time (issue 21: "neighbour table built in 9714 ms" for 181 nodes)."""
    import os
    import subprocess
    import sys

    src = Path(__file__).resolve().parents[2] / "src"
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    argv = ["nodes", "--method", "halton", "--n", "181", "--lower", "10", "0", "--upper", "18",
            "5", "--json"]  # fmt: skip
    for _ in range(2):  # cold, then warm
        out = subprocess.run(
            [sys.executable, "-m", "morphq", *argv], env=env, capture_output=True, text=True,
            check=True,
        ).stdout  # fmt: skip
        assert json.loads(out)["neighbor_build_s"] < 0.5  # the table itself: about 1 ms
