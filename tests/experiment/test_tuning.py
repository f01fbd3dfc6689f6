"""Tests of morphq.experiment.studies.tuning and ``morphq tune``: best trial, determinism, feasibility, resuming.

Every trial runs a tiny configuration (the tuned settings on two levels of a few tens of
nodes, 40 panels, 300 episodes per level; ~10 ms a run), so a 4-trial study over two seeds
takes well under a second. The references are independent of the tuner: costs are recomputed
from :func:`morphq.experiment.studies.study.run_one` summaries, feasibility from their stop reasons and
end-to-end successes.
"""

from __future__ import annotations

import dataclasses
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("optuna")

import optuna

import morphq.experiment.studies.tuning
from morphq.airfoil.config import ExperimentConfig
from morphq.cli import main
from morphq.experiment.config import load_config, with_overrides
from morphq.experiment.studies.study import run_one
from morphq.experiment.studies.trials import (
    COST_FIGURES,
    TuningResult,
    format_trials,
    objective_weights,
    parse_bounds,
)
from morphq.experiment.studies.tuning import tune_nodes

TINY_SET = [
    "grid.nodes=[20, 40]",
    "multiresolution.levels=2",
    "aero.panels=40",
    "learning.episodes=300",
]
SEEDS = (0, 1)
BOUNDS = ((8, 40), (10, 80))


@pytest.fixture(scope="module")
def tiny() -> ExperimentConfig:
    return with_overrides(load_config("tuned"), TINY_SET)


@pytest.fixture(scope="module")
def study4(tiny: ExperimentConfig) -> TuningResult:
    return tune_nodes(tiny, seeds=SEEDS, trials=4, bounds=BOUNDS)


def _reference(config: ExperimentConfig, nodes: tuple[int, ...]) -> tuple[float, bool]:
    """Median cost and feasibility of ``nodes``, straight from run_one summaries."""
    cfg = with_overrides(config, [f"grid.nodes={list(nodes)}"])
    runs = [run_one(cfg, s) for s in SEEDS]
    cost = float(np.median([r["total_episodes"] + r["aero_evaluations"] for r in runs]))
    feasible = all(
        len(r["levels"]) == 2
        and all(lv["stop_reason"] == "converged" for lv in r["levels"])
        and r["end_to_end_success"] is not None
        and r["end_to_end_success"] >= 0.98
        for r in runs
    )
    return cost, feasible


def test_trials_costs_and_best(tiny: ExperimentConfig, study4: TuningResult) -> None:
    assert [t.number for t in study4.trials] == [0, 1, 2, 3]
    for t in study4.trials:
        assert all(lo <= n <= hi for n, (lo, hi) in zip(t.nodes, BOUNDS, strict=True))
        assert (t.cost, t.feasible) == _reference(tiny, t.nodes)
    feasible = [t for t in study4.trials if t.feasible]
    assert feasible, "the tiny study should have a feasible trial"
    assert study4.best_cost == min(t.cost for t in feasible)
    best = next(t for t in study4.trials if t.number == study4.best_number)
    assert best.feasible and best.nodes == study4.best_nodes
    assert study4.best_config is not None
    assert study4.best_config.grid.nodes == study4.best_nodes
    assert "*" in format_trials(study4).splitlines()[1 + study4.trials.index(best)]


def test_same_sampler_seed_same_trials(tiny: ExperimentConfig, study4: TuningResult) -> None:
    again = tune_nodes(tiny, seeds=SEEDS, trials=4, bounds=BOUNDS)
    assert again.trials == study4.trials
    other = tune_nodes(tiny, seeds=SEEDS, trials=4, bounds=BOUNDS, sampler_seed=1)
    assert [t.nodes for t in other.trials] != [t.nodes for t in study4.trials]


def test_tpe_phase_is_deterministic(tiny: ExperimentConfig) -> None:
    # past the random start-up trials, so TPE's own modelling is exercised too
    kw = {"seeds": (0,), "trials": 5, "bounds": BOUNDS, "startup_trials": 2}
    a = tune_nodes(tiny, **kw)  # type: ignore[arg-type]
    b = tune_nodes(tiny, **kw)  # type: ignore[arg-type]
    assert a.trials == b.trials


def test_failing_levels_are_infeasible(tiny: ExperimentConfig, tmp_path: Path) -> None:
    # 100 episodes with pauses every 100: every level stops by its budget, never converged
    budget = with_overrides(tiny, ["learning.episodes=100"])
    storage = f"sqlite:///{tmp_path / 'inf.db'}"
    res = tune_nodes(budget, seeds=SEEDS, trials=3, bounds=BOUNDS, storage=storage)
    assert res.best_number is None and res.best_nodes is None and res.best_config is None
    for t in res.trials:
        assert not t.feasible
        assert t.unconverged_fraction == 1.0
        # a level stopped by its budget, or never run (the coarser level left no pseudogoal)
        assert all(set(r) <= {"budget", "no_pseudogoals"} for r in t.stop_reasons), t
    assert any(r == ("budget", "budget") for t in res.trials for r in t.stop_reasons)
    # Optuna sees the violation through its constraints, not through a penalised value
    study = optuna.load_study(study_name=res.study_name, storage=storage)
    for ft, t in zip(study.trials, res.trials, strict=True):
        cons = {k: v for k, v in ft.system_attrs.items() if k.startswith("constraint")}
        assert cons, ft.system_attrs
        assert ft.values[0] == t.cost == _reference(budget, t.nodes)[0]


def test_unreachable_success_is_infeasible(tiny: ExperimentConfig, study4: TuningResult) -> None:
    # only trials at 100 % end-to-end success on every seed stay feasible
    res = tune_nodes(tiny, seeds=SEEDS, trials=4, bounds=BOUNDS, min_success=1.0)
    for t in res.trials:
        ok = all(v is not None and v >= 1.0 for v in t.end_to_end)
        assert t.feasible == (ok and t.unconverged_fraction == 0.0)
        assert t.success_shortfall == pytest.approx(1.0 - min(v or 0.0 for v in t.end_to_end))


def test_weighted_objective(tiny: ExperimentConfig, study4: TuningResult) -> None:
    res = tune_nodes(
        tiny,
        seeds=SEEDS,
        trials=2,
        bounds=BOUNDS,
        objective={"total_episodes": 0.5, "total_nodes": 2.0},
    )
    for t in res.trials:
        cfg = with_overrides(tiny, [f"grid.nodes={list(t.nodes)}"])
        runs = [run_one(cfg, s) for s in SEEDS]
        expected = np.median([0.5 * r["total_episodes"] + 2.0 * r["total_nodes"] for r in runs])
        assert t.cost == pytest.approx(expected)
    assert objective_weights("episodes") == {"total_episodes": 1.0}


def test_resume_continues_trial_count(
    tiny: ExperimentConfig, study4: TuningResult, tmp_path: Path
) -> None:
    storage = f"sqlite:///{tmp_path / 'study.db'}"
    first = tune_nodes(tiny, seeds=SEEDS, trials=2, bounds=BOUNDS, storage=storage)
    assert [t.number for t in first.trials] == [0, 1]
    resumed = tune_nodes(tiny, seeds=SEEDS, trials=4, bounds=BOUNDS, storage=storage)
    assert [t.number for t in resumed.trials] == [0, 1, 2, 3]
    assert resumed.trials == study4.trials  # the same as an uninterrupted study
    done = tune_nodes(tiny, seeds=SEEDS, trials=4, bounds=BOUNDS, storage=storage)
    assert done.trials == study4.trials  # nothing left to run
    with pytest.raises(ValueError, match="tunes a different seeds"):
        tune_nodes(tiny, seeds=(0,), trials=5, bounds=BOUNDS, storage=storage)


def test_interrupted_trial_is_failed_and_rerun(
    tiny: ExperimentConfig, study4: TuningResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    storage = f"sqlite:///{tmp_path / 'int.db'}"
    calls = 0

    def interrupting(config: ExperimentConfig, seed: int, out: str | None = None) -> dict:
        nonlocal calls
        calls += 1
        if calls == 5:  # the first seed of trial 2
            raise KeyboardInterrupt
        return run_one(config, seed, out)

    monkeypatch.setattr(morphq.experiment.studies.tuning, "run_one", interrupting)
    with pytest.raises(KeyboardInterrupt):
        tune_nodes(tiny, seeds=SEEDS, trials=4, bounds=BOUNDS, storage=storage)
    monkeypatch.undo()
    study = optuna.load_study(study_name="morphq-tune-tuned", storage=storage)
    assert [t.state.name for t in study.trials] == ["COMPLETE", "COMPLETE", "FAIL"]
    resumed = tune_nodes(tiny, seeds=SEEDS, trials=4, bounds=BOUNDS, storage=storage)
    assert [t.nodes for t in resumed.trials] == [t.nodes for t in study4.trials]
    assert [t.cost for t in resumed.trials] == [t.cost for t in study4.trials]


def test_knobs_are_searched_with_the_nodes(tiny: ExperimentConfig, tmp_path: Path) -> None:
    knobs = {"learning.discount": (0.9, 0.99), "learning.max_steps": (50, 200)}
    res = tune_nodes(tiny, seeds=(0,), trials=3, bounds=BOUNDS, knobs=knobs)
    for t in res.trials:
        values = dict(t.knobs)
        assert 0.9 <= values["learning.discount"] <= 0.99
        assert isinstance(values["learning.max_steps"], int)
        assert 50 <= values["learning.max_steps"] <= 200
        cfg = with_overrides(
            tiny,
            [
                f"grid.nodes={list(t.nodes)}",
                f"learning.discount={values['learning.discount']!r}",
                f"learning.max_steps={values['learning.max_steps']}",
            ],
        )
        run = run_one(cfg, 0)
        assert t.cost == run["total_episodes"] + run["aero_evaluations"]
    assert res.best_config is not None and res.best_knobs is not None
    assert res.best_config.learning.discount == res.best_knobs["learning.discount"]
    assert res.best_config.learning.max_steps == res.best_knobs["learning.max_steps"]
    assert "learning.discount" in format_trials(res).splitlines()[0]
    # the knobs are part of what a stored study tunes
    storage = f"sqlite:///{tmp_path / 'k.db'}"
    tune_nodes(tiny, seeds=(0,), trials=1, bounds=BOUNDS, knobs=knobs, storage=storage)
    with pytest.raises(ValueError, match="tunes a different knobs"):
        tune_nodes(tiny, seeds=(0,), trials=2, bounds=BOUNDS, storage=storage)


@pytest.mark.parametrize(
    ("knobs", "exc", "match"),
    [
        ({"grid.nodes": (2, 3)}, ValueError, "other than grid.nodes .* got 'grid.nodes'"),
        ({"multiresolution.levels": (2, 3)}, ValueError, "got 'multiresolution.levels'"),
        ({"learning.nope": (1, 2)}, ValueError, "scalar numeric settings .* 'learning.nope'"),
        ({"grid.method": (1, 2)}, ValueError, r"got 'grid.method' \(value 'halton'\)"),
        ({"learning.discount": (0.99, 0.9)}, ValueError, "lo <= hi, got 0.99:0.9"),
        ({"learning.discount": (0.9, 1.5)}, ValueError, r"learning.discount must be in \[0, 1\)"),
        ({"learning.max_steps": (1.5, 3)}, TypeError, r"knob learning.max_steps \(lo\) must be"),
        ({"learning.discount": (0.9,)}, ValueError, "must be \\(lo, hi\\)"),
    ],
)
def test_bad_knobs(tiny: ExperimentConfig, knobs: dict, exc: type[Exception], match: str) -> None:
    with pytest.raises(exc, match=match):
        tune_nodes(tiny, seeds=SEEDS, trials=1, bounds=BOUNDS, knobs=knobs)


def test_parse_knobs() -> None:
    from morphq.commands.tune import parse_knobs

    assert parse_knobs(["learning.discount=0.9:0.99", "learning.max_steps=50:200"]) == {
        "learning.discount": (0.9, 0.99),
        "learning.max_steps": (50, 200),
    }
    assert isinstance(parse_knobs(["learning.max_steps=50:200"])["learning.max_steps"][0], int)
    for bad in ["learning.discount", "learning.discount=0.9", "=1:2", "x=a:b"]:
        with pytest.raises(ValueError, match=r"--knob takes section\.key=lo:hi"):
            parse_knobs([bad])


def test_foreign_study_is_refused(tiny: ExperimentConfig, tmp_path: Path) -> None:
    storage = f"sqlite:///{tmp_path / 'foreign.db'}"
    foreign = optuna.create_study(storage=storage, study_name="mine")
    foreign.optimize(lambda t: t.suggest_float("x", 0, 1), n_trials=1)
    with pytest.raises(ValueError, match=r"'mine' in sqlite.* holds trials not made by morphq"):
        tune_nodes(tiny, seeds=SEEDS, trials=1, bounds=BOUNDS, storage=storage, study_name="mine")


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"bounds": ((8, 40),)}, ValueError, r"one \(lo, hi\) per level: .* 2 levels, got 1"),
        ({"bounds": ((40, 8), (10, 80))}, ValueError, "level 1 must have lo <= hi, got 40:8"),
        ({"bounds": ((1, 8), (10, 80))}, ValueError, r"level 1 \(lo\) must be an integer in \[2"),
        ({"bounds": ((2.5, 8), (10, 80))}, TypeError, r"level 1 \(lo\) must be an integer"),
        ({"trials": 0}, ValueError, r"trials must be an integer in \[1"),
        ({"seeds": ()}, ValueError, "at least one seed"),
        ({"seeds": (1, 1)}, ValueError, "must not repeat"),
        ({"min_success": 1.5}, ValueError, "min_success"),
        ({"objective": "speed"}, ValueError, "objective must be one of episodes"),
        ({"objective": {"wall_time_s": 1.0}}, ValueError, "figures must be among total_ep"),
        ({"objective": {"total_nodes": -1.0}}, ValueError, "weight of total_nodes"),
        ({"objective": {"total_nodes": 0.0}}, ValueError, "at least one positive weight"),
    ],
)
def test_bad_input(tiny: ExperimentConfig, kwargs: dict, exc: type[Exception], match: str) -> None:
    args: dict = {"seeds": SEEDS, "trials": 1, "bounds": BOUNDS, **kwargs}
    with pytest.raises(exc, match=match):
        tune_nodes(tiny, **args)


def test_parse_bounds() -> None:
    assert parse_bounds("50:400, 100:800,200:3000") == ((50, 400), (100, 800), (200, 3000))
    for bad in ["", "50", "50-400", "a:b", "50:400,"]:
        with pytest.raises(ValueError, match="bounds must be lo:hi"):
            parse_bounds(bad)
    with pytest.raises(ValueError, match="lo <= hi, got 400:50"):
        parse_bounds("400:50")
    assert set(COST_FIGURES) >= {"total_episodes", "aero_evaluations"}


def _cli(tmp_path: Path, *extra: str) -> list[str]:
    args = ["tune", "--config", "tuned", "--seeds", "0-1", "--trials", "4"]
    for item in TINY_SET:
        args += ["--set", item]
    return [*args, "--bounds", "8:40,10:80", "--out", str(tmp_path / "out"), *extra]


def test_cli_writes_tuning_json_and_loadable_best_toml(
    tiny: ExperimentConfig,
    study4: TuningResult,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(_cli(tmp_path)) == 0
    captured = capsys.readouterr()
    progress = [ln for ln in captured.err.splitlines() if ln.startswith("[")]
    assert len(progress) == 4 and progress[0].startswith("[1/4] trial 0: nodes [")
    assert f"best: trial {study4.best_number}" in captured.out
    doc = json.loads((tmp_path / "out" / "tuning.json").read_text())
    assert [t["nodes"] for t in doc["trials"]] == [list(t.nodes) for t in study4.trials]
    assert doc["best"] == {
        "number": study4.best_number,
        "nodes": list(study4.best_nodes or ()),
        "knobs": {},
        "cost": study4.best_cost,
    }
    best = load_config(tmp_path / "out" / "best.toml")
    assert study4.best_config is not None
    # named after the study: `morphq learn --config best.toml` writes runs/morphq-tune-tuned-seed0
    assert best.name == "morphq-tune-tuned"
    assert best == dataclasses.replace(study4.best_config, name="morphq-tune-tuned")
    runs = [run_one(best, s) for s in SEEDS]
    assert np.median([r["total_episodes"] + r["aero_evaluations"] for r in runs]) == (
        study4.best_cost
    )


def test_cli_no_feasible_trial(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main([*_cli(tmp_path, "--quiet"), "--set", "learning.episodes=100", "--trials", "2"])
    assert code == 1
    out = capsys.readouterr()
    assert "no feasible trial among 2" in out.out and out.err == ""
    assert (tmp_path / "out" / "tuning.json").is_file()
    assert not (tmp_path / "out" / "best.toml").exists()
    # an earlier tuning's best.toml in --out is not this tuning's best: removed, and said so
    (tmp_path / "out" / "best.toml").write_text('name = "earlier"\n')
    code = main([*_cli(tmp_path, "--quiet"), "--set", "learning.episodes=100", "--trials", "2"])
    assert code == 1
    assert "removed the earlier one" in capsys.readouterr().out
    assert json.loads((tmp_path / "out" / "tuning.json").read_text())["best"] is None
    assert not (tmp_path / "out" / "best.toml").exists()


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        (["--bounds", "8:40"], "--bounds must give one lo:hi per level: .* 2 levels, got 1"),
        (["--bounds", "8-40,10-80"], "bounds must be lo:hi node counts"),
        (["--bounds", "40:8,10:80"], "lo <= hi, got 40:8"),
        (["--trials", "0"], r"--trials must be an integer in \[1"),
        (["--objective", "total_episodes=x"], "--objective weights must be figure=number"),
        (["--seeds", "x"], "--seeds must be integers >= 0"),
    ],
)
def test_cli_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], match: str
) -> None:
    assert main([*_cli(tmp_path), *extra]) == 2
    err = capsys.readouterr().err
    assert err.startswith("morphq tune: error: ")
    assert len(err.strip().splitlines()) == 1
    assert re.search(match, err), err


def test_cli_without_optuna(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "optuna", None)  # import optuna raises ImportError
    assert main(_cli(tmp_path)) == 2
    err = capsys.readouterr().err
    assert "pip install 'morphq[tune]'" in err and err.startswith("morphq tune: error: ")
    with pytest.raises(ImportError, match=r"pip install 'morphq\[tune\]'"):
        tune_nodes(
            with_overrides(load_config("tuned"), TINY_SET), seeds=SEEDS, trials=1, bounds=BOUNDS
        )
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_process_pool_gives_the_same_trials(tiny: ExperimentConfig, study4: TuningResult) -> None:
    # slow only for the spawned workers' start-up (imports and numba cache loads)
    pooled = tune_nodes(tiny, seeds=SEEDS, trials=4, bounds=BOUNDS, jobs=2)
    assert pooled.trials == study4.trials


def test_a_failed_seed_makes_the_trial_infeasible_not_a_key_error() -> None:
    """One seed's run failing (run_one's {"failed": ...}) gives the worst cost and no success."""
    from morphq.experiment.studies.trials import cost_ceiling, trial_cost

    ok = {
        "seed": 0,
        "total_episodes": 300,
        "aero_evaluations": 200,
        "end_to_end_success": 1.0,
        "levels": [{"stop_reason": "converged"}] * 2,
    }
    failed = {"seed": 1, "failed": "no level-1 node reaches the goal", "levels": []}
    weights = {"total_episodes": 1.0, "aero_evaluations": 1.0}
    ev = trial_cost([ok, failed], 2, weights, ceiling=1e6)
    assert ev["costs"] == [500.0, 500.0]
    assert ev["end_to_end"] == [1.0, 0.0] and ev["unconverged_fraction"] == 0.5
    assert ev["failed"] == [{"seed": 1, "error": "no level-1 node reaches the goal"}]
    every = trial_cost([failed], 2, weights, ceiling=1e6)
    assert every["costs"] == [1e6] and every["unconverged_fraction"] == 1.0
    config = load_config()
    assert cost_ceiling(config, weights) == config.episode_budget() + sum(config.grid.nodes)


@pytest.mark.parametrize(
    "argv",
    [
        ["--knob", "zzz"],
        ["--knob", "learning.zzz=0:1"],
        ["--knob", "learning.discount=0.99:0.9"],
        ["--knob", "learning.max_steps=1.5:3"],
        ["--objective", "a=b"],
        ["--objective", "nosuch"],
    ],
)
def test_a_bad_knob_or_objective_is_refused_before_the_kernels_compile(
    argv: list[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """On a cold cache the compile notice came first: two lines on stderr, not one."""
    import morphq.experiment.compiling

    def compile_first(*args: object, **kwargs: object) -> None:
        raise AssertionError("the kernels were prepared before the arguments were checked")

    monkeypatch.setattr(morphq.experiment.compiling, "prepare_for", compile_first)
    assert main(["tune", *argv, "--trials", "1", "--out", str(tmp_path / "t")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("morphq tune: error: "), err
    assert not (tmp_path / "t").exists()


@pytest.mark.parametrize("storage", ["", "sqlite://", "file"], ids=["none", "memory", "file"])
def test_cli_a_full_disk_at_the_end_keeps_the_results(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    storage: str,
) -> None:
    """The disk fills when tuning.json is written, after the trials: the table and the best
    are on stdout already (they were printed only after the write, so an hour of trials was
    lost), then one line naming the file and the errno, exit 2, nothing in --out; with
    --storage the line says where the trials are, and rerunning reads them back without
    running one again (an in-memory sqlite:// keeps nothing: not said to)."""
    from doubles import full_disk_under

    db = tmp_path / "tune.db"
    url = f"sqlite:///{db}" if storage == "file" else storage
    argv = [*_cli(tmp_path, "--trials", "2"), *(["--storage", url] if url else [])]
    out_dir = tmp_path / "out"
    full_disk_under(monkeypatch, out_dir)
    assert main(argv) == 2
    failed = capsys.readouterr()
    assert "best: trial " in failed.out, failed  # printed before the write
    assert not out_dir.exists()
    lines = failed.err.splitlines()
    assert len([ln for ln in lines if ln.startswith("[")]) == 2  # the trials ran
    err = [ln for ln in lines if not ln.startswith("[")]
    assert len(err) == 1, failed.err
    assert re.match(
        rf"morphq tune: error: --out: cannot write '{re.escape(str(out_dir))}/"
        r"(tuning\.json|best\.toml)': No space left on device \[ENOSPC\]; ",
        err[0],
    ), err
    assert (f"kept in {url}: rerun" in err[0]) == (storage == "file"), err
    assert ("only copy" in err[0]) == (storage != "file"), err
    if storage != "file":
        return
    monkeypatch.undo()
    assert main(argv) == 0
    again = capsys.readouterr()
    assert not [ln for ln in again.err.splitlines() if ln.startswith("[")]  # no trial rerun
    assert again.out.startswith(failed.out) and again.out[len(failed.out) :].startswith("wrote ")
    doc = json.loads((out_dir / "tuning.json").read_text())
    rows = [re.match(r"\s*(\d+)\*?\s+\[", ln) for ln in failed.out.splitlines()]
    printed = [int(m.group(1)) for m in rows if m]
    assert [t["number"] for t in doc["trials"]] == printed == [0, 1]


def test_cli_keeps_another_tunings_results_unless_forced(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A second tuning into the same --out replaced the first one's tuning.json without a word;
    a tuning into a run directory wrote beside the run's files. The same study (rerun, or
    resumed from --storage) still writes over its own results."""
    out = tmp_path / "out"
    assert main(_cli(tmp_path, "--trials", "1", "-q")) == 0
    first = (out / "tuning.json").read_bytes()
    assert main(_cli(tmp_path, "--trials", "1", "-q")) == 0  # the same study: rerun
    capsys.readouterr()
    assert main(_cli(tmp_path, "--trials", "1", "-q", "--study-name", "other")) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "another tuning" in err and "--force" in err, err
    assert (out / "tuning.json").read_bytes() == first
    assert main(_cli(tmp_path, "--trials", "1", "-q", "--study-name", "other", "--force")) == 0
    assert json.loads((out / "tuning.json").read_text())["study_name"] == "other"
    run = tmp_path / "run"
    run.mkdir()
    (run / "summary.json").write_text("{}")
    argv = _cli(tmp_path, "--trials", "1", "-q", "--force")
    argv[argv.index("--out") + 1] = str(run)
    assert main(argv) == 2
    assert "holds a run, goal set or study" in capsys.readouterr().err
    assert sorted(p.name for p in run.iterdir()) == ["summary.json"]
