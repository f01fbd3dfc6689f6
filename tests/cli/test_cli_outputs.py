"""Every option that writes a file or a directory, tried as an adversary would: the core's
guarantees (:mod:`morphq._output`) hold on each surface.

An empty name, a FIFO, a path under a regular file, a name over 255 bytes, a directory of
``/proc`` (which ``root`` passes :func:`os.access` on, and which refuses only the creation of
a file), a directory where a file is wanted and a file where a directory is: one line on stderr naming the option and the
problem, exit 2, before any work, and nothing written (not into the working directory either:
``export --shapes ''`` wrote its shapes there, ``fly --csv ''`` fell back to the default).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path

import pytest

from doubles import full_disk_under
from morphq.cli import main


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from plotting_runs import make_run

    root = tmp_path_factory.mktemp("outputs")
    run = make_run(root, "out")
    (root / "flight.csv").write_text("segment,cl\ncruise,0.3\n")
    return run


def _fly(r: Path, *extra: str) -> list[str]:
    return ["fly", str(r), "--schedule", str(r.parent / "flight.csv"), "-q", *extra]


def _config(r: Path) -> str:
    return str(r.parent / "out.toml")


#: (option, kind, ext, argv of (run, path)): every writing option of the commands
SURFACES: list[tuple[str, str, str, Callable[[Path, str], list[str]]]] = [
    ("--csv", "file", ".csv", lambda r, p: ["aero", "--naca", "2412", "--alpha", "2", "--csv", p]),
    ("--plot", "file", ".png", lambda r, p: ["aero", "--naca", "2412", "--plot", p]),
    ("--plot-polar", "file", ".png", lambda r, p: ["aero", "--naca", "2412", "--plot-polar", p]),
    ("--out", "file", ".npz", lambda r, p: ["nodes", "--n", "20", "--out", p]),
    ("--plot", "file", ".png", lambda r, p: ["nodes", "--n", "20", "--plot", p]),
    ("--csv", "file", ".csv", lambda r, p: _fly(r, "--csv", p)),
    ("--animate", "file", ".gif", lambda r, p: _fly(r, "--animate", p)),
    ("--frame", "file", ".png", lambda r, p: _fly(r, "--animate", "a.gif", "--frame", p)),
    ("--out", "file", ".json", lambda r, p: ["export", str(r), "--out", p]),
    ("--out", "dir", "", lambda r, p: ["export", str(r), "--format", "csv", "--out", p]),
    ("--shapes", "dir", "", lambda r, p: ["export", str(r), "--out", "c.json", "--shapes", p]),
    (
        "--write-dat",
        "file",
        ".dat",
        lambda r, p: [
            "control",
            str(r),
            "--start",
            "t=12,m=2",
            "--goal",
            "cl=0.3",
            "--write-dat",
            p,
        ],
    ),
    ("--out", "dir", "", lambda r, p: ["plot", str(r), "-q", "--out", p]),
    ("--out", "file", ".html", lambda r, p: ["report", str(r), "-q", "--out", p]),
    ("--out", "dir", "", lambda r, p: ["learn", "--config", _config(r), "-q", "--out", p]),
    ("--out", "dir", "", lambda r, p: ["learn", "--goals", "0.3,0.4", "-q", "--out", p]),
    ("--out", "dir", "", lambda r, p: ["study", "--seeds", "0", "-q", "--out", p]),
    ("--out", "dir", "", lambda r, p: ["tune", "--trials", "1", "-q", "--out", p]),
    (
        "--storage",
        "file",
        ".db",
        lambda r, p: ["tune", "--trials", "1", "--storage", f"sqlite:///{p}"],
    ),
]
IDS = [
    "aero --csv", "aero --plot", "aero --plot-polar", "nodes --out", "nodes --plot", "fly --csv",
    "fly --animate", "fly --frame", "export --out (json)", "export --out (csv)", "export --shapes",
    "control --write-dat", "plot --out", "report --out", "learn --out", "learn --goals --out", "study --out", "tune --out",
    "tune --storage",
]  # fmt: skip


def _inputs(tmp: Path, kind: str, ext: str) -> dict[str, tuple[str, str]]:
    """name -> (path, what the one line must say)."""
    os.mkfifo(tmp / "fifo")
    (tmp / "afile").write_text("GOOD\n")
    (tmp / f"adir{ext}").mkdir()
    cases = {
        "empty": ("", "the path is empty"),
        "FIFO": (str(tmp / "fifo"), "is a FIFO" if kind == "file" else "is not a directory"),
        "under a file": (
            str(tmp / "afile" / f"x{ext}"),
            "is a file" if kind == "dir" else "is a regular file",
        ),
        "existing": (
            (str(tmp / f"adir{ext}"), "is a directory; give a file name")
            if kind == "file"
            else (str(tmp / "afile"), "exists and is not a directory")
        ),
    }
    cases["long name"] = (str(tmp / ("x" * 300 + ext)), "a file name is at most 255 bytes")
    if sys.platform.startswith("linux") and os.path.isdir("/proc/self"):
        cases["/proc"] = (f"/proc/morphq-test{ext}", "takes no new files")
    return cases


@pytest.mark.parametrize(
    "case", ["empty", "FIFO", "under a file", "existing", "long name", "/proc"]
)
@pytest.mark.parametrize(("option", "kind", "ext", "argv"), SURFACES, ids=IDS)
def test_a_bad_output_is_one_line_before_the_work_with_nothing_written(
    run_dir: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    option: str,
    kind: str,
    ext: str,
    argv: Callable[[Path, str], list[str]],
    case: str,
) -> None:
    if argv(run_dir, "P")[0] == "tune":
        pytest.importorskip("optuna")
    cases = _inputs(tmp_path, kind, ext)
    if case not in cases:
        pytest.skip("no /proc here")
    if case == "empty" and option == "--storage":
        pytest.skip("sqlite:/// is an in-memory database")
    path, message = cases[case]
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)  # "" must not fall back to the working directory, nor a default
    before = sorted(p.name for p in tmp_path.iterdir())
    capsys.readouterr()
    args = argv(run_dir, path)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"morphq {args[0]}: error: {option}"), err
    assert message in err, err
    assert list(work.iterdir()) == []
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert (tmp_path / "fifo").is_fifo() and (tmp_path / "afile").read_text() == "GOOD\n"
    assert not os.path.lexists(f"/proc/morphq-test{ext}")


def test_a_failed_write_names_its_target_and_keeps_the_old_file(tmp_path: Path) -> None:
    """A write that fails (here: a full disk, raised mid-write) leaves the old file and no
    temporary file, and the one line names the target: it named the temporary file."""
    import errno

    from morphq._output import atomic_write

    good = tmp_path / "good.csv"
    good.write_text("GOOD\n")
    with pytest.raises(OSError) as err, atomic_write(good) as handle:
        handle.write(b"half")
        raise OSError(errno.ENOSPC, "No space left on device", str(tmp_path / ".good.csv.x.tmp"))
    assert err.value.errno == errno.ENOSPC
    assert str(good) in str(err.value) and ".tmp" not in str(err.value)
    assert good.read_text() == "GOOD\n" and os.listdir(tmp_path) == ["good.csv"]


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("", "--resume: the path is empty"),
        ("fifo", "is a FIFO (named pipe), not a directory"),
        ("afile", "is a regular file, not a directory"),
    ],
)
def test_resume_names_what_the_path_is(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    name: str,
    message: str,
) -> None:
    """``--resume`` (a run written in place) said "not found" of a FIFO or a file, and read
    ``''`` as the working directory."""
    _inputs(tmp_path, "dir", "")
    monkeypatch.chdir(tmp_path)
    assert main(["learn", "--resume", name, "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


#: (option, argv of (run, tmp dir), the file the line names): writes that fail at the end
FULL_DISK: list[tuple[str, Callable[[Path, Path], list[str]], str]] = [
    ("--plot", lambda r, t: ["aero", "--naca", "2412", "--plot", str(t / "x.png")], "x.png"),
    (
        "--plot-polar",
        lambda r, t: ["aero", "--naca", "2412", "--plot-polar", str(t / "x.png")],
        "x.png",
    ),
    (
        "--csv",
        lambda r, t: ["aero", "--naca", "2412", "--alpha", "2", "--csv", str(t / "x.csv")],
        "x.csv",
    ),
    ("--out", lambda r, t: ["export", str(r)], "run/export/controller.json"),
    ("--out", lambda r, t: ["export", str(r), "--out", str(t / "new" / "c.json")], "new/c.json"),
    ("--out", lambda r, t: ["export", str(r), "--format", "csv", "--out", str(t / "csv")], "csv/"),
    (  # the controller is written before the shapes are moved in, so it fails first (the
        # shapes failing alone: tests/cli/test_export_all_or_none.py)
        "--out",
        lambda r, t: ["export", str(r), "--out", str(t / "c.json"), "--shapes", str(t / "sh")],
        "c.json",
    ),
    ("--out", lambda r, t: ["nodes", "--n", "20", "--out", str(t / "n.npz")], "n.npz"),
    ("--plot", lambda r, t: ["nodes", "--n", "20", "--plot", str(t / "n.png")], "n.png"),
    ("--out", lambda r, t: ["report", str(r), "-q", "--out", str(t / "r.html")], "r.html"),
    (
        "--csv",
        lambda r, t: [
            "fly",
            str(r),
            "--schedule",
            str(t / "flight.csv"),
            "-q",
            "--csv",
            str(t / "f.csv"),
        ],
        "f.csv",
    ),
]
FULL_IDS = [
    "aero --plot", "aero --plot-polar", "aero --csv", "export (json, default path)",
    "export --out (json, new directory)", "export --out (csv)", "export --shapes",
    "nodes --out", "nodes --plot", "report --out", "fly --csv",
]  # fmt: skip


@pytest.mark.parametrize(("option", "argv", "named"), FULL_DISK, ids=FULL_IDS)
def test_a_full_disk_at_the_end_is_one_line_naming_the_option_with_nothing_left(
    run_dir: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    option: str,
    argv: Callable[[Path, Path], list[str]],
    named: str,
) -> None:
    """The disk fills during the write, after the work: one line naming the option and the
    file once, exit 2, and nothing left, not even a directory the command made (``export``
    left an empty ``RUN/export/``; ``aero --plot`` named only the path; a set of files named
    every staged file, ``cannot write 'a': cannot write 'b': ...``)."""
    import shutil

    run = tmp_path / "run"
    shutil.copytree(run_dir, run)
    shutil.copy(run_dir.parent / "flight.csv", tmp_path / "flight.csv")  # fly's schedule
    before = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*"))
    full_disk_under(monkeypatch, tmp_path)
    capsys.readouterr()
    args = argv(run, tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert sorted(str(p.relative_to(tmp_path)) for p in tmp_path.rglob("*")) == before
    assert err.count("\n") == 1 and err.count("cannot write") == 1, err
    assert err.startswith(f"morphq {args[0]}: error: {option}: cannot write '{tmp_path}/{named}")
    assert err.endswith(": No space left on device\n"), err


#: (option, the run's file it names, argv of (run, path)): file outputs pointed at a run's files
RUN_FILE_CASES: list[tuple[str, str, Callable[[Path, str], list[str]]]] = [
    ("--csv", "history.csv", lambda r, p: _fly(r, "--csv", p)),
    ("--out", "summary.json", lambda r, p: ["export", str(r), "--out", p]),
    ("--csv", "config.toml", lambda r, p: ["aero", "--naca", "2412", "--csv", p]),
    ("--out", "level_1.npz", lambda r, p: ["nodes", "--n", "20", "--out", p]),
]


@pytest.mark.parametrize(("option", "name", "argv"), RUN_FILE_CASES)
def test_no_output_is_written_over_a_file_of_a_run(
    run_dir: Path,
    capsys: pytest.CaptureFixture[str],
    option: str,
    name: str,
    argv: Callable[[Path, str], list[str]],
) -> None:
    """``fly RUN --csv RUN/history.csv`` replaced the run's history (and broke the run);
    ``export G --out G/summary.json`` a goal set's summary."""
    target = run_dir / name
    before = target.read_bytes()
    capsys.readouterr()
    assert main(argv(run_dir, str(target))) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and option in err and "files of the morphq run" in err, err
    assert target.read_bytes() == before


def test_every_file_name_of_the_run_store_is_protected() -> None:
    """:data:`morphq._output.RUN_FILE` names every file the run store, goal sets and studies
    write into their directories (the names defined where they are written)."""
    from morphq._output import RUN_FILE
    from morphq.experiment.goalset_summary import RECORD_NAME
    from morphq.experiment.goalset_targets import COEFFICIENTS_NAME
    from morphq.experiment.store.checkpoint import CHECKPOINT_NAME, LEGACY_CHECKPOINT_NAME
    from morphq.experiment.store.layout import CONFIG_NAME, HISTORY_NAME, SUMMARY_NAME, level_name
    from morphq.experiment.store.lock import LOCK_NAME
    from morphq.plotting.source import STUDY_NAME

    names = [SUMMARY_NAME, HISTORY_NAME, CONFIG_NAME, level_name(1), level_name(12)]
    names += [CHECKPOINT_NAME, LEGACY_CHECKPOINT_NAME, RECORD_NAME, COEFFICIENTS_NAME]
    names += [LOCK_NAME, STUDY_NAME]
    assert [n for n in names if not RUN_FILE.match(n)] == []
    assert not RUN_FILE.match("path.csv") and not RUN_FILE.match("level_1.npz.bak")


def test_a_file_of_that_name_outside_a_run_is_written(tmp_path: Path) -> None:
    out = tmp_path / "history.csv"  # no run here: an ordinary name
    assert main(["aero", "--naca", "2412", "--alpha", "2", "--csv", str(out)]) == 0
    assert out.read_text().startswith("alpha")
