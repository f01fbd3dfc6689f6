"""``python -m morphq.aero.validate --csv/--reference``: a path that cannot be written is refused
with one line and exit 2 before XFOIL runs, and an interrupted write leaves the old file as it
was (no half-written CSV, no temporary file)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import morphq.aero.validate as validate
import morphq.aero.xfoil as xfoil
from morphq.aero.validate import Comparison, main

PARAMS = np.array([[12.0, 2.0, 40.0, 0.0], [12.0, 2.0, 40.0, 4.0]])


def _fake_comparison(**_: Any) -> Comparison:
    return Comparison(
        params=PARAMS,
        cl_doublet=np.array([0.25, 0.75]),
        cl_xfoil=np.array([0.25, 0.75]),
        panels=160,
        closed_trailing_edge=False,
    )


def _no_work(*_: Any, **__: Any) -> Any:
    raise AssertionError("the work ran although the output path was refused")


@pytest.mark.parametrize("option", ["--csv", "--reference"])
@pytest.mark.parametrize(
    ("target", "named"),
    [
        ("missing-dir/out.csv", "'missing-dir' does not exist"),
        (".", "'.' is a directory"),
        ("/dev/null", "'/dev/null' is a device"),
    ],
)
def test_a_bad_output_path_is_refused_in_one_line_before_any_work(
    option: str,
    target: str,
    named: str,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(validate, "compare_with_xfoil", _no_work)
    monkeypatch.setattr(xfoil, "xfoil_coefficients", _no_work)
    assert main([option, target]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert option in lines[0] and named in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing written


def test_csv_and_reference_hold_the_numbers(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(validate, "compare_with_xfoil", _fake_comparison)
    assert main(["--csv", str(tmp_path / "points.csv")]) == 0
    lines = (tmp_path / "points.csv").read_text().splitlines()
    assert lines == [
        "thickness,camber,camber_pos,incidence,cl_doublet,cl_xfoil",
        "12,2,40,0,0.25,0.25",
        "12,2,40,4,0.75,0.75",
    ]

    def coefficients(rows: Any, cfg: Any) -> Any:
        return np.column_stack([rows[:, 3] / 10, np.zeros(len(rows)), -rows[:, 0] / 100])

    monkeypatch.setattr(xfoil, "xfoil_coefficients", coefficients)
    assert main(["--reference", str(tmp_path / "ref.csv")]) == 0
    ref = (tmp_path / "ref.csv").read_text().splitlines()
    assert ref[0] == "thickness,camber,camber_pos,incidence,cl,cm"
    assert ref[1] == "10,0,40,-4,-0.4,-0.1"  # the grid's first state: t 10, m 0, alpha -4
    assert len(ref) == 1 + 910


@pytest.mark.parametrize("option", ["--csv", "--reference"])
def test_an_interrupted_write_leaves_the_old_file_and_no_temporary(
    option: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(validate, "compare_with_xfoil", _fake_comparison)
    monkeypatch.setattr(xfoil, "xfoil_coefficients", lambda rows, cfg: np.zeros((len(rows), 3)))
    target = tmp_path / "out.csv"
    target.write_text("the previous file\n")

    def torn(handle: Any, *_: Any, **__: Any) -> None:
        handle.write(b"thickness,camber\n12,")
        raise KeyboardInterrupt

    monkeypatch.setattr(np, "savetxt", torn)
    with pytest.raises(KeyboardInterrupt):
        main([option, str(target)])
    assert target.read_text() == "the previous file\n"
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]
