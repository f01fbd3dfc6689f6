"""``morphq export RUN --shapes DIR`` writes the controller (JSON or CSV) and the shapes all or
none: the shapes were moved into place first, so that a controller that failed to write (a full
disk) left them behind, with exit status 2.

The full disk is :func:`doubles.full_disk_under`: every move into place under a path fails with
ENOSPC (the last step of :mod:`morphq._output`'s writes).
"""

from __future__ import annotations

import errno
import os
import shutil
from pathlib import Path
from typing import Any

import pytest

from doubles import full_disk_under
from morphq._output import write_files
from morphq.cli import main


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from plotting_runs import make_run

    return make_run(tmp_path_factory.mktemp("export"), "out")


def _tree(root: Path) -> dict[str, bytes]:
    """Every path under ``root`` -> its bytes (b"" for a directory)."""
    return {
        str(p.relative_to(root)): b"" if p.is_dir() else p.read_bytes()
        for p in sorted(root.rglob("*"))
    }


def _export(run: Path, t: Path, fmt: str) -> list[str]:
    out = t / "c.json" if fmt == "json" else t / "csv"
    return ["export", str(run), "--format", fmt, "--out", str(out), "--shapes", str(t / "sh")]


@pytest.mark.parametrize(
    ("fmt", "full", "named"),
    [
        ("json", "c.json", "--out: cannot write '{t}/c.json'"),
        ("csv", "csv", "--out: cannot write '{t}/csv/"),
        ("json", "sh", "--shapes: cannot write '{t}/sh/"),  # the shapes, after the controller
        ("csv", "sh", "--shapes: cannot write '{t}/sh/"),
    ],
    ids=["json fails", "csv fails", "shapes fail after the json", "shapes fail after the csv"],
)
@pytest.mark.parametrize("shapes_before", [False, True], ids=["new shapes dir", "old shapes dir"])
def test_a_failed_write_leaves_nothing_new(
    run_dir: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    fmt: str,
    full: str,
    named: str,
    shapes_before: bool,
) -> None:
    """Whichever half fails, neither is left: no shape, no controller, no directory the
    command made, and an older shapes directory with its old files only, as they were."""
    run = tmp_path / "run"
    shutil.copytree(run_dir, run)
    if shapes_before:
        (tmp_path / "sh").mkdir()
        (tmp_path / "sh" / "index.csv").write_text("OLD INDEX\n")
        (tmp_path / "sh" / "goal_000_node_99999.dat").write_text("OLD SHAPE\n")
    before = _tree(tmp_path)
    with monkeypatch.context() as mp:
        full_disk_under(mp, tmp_path / full)
        capsys.readouterr()
        assert main(_export(run, tmp_path, fmt)) == 2
    err = capsys.readouterr().err
    assert _tree(tmp_path) == before
    assert err.count("\n") == 1 and err.endswith(": No space left on device\n"), err
    assert err.startswith(f"morphq export: error: {named.format(t=tmp_path)}"), err
    # the same command with room on the disk writes both
    assert main(_export(run, tmp_path, fmt)) == 0
    shapes = sorted(p.name for p in (tmp_path / "sh").glob("goal_*_node_*.dat"))
    assert len(shapes) >= 1 + shapes_before and "index.csv" in os.listdir(tmp_path / "sh")
    assert (tmp_path / ("c.json" if fmt == "json" else "csv/goals.csv")).is_file()


def test_write_files_removes_the_files_it_moved_in_when_a_later_move_fails(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The first file moved into place stayed (with the directory made for it) when the move
    of the second failed: "all of them or none" held for the writes, not for the moves."""
    real = os.replace
    moves: list[str] = []

    def second_fails(src: Any, dst: Any, *args: Any, **kwargs: Any) -> None:
        moves.append(str(dst))
        if len(moves) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(src, dst, *args, **kwargs)

    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "b.txt").write_text("OLD\n")
    monkeypatch.setattr(os, "replace", second_fails)
    for out in (tmp_path / "new" / "dir", tmp_path / "old"):
        moves.clear()
        with pytest.raises(OSError, match="No space left on device"):
            write_files(out, {"a.txt": "A\n", "b.txt": "B\n", "c.txt": "C\n"})
        assert len(moves) == 2
    assert _tree(tmp_path) == {"old": b"", "old/b.txt": b"OLD\n"}


def test_a_failing_before_move_writes_nothing(tmp_path: Path) -> None:
    """``before_move`` (the other output of a command) fails: no file, no directory made."""

    def fail() -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(OSError, match="No space"):
        write_files(tmp_path / "new", {"a.txt": "A\n"}, before_move=fail)
    assert os.listdir(tmp_path) == []
