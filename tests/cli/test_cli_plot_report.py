"""``morphq plot``, ``morphq report`` and ``morphq nodes --plot``: files written, bad input."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

import morphq.aero
import morphq.airfoil.problem
from morphq.cli import main
from morphq.plotting.source import as_run

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from plotting_runs import make_run

    return make_run(tmp_path_factory.mktemp("cli"), "cli")


def test_plot_run_writes_every_figure_without_learning(
    run_dir: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def forbidden(*args: object, **kwargs: object) -> None:
        raise AssertionError("plotting must not learn or evaluate aerodynamics")

    monkeypatch.setattr(morphq.airfoil.problem, "run_experiment", forbidden)
    monkeypatch.setattr(morphq.aero, "make_model", forbidden)
    assert main(["plot", str(run_dir), "--dpi", "30"]) == 0
    printed = capsys.readouterr().out.splitlines()
    from morphq.plotting.figures import run_figures

    stems = list(run_figures(as_run(run_dir)))
    assert printed == [f"wrote {run_dir / 'figures' / f'{s}.png'}" for s in stems]
    assert "fig3_refinement_1to2" in stems and "fig1_generators" in stems
    for s in stems:
        assert (run_dir / "figures" / f"{s}.png").read_bytes()[:8] == PNG


def test_plot_and_report_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", str(tmp_path / "nope")]) == 2
    assert "run directory" in capsys.readouterr().err
    (tmp_path / "checkpoint.npz").write_bytes(b"x")
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "finish it with `morphq learn --resume" in err
    assert not (tmp_path / "report.html").exists()
    assert main(["report", str(tmp_path / "nope")]) == 2
    assert "not a run or study directory" in capsys.readouterr().err
    # a file given as DIR is named as DIR, not as the default --out DIR/figures under it
    assert main(["plot", str(tmp_path / "checkpoint.npz")]) == 2
    err = capsys.readouterr().err
    assert "checkpoint.npz' is a regular file, not a directory" in err and "--out" not in err


def test_report_out_checks(
    run_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["report", str(run_dir), "--out", str(tmp_path / "r.txt")]) == 2
    assert "the formats written are .html" in capsys.readouterr().err
    assert main(["report", str(run_dir), "--out", str(tmp_path / "no" / "r.html")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_report_open(run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                     capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    import webbrowser

    import morphq.plotting.report

    monkeypatch.setattr(morphq.plotting.report, "build_report", lambda *a, **k: "<p>r</p>")
    opened: list[str] = []
    monkeypatch.setattr(webbrowser, "get", lambda *a: object())
    monkeypatch.setattr(webbrowser, "open", lambda url, *a, **k: opened.append(url) or True)
    out = tmp_path / "r.html"
    assert main(["report", str(run_dir), "--out", str(out), "--open", "-q"]) == 0
    assert opened == [out.resolve().as_uri()]
    assert capsys.readouterr().out.startswith(f"wrote {out} (")

    def none(*a: object) -> None:
        raise webbrowser.Error("no browser")

    monkeypatch.setattr(webbrowser, "get", none)
    assert main(["report", str(run_dir), "--out", str(out), "--open", "-q"]) == 0
    assert "no web browser found" in capsys.readouterr().err


def test_plot_study(tmp_path: Path, run_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from plotting_runs import make_study

    study = make_study(tmp_path)
    assert main(["plot", str(study), "--out", str(tmp_path / "f"), "--dpi", "30"]) == 0
    assert sorted(p.name for p in (tmp_path / "f").iterdir()) == [
        "study_distributions.png",
        "study_success.png",
    ]
    shutil.rmtree(tmp_path / "f")


def test_nodes_plot_and_neighbors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fig1, fig2 = tmp_path / "fig1.png", tmp_path / "fig2.svg"
    assert main(["nodes", "--n", "40", "--plot", str(fig1)]) == 0
    assert fig1.read_bytes()[:8] == PNG
    assert main(["nodes", "--n", "40", "--plot", str(fig2), "--neighbors", "5"]) == 0
    out = capsys.readouterr().out
    assert "neighbours of node 5" in out and fig2.read_text().lstrip().startswith("<?xml")
    for bad, msg in ((["--neighbors", "3"], "needs --plot"),
                     (["--plot", str(tmp_path / "x.jpg")], ".png (PNG), .pdf (PDF), .svg (SVG)"),
                     (["--plot", str(fig1), "--neighbors", "40"], "node index in 0..39")):  # fmt: skip
        assert main(["nodes", "--n", "40", *bad]) == 2
        assert msg in capsys.readouterr().err
