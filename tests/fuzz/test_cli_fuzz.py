"""Fuzz suite of the command line: every command, every file it reads, damaged every way.

Property (issue 7): exit 0 with a correct result, or exit 2 with one line on stderr and
nothing written or overwritten; never a traceback, a signal or a hang.

Two parts:

- a table of cases per command (``CASES``): bad paths, URLs, sizes, argv, and files damaged
  by truncation, bit flips, garbage, pickles, wrong types and shapes, missing keys, each with
  the outcome it must have;
- hypothesis over the bytes of every file the CLI reads (configuration, checkpoint,
  summary.json, level_<j>.npz, history.csv, coordinate files) and over option values.

Everything runs in this process (``morphq.cli.main``), a few seconds in all. The longer
profile: ``MORPHQ_FUZZ=long python -m pytest tests/fuzz`` (hypothesis examples x20, the slow
table cases: a closed Dask port, resumes that finish, plots that draw). ``MORPHQ_FUZZ_REPORT=
FILE`` writes the outcome of every case tried (one JSON line each) for the closing table.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import stat
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fuzz.harness import (
    Outcome,
    check_promise,
    flip,
    json_edit,
    npz_edit,
    run_cli,
    snapshot,
    trap_pickle,
    truncate,
)

LONG = os.environ.get("MORPHQ_FUZZ", "") == "long"
EXAMPLES = 20 if LONG else 1  # multiplier of every hypothesis test's examples
REPORT = os.environ.get("MORPHQ_FUZZ_REPORT")
#: Record the outcomes without failing (to tabulate an older morphq: PYTHONPATH=old/src).
SURVEY = os.environ.get("MORPHQ_FUZZ_SURVEY", "") == "1"

FUZZ_TOML = """\
name = "fuzz"
[grid]
nodes = [30, 30]
[multiresolution]
levels = 2
[learning]
episodes = 100
max_steps = 40
[stopping]
pause_every = 20
rollouts = 50
[aero]
panels = 40
"""
DATA = Path(__file__).resolve().parents[1] / "data"


def _report(command: str, case: str, outcome: Outcome, problem: str) -> None:
    if REPORT:
        with open(REPORT, "a", encoding="utf-8") as fh:
            line = {"command": command, "case": case, "kind": outcome.kind, "problem": problem}
            fh.write(json.dumps(line) + "\n")


# --------------------------------------------------------------------------------------------
# fixtures: a configuration, a complete run, an interrupted run (with its checkpoint)


@pytest.fixture(scope="session")
def seeds_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("fuzz-seeds")
    (root / "fuzz.toml").write_text(FUZZ_TOML)
    # the first run compiles the numba kernels (minutes on a cold cache): no hang alarm
    out = run_cli(["learn", "--config", "fuzz.toml", "--out", "good", "-q"], root, hang_s=3600)
    assert out.rc == 0, out.err
    _interrupted_run(root / "fuzz.toml", root / "ckpt")
    shutil.copy(DATA / "naca2412_60_selig.dat", root / "foil.dat")
    argv = ["learn", "--config", "fuzz.toml", "--goals", GOALS, "--out", "gs", "-q"]
    out = run_cli(argv, root, hang_s=3600)  # a goal set of two goals (issue 17's surfaces)
    assert out.rc == 0, out.err
    (root / "sched.csv").write_text("segment,cl\ncruise,0.3\nclimb,0.4\n")
    return root


class _Stop(Exception):
    pass


def _interrupted_run(config_path: Path, out: Path) -> None:
    """A run directory stopped at its third pause: config.toml and checkpoint.npz."""
    from morphq.airfoil.problem import run_experiment
    from morphq.experiment.config import load_config
    from morphq.experiment.progress import CheckpointObserver, ObserverGroup
    from morphq.learn.records import NullObserver

    try:
        from morphq.experiment.store.write import RunWriter
    except ImportError:  # surveying a morphq from before the run store (ff43a03)
        from morphq.experiment.store.write import RunWriter

    config = load_config(str(config_path))
    writer = RunWriter(out, config, 0)
    getattr(writer, "claim", lambda: None)()
    saver = CheckpointObserver(writer)

    class StopAt(NullObserver):
        n = 0

        def paused(self, state: Any, record: Any) -> None:
            self.n += 1
            if self.n == 3:
                raise _Stop

    with contextlib.suppress(_Stop):
        run_experiment(config, 0, observer=ObserverGroup([saver, StopAt()]))
    getattr(writer, "release", lambda: None)()
    ckpt = out / "checkpoint.pkl"
    if ckpt.is_file():  # an older morphq (surveyed): give its checkpoint the cases' name
        ckpt.rename(out / "checkpoint.npz")
    assert (out / "checkpoint.npz").is_file() and not (out / "summary.json").exists()


@pytest.fixture
def ws(seeds_dir: Path, tmp_path: Path) -> Path:
    """A fresh workspace: fuzz.toml, good/ (complete run), ckpt/ (interrupted), foil.dat."""
    for item in seeds_dir.iterdir():
        if item.is_dir():
            shutil.copytree(item, tmp_path / item.name, symlinks=True)
        else:
            shutil.copy(item, tmp_path / item.name)
    (tmp_path / "afile").write_text("not a directory\n")
    return tmp_path


def expect(ws: Path, argv: list[str], kind: str | None, command: str, case: str) -> Outcome:
    """Run ``argv`` in ``ws`` and check the promise (and ``kind``: ok or error, if given)."""
    try:
        from morphq.experiment.store import checkpoint as runio
    except ImportError:  # surveying a morphq from before the run store (ff43a03)
        try:
            from morphq.experiment import rundir as runio  # type: ignore[no-redef]
        except ImportError:  # surveying a morphq from before the layers (0.1.0)
            from morphq import runio  # type: ignore[no-redef]

    old = ws / "ckpt" / "checkpoint.npz"
    legacy = ws / "ckpt" / "checkpoint.pkl"
    if legacy.name == runio.CHECKPOINT_NAME and old.is_file() and not legacy.exists():
        old.rename(legacy)  # surveying morphq 0.x, which reads checkpoint.pkl
    before = snapshot(ws)
    outcome = run_cli(argv, ws)
    after = snapshot(ws)
    problem = check_promise(outcome, before, after)
    if not problem and kind is not None and outcome.kind != kind:
        problem = f"expected {kind}, got {outcome.kind}: {outcome.err.strip()[:200]}"
    _report(command, case, outcome, problem)
    if not SURVEY:
        assert not problem, f"morphq {' '.join(argv)}: {problem}"
    return outcome


# --------------------------------------------------------------------------------------------
# the table


Setup = Callable[[Path], list[str]]


@dataclass(frozen=True)
class Case:
    command: str
    name: str
    setup: Setup  # prepares files in the workspace, returns argv
    kind: str | None = "error"  # ok, error, or None (either keeps the promise)
    slow: bool = False
    survey: bool = True  # False: not run against an older morphq (it would exhaust memory)


def _write(path: Path, data: bytes | str) -> Path:
    path.write_bytes(data.encode() if isinstance(data, str) else data)
    return path


def _cfg(text: str) -> Setup:
    def setup(ws: Path) -> list[str]:
        _write(ws / "bad.toml", text)
        return ["learn", "--config", "bad.toml", "--out", "new", "-q"]

    return setup


def _damaged(rel: str, damage: Callable[[bytes], bytes], argv: list[str]) -> Setup:
    def setup(ws: Path) -> list[str]:
        p = ws / rel
        p.write_bytes(damage(p.read_bytes()))
        return argv

    return setup


def _argv(*argv: str) -> Setup:
    return lambda ws: list(argv)


def _fuzz(command: str, *argv: str) -> Setup:
    """``morphq COMMAND --config fuzz.toml ARGV...``: the workspace's small configuration."""
    return _argv(command, "--config", "fuzz.toml", *argv)


def _link(ws: Path) -> list[str]:
    (ws / "dangling").symlink_to(ws / "nowhere" / "x")
    return ["learn", "--config", "fuzz.toml", "--out", "dangling", "-q"]


def _q_shape(a: dict[str, np.ndarray]) -> None:
    a["current.q"] = a["current.q"][:-1]


def _sign(data: bytes, edit: Callable[[dict[str, np.ndarray], dict[str, Any]], None]) -> bytes:
    """A checkpoint edited and re-signed (valid checksum): only validation can refuse it."""
    try:
        from morphq.experiment.store.checkpoint import _digest
    except ImportError:  # surveying a morphq from before the run store (ff43a03)
        from morphq.experiment.store.checkpoint import _digest

    arrays: dict[str, np.ndarray] = {}

    def grab(a: dict[str, np.ndarray]) -> None:
        arrays.update(a)

    npz_edit(data, grab)
    meta = json.loads(arrays.pop("meta.json").tobytes())
    edit(arrays, meta)
    meta["sha256"] = _digest({k: v for k, v in meta.items() if k != "sha256"}, arrays)
    arrays["meta.json"] = np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def _other_study(ws: Path) -> list[str]:
    (ws / "s0").mkdir()
    _write(ws / "s0" / "config.toml", FUZZ_TOML.replace("episodes = 100", "episodes = 120"))
    return ["study", "--config", "fuzz.toml", "--seeds", "0", "--out", "s0"]


def _pickle_at(name: str) -> Setup:
    def setup(ws: Path) -> list[str]:
        (ws / "ckpt" / "checkpoint.npz").unlink()
        _write(ws / "ckpt" / name, trap_pickle(ws / "PWNED"))
        return ["learn", "--resume", "ckpt", "-q"]

    return setup


RESUME = ["learn", "--resume", "ckpt", "-q"]
PLOT = ["plot", "good", "--out", "figs"]
LONG_NAME = "n" * 300

CASES: list[Case] = [
    # ---------------------------------------------------------------- top level
    Case("-", "no command", _argv()),
    Case("-", "unknown command", _argv("bogus")),
    Case("-", "unknown option", _argv("--bogus")),
    # ---------------------------------------------------------------- learn: paths
    Case("learn", "--out under a file", _fuzz("learn", "--out", "afile/x")),
    Case("learn", "--out name 300 bytes", _fuzz("learn", "--out", LONG_NAME)),
    Case("learn", "--out dangling link", _link),
    Case(
        "learn",
        "--out holds a finished run",
        _fuzz("learn", "--out", "good"),
    ),
    Case("learn", "--out is a file", _fuzz("learn", "--out", "afile")),
    Case("learn", "--out empty string", _fuzz("learn", "--out", "")),
    # ---------------------------------------------------------------- learn: configuration
    Case("learn", "--config missing", _argv("learn", "--config", "nope.toml", "--out", "new")),
    Case("learn", "--config a directory", _argv("learn", "--config", "good", "--out", "new")),
    Case("learn", "config truncated", _cfg(FUZZ_TOML[: len(FUZZ_TOML) // 2] + "[")),
    Case("learn", "config binary garbage", _cfg("\x00\xff\xfe garbage \x80")),
    Case(
        "learn",
        "config not UTF-8",
        lambda ws: (
            _write(ws / "bad.toml", b"name = '\xff'"),
            ["learn", "--config", "bad.toml", "--out", "new"],
        )[1],
    ),
    Case("learn", "config nested 5000 deep", _cfg("a = " + "[" * 5000 + "]" * 5000)),
    Case(
        "learn", "config inline tables 5000 deep", _cfg("a = " + "{b = " * 5000 + "1" + "}" * 5000)
    ),
    Case(
        "learn", "config wrong type", _cfg(FUZZ_TOML.replace("nodes = [30, 30]", 'nodes = "many"'))
    ),
    Case("learn", "config unknown key", _cfg(FUZZ_TOML + "[grid.extra]\nx = 1\n")),
    Case("learn", "config unknown section", _cfg(FUZZ_TOML + "[bogus]\nx = 1\n")),
    Case(
        "learn",
        "grid.nodes 10^7",
        _cfg(FUZZ_TOML.replace("nodes = [30, 30]", "nodes = [10000000, 30]")),
        survey=False,
    ),
    Case(
        "learn",
        "grid.nodes negative",
        _cfg(FUZZ_TOML.replace("nodes = [30, 30]", "nodes = [-5, 30]")),
    ),
    Case("learn", "levels mismatch", _cfg(FUZZ_TOML.replace("levels = 2", "levels = 3"))),
    Case("learn", "discount NaN", _cfg(FUZZ_TOML + "discount = nan\n")),
    Case("learn", "episodes 1e300", _cfg(FUZZ_TOML.replace("episodes = 100", "episodes = 1e300"))),
    Case("learn", "config 2 MB", _cfg("# " + "x" * 2_100_000 + "\n" + FUZZ_TOML)),
    Case(
        "learn",
        "--set no =",
        _fuzz("learn", "--set", "nonsense", "--out", "new"),
    ),
    Case(
        "learn",
        "--set grid.nodes huge",
        _fuzz("learn", "--set", "grid.nodes=[99999999999,2]", "--out", "new"),
    ),
    Case(
        "learn",
        "--set nested deep",
        _fuzz(
            "learn",
            "--set",
            "grid.nodes=" + "[" * 3000 + "]" * 3000,
            "--out",
            "new",
        ),
    ),
    Case(
        "learn",
        "--seed negative",
        _fuzz("learn", "--seed", "-1", "--out", "new"),
    ),
    Case("learn", "--seed text", _argv("learn", "--seed", "x")),
    # ---------------------------------------------------------------- learn: resume / checkpoint
    Case(
        "learn",
        "resume: checkpoint truncated to half",
        _damaged("ckpt/checkpoint.npz", lambda b: truncate(b, 0.5), RESUME),
    ),
    Case(
        "learn", "resume: checkpoint empty", _damaged("ckpt/checkpoint.npz", lambda b: b"", RESUME)
    ),
    Case(
        "learn",
        "resume: checkpoint 1 bit flipped",
        _damaged("ckpt/checkpoint.npz", lambda b: flip(b, [len(b) // 2]), RESUME),
    ),
    Case(
        "learn",
        "resume: checkpoint 50 bits flipped",
        _damaged("ckpt/checkpoint.npz", lambda b: flip(b, range(100, 5100, 100)), RESUME),
    ),
    Case(
        "learn",
        "resume: checkpoint garbage",
        _damaged("ckpt/checkpoint.npz", lambda b: os.urandom(len(b)), RESUME),
    ),
    Case("learn", "resume: pickle as checkpoint.pkl", _pickle_at("checkpoint.pkl")),
    Case("learn", "resume: pickle as checkpoint.npz", _pickle_at("checkpoint.npz")),
    Case(
        "learn",
        "resume: Q of the wrong shape (re-signed)",
        _damaged("ckpt/checkpoint.npz", lambda b: _sign(b, lambda a, m: _q_shape(a)), RESUME),
    ),
    Case(
        "learn",
        "resume: neighbour index 10^9 (re-signed)",
        _damaged(
            "ckpt/checkpoint.npz",
            lambda b: _sign(
                b, lambda a, m: a.__setitem__("current.neighbors", a["current.neighbors"] + 10**9)
            ),
            RESUME,
        ),
    ),
    Case(
        "learn",
        "resume: level = 7 of 2 (re-signed)",
        _damaged(
            "ckpt/checkpoint.npz",
            lambda b: _sign(b, lambda a, m: m["state"].__setitem__("level", 7)),
            RESUME,
        ),
    ),
    Case(
        "learn",
        "resume: missing key (re-signed)",
        _damaged(
            "ckpt/checkpoint.npz",
            lambda b: _sign(b, lambda a, m: m["state"].pop("episodes")),
            RESUME,
        ),
    ),
    Case(
        "learn",
        "resume: wrong type (re-signed)",
        _damaged(
            "ckpt/checkpoint.npz",
            lambda b: _sign(b, lambda a, m: m["state"].__setitem__("episodes", [1])),
            RESUME,
        ),
    ),
    Case(
        "learn",
        "resume: no checkpoint",
        lambda ws: ((ws / "ckpt" / "checkpoint.npz").unlink(), RESUME)[1],
    ),
    Case("learn", "resume: a file", _argv("learn", "--resume", "afile")),
    Case("learn", "resume: missing dir", _argv("learn", "--resume", "nowhere")),
    Case("learn", "resume with --force", _argv("learn", "--resume", "ckpt", "--force")),
    Case("learn", "resume with another seed", _argv("learn", "--resume", "ckpt", "--seed", "5")),
    Case("learn", "resume: complete run", _argv("learn", "--resume", "good", "-q"), kind="ok"),
    Case(
        "learn", "resume: finishes", _argv("learn", "--resume", "ckpt", "-q"), kind="ok", slow=True
    ),
    # ---------------------------------------------------------------- aero
    Case("aero", "--alpha=--", _argv("aero", "--thickness", "12", "--alpha=--")),
    Case("aero", "--alpha text", _argv("aero", "--thickness", "12", "--alpha", "x")),
    Case(
        "aero",
        "--alpha huge range",
        _argv("aero", "--thickness", "12", "--alpha", "-30:30:0.00001"),
    ),
    Case("aero", "--alpha nan", _argv("aero", "--thickness", "12", "--alpha", "nan")),
    Case("aero", "--alpha 1e309", _argv("aero", "--thickness", "12", "--alpha", "1e309")),
    Case("aero", "--thickness 0", _argv("aero", "--thickness", "0")),
    Case("aero", "--panels 10^9", _argv("aero", "--thickness", "12", "--panels", "1000000000")),
    Case("aero", "no airfoil", _argv("aero")),
    Case("aero", "--coords missing", _argv("aero", "--coords", "nope.dat")),
    Case("aero", "--coords a directory", _argv("aero", "--coords", "good")),
    Case(
        "aero",
        "--coords empty",
        lambda ws: (_write(ws / "e.dat", ""), ["aero", "--coords", "e.dat"])[1],
    ),
    Case(
        "aero",
        "--coords truncated",
        _damaged("foil.dat", lambda b: truncate(b, 0.3), ["aero", "--coords", "foil.dat"]),
        kind=None,
    ),
    Case(
        "aero",
        "--coords binary",
        _damaged("foil.dat", lambda b: os.urandom(2000), ["aero", "--coords", "foil.dat"]),
    ),
    Case(
        "aero",
        "--coords a pickle",
        lambda ws: (_write(ws / "p.dat", trap_pickle(ws / "PWNED")), ["aero", "--coords", "p.dat"])[
            1
        ],
    ),
    Case("aero", "--plot a directory", _argv("aero", "--thickness", "12", "--plot", "good")),
    Case("aero", "--plot /dev/full", _argv("aero", "--thickness", "12", "--plot", "/dev/full")),
    Case(
        "aero",
        "--plot in a missing dir",
        _argv("aero", "--thickness", "12", "--plot", "nowhere/x.png"),
    ),
    Case("aero", "--plot unknown format", _argv("aero", "--thickness", "12", "--plot", "x.xyz")),
    Case(
        "aero", "--plot under a file", _argv("aero", "--thickness", "12", "--plot", "afile/x.png")
    ),
    Case(
        "aero",
        "--plot out (no suffix)",
        _argv("aero", "--thickness", "12", "--plot", "out"),
        kind="ok",
    ),
    # ---------------------------------------------------------------- nodes
    Case("nodes", "--skip 10^20", _argv("nodes", "--skip", "99999999999999999999")),
    Case("nodes", "--n 10^12", _argv("nodes", "--n", "1000000000000"), survey=False),
    Case("nodes", "--n 1", _argv("nodes", "--n", "1")),
    Case("nodes", "--out under a file", _argv("nodes", "--n", "20", "--out", "afile/x.npz")),
    Case("nodes", "--out name 300 bytes", _argv("nodes", "--n", "20", "--out", LONG_NAME + ".npz")),
    Case("nodes", "--out a directory", _argv("nodes", "--n", "20", "--out", "good")),
    Case("nodes", "--out not .npz", _argv("nodes", "--n", "20", "--out", "x.txt")),
    Case("nodes", "box inverted", _argv("nodes", "--lower", "1", "--upper", "0")),
    Case("nodes", "box nan", _argv("nodes", "--lower", "nan", "0", "--upper", "1", "1")),
    Case("nodes", "--method bogus", _argv("nodes", "--method", "bogus")),
    Case(
        "nodes",
        "--config truncated",
        lambda ws: (_write(ws / "t.toml", "[grid"), ["nodes", "--config", "t.toml"])[1],
    ),
    Case("nodes", "writes a node set", _argv("nodes", "--n", "30", "--out", "n.npz"), kind="ok"),
    # ---------------------------------------------------------------- plot
    Case("plot", "summary.json empty", _damaged("good/summary.json", lambda b: b"", PLOT)),
    Case(
        "plot",
        "summary.json truncated",
        _damaged("good/summary.json", lambda b: truncate(b, 0.5), PLOT),
    ),
    Case("plot", "summary.json a list", _damaged("good/summary.json", lambda b: b"[]", PLOT)),
    Case(
        "plot",
        "summary.json no levels",
        _damaged("good/summary.json", lambda b: json_edit(b, lambda d: {**d, "levels": []}), PLOT),
    ),
    Case(
        "plot",
        "summary.json no config",
        _damaged(
            "good/summary.json",
            lambda b: json_edit(b, lambda d: {k: v for k, v in d.items() if k != "config"}),
            PLOT,
        ),
    ),
    Case(
        "plot",
        "summary.json config wrong type",
        _damaged(
            "good/summary.json",
            lambda b: json_edit(b, lambda d: {**d, "config": {"grid": {"nodes": "x"}}}),
            PLOT,
        ),
    ),
    Case(
        "plot",
        "summary.json level 9",
        _damaged(
            "good/summary.json",
            lambda b: json_edit(b, lambda d: {**d, "levels": [{**d["levels"][0], "level": 9}]}),
            PLOT,
        ),
    ),
    Case(
        "plot",
        "summary.json nested 100000 deep",
        _damaged("good/summary.json", lambda b: b"[" * 100000 + b"]" * 100000, PLOT),
    ),
    Case(
        "plot",
        "level_1.npz truncated",
        _damaged("good/level_1.npz", lambda b: truncate(b, 0.5), PLOT),
    ),
    Case("plot", "level_1.npz empty", _damaged("good/level_1.npz", lambda b: b"", PLOT)),
    Case(
        "plot",
        "level_1.npz q wrong shape",
        _damaged(
            "good/level_1.npz",
            lambda b: npz_edit(b, lambda a: a.__setitem__("q", a["q"][:3])),
            PLOT,
        ),
    ),
    Case(
        "plot",
        "level_1.npz no nodes",
        _damaged("good/level_1.npz", lambda b: npz_edit(b, lambda a: a.pop("nodes")), PLOT),
    ),
    Case(
        "plot",
        "level_1.npz neighbours out of range",
        _damaged(
            "good/level_1.npz",
            lambda b: npz_edit(b, lambda a: a.__setitem__("neighbors", a["neighbors"] + 10**6)),
            PLOT,
        ),
    ),
    Case(
        "plot",
        "level_1.npz pickled object array",
        lambda ws: (
            np.savez(ws / "good" / "level_1.npz", nodes=np.array([object()], dtype=object)),
            PLOT,
        )[1],
    ),
    Case(
        "plot", "level_2.npz missing", lambda ws: ((ws / "good" / "level_2.npz").unlink(), PLOT)[1]
    ),
    Case(
        "plot", "history.csv garbage", _damaged("good/history.csv", lambda b: b"a,b\n1,2\n", PLOT)
    ),
    Case(
        "plot", "history.csv binary", _damaged("good/history.csv", lambda b: os.urandom(500), PLOT)
    ),
    Case("plot", "unfinished run", _argv("plot", "ckpt")),
    Case("plot", "missing dir", _argv("plot", "nowhere")),
    Case("plot", "--dpi 0", _argv("plot", "good", "--dpi", "0")),
    Case("plot", "--out under a file", _argv("plot", "good", "--out", "afile/figs")),
    Case("plot", "draws the figures", _argv("plot", "good", "--out", "figs"), kind="ok", slow=True),
    # ---------------------------------------------------------------- study
    Case(
        "study",
        "--seeds 0-999999999",
        _fuzz("study", "--seeds", "0-999999999", "--out", "s"),
        survey=False,
    ),
    Case(
        "study",
        "--seeds text",
        _fuzz("study", "--seeds", "a-b", "--out", "s"),
    ),
    Case(
        "study",
        "--seeds repeated",
        _fuzz("study", "--seeds", "3,3", "--out", "s"),
    ),
    Case(
        "study",
        "--seeds huge number",
        _fuzz("study", "--seeds", "9" * 5000, "--out", "s"),
    ),
    Case(
        "study",
        "--jobs 0",
        _fuzz("study", "--seeds", "0", "--jobs", "0", "--out", "s"),
    ),
    Case(
        "study",
        "--out under a file",
        _fuzz("study", "--seeds", "0", "--out", "afile/s"),
    ),
    Case(
        "study",
        "--out name 300 bytes",
        _fuzz("study", "--seeds", "0", "--out", LONG_NAME),
    ),
    Case(
        "study",
        "--config truncated",
        lambda ws: (_write(ws / "t.toml", "[grid"), ["study", "--config", "t.toml", "--out", "s"])[
            1
        ],
    ),
    Case(
        "study",
        "--scheduler not an address",
        _fuzz(
            "study",
            "--seeds",
            "0",
            "--scheduler",
            "nonsense",
            "--out",
            "s",
        ),
    ),
    Case(
        "study",
        "--scheduler closed port",
        _fuzz(
            "study",
            "--seeds",
            "0",
            "--scheduler",
            "tcp://127.0.0.1:9",
            "--out",
            "s",
        ),
        slow=True,
    ),
    Case("study", "another configuration in --out", _other_study),
    Case(
        "study",
        "one seed",
        _fuzz("study", "--seeds", "0", "--out", "s", "--quiet"),
        kind="ok",
        slow=True,
    ),
    # ---------------------------------------------------------------- tune
    Case(
        "tune",
        "--storage malformed",
        _fuzz("tune", "--storage", "::::", "--out", "t"),
    ),
    Case(
        "tune",
        "--storage unknown dialect",
        _fuzz("tune", "--storage", "foo://x", "--out", "t"),
    ),
    Case(
        "tune",
        "--storage missing driver",
        _fuzz("tune", "--storage", "mysql://u@localhost/db", "--out", "t"),
    ),
    Case(
        "tune",
        "--storage missing directory",
        _fuzz("tune", "--storage", "sqlite:///nowhere/t.db", "--out", "t"),
    ),
    Case(
        "tune",
        "--storage not a database",
        _fuzz("tune", "--storage", "sqlite:///fuzz.toml", "--out", "t"),
    ),
    Case("tune", "--out under a file", _fuzz("tune", "--out", "afile/t")),
    Case("tune", "--out name 300 bytes", _fuzz("tune", "--out", LONG_NAME)),
    Case(
        "tune",
        "--bounds garbage",
        _fuzz("tune", "--bounds", "x:y", "--out", "t"),
    ),
    Case(
        "tune",
        "--bounds 10^9",
        _fuzz("tune", "--bounds", "2:1000000000,2:5", "--out", "t"),
    ),
    Case(
        "tune",
        "--knob garbage",
        _fuzz("tune", "--knob", "zzz", "--out", "t"),
    ),
    Case(
        "tune",
        "--objective garbage",
        _fuzz("tune", "--objective", "a=b", "--out", "t"),
    ),
    Case("tune", "--trials 0", _fuzz("tune", "--trials", "0", "--out", "t")),
    Case(
        "tune",
        "--seeds 0-999999999",
        _fuzz("tune", "--seeds", "0-999999999", "--out", "t"),
        survey=False,
    ),
]

# --------------------------------------------------------------------------------------------
# goal sets, control, fly, export, report (issue 17)

GOALS = "0.3,0.4"
CONTROL = ["control", "gs", "--goal", "cl=0.35", "--start", "t=12,m=1"]
FLY = ["fly", "gs", "--schedule", "sched.csv", "-q"]
_HELD: list[Any] = []  # directory locks held by this process for the busy-directory cases


def _huge_header(data: bytes, member: str = "nodes") -> bytes:
    """The archive with ``member``'s header declaring a (10^6, 10^6) float array (7.3 TiB),
    the data a few bytes (compressed, the file is small)."""
    import zipfile

    src = zipfile.ZipFile(io.BytesIO(data))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as dst:
        for info in src.infolist():
            if info.filename == f"{member}.npy":
                head = io.BytesIO()
                np.lib.format.write_array_header_1_0(
                    head, {"descr": "<f8", "fortran_order": False, "shape": (10**6, 10**6)}
                )
                dst.writestr(info.filename, head.getvalue() + b"\0" * 64)
            else:
                dst.writestr(info.filename, src.read(info))
    return buf.getvalue()


def _goal_summary(edit: Callable[[dict[str, Any]], None], argv: list[str]) -> Setup:
    def setup(ws: Path) -> list[str]:
        p = ws / "gs" / "summary.json"
        doc = json.loads(p.read_text())
        edit(doc)
        p.write_text(json.dumps(doc))
        return argv

    return setup


def _point_goal_1_at_goal_0(doc: dict[str, Any]) -> None:
    doc["goals"][1]["dir"] = "goal_000"


def _out_link(name: str, argv: Callable[[str], list[str]]) -> Setup:
    """An output path that is a symbolic link to a regular file (must not be replaced)."""

    def setup(ws: Path) -> list[str]:
        _write(ws / "target.txt", "keep me\n")
        (ws / name).symlink_to(ws / "target.txt")
        return argv(name)

    return setup


def _fifo(name: str, argv: list[str]) -> Setup:
    def setup(ws: Path) -> list[str]:
        os.mkfifo(ws / name)
        return argv

    return setup


def _busy_goal_set(ws: Path) -> list[str]:
    try:
        from morphq.experiment.store.lock import claim
    except ImportError:  # surveying a morphq from before the run store (ff43a03)
        from morphq.experiment.store.lock import claim
    _HELD.append(claim(ws / "gs"))  # as if another morphq were writing it
    return ["learn", "--config", "fuzz.toml", "--goals", GOALS, "--seed", "1", "--out", "gs",
            "-q"]  # fmt: skip


def _schedule(text: str | bytes, *extra: str) -> Setup:
    def setup(ws: Path) -> list[str]:
        _write(ws / "s.csv", text)
        return ["fly", "gs", "--schedule", "s.csv", "-q", *extra]

    return setup


def _many_rows(ws: Path) -> list[str]:
    _write(ws / "s.csv", "segment,cl\n" + "".join(f"s{k},0.3\n" for k in range(10**6)))
    return ["fly", "gs", "--schedule", "s.csv", "-q"]


def _long_coords(ws: Path) -> list[str]:
    _write(ws / "long.dat", "foil\n" + "1.0 0.0\n" * 10**6)
    return ["aero", "--coords", "long.dat", "--alpha", "2"]


DEV_FULL = "full"  # a private device node like /dev/full (never the system's: a morphq that
# renames over a device would replace it, as ff43a03 did)


def _device(argv: list[str]) -> Setup:
    def setup(ws: Path) -> list[str]:
        try:
            os.mknod(ws / DEV_FULL, 0o666 | stat.S_IFCHR, os.makedev(1, 7))
        except PermissionError:
            pytest.skip("creating a device node needs root")
        return argv

    return setup


# fmt: off
GOALSET_CASES: list[Case] = [
    Case("learn --goals", "--goals 1_0", _fuzz("learn", "--goals", "1_0", "--out", "n", "-q")),
    Case(
        "learn --goals",
        "--goals Arabic-Indic digits",
        _fuzz("learn", "--goals", "\u0660.\u0663", "--out", "n", "-q"),
    ),
    Case(
        "learn --goals",
        "--goals 10^7 goals",
        _fuzz("learn", "--goals", "0.3:0.9:0.00000006", "--out", "n", "-q"),
    ),
    Case(
        "learn --goals",
        "another seed into a finished set, no --force",
        _fuzz("learn", "--goals", GOALS, "--seed", "1", "--out", "gs", "-q"),
    ),
    Case("learn --goals", "a set whose directory another process holds", _busy_goal_set),
    Case(
        "learn --goals",
        "the same set again (reused)",
        _fuzz("learn", "--goals", GOALS, "--out", "gs", "-q"),
        kind="ok",
    ),
    Case("control", "ok", _argv(*CONTROL), kind="ok"),
    Case(
        "control",
        "--start t=12,m=1,t=13",
        _argv("control", "gs", "--goal", "cl=0.35", "--start", "t=12,m=1,t=13"),
    ),
    Case(
        "control",
        "--start t=12,m=1,thickness=13",
        _argv("control", "gs", "--goal", "cl=0.35", "--start", "t=12,m=1,thickness=13"),
    ),
    Case(
        "control",
        "--start Arabic-Indic digits",
        _argv("control", "gs", "--goal", "cl=0.35", "--start", "t=\u0661\u0662,m=1"),
    ),
    Case(
        "control",
        "--goal cl=1_0",
        _argv("control", "gs", "--goal", "cl=0_3", "--start", "t=12,m=1"),
    ),
    Case(
        "control",
        "summary points goal 1 at goal_000",
        _goal_summary(
            _point_goal_1_at_goal_0, ["control", "gs", "--goal", "cl=0.4", "--start", "t=12,m=1"]
        ),
    ),
    Case(
        "control",
        "summary goals null",
        _goal_summary(lambda d: d.__setitem__("goals", None), CONTROL),
    ),
    Case(
        "control",
        "summary goals a dict",
        _goal_summary(lambda d: d.__setitem__("goals", {"a": 1}), CONTROL),
    ),
    Case(
        "control",
        "summary requirement edited",
        _goal_summary(lambda d: d["goals"][0].__setitem__("requirement", {"cl": 0.9}), CONTROL),
    ),
    Case(
        "control",
        "level_1.npz header 10^6 x 10^6",
        _damaged("gs/goal_000/level_1.npz", _huge_header, CONTROL),
    ),
    Case(
        "control",
        "coefficients.npz header 10^6 x 10^6",
        _damaged("gs/goal_000/coefficients.npz", lambda b: _huge_header(b, "cl_1"), CONTROL),
    ),
    Case("fly", "ok", _argv(*FLY), kind="ok"),
    Case("fly", "--csv a device node", _device([*FLY, "--csv", DEV_FULL])),
    Case("fly", "--csv a symbolic link", _out_link("p.csv", lambda n: [*FLY, "--csv", n])),
    Case("fly", "--csv a directory", _argv(*FLY, "--csv", "gs")),
    Case("fly", "--csv a FIFO", _fifo("p.csv", [*FLY, "--csv", "p.csv"])),
    Case("fly", "--frame f.jpg", _argv(*FLY, "--animate", "a.gif", "--frame", "f.jpg")),
    Case(
        "fly", "--animate a symbolic link", _out_link("a.gif", lambda n: [*FLY, "--animate", n])
    ),
    Case("fly", "--schedule a directory", _argv("fly", "gs", "--schedule", "gs", "-q")),
    Case("fly", "--schedule a FIFO", _fifo("f.csv", ["fly", "gs", "--schedule", "f.csv"])),
    Case(
        "fly",
        "--schedule with a byte-order mark",
        _schedule("\ufeffsegment,cl\ncruise,0.3\n"),
        kind="ok",
    ),
    Case("fly", "--schedule cl 0_3", _schedule("segment,cl\ncruise,0_3\n")),
    Case("fly", "--schedule 10^6 rows", _many_rows, slow=False),
    Case(
        "fly",
        "--schedule segment =cmd|... (text cell)",
        _schedule("segment,cl\n=cmd|' /C calc'!A0,0.3\n"),
        kind="ok",
    ),
    Case(
        "fly", "summary points goal 1 at goal_000", _goal_summary(_point_goal_1_at_goal_0, FLY)
    ),
    Case("export", "ok", _argv("export", "gs", "--out", "c.json"), kind="ok"),
    Case("export", "--out a device node", _device(["export", "gs", "--out", DEV_FULL])),
    Case(
        "export",
        "--out a symbolic link",
        _out_link("c.json", lambda n: ["export", "gs", "--out", n]),
    ),
    Case(
        "export",
        "summary points goal 1 at goal_000",
        _goal_summary(_point_goal_1_at_goal_0, ["export", "gs", "--out", "c.json"]),
    ),
    Case(
        "export",
        "level_1.npz header 10^6 x 10^6",
        _damaged("gs/goal_001/level_1.npz", _huge_header, ["export", "gs", "--out", "c.json"]),
    ),
    Case("report", "--out a device node", _device(["report", "good", "--out", DEV_FULL])),
    Case(
        "report",
        "--out a symbolic link",
        _out_link("r.html", lambda n: ["report", "good", "--out", n]),
    ),
    Case(
        "report",
        "level_1.npz header 10^6 x 10^6",
        _damaged("good/level_1.npz", _huge_header, ["report", "good", "--out", "r.html"]),
    ),
    Case(
        "plot",
        "level_1.npz header 10^6 x 10^6",
        _damaged("good/level_1.npz", _huge_header, ["plot", "good", "--out", "figs"]),
    ),
    Case("aero", "--csv a device node", _device(["aero", "--naca", "2412", "--csv", DEV_FULL])),
    Case(
        "aero",
        "--csv a symbolic link",
        _out_link("p.csv", lambda n: ["aero", "--naca", "2412", "--csv", n]),
    ),
    Case("aero", "--coords 10^6 lines", _long_coords),
    Case("aero", "--coords a FIFO", _fifo("f.dat", ["aero", "--coords", "f.dat"])),
    Case(
        "nodes",
        "--out a symbolic link",
        _out_link("n.npz", lambda n: ["nodes", "--n", "20", "--out", n]),
    ),
]
# fmt: on


@pytest.mark.parametrize(
    "case",
    [
        pytest.param(c, id=f"{c.command}: {c.name}", marks=[pytest.mark.slow] if c.slow else [])
        for c in [*CASES, *GOALSET_CASES]
    ],
)
def test_case(case: Case, ws: Path) -> None:
    if case.slow and not LONG:
        pytest.skip("a slow case: MORPHQ_FUZZ=long")
    if SURVEY and not case.survey:
        pytest.skip("not surveyed: would exhaust the memory of an older morphq")
    try:
        argv = case.setup(ws)
    except Exception as exc:
        if not SURVEY:
            raise
        if REPORT:
            with open(REPORT, "a", encoding="utf-8") as fh:
                fh.write(
                    json.dumps(
                        {
                            "command": case.command,
                            "case": case.name,
                            "kind": "n/a",
                            "problem": repr(exc)[:100],
                        }
                    )
                    + "\n"
                )
        return
    outcome = expect(ws, argv, case.kind, case.command, case.name)
    if (ws / "PWNED").exists():
        _report(case.command, case.name + " [PICKLE LOADED]", outcome, "a pickle was loaded")
    if SURVEY:
        return
    assert not (ws / "PWNED").exists(), "a pickle was loaded"
    if case.name == "--schedule segment =cmd|... (text cell)":
        assert (ws / "s.path.csv").read_text().splitlines()[1].startswith("'=cmd")
    if os.path.lexists(ws / DEV_FULL):
        assert (ws / DEV_FULL).is_char_device(), "a device node was replaced"
    if (ws / "target.txt").exists():
        assert (ws / "target.txt").read_text() == "keep me\n"
    if case.name == "--plot out (no suffix)":
        assert (ws / "out.png").is_file() and "wrote out.png" in outcome.err
    if case.name == "resume: finishes":
        good = json.loads((ws / "good" / "summary.json").read_text())
        done = json.loads((ws / "ckpt" / "summary.json").read_text())
        for key in ("total_episodes", "aero_evaluations", "end_to_end_success", "q_updates"):
            assert done[key] == good[key], key


# --------------------------------------------------------------------------------------------
# hypothesis: the bytes of every file the CLI reads


def _mutate(data: bytes, op: str, pos: list[int], keep: float) -> bytes:
    if op == "truncate":
        return truncate(data, keep)
    if op == "flip":
        return flip(data, pos)
    if op == "splice":  # a run of garbage bytes in the middle
        at = pos[0] % max(1, len(data))
        return data[:at] + bytes(p % 256 for p in pos) + data[at + len(pos) :]
    return data + bytes(p % 256 for p in pos)  # append


MUTATION = st.tuples(
    st.sampled_from(["truncate", "flip", "splice", "append"]),
    st.lists(st.integers(0, 2**31), min_size=1, max_size=40),
    st.floats(0.0, 1.0),
)

FILE_TARGETS: dict[str, tuple[str, list[str]]] = {
    "learn --resume": ("ckpt/checkpoint.npz", RESUME),
    "plot summary.json": ("good/summary.json", PLOT),
    "plot level_1.npz": ("good/level_1.npz", PLOT),
    "plot history.csv": ("good/history.csv", PLOT),
    "aero --coords": ("foil.dat", ["aero", "--coords", "foil.dat", "--alpha", "2"]),
    "nodes --config": ("fuzz.toml", ["nodes", "--config", "fuzz.toml", "--n", "20"]),
}


@pytest.fixture
def no_drawing(monkeypatch: pytest.MonkeyPatch) -> None:
    """``morphq plot`` reads and checks everything, then draws nothing (figures take seconds)."""
    if LONG:
        return
    import morphq.plotting.figures as figures

    monkeypatch.setattr(figures, "run_figures", lambda run, on_figure=None: {})


@pytest.mark.parametrize("target", sorted(FILE_TARGETS))
@settings(
    max_examples=8 * EXAMPLES,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    derandomize=not LONG,
)
@given(mutation=MUTATION)
def test_damaged_file_keeps_the_promise(
    seeds_dir: Path,
    tmp_path_factory: pytest.TempPathFactory,
    no_drawing: None,
    target: str,
    mutation: tuple[str, list[int], float],
) -> None:
    rel, argv = FILE_TARGETS[target]
    ws = tmp_path_factory.mktemp("h")
    for item in seeds_dir.iterdir():
        (shutil.copytree if item.is_dir() else shutil.copy)(item, ws / item.name)
    p = ws / rel
    p.write_bytes(_mutate(p.read_bytes(), *mutation))
    outcome = expect(ws, argv, None, target.split()[0], f"hypothesis {target} {mutation[0]}")
    if target == "learn --resume" and not SURVEY:
        # a damaged checkpoint is refused, or (bytes outside the payload) resumes the run
        assert outcome.kind == "error" or (ws / "ckpt" / "summary.json").is_file()
    shutil.rmtree(ws, ignore_errors=True)


@settings(max_examples=30 * EXAMPLES, deadline=None, derandomize=not LONG,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(
    command=st.sampled_from(["aero-alpha", "study-seeds", "nodes-size", "tune-bounds"]),
    text=st.text(st.characters(codec="utf-8", exclude_characters="\x00"), max_size=30),
    number=st.integers(-(2**70), 2**70),
)
def test_option_values_keep_the_promise(
    tmp_path_factory: pytest.TempPathFactory, command: str, text: str, number: int
) -> None:
    ws = tmp_path_factory.mktemp("o")
    (ws / "fuzz.toml").write_text(FUZZ_TOML)
    (ws / "afile").write_text("x")
    skip = number if not 0 <= number <= 10**7 else number % 1000  # a valid skip: kept small
    argv = {
        "aero-alpha": ["aero", "--thickness", "12", "--panels", "40", f"--alpha={text}"],
        # --jobs 0 is refused after the seeds are parsed: nothing runs, whatever the seeds
        "study-seeds": ["study", "--config", "fuzz.toml", f"--seeds={text}", "--jobs", "0"],
        "nodes-size": ["nodes", "--n", str(number % 2000), f"--skip={skip}"],
        # --out under a file is refused after the bounds are parsed: no trial runs
        "tune-bounds": ["tune", "--config", "fuzz.toml", f"--bounds={text}", "--out", "afile/t"],
    }[command]
    expect(ws, argv, None, command.split("-")[0], f"hypothesis {command}")
