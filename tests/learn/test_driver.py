"""Tests of morphq.learn.driver: regions, carry-over, and run_experiment's contract (determinism,
resume, stopping rules, error handling) with an analytic stand-in for the aerodynamic model."""

from __future__ import annotations

import dataclasses
import math
import pickle
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from doubles import LinearAero, small_config
from morphq.airfoil.config import ProblemConfig
from morphq.airfoil.problem import run_experiment
from morphq.experiment.config import load_config
from morphq.grid.regions import node_spacing
from morphq.learn.config import GoalConfig
from morphq.learn.records import LevelResult, NullObserver, PauseRecord, RunState
from morphq.learn.refine import carry_over, idw_interpolate, next_region, spacing_ratio


class Recorder(NullObserver):
    def __init__(self) -> None:
        self.states: list[RunState] = []
        self.records: list[PauseRecord] = []
        self.started: list[tuple[int, int, int, float]] = []
        self.finished: list[LevelResult] = []

    def level_started(self, level: int, nodes: int, budget: int, goal_range: float) -> None:
        self.started.append((level, nodes, budget, goal_range))

    def paused(self, state: RunState, record: PauseRecord) -> None:
        self.states.append(state)
        self.records.append(record)

    def level_finished(self, result: LevelResult) -> None:
        self.finished.append(result)


def same_levels(a: tuple[LevelResult, ...], b: tuple[LevelResult, ...]) -> None:
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        for f in dataclasses.fields(LevelResult):
            u, v = getattr(x, f.name), getattr(y, f.name)
            if f.name in ("wall_time_s", "aero_evaluations"):
                continue
            if isinstance(u, np.ndarray):
                assert np.array_equal(u, v), f.name
            elif isinstance(u, float) and math.isnan(u):
                assert math.isnan(v), f.name
            elif f.name == "history":
                assert len(u) == len(v)
                for r, s in zip(u, v, strict=True):
                    assert dataclasses.astuple(r) == pytest.approx(
                        dataclasses.astuple(s), nan_ok=True
                    )
            else:
                assert u == v, f.name


# --------------------------------------------------------------------------- regions


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 10_000), margin=st.floats(0.01, 3.0), n=st.integers(5, 500))
def test_next_region_inside_domain_and_contains_pseudogoals(
    seed: int, margin: float, n: int
) -> None:
    rng = np.random.default_rng(seed)
    lower, upper = np.array([10.0, 0.0]), np.array([18.0, 5.0])
    region = np.stack([lower + rng.random(2) * 2, upper - rng.random(2) * 2])
    nodes = region[0] + rng.random((n, 2)) * (region[1] - region[0])
    goal = np.zeros(n, dtype=bool)
    goal[rng.choice(n, size=rng.integers(1, 5), replace=False)] = True
    pts = nodes[goal]
    r = next_region(SimpleNamespace(nodes=nodes, goal=goal, region=region), lower, upper, margin)
    assert np.all(r[0] >= lower) and np.all(r[1] <= upper)
    assert np.all(pts >= r[0]) and np.all(pts <= r[1])
    # the widening is margin node spacings of the level, unless D clips it
    sp = node_spacing(n, region[0], region[1])
    assert np.allclose(r[0], np.maximum(pts.min(axis=0) - margin * sp, lower))
    assert np.allclose(r[1], np.minimum(pts.max(axis=0) + margin * sp, upper))


def test_spacing_ratio_by_hand() -> None:
    old = np.array([[0.0, 0.0], [4.0, 2.0]])
    new = np.array([[0.0, 0.0], [2.0, 1.0]])
    assert spacing_ratio(100, old, 100, new) == pytest.approx(0.5)
    assert spacing_ratio(100, old, 400, old) == pytest.approx(0.5)


# --------------------------------------------------------------------------- carry-over


def test_idw_reproduces_values_at_old_nodes_and_constants() -> None:
    rng = np.random.default_rng(1)
    old = rng.random((50, 2))
    vals = rng.normal(size=(50, 4))
    mask = np.ones((50, 4), dtype=bool)
    out = idw_interpolate(old, vals, mask, old[[3, 10, 49]], k=4)
    assert np.array_equal(out, vals[[3, 10, 49]])
    const = np.full((50, 4), 2.5)
    anywhere = rng.random((30, 2))
    assert np.allclose(idw_interpolate(old, const, mask, anywhere, k=6), 2.5, rtol=0, atol=1e-14)


def test_idw_weights_by_hand_and_masks_unknown_entries() -> None:
    old = np.array([[0.0], [1.0], [3.0]])
    vals = np.array([[1.0, 7.0], [3.0, 9.0], [100.0, 100.0]])
    mask = np.array([[True, False], [True, True], [True, True]])
    out = idw_interpolate(old, vals, mask, np.array([[0.25]]), k=2)
    # weights 1/0.25**2 = 16 and 1/0.75**2 = 16/9: (16*1 + 16/9*3) / (16 + 16/9) = 1.2
    assert out[0, 0] == pytest.approx(1.2, abs=1e-14)
    assert out[0, 1] == pytest.approx(9.0, abs=1e-14)  # node 0's entry is unknown
    none_known = idw_interpolate(old, vals, np.zeros((3, 2), bool), np.array([[0.5]]), k=2)
    assert none_known.tolist() == [[0.0, 0.0]]


def test_carry_over_schemes() -> None:
    lower, upper = np.array([0.0, 0.0]), np.array([2.0, 4.0])
    rng = np.random.default_rng(3)
    old = lower + rng.random((40, 2)) * (upper - lower)
    q = rng.normal(size=(40, 4))
    nb = rng.integers(-1, 40, size=(40, 4))
    goal = np.zeros(40, bool)
    goal[5] = True
    new = np.vstack([old[[0, 5, 7]], lower + rng.random((10, 2)) * (upper - lower)])
    level = SimpleNamespace(nodes=old, q=q, neighbors=nb, goal=goal)  # what carry_over reads
    idw = carry_over("idw", level, new, lower, upper, k=4)
    for row, s in enumerate([0, 5, 7]):
        for a in range(4):
            if goal[s]:
                assert idw[row, a] == 0.0  # a pseudogoal's value is 0
            elif nb[s, a] >= 0:
                assert idw[row, a] == q[s, a]  # reproduced at an old node
    assert np.array_equal(carry_over("zero", level, new, lower, upper), np.zeros((13, 4)))
    scaled = carry_over("scaled", level, new, lower, upper, k=4, ratio=0.25)
    assert np.allclose(scaled, 0.25 * idw, rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="scheme must be one of"):
        carry_over("cubic", level, new, lower, upper)


# --------------------------------------------------------------------------- the driver


@pytest.fixture(scope="module")
def reference() -> tuple[object, Recorder]:
    rec = Recorder()
    return run_experiment(small_config(), 3, observer=rec, aero=LinearAero()), rec


def test_run_structure_regions_and_totals(reference: tuple) -> None:
    result, rec = reference
    cfg = result.config
    lower, upper = np.array(cfg.problem.lower), np.array(cfg.problem.upper)
    assert len(result.levels) == 3
    assert [s[0] for s in rec.started] == [1, 2, 3]
    assert [s[3] for s in rec.started] == pytest.approx(list(cfg.goal_ranges()))
    prev = None
    for lev in result.levels:
        assert np.all(lev.region[0] >= lower) and np.all(lev.region[1] <= upper)
        assert np.all(lev.nodes >= lev.region[0]) and np.all(lev.nodes <= lev.region[1])
        if prev is not None:
            pg = prev.nodes[prev.goal]
            assert np.all(pg >= lev.region[0]) and np.all(pg <= lev.region[1])
        assert lev.pseudogoals == int(lev.goal.sum()) > 0
        assert np.array_equal(lev.goal, np.abs(lev.values - 0.3) <= lev.goal_range)
        assert lev.stop_reason in ("converged", "budget")
        assert lev.episodes == lev.history[-1].episode
        assert lev.q_updates == lev.history[-1].q_updates
        assert np.all(lev.neighbors[lev.noted] < 0)
        prev = lev
    assert result.total_nodes == 60 + 80 + 120
    assert result.total_state_action_pairs == 4 * 260  # eq. (5): 2N sum v_j
    assert result.total_episodes == sum(lev.episodes for lev in result.levels)
    assert result.aero_evaluations == 260
    assert 0.0 <= result.end_to_end_low <= result.end_to_end_success <= result.end_to_end_high
    assert result.end_to_end_trials == 10_000


def test_stopping_rules_as_defined(reference: tuple) -> None:
    result, _ = reference
    st = result.config.stopping
    for lev in result.levels:
        h = lev.history
        assert math.isnan(h[0].policy_change)  # the first pause only stores pi_1
        assert h[0].episode == st.pause_every
        for rec in h[:-1]:  # no earlier pause met both criteria
            assert not (rec.policy_change < st.policy_change and rec.success >= st.success)
        last = h[-1]
        met = last.policy_change < st.policy_change and last.success >= st.success
        assert lev.stop_reason == ("converged" if met else "budget")
        if lev.stop_reason == "budget":
            assert lev.episodes == result.config.learning.episodes
        first = next((r.episode for r in h if r.success >= st.success), None)
        assert lev.first_success_episode == first
        assert lev.success_method == "monte_carlo"
        assert lev.success_low <= lev.success <= lev.success_high


def test_first_pause_never_stops_a_level() -> None:
    # exact success with a generous budget: level 1 succeeds at once but must pause twice
    cfg = small_config("stopping.exact=true", "stopping.policy_change=1.0")
    res = run_experiment(cfg, 0, aero=LinearAero())
    lev = res.levels[0]
    assert lev.history[0].success >= 0.98 or lev.episodes > 20
    assert lev.episodes >= 2 * cfg.stopping.pause_every
    assert lev.success_method == "exact" and lev.success_low == lev.success == lev.success_high


def test_same_seed_identical_and_other_seed_differs(reference: tuple) -> None:
    result, _ = reference
    again = run_experiment(small_config(), 3, aero=LinearAero())
    same_levels(result.levels, again.levels)
    assert again.end_to_end_success == result.end_to_end_success
    other = run_experiment(small_config(), 4, aero=LinearAero())
    assert not np.array_equal(other.levels[0].q, result.levels[0].q)


def test_resume_from_any_pause_equals_uninterrupted(reference: tuple) -> None:
    result, rec = reference
    picks = sorted({0, 1, len(rec.states) // 2, len(rec.states) - 2, len(rec.states) - 1})
    for i in picks:
        state = pickle.loads(pickle.dumps(rec.states[i]))
        resumed = run_experiment(result.config, 3, resume=state, aero=LinearAero())
        same_levels(result.levels, resumed.levels)
        assert resumed.end_to_end_success == result.end_to_end_success
        assert resumed.total_episodes == result.total_episodes


def test_snapshots_are_independent_copies(reference: tuple) -> None:
    _, rec = reference
    a, b = rec.states[0], rec.states[1]
    assert a.level == b.level == 1 and a.episodes == 20 and b.episodes == 40
    assert not np.array_equal(a.q, b.q)
    assert a.rng_state != b.rng_state


def test_partial_observer_and_exact_mode() -> None:
    class OnlyPauses:
        def __init__(self) -> None:
            self.n = 0

        def paused(self, state: RunState, record: PauseRecord) -> None:
            self.n += 1

    obs = OnlyPauses()
    cfg = small_config("stopping.exact=true")
    res = run_experiment(cfg, 2, observer=obs, aero=LinearAero())  # type: ignore[arg-type]
    assert obs.n == sum(len(lev.history) for lev in res.levels)
    for lev in res.levels:
        assert lev.success_method == "exact"
        for rec in lev.history:
            assert rec.success_low == rec.success == rec.success_high


def test_no_pseudogoal_past_level_one_stops_with_reason() -> None:
    cfg = small_config("multiresolution.shrink=1e-6")
    res = run_experiment(cfg, 0, aero=LinearAero())
    assert res.levels[-1].stop_reason == "no_pseudogoals"
    assert res.levels[-1].episodes == 0 and len(res.levels) == 2
    assert res.end_to_end_success == 0.0


def test_all_goal_level_is_skipped() -> None:
    cfg = small_config(**{"goal.initial_range": 10.0})
    res = run_experiment(cfg, 0, aero=LinearAero())
    assert res.levels[0].stop_reason == "all_goal" and res.levels[0].episodes == 0


def test_goal_no_node_reaches_is_an_error() -> None:
    cfg = small_config(**{"goal.target": 5.0})
    with pytest.raises(ValueError, match=r"goal.target = 5 \+- goal.initial_range = 0.025.*spans"):
        run_experiment(cfg, 0, aero=LinearAero())


def test_bad_arguments() -> None:
    cfg = small_config()
    with pytest.raises(TypeError, match="config must be an ExperimentConfig"):
        run_experiment({"a": 1}, 0, aero=LinearAero())  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"seed must be an integer >= 0"):
        run_experiment(cfg, -1, aero=LinearAero())
    rec = Recorder()
    run_experiment(
        small_config(**{"grid.nodes": "[30, 40, 50]"}), 1, observer=rec, aero=LinearAero()
    )
    with pytest.raises(ValueError, match="same config and seed"):
        run_experiment(rec.states[0].config, 2, resume=rec.states[0], aero=LinearAero())


def test_cm_goal_and_other_state_axes() -> None:
    base = small_config()
    cfg = dataclasses.replace(
        base,
        problem=ProblemConfig(state=("camber", "incidence"), lower=(0.0, -2.0), upper=(5.0, 6.0)),
        goal=GoalConfig(coefficient="cm", target=-0.05, initial_range=0.005),
    )
    res = run_experiment(cfg, 0, aero=LinearAero())
    for lev in res.levels:
        assert np.allclose(lev.values, -0.025 * lev.nodes[:, 0])  # cm depends on camber only


@pytest.mark.slow
def test_paper_configuration_level_one_as_method_section_9() -> None:
    # METHOD.md section 9: with Table 3, level 1 stops within 200-300 episodes at 100 %
    cfg = load_config()
    res = run_experiment(cfg, 0)
    lev1 = res.levels[0]
    assert lev1.stop_reason == "converged" and lev1.episodes <= 300 and lev1.success == 1.0
    assert [lev.nodes.shape[0] for lev in res.levels] == [181, 359, 2003]
    assert res.total_state_action_pairs == 4 * 2543
    assert all(lev.episodes <= 5000 for lev in res.levels)


# --------------------------------------------------------------------------- per-level learning


def test_identical_per_level_lists_give_exactly_the_scalar_run(reference: tuple) -> None:
    result, rec = reference
    lists = small_config(
        **{
            "learning.learning_rate": "[0.2, 0.2, 0.2]",
            "learning.discount": "[0.7, 0.7, 0.7]",
            "learning.episodes": "[300, 300, 300]",
            "learning.max_steps": "[60, 60, 60]",
        }
    )
    rec2 = Recorder()
    again = run_experiment(lists, 3, observer=rec2, aero=LinearAero())
    same_levels(result.levels, again.levels)
    assert again.end_to_end_success == result.end_to_end_success
    assert again.q_updates == result.q_updates and again.total_episodes == result.total_episodes
    assert rec2.started == rec.started


def test_per_level_discount_changes_only_its_level() -> None:
    base = run_experiment(small_config(), 5, aero=LinearAero())
    # only level 3's discount differs: levels 1 and 2 are bit-identical, level 3 is not
    only3 = run_experiment(
        small_config(**{"learning.discount": "[0.7, 0.7, 0.95]"}), 5, aero=LinearAero()
    )
    same_levels(base.levels[:2], only3.levels[:2])
    assert not np.array_equal(base.levels[2].q, only3.levels[2].q)
    # only level 2's: level 1 identical, level 2 learned differently; level 3's nodes (set by
    # level 2's pseudogoals, not by its learning) are the same
    only2 = run_experiment(
        small_config(**{"learning.discount": "[0.7, 0.95, 0.7]"}), 5, aero=LinearAero()
    )
    same_levels(base.levels[:1], only2.levels[:1])
    assert not np.array_equal(base.levels[1].q, only2.levels[1].q)
    assert np.array_equal(base.levels[2].nodes, only2.levels[2].nodes)


def test_per_level_budgets_and_step_limits_are_used() -> None:
    from morphq.experiment.store.layout import summary_dict

    cfg = small_config(
        **{
            "learning.episodes": "[40, 60, 80]",
            "learning.max_steps": "[60, 1, 60]",
            "stopping.policy_change": "1e-9",  # never met: every level runs its budget
        }
    )
    rec = Recorder()
    res = run_experiment(cfg, 1, observer=rec, aero=LinearAero())
    assert [s[2] for s in rec.started] == [40, 60, 80]  # the budget passed to observers
    assert [lev.episodes for lev in res.levels] == [40, 60, 80]
    assert all(lev.stop_reason == "budget" for lev in res.levels)
    assert summary_dict(res)["episode_budget"] == 180
    # with a step limit of 1 at level 2 an episode makes at most one update (the learner
    # notes a boundary and chooses again, so each episode is at most one move)
    assert res.levels[1].q_updates <= 60
    assert res.levels[0].q_updates > 40


def test_controller_takes_per_level_step_limits() -> None:
    from morphq.learn.controller import HierarchicalController

    sets = {"learning.learning_rate": "1.0", "learning.discount": "0.97"}
    result = run_experiment(
        small_config(**sets, **{"multiresolution.carry_over": "'zero'"}), 3, aero=LinearAero()
    )
    assert result.end_to_end_success > 0.9
    cfg = result.config
    args = (result.levels, cfg.problem.lower, cfg.problem.upper, 0.3, cfg.goal_ranges()[-1])
    scalar = HierarchicalController(*args, 60)
    per = HierarchicalController(*args, [60, 60, 60])
    assert np.array_equal(scalar.node_success, per.node_success)
    assert per.level_max_steps == (60, 60, 60) == scalar.level_max_steps
    # one move at level 1 reaches a pseudogoal from fewer nodes, never from more
    short = HierarchicalController(*args, [1, 60, 60])
    assert short.node_success.sum() < scalar.node_success.sum()
    assert not np.any(short.node_success & ~scalar.node_success)
    with pytest.raises(ValueError, match=r"max_steps must be one int or one per level \(3\)"):
        HierarchicalController(*args, [60, 60])


def test_non_finite_coefficient_names_the_node() -> None:
    """A model that gives NaN at a node (say, unconverged viscous XFOIL) is a clear error."""
    from types import SimpleNamespace

    from morphq.airfoil.problem import run_experiment
    from morphq.experiment.config import load_config

    class HalfBroken:
        evaluations = 0

        def coefficients(self, params):  # type: ignore[no-untyped-def]
            cl = 0.1 * params[:, 1] + 0.01 * params[:, 0]
            cl[3] = np.nan
            self.evaluations += len(params)
            return SimpleNamespace(cl=cl, cm=0 * cl)

    config = load_config(None, ["grid.nodes=[30, 30]", "multiresolution.levels=2"])
    with pytest.raises(
        ValueError, match=r"no finite cl at 1 of 30 nodes \(first: node 3, thickness"
    ):
        run_experiment(config, 0, aero=HalfBroken())
