"""What each command loads: the start-up work that benchmarks/bench_startup.py times.

Not timed here (timings live in benchmarks/); these check the imports that set the times:
``morphq --help`` loads no NumPy, one airfoil through ``morphq aero`` loads neither numba nor
SciPy, and ``morphq learn`` does not load ``scipy.stats``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src"


def modules_after(code: str) -> set[str]:
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys; print(' '.join(sorted(sys.modules)))"],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    ).stdout
    return set(out.splitlines()[-1].split())


def test_help_loads_no_numpy() -> None:
    mods = modules_after(
        "import contextlib, io\nfrom morphq.cli import build_parser\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n        build_parser().parse_args(['--help'])\n"
        "    except SystemExit:\n        pass"
    )
    assert "morphq.commands.learn" in mods  # every command's parser was built
    assert "numpy" not in mods and "morphq.experiment.config" not in mods


def test_one_airfoil_loads_neither_numba_nor_scipy() -> None:
    mods = modules_after(
        "import contextlib, io\nfrom morphq.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['aero', '--thickness', '12', '--camber', '2', '--alpha', '2']) == 0"
    )
    assert "morphq.aero.panels" in mods
    assert "numba" not in mods and "scipy" not in mods
    assert "morphq.aero.panel_kernels" not in mods


def test_learn_loads_no_scipy_stats(tmp_path: Path) -> None:
    mods = modules_after(
        "import contextlib, io\nfrom morphq.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    assert main(['learn', '--out', {str(tmp_path / 'r')!r}, '-q',"
        " '--set', 'grid.nodes=[60, 80, 120]', '--set', 'learning.episodes=200']) == 0"
    )
    assert "morphq.learn.driver" in mods and "numba" in mods
    assert "scipy.stats" not in mods


def test_the_run_directory_names_agree() -> None:
    from morphq.commands import learn
    from morphq.experiment import rundir

    assert learn.CHECKPOINT_NAME == rundir.CHECKPOINT_NAME
    assert learn.LEGACY_CHECKPOINT_NAME == rundir.LEGACY_CHECKPOINT_NAME
    assert learn.SUMMARY_NAME == rundir.SUMMARY_NAME
