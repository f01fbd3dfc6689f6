"""Tests of the run store (morphq.experiment.store): the run directory's files, atomic writes, checkpoints, read_run.

The results written here are hand-made LevelResult/ExperimentResult objects with known content,
so every file can be checked against what was put in, independently of the learning core.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphq import __version__
from morphq._output import atomic_write
from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import config_from_dict, load_config, with_overrides
from morphq.experiment.results import load_result
from morphq.experiment.store.checkpoint import CHECKPOINT_NAME
from morphq.experiment.store.layout import HISTORY_COLUMNS, history_rows, json_safe, summary_dict
from morphq.experiment.store.read import read_history, read_run
from morphq.experiment.store.write import (
    RunWriter,
    check_out_dir,
    default_run_dir,
    run_files,
    write_history,
    write_run,
)
from morphq.learn.records import ExperimentResult, LevelResult, PauseRecord

CONFIG = config_from_dict(
    {"name": "tiny", "grid": {"nodes": [6, 5]}, "multiresolution": {"levels": 2}},
    base=with_overrides(ExperimentConfig(), ["learning.episodes=300"]),
)


def make_level(level: int, n: int, episodes: int, rng: np.random.Generator) -> LevelResult:
    """A level with random arrays and a history of pauses every 100 episodes."""
    lower, upper = np.array([10.0, 0.0]), np.array([18.0, 5.0])
    nodes = lower + (upper - lower) * rng.random((n, 2))
    neighbors = rng.integers(-1, n, size=(n, 4)).astype(np.int64)
    history = tuple(
        PauseRecord(
            level=level,
            episode=e,
            policy_change=math.nan if e == 100 else 0.5 / e,
            success=min(1.0, e / 250),
            success_low=min(1.0, e / 250) - 0.01,
            success_high=min(1.0, e / 250),
            q_updates=7 * e,
        )
        for e in range(100, episodes + 1, 100)
    )
    return LevelResult(
        level=level,
        region=np.array([lower, upper]),
        nodes=nodes,
        values=rng.normal(0.3, 0.1, n),
        neighbors=neighbors,
        q=rng.normal(size=(n, 4)),
        goal=np.arange(n) % 3 == 0,
        goal_range=0.025 * 0.2 ** (level - 1),
        pseudogoals=(n + 2) // 3,
        episodes=episodes,
        first_success_episode=None if level == 2 else 300,
        success=history[-1].success,
        success_low=history[-1].success_low,
        success_high=history[-1].success_high,
        success_method="monte_carlo",
        policy_change=history[-1].policy_change,
        stop_reason="converged" if level == 1 else "budget",
        q_updates=history[-1].q_updates,
        aero_evaluations=n,
        wall_time_s=0.5,
        history=history,
        noted=neighbors < 0,
    )


def make_result(seed: int = 0) -> ExperimentResult:
    rng = np.random.default_rng(seed)
    levels = (make_level(1, 6, 300, rng), make_level(2, 5, 200, rng))
    return ExperimentResult(
        config=CONFIG,
        seed=seed,
        levels=levels,
        end_to_end_success=0.97,
        end_to_end_low=0.95,
        end_to_end_high=0.98,
        end_to_end_trials=500,
        total_nodes=11,
        total_state_action_pairs=44,
        total_episodes=500,
        aero_evaluations=11,
        q_updates=3500,
        wall_time_s=1.25,
        version=__version__,
    )


# ---------------------------------------------------------------------------------------------
# atomic writes and JSON


def test_atomic_write_replaces_and_leaves_no_temp(tmp_path: Path) -> None:
    target = tmp_path / "f.bin"
    target.write_bytes(b"old")
    with atomic_write(target) as fh:
        fh.write(b"new")
    assert target.read_bytes() == b"new"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.bin"]


@pytest.mark.parametrize("exc", [RuntimeError, KeyboardInterrupt])
def test_atomic_write_failure_keeps_old_file(tmp_path: Path, exc: type[BaseException]) -> None:
    target = tmp_path / "f.bin"
    target.write_bytes(b"old")
    with pytest.raises(exc), atomic_write(target) as fh:
        fh.write(b"half")
        raise exc()
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.bin"]


def test_json_safe_turns_nan_into_null() -> None:
    data = {"a": math.nan, "b": [np.float64(np.inf), np.int64(3)], "c": (np.bool_(True), 1.5)}
    assert json_safe(data) == {"a": None, "b": [None, 3], "c": [True, 1.5]}
    assert json.dumps(json_safe(np.array([1.0, np.nan])), allow_nan=False) == "[1.0, null]"
    with pytest.raises(TypeError, match="cannot store a value of type object"):
        json_safe(object())


# ---------------------------------------------------------------------------------------------
# writing a run and reading it back


def test_summary_has_the_issue_keys_and_values() -> None:
    result = make_result()
    s = summary_dict(result)
    for key in ("levels", "total_nodes", "total_episodes", "end_to_end_success", "seed", "config"):
        assert key in s
    assert s["version"] == __version__ and s["seed"] == 0 and s["name"] == "tiny"
    assert s["config"]["grid"]["nodes"] == [6, 5]
    assert s["total_nodes"] == 11 and s["total_episodes"] == 500 and s["episode_budget"] == 600
    assert s["end_to_end_success"] == 0.97 and s["aero_evaluations"] == 11
    lv1, lv2 = s["levels"]
    for key in ("nodes", "goal_range", "episodes", "success", "policy_change", "stop_reason"):
        assert key in lv1
    assert lv1["nodes"] == 6 and lv1["episodes"] == 300 and lv1["stop_reason"] == "converged"
    assert lv1["region"] == {"lower": [10.0, 0.0], "upper": [18.0, 5.0]}
    assert lv1["first_success_episode"] == 300 and lv2["first_success_episode"] is None
    assert lv1["policy_change"] == pytest.approx(0.5 / 300)
    assert lv2["goal_range"] == pytest.approx(0.005)
    assert lv1["state_action_pairs"] == 24 and lv1["pauses"] == 3
    assert "q" not in lv1 and "history" not in lv1
    assert s["final_goal_range"] == pytest.approx(0.005)


def test_write_run_then_load_result_round_trips(tmp_path: Path) -> None:
    result = make_result()
    paths = write_run(tmp_path / "run", result)
    run_dir = tmp_path / "run"
    assert sorted(p.name for p in run_files(run_dir)) == [
        "config.toml",
        "history.csv",
        "level_1.npz",
        "level_2.npz",
        "summary.json",
    ]
    assert paths["summary"] == run_dir / "summary.json"
    run = load_result(run_dir)
    assert run.config == CONFIG and run.seed == 0 and run.state == ("thickness", "camber")
    np.testing.assert_array_equal(run.domain, [[10.0, 0.0], [18.0, 5.0]])
    for got, want in zip(run.levels, result.levels, strict=True):
        assert got.level == want.level and got.goal_range == want.goal_range
        for name in ("nodes", "values", "neighbors", "q", "goal", "region"):
            np.testing.assert_array_equal(getattr(got, name), getattr(want, name))
        assert got.neighbors.dtype == np.int64 and got.goal.dtype == bool
    # the history of both levels, the second offset by the first level's 300 episodes
    history = read_run(run_dir).history
    np.testing.assert_array_equal(history["level"], [1, 1, 1, 2, 2])
    np.testing.assert_array_equal(history["episode"], [100, 200, 300, 100, 200])
    np.testing.assert_array_equal(history["total_episode"], [100, 200, 300, 400, 500])
    assert math.isnan(history["policy_change"][0]) and math.isnan(history["policy_change"][3])
    np.testing.assert_allclose(history["success"], [0.4, 0.8, 1.0, 0.4, 0.8])


def test_summary_json_is_strict_json(tmp_path: Path) -> None:
    write_run(tmp_path, make_result())
    text = (tmp_path / "summary.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    # the stdlib parser rejects NaN when told to: strict JSON
    json.loads(text, parse_constant=lambda c: pytest.fail(f"bare {c} in summary.json"))


def test_history_csv_text(tmp_path: Path) -> None:
    write_run(tmp_path, make_result())
    with (tmp_path / "history.csv").open() as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == HISTORY_COLUMNS
    assert rows[1] == ["1", "100", "100", "nan", "nan", "0.4", "0.39", "0.4", "700"]
    # delta_pi repeats policy_change under the paper's name
    assert rows[5][:5] == ["2", "200", "500", repr(0.5 / 200), repr(0.5 / 200)]


def test_history_rows_offsets_from_level_episodes() -> None:
    recs = [
        {"level": 1, "episode": 100, "policy_change": 0.1, "success": 1.0, "success_low": 1.0,
         "success_high": 1.0, "q_updates": 1},
        {"level": 2, "episode": 100, "policy_change": 0.1, "success": 1.0, "success_low": 1.0,
         "success_high": 1.0, "q_updates": 1},
    ]  # fmt: skip
    # level 1 used 150 episodes although its last pause was at 100
    assert [r["total_episode"] for r in history_rows(recs, {1: 150})] == [100, 250]
    assert [r["total_episode"] for r in history_rows(recs)] == [100, 200]


def test_config_toml_reloads_to_the_same_config(tmp_path: Path) -> None:
    write_run(tmp_path, make_result())
    assert load_config(tmp_path / "config.toml") == CONFIG


def test_write_run_removes_checkpoint_and_stale_levels(tmp_path: Path) -> None:
    (tmp_path / CHECKPOINT_NAME).write_bytes(b"x")
    (tmp_path / "level_3.npz").write_bytes(b"x")
    (tmp_path / "notes.txt").write_text("mine")
    write_run(tmp_path, make_result())
    names = sorted(p.name for p in tmp_path.iterdir())
    assert CHECKPOINT_NAME not in names and "level_3.npz" not in names and "notes.txt" in names


def test_read_run_errors(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="not found"):
        read_run(tmp_path / "missing")
    (tmp_path / CHECKPOINT_NAME).write_bytes(b"x")
    with pytest.raises(FileNotFoundError, match=r"no summary\.json.*--resume"):
        read_run(tmp_path)
    write_run(tmp_path, make_result())
    (tmp_path / "level_2.npz").unlink()
    with pytest.raises(FileNotFoundError, match=r"level_2\.npz"):
        read_run(tmp_path)


def test_level_value_function_and_policy_skip_noted_moves(tmp_path: Path) -> None:
    result = make_result()
    neighbors = np.array([[-1, 0, 2, -1]] * 5 + [[-1, -1, -1, -1]], dtype=np.int64)
    noted = neighbors < 0
    noted[1, 3] = False  # a boundary never tried while learning: not noted, so it can be greedy
    level = dataclasses.replace(
        result.levels[0],
        q=np.array([[5.0, 1.0, 2.0, 0.5]] * 4 + [[5.0, 1.0, 2.0, 7.0]] * 2),
        neighbors=neighbors,
        noted=noted,
        goal=np.zeros(6, dtype=bool),
        pseudogoals=0,
    )
    write_run(tmp_path, dataclasses.replace(result, levels=(level, result.levels[1])))
    lv = load_result(tmp_path).levels[0]
    np.testing.assert_array_equal(lv.noted, noted)
    # action 0 has the largest Q but is noted: V and pi come from actions 1 and 2 (node 1 may
    # also use its un-noted action 3, Q 0.5; node 4's action 3, Q 7, is noted)
    np.testing.assert_array_equal(lv.value_function()[:5], [2.0, 2.0, 2.0, 2.0, 2.0])
    np.testing.assert_array_equal(lv.greedy_action(), [2, 2, 2, 2, 2, -1])
    assert math.isnan(lv.value_function()[5])
    assert not lv.greedy_into_boundary().any()
    # make the un-noted boundary of node 1 the best move: greedy, and a boundary
    q = lv.q.copy()
    q[1, 3] = 9.0
    lv2 = dataclasses.replace(lv, q=q)
    assert lv2.greedy_action()[1] == 3 and lv2.value_function()[1] == 9.0
    np.testing.assert_array_equal(np.flatnonzero(lv2.greedy_into_boundary()), [1])


# ---------------------------------------------------------------------------------------------
# checkpoints


# The checkpoint format and its checks: tests/test_checkpoint.py.


# ---------------------------------------------------------------------------------------------
# the output directory


def test_default_run_dir() -> None:
    assert default_run_dir(CONFIG, 3) == Path("runs/tiny-seed3")
    odd = with_overrides(CONFIG, ["name='my run/2'"])
    assert default_run_dir(odd, 0, root="x") == Path("x/my_run_2-seed0")


def test_check_out_dir(tmp_path: Path) -> None:
    check_out_dir(tmp_path / "new")  # absent: fine
    check_out_dir(tmp_path)  # empty: fine
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match="exists and is not a directory"):
        check_out_dir(tmp_path / "file")
    with pytest.raises(ValueError, match=r"is not empty \(file\).*--force"):
        check_out_dir(tmp_path)
    check_out_dir(tmp_path, force=True)
    (tmp_path / CHECKPOINT_NAME).write_bytes(b"x")
    with pytest.raises(ValueError, match="unfinished run: continue it with --resume"):
        check_out_dir(tmp_path)


def test_run_writer_creates_nothing_until_first_write(tmp_path: Path) -> None:
    out = tmp_path / "a" / "run"
    writer = RunWriter(out, CONFIG, 0)
    assert not (tmp_path / "a").exists()
    writer.open()
    assert sorted(p.name for p in out.iterdir()) == ["config.toml"]
    assert writer.created
    writer.discard()
    assert not out.exists()


def test_run_writer_force_replaces_only_run_files(tmp_path: Path) -> None:
    write_run(tmp_path, make_result())
    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="not empty"):
        RunWriter(tmp_path, CONFIG, 0)
    writer = RunWriter(tmp_path, CONFIG, 1, force=True)
    # nothing removed until the writer's first write: a failing start leaves the old run intact
    assert (tmp_path / "summary.json").is_file()
    writer.open()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.toml", "notes.txt"]
    assert {p.name for p in writer.removed} >= {"summary.json", "level_1.npz"}
    writer.discard()  # it did not create the directory: keeps it
    assert (tmp_path / "notes.txt").is_file()


# ---------------------------------------------------------------------------------------------
# invariants


_floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
_leaf = st.one_of(st.none(), st.booleans(), st.integers(-(2**62), 2**62), _floats, st.text())
_nested = st.recursive(
    _leaf,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.tuples(inner, inner),
        st.dictionaries(st.text(max_size=5), inner, max_size=4),
    ),
    max_leaves=20,
)


def _expected(value: Any) -> Any:
    """json_safe's result written independently: non-finite floats -> None, tuples -> lists."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, list | tuple):
        return [_expected(v) for v in value]
    if isinstance(value, dict):
        return {k: _expected(v) for k, v in value.items()}
    return value


@given(_nested)
def test_json_safe_is_strict_json_and_keeps_finite_values(value: Any) -> None:
    safe = json_safe(value)
    text = json.dumps(safe, allow_nan=False)  # never raises: no NaN or infinity left
    assert json.loads(text) == _expected(value)


_prob = st.floats(0.0, 1.0)


@settings(deadline=None, max_examples=30)
@given(
    st.lists(
        st.tuples(
            st.integers(1, 3),
            st.integers(1, 10_000),
            st.one_of(st.just(math.nan), _prob),
            _prob,
            _prob,
            _prob,
            st.integers(0, 2**40),
        ),
        max_size=12,
    )
)
def test_history_csv_round_trips(tmp_path_factory: pytest.TempPathFactory, rows: list) -> None:
    records = [PauseRecord(*r) for r in sorted(rows, key=lambda r: r[0])]
    path = tmp_path_factory.mktemp("h")
    write_history(path, records)
    h = read_history(path / "history.csv")
    assert list(h["level"]) == [r.level for r in records]
    assert list(h["episode"]) == [r.episode for r in records]
    assert list(h["q_updates"]) == [r.q_updates for r in records]
    for name in ("policy_change", "success", "success_low", "success_high"):
        np.testing.assert_array_equal(h[name], [getattr(r, name) for r in records])  # exact


def test_summary_records_the_versions_its_model_depends_on() -> None:
    """numpy/scipy/numba always; NeuralFoil's run also neuralfoil's and aerosandbox's."""
    import dataclasses

    result = make_result()
    versions = summary_dict(result)["versions"]
    assert {"morphq", "python", "numpy", "scipy", "numba", "platform"} <= set(versions)
    assert "neuralfoil" not in versions and "aerosandbox" not in versions
    nf = with_overrides(CONFIG, ["aero.model=neuralfoil", "aero.reynolds=1e6"])
    versions = summary_dict(dataclasses.replace(result, config=nf))["versions"]
    assert {"neuralfoil", "aerosandbox"} <= set(versions)


def test_write_run_cut_short_leaves_no_run_file(tmp_path: Path, monkeypatch) -> None:
    """A write stopped before summary.json (here by an error) leaves only the hidden staging
    folder, which the next write replaces; no run file lands in the directory."""
    import morphq.experiment.store.write as rundir

    result = make_result()
    real = rundir.write_summary

    def killed(*args: Any, **kwargs: Any) -> Path:
        raise KeyboardInterrupt

    monkeypatch.setattr(rundir, "write_summary", killed)
    with pytest.raises(KeyboardInterrupt):
        rundir.write_run(tmp_path / "r", result)
    assert rundir.run_files(tmp_path / "r") == []
    assert (tmp_path / "r" / rundir.STAGING_NAME).is_dir()
    monkeypatch.setattr(rundir, "write_summary", real)
    paths = rundir.write_run(tmp_path / "r", result)
    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == sorted(
        p.name for p in paths.values()
    )
    assert all(p.parent == tmp_path / "r" for p in paths.values())
