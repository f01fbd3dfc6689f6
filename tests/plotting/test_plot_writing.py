"""``morphq plot`` draws in parallel and says so (issue 21): the same files from two worker
processes as from one, one progress line per figure, none with -q."""

from __future__ import annotations

from pathlib import Path

import pytest

from morphq.cli import main
from morphq.plotting.figures import FIGURES, figure_makers, iter_run_figures


def test_the_makers_are_the_figures_in_order(run2: Path) -> None:
    stems = [stem for stem, _ in figure_makers(run2)]
    assert stems == [stem for stem, _ in iter_run_figures(run2)]
    assert len(stems) == len(FIGURES) - 1 + 1  # one Fig. 3 for the one transition of run2


def test_parallel_and_serial_plots_write_the_same_files(
    run2: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plot", str(run2), "--out", str(tmp_path / "two"), "--jobs", "2"]) == 0
    captured = capsys.readouterr()
    n = len(figure_makers(run2))
    progress = captured.err.strip().splitlines()
    assert progress[0].startswith(f"drawing {n} figures into ")
    assert sum(line.startswith("[") and f"/{n}] " in line for line in progress) == n
    assert progress[-1].startswith(f"{n} figures in ")
    wrote = [line for line in captured.out.splitlines() if line.startswith("wrote ")]
    assert len(wrote) == n
    assert main(["plot", str(run2), "--out", str(tmp_path / "one"), "--jobs", "1", "-q"]) == 0
    quiet = capsys.readouterr()
    assert quiet.err == "" and len(quiet.out.splitlines()) == n
    two = sorted(p.name for p in (tmp_path / "two").iterdir())
    assert two == sorted(p.name for p in (tmp_path / "one").iterdir()) and len(two) == n
    for name in two:
        assert (tmp_path / "two" / name).read_bytes() == (tmp_path / "one" / name).read_bytes()
