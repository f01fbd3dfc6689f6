"""Tests of the configurations shipped from docs/beyond.md (``pitching_moment``).

The fast tests pin what ``pitching_moment`` is: it loads under its name with a one-line description,
it is exactly ``tuned`` with the goal table changed (built independently here from tuned.toml
with overrides), and its target lies inside the range of cm over the paper's state box
according to the doublet model (a goal no node reaches is an error by design). The slow test
runs it on two seeds and checks what docs/beyond.md reports.
"""

from __future__ import annotations

from importlib import resources

import numpy as np
import pytest

from morphq.experiment.config import config_to_dict, load_config, shipped_configs, with_overrides


def test_pitching_moment_is_shipped_and_loads() -> None:
    names = shipped_configs()
    assert "pitching_moment" in names
    assert names["pitching_moment"].startswith("A pitching-moment goal")
    cfg = load_config("pitching_moment")
    assert cfg.name == "pitching_moment"
    first = resources.files("morphq.configs").joinpath("pitching_moment.toml").read_text("utf-8")
    assert first.splitlines()[0].startswith("# ")


def test_pitching_moment_is_tuned_with_a_cm_goal() -> None:
    reference = with_overrides(
        load_config("tuned"),
        [
            "name=pitching_moment",
            "goal.coefficient=cm",
            "goal.target=-0.06",
            "goal.initial_range=0.0053",
        ],
    )
    assert config_to_dict(load_config("pitching_moment")) == config_to_dict(reference)


def test_pitching_moment_target_is_reachable_in_the_box() -> None:
    from morphq.aero import make_model

    cfg = load_config("pitching_moment")
    p = cfg.problem
    t, m = np.meshgrid(
        np.linspace(p.lower[0], p.upper[0], 3), np.linspace(p.lower[1], p.upper[1], 6)
    )
    params = np.column_stack(
        [t.ravel(), m.ravel(), np.full(t.size, p.camber_pos), np.full(t.size, p.incidence)]
    )
    cm = make_model(cfg.aero).coefficients(params).cm
    g = cfg.goal.target
    assert cm.min() < g < cm.max()
    # cm depends mostly on camber: above the target at camber <= 1 %, below it at >= 3 %, at
    # every thickness (the ridge lies near 2 % camber, docs/beyond.md)
    by_camber = cm.reshape(m.shape)
    assert np.all(by_camber[m[:, 0] <= 1.0] > g)
    assert np.all(by_camber[m[:, 0] >= 3.0] < g)


@pytest.mark.slow
def test_pitching_moment_learns_on_two_seeds() -> None:
    from morphq.airfoil.problem import run_experiment

    cfg = load_config("pitching_moment")
    for seed in (0, 1):
        result = run_experiment(cfg, seed)
        assert [lv.stop_reason for lv in result.levels] == ["converged"] * 3
        assert result.end_to_end_success >= 0.98
        assert result.aero_evaluations <= 700
