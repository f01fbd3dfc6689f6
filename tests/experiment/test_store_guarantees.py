"""The run store's guarantees on every command (issue 17): one output writer, one checked
reader, input limits stated in the messages, numbers as a person types them.

Each test is one defect of the issue and fails on ff43a03. The goal set is the tiny one of
tests/experiment/test_goalset_store.py.
"""

from __future__ import annotations

import io
import json
import os
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

from doubles import TINY_GOALS as TINY
from morphq.cli import main


@pytest.fixture(scope="module")
def goal_set(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("gs")
    (root / "tiny.toml").write_text(TINY)
    out = root / "G"
    argv = ["learn", "--config", str(root / "tiny.toml"), "--goals", "0.35,0.4", "--out", str(out)]
    assert main([*argv, "-q"]) == 0
    (root / "ok.csv").write_text("segment,cl\ncruise,0.35\nclimb,0.4\n")
    return out


def err_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


def fly(goal_set: Path, *extra: str) -> list[str]:
    return ["fly", str(goal_set), "--schedule", str(goal_set.parent / "ok.csv"), "-q", *extra]


# --------------------------------------------------------------------------------------------
# the one output writer


@pytest.fixture
def device(tmp_path: Path) -> Path:
    """A private device node like /dev/full (the test never touches the system's devices)."""
    import stat

    node = tmp_path / "full"
    try:
        os.mknod(node, 0o666 | stat.S_IFCHR, os.makedev(1, 7))
    except PermissionError:
        pytest.skip("creating a device node needs root")
    return node


@pytest.mark.parametrize(
    "argv",
    [
        lambda g, d: fly(g, "--csv", d),
        lambda g, d: ["aero", "--naca", "2412", "--csv", d],
        lambda g, d: ["export", str(g), "--out", d],
        lambda g, d: ["report", str(g / "goal_000"), "--out", d],
        lambda g, d: ["nodes", "--n", "20", "--out", d],
    ],
    ids=["fly --csv", "aero --csv", "export --out", "report --out", "nodes --out"],
)
def test_a_device_is_never_written_or_replaced(
    goal_set: Path, device: Path, capsys: pytest.CaptureFixture[str], argv: object
) -> None:
    """``--csv /dev/full`` exited 0 printing "wrote /dev/full" (a file renamed over the
    device: as root, ``/dev/null`` would be replaced); now exit 2, one line, before any work,
    and the device is still a device."""
    capsys.readouterr()
    assert main(argv(goal_set, str(device))) == 2  # type: ignore[operator]
    err = err_line(capsys)
    assert str(device) in err and ("is a device" in err or "npz" in err)
    assert device.is_char_device()


@pytest.mark.parametrize(
    ("option", "name"),
    [("--csv", "p.csv"), ("--animate", "a.gif")],
)
def test_a_symlink_output_is_refused_not_replaced(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], option: str, name: str
) -> None:
    target = tmp_path / "keep.txt"
    target.write_text("keep me\n")
    link = tmp_path / name
    link.symlink_to(target)
    capsys.readouterr()
    assert main(fly(goal_set, option, str(link))) == 2
    assert "is a symbolic link" in err_line(capsys)
    assert link.is_symlink() and target.read_text() == "keep me\n"


def test_fly_frame_jpg_is_refused_before_the_flight(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--frame f.jpg`` flew, wrote the GIF, then failed with a traceback (RGBA as JPEG)."""
    gif, jpg = tmp_path / "a.gif", tmp_path / "f.jpg"
    capsys.readouterr()
    assert main(fly(goal_set, "--animate", str(gif), "--frame", str(jpg))) == 2
    err = err_line(capsys)
    assert "--frame" in err and ".png (PNG image)" in err
    assert not gif.exists() and not jpg.exists()
    assert not (goal_set.parent / "ok.path.csv").exists()  # nothing flown, nothing written


def test_fly_csv_onto_a_directory_says_so_before_the_flight(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--csv DIR`` failed after the flight, naming the writer's temporary file."""
    capsys.readouterr()
    assert main(fly(goal_set, "--csv", str(tmp_path))) == 2
    err = err_line(capsys)
    assert "is a directory" in err and ".tmp" not in err


def test_csv_text_cells_cannot_run_as_formulas(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sched = tmp_path / "s.csv"
    sched.write_text("segment,cl\n=cmd|' /C calc'!A0,0.35\n+SUM(1),0.4\n")
    out = tmp_path / "p.csv"
    assert main(["fly", str(goal_set), "--schedule", str(sched), "-q", "--csv", str(out)]) == 0
    cells = [line.split(",")[0] for line in out.read_text().splitlines()[1:]]
    assert cells and all(c.startswith("'") for c in cells), cells[:3]
    from morphq._output import safe_cell

    assert safe_cell("-0.5") == "-0.5" and safe_cell("@x") == "'@x" and safe_cell(3) == 3


# --------------------------------------------------------------------------------------------
# the checked reader


def _huge(path: Path, member: str) -> None:
    """Make ``member`` of the archive declare a (10^6, 10^6) float array (7.3 TiB)."""
    src = zipfile.ZipFile(io.BytesIO(path.read_bytes()))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == f"{member}.npy":
                head = io.BytesIO()
                np.lib.format.write_array_header_1_0(
                    head, {"descr": "<f8", "fortran_order": False, "shape": (10**6, 10**6)}
                )
                data = head.getvalue() + b"\0" * 64
            dst.writestr(info.filename, data)
    path.write_bytes(buf.getvalue())


@pytest.mark.parametrize("command", ["plot", "control", "export", "report"])
def test_a_huge_npy_header_is_refused_before_any_array_is_loaded(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str
) -> None:
    """plot, control, export and report ended in ``_ArrayMemoryError: 7.28 TiB``."""
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(goal_set, bad)
    _huge(bad / "goal_000" / "level_1.npz", "nodes")
    argv = {
        "plot": ["plot", str(bad / "goal_000"), "--out", str(tmp_path / "f")],
        "control": ["control", str(bad), "--goal", "cl=0.35", "--start", "t=12,m=1"],
        "export": ["export", str(bad), "--out", str(tmp_path / "c.json")],
        "report": ["report", str(bad / "goal_000"), "--out", str(tmp_path / "r.html")],
    }[command]
    capsys.readouterr()
    assert main(argv) == 2
    err = err_line(capsys)
    assert "level_1.npz" in err and "(1000000, 1000000)" in err


def test_a_huge_coefficients_header_is_refused(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(goal_set, bad)
    _huge(bad / "goal_000" / "coefficients.npz", "cl_1")
    capsys.readouterr()
    assert main(["control", str(bad), "--goal", "cl=0.35", "--start", "t=12,m=1"]) == 2
    assert "coefficients.npz" in err_line(capsys)


# --------------------------------------------------------------------------------------------
# limits and messages


def test_a_million_row_schedule_is_refused_at_once(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """10^6 rows ran for minutes at 1.4 GB; now one line stating the limit, at once."""
    sched = tmp_path / "big.csv"
    sched.write_text("segment,cl\n" + "".join(f"s{k},0.35\n" for k in range(10**6)))
    t0 = time.perf_counter()
    capsys.readouterr()
    assert main(["fly", str(goal_set), "--schedule", str(sched), "-q"]) == 2
    err = err_line(capsys)
    assert "at most" in err and time.perf_counter() - t0 < 10
    sched.write_text("segment,cl\n" + "".join(f"s{k},0.35\n" for k in range(10_001)))
    assert main(["fly", str(goal_set), "--schedule", str(sched), "-q"]) == 2
    assert "at most 10000 are flown" in err_line(capsys)


def test_a_ten_million_line_coordinate_file_is_refused_before_parsing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A 10^7-line file was read whole (82 s) before being refused for its point count."""
    big = tmp_path / "big.dat"
    with big.open("w") as fh:
        fh.write("foil\n")
        for _ in range(10):
            fh.write("1.0 0.0\n" * 10**6)
    t0 = time.perf_counter()
    capsys.readouterr()
    assert main(["aero", "--coords", str(big), "--alpha", "2"]) == 2
    err = err_line(capsys)
    assert "bytes; at most" in err and time.perf_counter() - t0 < 5


@pytest.mark.parametrize("kind", ["directory", "fifo", "loop"])
@pytest.mark.parametrize("option", ["--schedule", "--coords"])
def test_an_input_that_is_not_a_file_is_named_for_what_it_is(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str, option: str
) -> None:
    """A directory, FIFO or symlink loop was reported as "not found"."""
    path = tmp_path / ("x.csv" if option == "--schedule" else "x.dat")
    if kind == "directory":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    else:
        path.symlink_to(path)
    argv = (
        ["fly", str(goal_set), "--schedule", str(path), "-q"]
        if option == "--schedule"
        else ["aero", "--coords", str(path)]
    )
    capsys.readouterr()
    assert main(argv) == 2
    err = err_line(capsys)
    said = {"directory": "a directory", "fifo": "a FIFO", "loop": "a symbolic link loop"}[kind]
    assert said in err and "not found" not in err


def test_a_schedule_with_a_byte_order_mark_is_read(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sched = tmp_path / "bom.csv"
    sched.write_bytes(b"\xef\xbb\xbfsegment,cl\ncruise,0.35\n")
    assert main(["fly", str(goal_set), "--schedule", str(sched), "-q"]) == 0


@pytest.mark.parametrize("start", ["t=12,m=1,t=13", "t=12,m=1,thickness=13"])
def test_a_repeated_start_axis_is_refused(
    goal_set: Path, capsys: pytest.CaptureFixture[str], start: str
) -> None:
    capsys.readouterr()
    assert main(["control", str(goal_set), "--goal", "cl=0.35", "--start", start]) == 2
    assert "thickness twice" in err_line(capsys)


@pytest.mark.parametrize("text", ["1_0", "\u0660.\u0663", "\uff10.3"])
def test_numbers_are_ascii_digits_sign_point_exponent(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str
) -> None:
    """``--goals 1_0`` was 10 and Arabic-Indic digits parsed (Python's float accepts both)."""
    from morphq.experiment.goalset_targets import parse_goal_range

    with pytest.raises(ValueError, match="--goals"):
        parse_goal_range(text)
    from morphq._validate import parse_number

    with pytest.raises(ValueError, match="not a number"):
        parse_number(text)
    assert parse_number(" -1.5e-3 ") == -1.5e-3 and parse_goal_range("0.3,+.5") == (0.3, 0.5)


def test_an_edited_goal_set_summary_gives_one_line_not_python_text(
    goal_set: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """ "'NoneType' object is not iterable" and "Out of range float values are not JSON
    compliant" reached the user."""
    import shutil

    for edit in (
        lambda d: d.__setitem__("goals", None),
        lambda d: d.__setitem__("goals", {"x": 1}),
        lambda d: d.__setitem__("config", None),
    ):
        bad = tmp_path / f"bad{len(list(tmp_path.iterdir()))}"
        shutil.copytree(goal_set, bad)
        doc = json.loads((bad / "summary.json").read_text())
        edit(doc)
        (bad / "summary.json").write_text(json.dumps(doc))
        capsys.readouterr()
        assert main(["export", str(bad), "--out", str(tmp_path / "c.json")]) == 2
        err = err_line(capsys)
        assert "object" not in err and "JSON compliant" not in err
