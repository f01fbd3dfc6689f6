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


def _count_draws(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    from matplotlib.figure import Figure

    draws = [0]
    original = Figure.draw

    def counting(self: Figure, renderer: object) -> None:
        draws[0] += 1
        original(self, renderer)  # type: ignore[arg-type]

    monkeypatch.setattr(Figure, "draw", counting)
    return draws


@pytest.mark.parametrize("stem", ["convergence", "fig5_learning"])
def test_a_png_is_drawn_once_with_the_pixels_of_savefig(
    run2: Path, stem: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """save_figure lays out and draws a figure once (savefig draws one with a layout engine
    twice) and writes the pixels Matplotlib's own savefig writes, as RGB."""
    import io

    import numpy as np
    from PIL import Image

    from morphq.plotting.writing import save_figure

    make = dict(figure_makers(run2))[stem]
    draws = _count_draws(monkeypatch)
    ours, theirs = io.BytesIO(), io.BytesIO()
    save_figure(make(), ours, "png", 80)
    assert draws[0] == 1
    make().savefig(theirs, format="png", dpi=80)
    assert draws[0] == 3  # savefig: the dry run that lays it out, then the drawing
    a, b = Image.open(ours), Image.open(theirs)
    assert a.mode == "RGB" and b.mode == "RGBA" and a.size == b.size
    assert np.array_equal(np.asarray(a), np.asarray(b.convert("RGB")))
    assert round(a.info["dpi"][0]) == 80


def test_morphq_plot_draws_each_figure_once(
    run2: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """One draw per figure written, the figures laid out before their arrows included."""
    draws = _count_draws(monkeypatch)
    assert main(["plot", str(run2), "--out", str(tmp_path), "--jobs", "1", "-q"]) == 0
    assert draws[0] == len(figure_makers(run2)) == len(list(tmp_path.glob("*.png")))


def test_the_dearest_figures_are_drawn_first(tmp_path: Path) -> None:
    """With a cost, the work goes out longest first; the paths come back in the given order."""
    from matplotlib.figure import Figure

    from morphq.plotting.figures import figure_cost
    from morphq.plotting.writing import write_figures

    drawn: list[str] = []

    def maker(stem: str):  # type: ignore[no-untyped-def]
        def make() -> Figure:
            drawn.append(stem)
            return Figure(figsize=(1, 1))

        return make

    stems = ["fig2_neighbors", "coefficient", "fig3_refinement_1to2", "levels_policy_value"]
    makers = [(s, maker(s)) for s in stems]
    lines: list[str] = []
    paths = write_figures(makers, tmp_path, jobs=1, progress=lines.append, cost=figure_cost)
    assert [p.stem for p in paths] == stems and drawn == stems  # one process: in order
    assert lines[0] == f"drawing 4 figures into {tmp_path} with 1 process"
    assert [ln.split()[1] for ln in lines[1:-1]] == stems
    assert figure_cost("levels_policy_value") > figure_cost("fig3_refinement_2to3")
    assert figure_cost("fig3_refinement_2to3") > figure_cost("fig2_neighbors")
    from morphq.plotting import writing

    assert writing._work_order(makers, figure_cost) == [3, 2, 1, 0]


def test_a_transparent_png_keeps_its_alpha() -> None:
    """A figure that is not opaque is written as RGBA, with savefig's pixels."""
    import io

    import numpy as np
    from matplotlib.figure import Figure
    from PIL import Image

    from morphq.plotting.writing import save_figure

    fig = Figure(figsize=(2, 1))
    fig.patch.set_alpha(0.0)
    fig.add_subplot().plot([0, 1], [1, 0])
    ours, theirs = io.BytesIO(), io.BytesIO()
    save_figure(fig, ours, "png", 60)
    fig.savefig(theirs, format="png", dpi=60)
    a, b = Image.open(ours), Image.open(theirs)
    assert a.mode == b.mode == "RGBA"
    assert np.array_equal(np.asarray(a), np.asarray(b))


def test_drawing_a_run_needs_no_numba_nor_scipy_stats_and_scipy_waits_for_its_figures(
    run2: Path,
) -> None:
    """Every figure of a saved run is drawn without numba (its import and kernels: 0.5 s of
    ``morphq plot``'s start) and without the scipy.stats package (0.8 s: Fig. 1's discrepancy
    is SciPy's compiled function, loaded alone), and what runs before the first figure
    (reading the run, the workers' warm-up) imports no SciPy: the policy arrows' nearest
    distances import scipy.spatial in the worker that draws them."""
    import subprocess
    import sys

    code = (
        "import io, sys\n"
        "from morphq.plotting.figures import figure_makers, warm_up\n"
        "from morphq.plotting.writing import save_figure\n"
        f"makers = figure_makers({str(run2)!r})\n"
        f"warm_up({str(run2)!r})\n"
        "print(sorted(m for m in ('numba', 'scipy') if m in sys.modules))\n"
        "for stem, make in makers:\n"
        "    save_figure(make(), io.BytesIO(), 'png', 30)\n"
        "print(sorted(m for m in ('numba', 'scipy.stats') if m in sys.modules))\n"
    )
    env = {**__import__("os").environ, "PYTHONPATH": str(Path(__file__).parents[2] / "src")}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    assert out.stdout.split("\n")[:2] == ["[]", "[]"]


@pytest.mark.parametrize(
    ("argv", "dpi"),
    [
        (["aero", "--naca", "2412", "--alpha", "0", "--alpha", "4", "--plot"], 150),
        (["aero", "--naca", "2412", "--alpha", "0", "--alpha", "4", "--plot-polar"], 150),
        (["nodes", "--n", "20", "--plot"], 120),
        (["nodes", "--n", "20", "--neighbors", "3", "--plot"], 120),
    ],
)
def test_the_commands_figures_are_written_by_the_figure_writer(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], dpi: int
) -> None:
    """``aero --plot``/``--plot-polar`` and ``nodes --plot`` write their PNGs through
    :func:`morphq.plotting.writing.write_figure`, at their own dpi: the file is byte for byte
    :func:`png_bytes`'s encoding of its pixels (``savefig``'s encoder filters the rows and
    writes RGBA: other bytes), and its svg still goes through ``savefig``."""
    import numpy as np
    from PIL import Image

    from morphq.plotting.writing import png_bytes

    png = tmp_path / "f.png"
    assert main([*argv, str(png)]) == 0
    captured = capsys.readouterr()
    assert f"wrote {png}" in captured.err + captured.out  # aero: stderr; nodes: stdout
    image = Image.open(png)
    rgba = np.asarray(image.convert("RGBA"))
    assert png.read_bytes() == png_bytes(rgba, dpi)
    assert image.info["dpi"] == pytest.approx((dpi, dpi), abs=0.05)
    svg = tmp_path / "f.svg"
    assert main([*argv, str(svg)]) == 0
    assert svg.read_text().startswith("<?xml") and "<svg" in svg.read_text()


def test_the_default_workers_are_the_cores_on_a_quiet_machine_and_one_on_a_busy_one(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Two workers drew the ten figures 1.6x faster on a quiet 2-core machine and slower than
    one where other work kept both cores busy."""
    import os

    from morphq.plotting.writing import default_jobs

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.setattr(os, "getloadavg", lambda: (0.4, 0.5, 0.6))
    assert default_jobs() == 2
    monkeypatch.setattr(os, "getloadavg", lambda: (3.0, 2.5, 2.0))
    assert default_jobs() == 1
    monkeypatch.setattr(os, "cpu_count", lambda: 16)
    monkeypatch.setattr(os, "getloadavg", lambda: (1.0, 1.0, 1.0))
    assert default_jobs() == 4
