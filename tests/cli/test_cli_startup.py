"""What each command loads: the start-up work that benchmarks/bench_startup.py times.

Not timed here (timings live in benchmarks/); these check the imports that set the times:
``morphq --help`` loads no NumPy and no command module, ``morphq CMD --help`` that command's
module only, one airfoil through ``morphq aero`` loads neither numba nor
SciPy, and ``morphq learn`` does not load ``scipy.stats``."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"


def modules_after(code: str, env: dict[str, str] | None = None) -> set[str]:
    env = {**os.environ, **(env or {}), "PYTHONPATH": str(SRC)}
    out = subprocess.run(
        [sys.executable, "-c", code + "\nimport sys; print(' '.join(sorted(sys.modules)))"],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        timeout=600,
    ).stdout
    return set(out.splitlines()[-1].split())


def help_modules(argv: list[str]) -> set[str]:
    """The modules loaded after ``morphq.cli.main(argv)`` printed a help text (exit 0)."""
    return modules_after(
        "import contextlib, io\nfrom morphq.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    try:\n"
        f"        main({argv!r})\n"
        "    except SystemExit as exc:\n"
        "        assert exc.code == 0, exc.code"
    )


def test_help_loads_no_numpy_and_no_command_module() -> None:
    mods = help_modules(["--help"])
    assert "morphq.cli" in mods
    assert "numpy" not in mods
    assert not {m for m in mods if m.startswith("morphq.commands")}
    assert {m for m in mods if m.startswith("morphq")} == {
        "morphq",
        "morphq._version",
        "morphq.cli",
    }


@pytest.mark.parametrize("command", ["learn", "study", "tune", "nodes", "plot", "report", "fly"])
def test_a_commands_help_loads_that_command_only(command: str) -> None:
    mods = help_modules([command, "--help"])
    assert f"morphq.commands.{command}" in mods
    others = {f"morphq.commands.{c}" for c in ("aero", "learn", "study", "control", "export")}
    assert not (others - {f"morphq.commands.{command}"}) & mods
    assert "numpy" not in mods and "morphq.experiment.config" not in mods


def test_the_help_summaries_are_the_commands_own() -> None:
    import argparse

    from morphq.cli import COMMANDS, SUMMARIES, build_parser

    parser = build_parser(["--help"], every=True)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {a.dest: a.help for a in sub._choices_actions}
    assert set(SUMMARIES) == set(COMMANDS)
    assert helps == {name: SUMMARIES[name] for name in helps}  # tune's needs its extra
    assert set(helps) >= set(COMMANDS) - {"tune"}


def test_only_the_chosen_command_is_registered() -> None:
    from morphq.cli import build_parser, chosen_command

    assert chosen_command(["--version"]) is None
    assert chosen_command(["--", "learn", "--seed", "3"]) == "learn"
    assert chosen_command(["-h", "nodes"]) == "nodes"
    args = build_parser(["nodes", "--n", "10"]).parse_args(["nodes", "--n", "10"])
    assert args.command == "nodes" and callable(args.func)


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


def test_learn_with_its_cell_shares_cached_loads_no_scipy_package(tmp_path: Path) -> None:
    """numba's BLAS and LAPACK come without ``scipy.linalg`` (morphq._lapack), the nearest
    nodes without ``scipy.spatial``; Qhull (``scipy.spatial``) runs once per level-1 node set."""
    env = {"MORPHQ_CACHE_DIR": str(tmp_path / "cache")}
    code = (
        "import contextlib, io\nfrom morphq.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    assert main(['learn', '--out', {str(tmp_path / 'r')!r}, '-q', '--force',"
        " '--set', 'grid.nodes=[60, 80, 120]', '--set', 'learning.episodes=200']) == 0"
    )
    first = modules_after(code, env)
    assert "scipy.spatial" in first  # the shares computed (Qhull), then cached
    again = modules_after(code, env)
    assert "morphq.learn.verify" in again and "scipy.linalg.cython_lapack" in again
    assert not {"scipy.linalg", "scipy.spatial", "scipy.special", "scipy.sparse"} & again
    assert "numpy.f2py" not in again and "matplotlib" not in again


def test_the_run_directory_names_agree() -> None:
    from morphq.commands import learn
    from morphq.experiment.store import checkpoint, layout

    assert learn.CHECKPOINT_NAME == checkpoint.CHECKPOINT_NAME
    assert learn.LEGACY_CHECKPOINT_NAME == checkpoint.LEGACY_CHECKPOINT_NAME
    assert learn.SUMMARY_NAME == layout.SUMMARY_NAME


TINY = "'--set', 'grid.nodes=[60, 80, 120]', '--set', 'learning.episodes=200'"


def test_learn_prints_its_first_line_before_numba_loads(tmp_path: Path) -> None:
    """The first line comes before numba (and the kernels) load: within a second (issue 21)."""
    code = (
        "import sys, importlib.abc\n"
        "class Watch(importlib.abc.MetaPathFinder):\n"
        "    def find_spec(self, name, path, target=None):\n"
        "        if name == 'numba':\n"
        "            print('<numba>', flush=True)\n"
        "sys.meta_path.insert(0, Watch())\n"
        "from morphq.cli import main\n"
        f"assert main(['learn', '--out', {str(tmp_path / 'r')!r}, {TINY}]) == 0\n"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout.splitlines()
    assert out[0] == "learning the paper configuration, seed 0, 3 levels", out[:3]
    assert "<numba>" in out[1:]


def test_prepared_kernels_leave_the_run_nothing_to_compile(tmp_path: Path) -> None:
    """An empty numba cache: one notice, the kernels compiled up front (in two processes),
    then the run compiles nothing, so no compile is booked as a level's time; a second
    prepare finds them all cached, loads them and says nothing."""
    code = (
        "import contextlib, io\n"
        "from morphq.experiment.compiling import CompileClock, groups_for, prepare_kernels\n"
        "notice = io.StringIO()\n"
        "prepare_kernels(groups_for('doublet'), notice)\n"
        "print(repr(notice.getvalue()))\n"
        "from morphq.cli import main\n"
        "with CompileClock() as clock, contextlib.redirect_stdout(io.StringIO()):\n"
        f"    assert main(['learn', '--out', {str(tmp_path / 'r')!r}, '-q', {TINY}]) == 0\n"
        "print(clock.compiles)\n"
        "again = io.StringIO()\n"
        "print(prepare_kernels(groups_for('doublet'), again), repr(again.getvalue()))\n"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC), "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout.splitlines()
    assert out[0].startswith("\"compiling morphq's kernels for this machine, once, about ")
    assert out[0].endswith(' s\\n"')
    assert out[1] == "0"
    seconds, notice = out[2].split(" ", 1)
    assert notice == "''" and float(seconds) >= 0.0  # loaded, not compiled: no notice


def test_the_compile_clock_counts_outermost_compiles_only() -> None:
    import numba

    from morphq.experiment.compiling import CompileClock

    inner = numba.njit(lambda x: x + 1)
    outer = numba.njit(lambda x: inner(x) * 2)
    with CompileClock() as clock:
        assert outer(1) == 4
    assert clock.compiles == 1 and clock.seconds > 0
    with CompileClock() as again:
        outer(2)
    assert again.compiles == 0 and again.seconds == 0
