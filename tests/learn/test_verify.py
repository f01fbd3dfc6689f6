"""Tests of morphq.learn.verify (exact end-to-end verification) and morphq.learn.repair
(failure-driven refinement), against brute force: sampled Voronoi shares, sampled controller success, and the
hierarchical controller of morphq.learn.controller."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from doubles import Level, chain_level
from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import config_to_dict, load_config
from morphq.learn.cells import cell_shares, cell_shares_sampled
from morphq.learn.config import BoxConfig, LearnerConfig, RefineConfig
from morphq.learn.controller import HierarchicalController
from morphq.learn.failures import FAILURE_KINDS
from morphq.learn.mdp import make_mdp
from morphq.learn.proposals import propose_nodes
from morphq.learn.verify import greedy_trace, optimal_misses, verify_controller

L, R = 0, 1


# --------------------------------------------------------------------------- shares


@pytest.mark.parametrize("ndim", [2, 3, 4])
def test_cell_shares_match_brute_force_and_sum_to_one(ndim: int) -> None:
    rng = np.random.default_rng(ndim)
    lower = np.array([10.0, 0.0, 20.0, -1.0][:ndim])
    upper = np.array([18.0, 5.0, 60.0, 4.0][:ndim])
    nodes = lower + rng.random((40, ndim)) * (upper - lower)
    exact = cell_shares(nodes, lower, upper)
    assert exact.sum() == pytest.approx(1.0, abs=1e-9)
    assert np.all(exact > 0)
    samples = 200_000
    sampled = cell_shares_sampled(nodes, lower, upper, samples, np.random.default_rng(99))
    # binomial standard error of each share, 5 sigma
    tol = 5 * np.sqrt(exact * (1 - exact) / samples) + 1e-12
    assert np.all(np.abs(sampled - exact) <= tol)


def test_cell_shares_on_a_lattice_and_on_the_boundary() -> None:
    # a 3 x 3 lattice with nodes on the box's faces and corners: cells are known rectangles
    g = np.array([0.0, 0.5, 1.0])
    nodes = np.array([[x, y] for x in g for y in g])
    shares = cell_shares(nodes, [0.0, 0.0], [1.0, 1.0]).reshape(3, 3)
    w = np.array([0.25, 0.5, 0.25])
    np.testing.assert_allclose(shares, np.outer(w, w), atol=1e-12)


def test_cell_shares_1d_duplicates_and_errors() -> None:
    assert cell_shares([[0.25], [0.5]], [0.0], [1.0]).tolist() == [0.375, 0.625]
    # a repeated node gets nothing (ties go to the smaller index, as in the controller)
    shares = cell_shares([[1.0, 1.0], [3.0, 2.0], [1.0, 1.0]], [0.0, 0.0], [4.0, 4.0])
    assert shares[2] == 0.0 and shares.sum() == pytest.approx(1.0)
    assert cell_shares([[2.0, 2.0]], [0.0, 0.0], [4.0, 4.0]).tolist() == [1.0]
    with pytest.raises(ValueError, match="lower < upper"):
        cell_shares([[1.0, 1.0]], [0.0, 0.0], [0.0, 4.0])


# --------------------------------------------------------------------------- traces


def test_greedy_trace_outcomes() -> None:
    lev = chain_level([0.0, 0.2, 0.4, 0.6, 0.8], [R, R, L, L, R], 0.01, 0.5)
    policy = np.argmax(lev.q, axis=1)
    # 0 -> 1 -> 2 -> 1: a cycle (1, 2)
    outcome, path = greedy_trace(policy, lev, 0, 50)
    assert outcome == 2 and path == [0, 1, 2, 1]
    # 4 moves right into nothing: a dead end
    outcome, path = greedy_trace(policy, lev, 4, 50)
    assert outcome == -1 and path == [4]
    # a step limit before the cycle closes
    outcome, path = greedy_trace(policy, lev, 0, 1)
    assert outcome == 0 and path == [0, 1]
    assert greedy_trace(np.full(5, -1), lev, 3, 5)[0] == -2


# --------------------------------------------------------------------------- verification


def test_verify_classifies_failures_and_weights_them_by_share() -> None:
    g = 0.5
    # level 1 on [0, 1], band 0.5 +- 0.15 holds 0.4 and 0.6; 1.0 walks right into nothing
    lev1 = chain_level([0.0, 0.2, 0.4, 0.6, 0.8, 1.0], [R, R, R, L, L, R], 0.15, g)
    # level 2: band 0.5 +- 0.01 holds no node; 0.45 and 0.55 swap: a straddling 2-cycle
    lev2 = chain_level([0.35, 0.45, 0.55, 0.65], [R, R, L, L], 0.01, g)
    ver = verify_controller([lev1, lev2], [0.0], [1.0], g, 0.01, 100)
    # node 5 (cell [0.9, 1]) dead-ends; every other start reaches level 2 and cycles
    assert ver.end_to_end == 0.0
    kinds = ver.by_kind()
    assert set(kinds) == set(FAILURE_KINDS)
    assert kinds["dead_end"] == pytest.approx(0.1)
    assert kinds["straddling_cycle"] == pytest.approx(0.9)
    cyc = next(f for f in ver.failures if f.kind == "straddling_cycle")
    assert cyc.level == 2 and set(cyc.nodes) == {1, 2}
    d = ver.to_dict([lev1, lev2])
    assert d["failures"][0]["kind"] == "straddling_cycle"
    assert d["failures"][0]["values"] == [0.45, 0.55] or d["failures"][0]["values"] == [0.55, 0.45]


def test_verify_agrees_with_the_controller_and_with_sampling() -> None:
    # random 2-D levels with random Q: many failures of every kind
    from morphq.grid.neighbors import directional_neighbors
    from morphq.learn.mdp import make_mdp

    rng = np.random.default_rng(5)
    lower, upper = np.array([0.0, 0.0]), np.array([2.0, 1.0])
    levels = []
    regions = [np.stack([lower, upper]), np.array([[0.5, 0.2], [1.5, 0.8]])]
    target = 0.5
    for j, (reg, n, gr) in enumerate(zip(regions, (60, 120), (0.1, 0.02), strict=True)):
        nodes = reg[0] + rng.random((n, 2)) * (reg[1] - reg[0])
        values = nodes[:, 0] * 0.4 + nodes[:, 1] * 0.3
        nb = directional_neighbors(nodes, lower, upper)
        mdp = make_mdp(values, nb, target, gr)
        q = rng.normal(size=(n, 4))
        noted = rng.random((n, 4)) < 0.05
        levels.append(Level(nodes, values, nb, q, noted, mdp.goal, gr, reg))
        del j
    ver = verify_controller(levels, lower, upper, target, 0.02, 30)
    ctrl = HierarchicalController(levels, lower, upper, target, 0.02, 30)
    np.testing.assert_array_equal(ver.start_success, ctrl.node_success)
    assert 0.0 < ver.end_to_end < 1.0
    pts = lower + np.random.default_rng(1).random((200_000, 2)) * (upper - lower)
    sampled = float(ctrl.succeeds(pts).mean())
    assert abs(sampled - ver.end_to_end) <= 5 * math.sqrt(0.25 / pts.shape[0])
    assert sum(f.share for f in ver.failures) == pytest.approx(1 - ver.end_to_end, abs=1e-9)
    assert ver.shares_sum == pytest.approx(1.0, abs=1e-9)


def test_optimal_misses_by_hand() -> None:
    # the METHOD.md section 9 case in 1-D: 0.45 and 0.55 around an empty band: Q* cycles
    lev = chain_level([0.35, 0.45, 0.55, 0.65], [R, R, L, L], 0.01, 0.5)
    misses = optimal_misses(make_mdp(lev.values, lev.neighbors, 0.5, 0.01), 0.9, 50)
    assert misses.tolist() == [0, 1, 2, 3]
    lev = chain_level([0.35, 0.45, 0.5, 0.55, 0.65], [R, R, L, L, L], 0.01, 0.5)
    assert optimal_misses(make_mdp(lev.values, lev.neighbors, 0.5, 0.01), 0.9, 50).size == 0


def test_propose_nodes_bisects_cycles_and_surrounds_dead_ends() -> None:
    g = 0.5
    lev1 = chain_level([0.0, 0.2, 0.4, 0.6, 0.8, 1.0], [R, R, R, L, L, R], 0.15, g)
    lev2 = chain_level([0.35, 0.45, 0.55, 0.65], [R, R, L, L], 0.01, g)
    ver = verify_controller([lev1, lev2], [0.0], [1.0], g, 0.01, 100)
    regions = [lev1.region, lev2.region]
    props = propose_nodes(ver.failures, [lev1, lev2], regions, [0.0], [1.0], 10)
    by_level = {p.level: p for p in props}
    assert by_level[2].point == pytest.approx((0.5,)) and by_level[2].reason == "straddling_cycle"
    dead = [p for p in props if p.level == 1]
    assert {p.reason for p in dead} == {"dead_end"}
    # around node 1.0 at half its nearest distance, clipped to the region [0, 1]
    assert sorted(round(p.point[0], 9) for p in dead) == [0.9]
    assert propose_nodes(ver.failures, [lev1, lev2], regions, [0.0], [1.0], 0) == []


# --------------------------------------------------------------------------- refinement


def _learned_level(xs: list[float], target: float, goal_range: float) -> object:
    from morphq.learn.mdp import make_mdp
    from morphq.learn.records import LevelResult
    from morphq.learn.value_iteration import value_iteration

    nodes = np.array(xs)[:, None]
    values = np.array(xs)
    nb = np.array([[i - 1 if i else -1, i + 1 if i < len(xs) - 1 else -1] for i in range(len(xs))])
    mdp = make_mdp(values, nb, target, goal_range)
    q = value_iteration(mdp, 0.9)  # as if learned to Q*
    return LevelResult(
        level=1, region=np.array([[0.0], [1.0]]), nodes=nodes, values=values,
        neighbors=nb.astype(np.int64), q=q, goal=mdp.goal,
        goal_range=goal_range, pseudogoals=int(mdp.goal.sum()), episodes=0,
        first_success_episode=None, success=0.0, success_low=0.0, success_high=0.0,
        success_method="exact", policy_change=math.nan, stop_reason="budget", q_updates=0,
        aero_evaluations=len(xs), wall_time_s=0.0, history=(),
        noted=np.zeros((len(xs), 2), dtype=bool),
    )  # fmt: skip


def test_refinement_fills_an_empty_band_and_records_it() -> None:
    from morphq.learn.repair import refine_levels

    base = load_config(
        None,
        [
            "multiresolution.levels=1",
            "grid.nodes=[11]",
            "goal.target=0.55",
            "goal.initial_range=0.01",
            "learning.learning_rate=1.0",
            "learning.discount=0.9",
            "multiresolution.carry_over=zero",
            "refine.enabled=true",
        ],
    )
    # 1-D objective problem: c(x) = x on [0, 1], band 0.55 +- 0.01 holds no node of 0, 0.1, ..
    tables = {f.name: getattr(base, f.name) for f in dataclasses.fields(LearnerConfig)}
    tables["problem"] = BoxConfig(state=("x",), lower=(0.0,), upper=(1.0,))
    config = LearnerConfig(**tables)
    xs = [i / 10 for i in range(11)]
    lev = _learned_level(xs, 0.55, 0.01)
    calls: list[int] = []

    def evaluate(points: np.ndarray) -> tuple[np.ndarray, int]:
        calls.append(points.shape[0])
        return points[:, 0].copy(), points.shape[0]

    levels, record, ver = refine_levels(
        [lev], config, np.array([0.0]), np.array([1.0]), evaluate, np.random.default_rng(0)
    )
    assert record.history[0] == 0.0 and ver.end_to_end == 1.0
    assert record.stop_reason == "target" and record.nodes_added == 1 == sum(calls)
    (r,) = record.rounds
    assert r.points == ((0.55,),) and r.reasons == ("straddling_cycle",)
    assert r.optimum_misses == 0  # the new graph's optimum succeeds everywhere
    out = levels[0]
    assert out.nodes.shape == (12, 1) and out.added_round.tolist() == [0] * 11 + [1]
    assert out.refine_aero_evaluations == 1 and out.refine_episodes == r.episodes > 0
    d = record.to_dict()
    assert d["rounds"][0]["points"] == [[0.55]] and d["end_to_end_history"] == [0.0, 1.0]


def test_refine_config_defaults_and_serialisation() -> None:
    paper = load_config()
    assert paper.refine == RefineConfig() and not paper.refine.enabled
    assert config_to_dict(paper)["refine"]["enabled"] is False
    for name in ("tuned", "three_params", "four_params", "pitching_moment"):
        cfg = load_config(name)
        assert cfg.refine.enabled and cfg.refine.target == 0.995
        assert config_to_dict(cfg)["refine"]["enabled"] is True
    with pytest.raises(ValueError, match=r"refine\.target"):
        load_config(None, ["refine.target=1.5"])
    with pytest.raises(TypeError, match=r"refine\.enabled"):
        RefineConfig(enabled=1)  # type: ignore[arg-type]
    assert ExperimentConfig().refine.max_nodes >= 1


def test_propose_nodes_with_the_goal_puts_nodes_where_c_meets_it() -> None:
    from morphq.learn.failures import Failure

    # a linear c on 2-D nodes: the Newton step lands exactly on c = g
    rng = np.random.default_rng(3)
    nodes = rng.random((30, 2)) * np.array([8.0, 5.0]) + np.array([10.0, 0.0])
    values = 0.02 * (nodes[:, 0] - 10.0) + 0.1 * nodes[:, 1]
    lev = Level(nodes, values, np.full((30, 4), -1), np.zeros((30, 4)), np.zeros((30, 4), bool),
                np.zeros(30, bool), 0.01, np.array([[10.0, 0.0], [18.0, 5.0]]))  # fmt: skip
    lower, upper = np.array([10.0, 0.0]), np.array([18.0, 5.0])
    g = 0.3
    (s,) = np.flatnonzero(np.abs(values - g) == np.abs(values - g)[values < g - 0.05].min())[:1]
    dead = Failure("dead_end", 1, (int(s),), int(s), 0.5, (int(s),))
    (p, *_) = propose_nodes([dead], [lev], [lev.region], lower, upper, 5, target=g)
    x = np.array(p.point)
    assert 0.02 * (x[0] - 10.0) + 0.1 * x[1] == pytest.approx(g, abs=1e-9)
    # a straddling 2-cycle: the point on the segment where the linear c crosses g
    a, b = int(np.argmin(values)), int(np.argmax(values))
    cyc = Failure("straddling_cycle", 1, (a, b), a, 0.5, (a,))
    (q,) = propose_nodes([cyc], [lev], [lev.region], lower, upper, 5, target=g)
    y = np.array(q.point)
    assert 0.02 * (y[0] - 10.0) + 0.1 * y[1] == pytest.approx(g, abs=1e-9)


# --------------------------------------------------------------------------- driver and CLI


def _small(*sets: str) -> ExperimentConfig:
    from morphq.experiment.config import with_overrides

    base = [
        "grid.method=scrambled_halton",
        "grid.nodes=[40, 60, 80]",
        "learning.episodes=400",
        "learning.max_steps=60",
        "learning.learning_rate=1.0",
        "learning.discount=0.97",
        "multiresolution.carry_over=zero",
        "stopping.pause_every=50",
    ]
    return with_overrides(load_config(), [*base, *sets])


def test_driver_reports_exact_success_and_refines_where_it_fails() -> None:
    from doubles import LinearAero
    from morphq.airfoil.problem import run_experiment
    from morphq.experiment.store.layout import summary_dict

    # seed 5 of this small set: a level-3 cycle leaves a quarter of D failing (found by trying)
    plain = run_experiment(_small(), 5, aero=LinearAero(), end_to_end_trials=20_000)
    assert plain.refinement is None
    assert abs(plain.end_to_end_exact - plain.end_to_end_success) <= 0.02
    assert plain.verification is not None and "failure_share" in plain.verification
    assert len(plain.verification["optimum_misses"]) == len(plain.levels)
    refined = run_experiment(
        _small("refine.enabled=true"), 5, aero=LinearAero(), end_to_end_trials=20_000
    )
    # the same learning up to the refinement: the levels start from the same graphs
    assert [lv.episodes for lv in refined.levels] == [lv.episodes for lv in plain.levels]
    ref = refined.refinement
    assert ref is not None
    assert ref["end_to_end_history"][0] == pytest.approx(plain.end_to_end_exact)
    assert plain.end_to_end_exact < 0.9 and plain.verification["failure_share"]["cycle"] > 0.1
    assert ref["nodes_added"] > 0 and ref["stop_reason"] == "target"
    assert refined.end_to_end_exact >= 0.995 and refined.end_to_end_success >= 0.99
    added = sum(
        int((lv.added_round > 0).sum()) for lv in refined.levels if lv.added_round is not None
    )
    assert added == ref["nodes_added"]
    assert refined.aero_evaluations == plain.aero_evaluations + ref["aero_evaluations"]
    s = summary_dict(refined)
    assert (
        s["refinement"]["rounds"] == ref["rounds"]
        and s["end_to_end_exact"] == refined.end_to_end_exact
    )
    assert "refine" not in s["config"] or s["config"]["refine"]["enabled"]


def test_learn_names_the_fix_when_success_is_low() -> None:
    from morphq.commands.learn_report import exact_lines, low_success_note

    base = {"name": "paper", "state": ["thickness", "camber"], "goal": {"coefficient": "cl"},
            "config": {}, "end_to_end_success": 0.70}  # fmt: skip
    low = {**base, "end_to_end_exact": 0.6997}
    note = low_success_note(low)
    assert note is not None and "69.97%" in note and "--config tuned" in note
    assert "\n" not in note
    assert low_success_note({**base, "end_to_end_exact": 0.99}) is None
    other = {**low, "state": ["thickness", "camber", "incidence"], "name": "mine"}
    assert "refine.enabled=true" in (low_success_note(other) or "")
    refined = {
        **other,
        "config": {"refine": {"enabled": True}},
        "refinement": {"stop_reason": "nodes"},
    }
    assert "refine.max_nodes" in (low_success_note(refined) or "")
    lines = exact_lines(
        {**low, "end_to_end_exact_last_level": 0.5,
         "verification": {"failure_share": {"straddling_cycle": 0.3, "cycle": 0.0},
                          "failures": [{"kind": "straddling_cycle", "level": 3, "nodes": [1, 2],
                                        "values": [0.2964, 0.3026], "share": 0.3}],
                          "optimum_misses": [0, 0, 10]}}
    )  # fmt: skip
    text = "\n".join(lines)
    assert (
        "69.97%" in text
        and "straddling_cycle 30.00%" in text
        and "10 non-goal nodes of level 3" in text
    )
