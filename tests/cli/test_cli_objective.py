"""``morphq learn --objective pkg.module:function``: a user's own objective from the command
line, recorded in the run directory, resumable, plotted on its own axes; refused in one line
(exit 2) when it does not import or is not callable."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"

MODULE = """\
import numpy as np


def ridge(x):
    return x[:, 1] + 0.1 * x[:, 0] ** 2


not_callable = 3.0
"""

SMALL = ["--set", "grid.nodes=[60, 120]", "--set", "multiresolution.levels=2",
         "--set", "learning.learning_rate=1.0", "--set", "learning.discount=0.97"]  # fmt: skip


def morphq(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    return subprocess.run(
        [sys.executable, "-m", "morphq", *args], cwd=cwd, env=env, capture_output=True, text=True
    )


@pytest.fixture(scope="module")
def project(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("project")
    (root / "mymodule.py").write_text(MODULE)
    return root


def test_learn_an_objective_from_the_command_line(project: Path) -> None:
    out = morphq(
        project, "learn", "--objective", "mymodule:ridge", "--lower", "0", "0", "--upper", "1",
        "1", "--target", "0.5", "--initial-range", "0.05", "--axes", "span", "sweep",
        "--out", "runs/ridge", *SMALL,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    run = project / "runs" / "ridge"
    config = tomllib.loads((run / "config.toml").read_text())
    assert config["objective"] == "mymodule:ridge" and "aero" not in config
    assert config["problem"]["state"] == ["span", "sweep"]
    summary = json.loads((run / "summary.json").read_text())
    assert summary["config"]["objective"] == "mymodule:ridge"
    assert summary["state"] == ["span", "sweep"]
    assert "objective evaluations" in out.stdout + out.stderr
    plot = morphq(project, "plot", "runs/ridge")
    assert plot.returncode == 0, plot.stderr
    assert (run / "figures" / "coefficient.png").is_file()


def test_the_same_objective_through_load_config_and_run_experiment(project: Path) -> None:
    """The run directory's config.toml is a LearnerConfig naming its objective: it runs again."""
    code = (
        "import sys; sys.path.insert(0, '.');"
        "from morphq.experiment.config import load_config;"
        "from morphq.airfoil.problem import run_experiment;"
        "c = load_config('runs/ridge/config.toml'); print(type(c).__name__);"
        "r = run_experiment(c, 0); print(r.total_episodes)"
    )
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    out = subprocess.run([sys.executable, "-c", code], cwd=project, env=env, capture_output=True,
                         text=True)  # fmt: skip
    assert out.returncode == 0, out.stderr
    kind, episodes = out.stdout.split()
    summary = json.loads((project / "runs" / "ridge" / "summary.json").read_text())
    assert kind == "LearnerConfig" and int(episodes) == summary["total_episodes"]


@pytest.mark.parametrize(
    ("path", "message"),
    [
        ("nosuchmodule:f", "module 'nosuchmodule' does not import (ModuleNotFoundError"),
        ("mymodule:missing", "'mymodule' has no 'missing'"),
        ("mymodule:not_callable", "is a float, not a callable"),
        ("not a path", "an objective is named pkg.module:function"),
    ],
)
def test_a_bad_objective_is_refused_in_one_line(project: Path, path: str, message: str) -> None:
    out = morphq(
        project, "learn", "--objective", path, "--lower", "0", "--upper", "1", "--target", "0.5",
        "--out", "runs/bad",
    )  # fmt: skip
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1 and message in out.stderr, out.stderr
    assert not (project / "runs" / "bad").exists()


def test_box_flags_need_an_objective(project: Path) -> None:
    out = morphq(project, "learn", "--lower", "0", "--target", "1")
    assert out.returncode == 2 and "give --objective too" in out.stderr
    out = morphq(project, "learn", "--objective", "mymodule:ridge", "--lower", "0")
    assert out.returncode == 2 and "--objective needs --upper, --target" in out.stderr


def learn_uv(project: Path, out: Path) -> None:
    """Learn ``ridge`` on the axes u, v into ``out``."""
    learned = morphq(
        project,
        "learn", "--objective", "mymodule:ridge", "--lower", "0", "0", "--upper", "1", "1",
        "--target", "0.5", "--initial-range", "0.05", "--axes", "u", "v", *SMALL,
        "-q", "--out", str(out),
    )  # fmt: skip
    assert learned.returncode == 0, learned.stderr


def test_control_reads_the_objective_a_run_recorded(project: Path) -> None:
    """morphq control on a run of ``learn --objective``: the run's own axes, its function
    imported from the path it recorded (issue 21); reached iff the final value, computed here
    from the function itself, is within the printed tolerance."""
    out = project / "runs" / "ctl"
    learn_uv(project, out)
    done = morphq(
        project, "control", str(out), "--start", "u=0.2,v=0.1", "--goal", "c=0.5", "--json"
    )
    assert done.returncode in (0, 1), done.stderr
    path = json.loads(done.stdout)
    final = path["path"][-1]["state"]
    u, v = final["u"], final["v"]
    value = v + 0.1 * u**2
    assert path["reached"] == (abs(value - 0.5) <= path["tolerance"]["c"]) and done.returncode == (
        0 if path["reached"] else 1
    )


def test_control_and_fly_name_the_objectives_own_coefficient(project: Path) -> None:
    """control's table and JSON and fly's path CSV on an objective's run: its coefficient
    under its own name, its value the function's (computed here), no cl or cm (issue 21)."""
    import csv

    out = project / "runs" / "named"
    learn_uv(project, out)
    argv = ["control", str(out), "--start", "u=0.2,v=0.1", "--goal", "c=0.5"]
    text = morphq(project, *argv)
    assert text.returncode in (0, 1), text.stderr
    header = text.stdout.splitlines()[0].split()
    assert header == ["move", "level", "kind", "u", "v", "c"]
    done = morphq(project, *argv, "--json")
    for row in json.loads(done.stdout)["path"]:
        assert set(row) == {"state", "c", "level"}
        u, v = row["state"]["u"], row["state"]["v"]
        assert row["c"] == pytest.approx(v + 0.1 * u**2, abs=1e-12)
    (project / "s.csv").write_text("segment,c\nup,0.5\nhold,0.505\n")
    flown = morphq(project, "fly", str(out), "--schedule", "s.csv", "--csv", "p.csv", "-q")
    assert flown.returncode in (0, 1), flown.stderr
    rows = list(csv.DictReader((project / "p.csv").open()))
    assert list(rows[0]) == ["segment", "move", "level", "kind", "u", "v", "c", "target_c",
                             "reached"]  # fmt: skip
    for r in rows:
        value = float(r["v"]) + 0.1 * float(r["u"]) ** 2
        assert float(r["c"]) == pytest.approx(value, abs=1e-9)
        assert float(r["target_c"]) == {"up": 0.5, "hold": 0.505}[r["segment"]]
