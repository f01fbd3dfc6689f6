"""Tests of the environment's conveniences for RL libraries: registered ids, rendering, masks,
``is_success``, the reward scale, and forked vector envs (morphq.integrations.gym,
gym_registry, gym_render).

References: Gymnasium's and (where installed) Stable-Baselines3's env checkers; the neighbour
table (a masked move is exactly a boundary); a SyncVectorEnv twin of every AsyncVectorEnv run;
the same script under GNU OpenMP, which must abort (the test can fail)."""

from __future__ import annotations

import functools
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env  # noqa: E402

from doubles import LinearAero, objective_config  # noqa: E402
from morphq.airfoil.problem import run_experiment  # noqa: E402
from morphq.experiment.config import load_config, with_overrides  # noqa: E402
from morphq.experiment.store.write import write_run  # noqa: E402
from morphq.integrations.gym import MorphingAirfoilEnv  # noqa: E402
from morphq.integrations.gym_registry import RUN_ID, env_id, shipped_ids  # noqa: E402

SRC = Path(__file__).resolve().parents[2] / "src"
coordinate_sum = functools.partial(np.sum, axis=1)


def checked(env: object) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env)  # type: ignore[arg-type]
    return [str(w.message) for w in caught]


def test_one_id_per_shipped_configuration_and_level() -> None:
    ids = shipped_ids()
    assert ids["morphq/Paper-L3-v0"] == ("paper", 3)
    assert ids["morphq/ThreeParams-L1-v0"] == ("three_params", 1)
    assert len(ids) == 15  # five configurations of three levels
    for gid in [*ids, RUN_ID, "morphq/MorphingAirfoil-v0"]:
        assert gid in gymnasium.registry
    assert env_id("four_params", 2) == "morphq/FourParams-L2-v0"


@pytest.mark.parametrize("gid", sorted(shipped_ids()))
def test_env_checker_passes_on_every_registered_id(gid: str) -> None:
    name, level = shipped_ids()[gid]
    env = gymnasium.make(gid)  # the shipped configuration, seed 0, the doublet panel method
    raw = env.unwrapped
    assert isinstance(raw, MorphingAirfoilEnv) and raw.level == level
    # the checker also makes the env in every render mode through its spec
    assert checked(raw) == []
    ref = run_experiment(load_config(name), 0).levels[level - 1] if level > 1 else None
    if ref is not None:  # level j of run_experiment(config, 0)
        np.testing.assert_array_equal(raw.nodes, ref.nodes)
        np.testing.assert_array_equal(raw.q, ref.q)
    sb3 = pytest.importorskip("stable_baselines3.common.env_checker")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # SB3 warns about what it would not learn from
        sb3.check_env(env.unwrapped, warn=True)


def test_run_id_builds_a_saved_run(tmp_path: Path) -> None:
    cfg = with_overrides(load_config(), ["grid.nodes=[60, 80, 120]", "learning.episodes=300"])
    result = run_experiment(cfg, 0, aero=LinearAero(), end_to_end_trials=100)
    write_run(tmp_path / "run", result)
    env = gymnasium.make(RUN_ID, run_dir=tmp_path / "run", level=2, reward_scale=10.0)
    np.testing.assert_array_equal(env.unwrapped.nodes, result.levels[1].nodes)
    assert checked(env.unwrapped) == []
    with pytest.raises(FileNotFoundError):
        gymnasium.make(RUN_ID, run_dir=tmp_path / "none", level=1)


def unit_square_env(**kwargs: object) -> MorphingAirfoilEnv:
    cfg = objective_config([0, 0], [1, 1], 1.0, initial_range=0.1, nodes=(60,))
    return MorphingAirfoilEnv(cfg, objective=coordinate_sum, **kwargs)  # type: ignore[arg-type]


def test_action_masks_are_the_moves_with_a_neighbour_and_is_success_the_goal() -> None:
    env = unit_square_env()
    assert env.action_masks().all()  # before reset: all allowed
    rng = np.random.default_rng(0)
    successes = 0
    for episode in range(40):
        _, info = env.reset(seed=episode)
        assert info["is_success"] is False
        done = False
        while not done:
            mask = env.action_masks()
            np.testing.assert_array_equal(mask, env.mdp.neighbors[env.node] >= 0)
            a = int(rng.choice(np.flatnonzero(mask)))
            _, _, term, trunc, info = env.step(a)
            assert not info["boundary"]  # a masked agent never hits one
            assert info["is_success"] == term == bool(env.mdp.goal[info["node"]])
            successes += term
            done = term or trunc
    assert successes > 0
    # and an unmasked move into the boundary is the masked one
    env.reset(options={"node": 0})
    blocked = np.flatnonzero(~env.action_masks())
    assert blocked.size > 0 and env.step(int(blocked[0]))[4]["boundary"]


def test_reward_scale_multiplies_every_reward() -> None:
    a, b = unit_square_env(), unit_square_env(reward_scale=100.0)
    for env in (a, b):
        env.reset(seed=5)
    for act in [1, 3, 1, 3, 0, 2, 1]:
        ra, rb = a.step(act)[1], b.step(act)[1]
        assert rb == pytest.approx(100.0 * ra, rel=1e-15, abs=0)
    for bad, exc in [(0.0, ValueError), (-1.0, ValueError), (np.inf, ValueError), ("x", TypeError)]:
        with pytest.raises(exc, match="reward_scale must be"):
            unit_square_env(reward_scale=bad)


def test_rgb_array_draws_the_airfoil_and_the_current_node() -> None:
    cfg = with_overrides(load_config(), ["grid.nodes=[60, 80, 120]"])
    env = MorphingAirfoilEnv(cfg, aero=LinearAero(), render_mode="rgb_array")
    env.reset(options={"node": 3})
    frame = env.render()
    assert frame.shape == (320, 720, 3) and frame.dtype == np.uint8
    red = (frame[..., 0] > 200) & (frame[..., 1] < 80) & (frame[..., 2] < 80)
    assert red[:, 360:].sum() > 10 and red[:, :360].sum() == 0  # the marker, in the graph panel
    dark = frame[:, :360].max(axis=2) < 60  # the airfoil's black outline on the left
    assert dark.sum() > 200
    env.step(int(np.flatnonzero(env.action_masks())[0]))
    assert not np.array_equal(env.render(), frame)  # the marker moved
    env.close()
    # an objective of no airfoil draws only the graph and its text
    plain = unit_square_env(render_mode="rgb_array")
    plain.reset(seed=0)
    assert plain.render().shape == (320, 720, 3)


def test_human_mode_draws_without_a_window_on_agg() -> None:
    import matplotlib

    assert matplotlib.get_backend().lower() == "agg"  # the tests' headless backend
    env = unit_square_env(render_mode="human")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env.reset(seed=0)
        env.step(1)
        assert env.render() is None
    env.close()
    with pytest.raises(ValueError, match="render_mode must be None, 'ansi', 'rgb_array' or 'h"):
        unit_square_env(render_mode="video")


VECTOR_SCRIPT = textwrap.dedent(
    """
    import sys
    import numpy as np
    import gymnasium
    import morphq.integrations.gym  # selects the fork-safe threading layer
    import numba
    from morphq.aero.naca import naca4_nodes
    from morphq.aero.panels import influence_matrix_numba

    # the parent runs a parallel kernel before forking, and so does each child below (the
    # doublet solve runs on Python threads, but a neighbour table of 10000 nodes or more,
    # or a user's own kernel, runs on numba's)
    rows = np.column_stack([np.linspace(0.10, 0.18, 16), np.full(16, 0.02), np.full(16, 0.4)])
    nodes = naca4_nodes(rows, 40, False)
    influence_matrix_numba(nodes)
    print("layer", numba.threading_layer(), flush=True)

    def make(i):
        influence_matrix_numba(nodes)
        return gymnasium.make(i)

    successes = 0
    for ids in (
        ["morphq/MorphingAirfoil-v0", "morphq/Paper-L1-v0", "morphq/Paper-L1-v0"],
        ["morphq/Tuned-L2-v0", "morphq/Tuned-L2-v0"],  # learned in the parent, then forked
    ):
        fns = [lambda i=i: make(i) for i in ids]
        # each child runs numba's parallel kernel, then builds its env
        venv = gymnasium.vector.AsyncVectorEnv(fns)  # default context: fork on Linux
        sync = gymnasium.vector.SyncVectorEnv(fns)
        a, _ = venv.reset(seed=7)
        b, _ = sync.reset(seed=7)
        assert np.array_equal(a, b), (a, b)
        rng = np.random.default_rng(0)
        for _ in range(300):
            act = rng.integers(0, 4, size=len(ids))
            ra = venv.step(act)
            rb = sync.step(act)
            for x, y in zip(ra[:4], rb[:4]):
                assert np.array_equal(x, y)
            successes += int(np.sum(ra[4]["is_success"]))
        venv.close(); sync.close()
    print("ok", successes, flush=True)
    """
)


def run_vector_script(layer: str | None) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC), str(Path(__file__).parents[1])])}
    env.pop("NUMBA_THREADING_LAYER", None)
    if layer is not None:
        env["NUMBA_THREADING_LAYER"] = layer
    return subprocess.run(
        [sys.executable, "-c", VECTOR_SCRIPT],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_async_vector_env_with_fork_after_a_parallel_kernel() -> None:
    done = run_vector_script(None)
    assert done.returncode == 0, done.stderr[-2000:]
    lines = done.stdout.split("\n")
    assert lines[0] in ("layer workqueue", "layer tbb")
    assert lines[1].startswith("ok ")


def test_the_same_script_aborts_under_gnu_openmp() -> None:
    """The failure the fork-safe layer avoids (skipped where numba has no OpenMP layer)."""
    done = run_vector_script("omp")
    if "No threading layer could be loaded" in done.stderr:
        pytest.skip("numba has no OpenMP threading layer here")
    assert done.returncode != 0
    assert "fork() called from a process already using GNU OpenMP" in done.stderr + done.stdout
