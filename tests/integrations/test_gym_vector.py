"""The registered ids as vector-env and MaskablePPO users meet them (issue 21): a finite
``max_episode_steps`` per id, ``action_masks()`` on what ``gymnasium.make`` returns, async
vector envs with spawn and forkserver workers, and a fresh worker that is given only an id.

References: each id's configuration (its level's ``learning.max_steps``), the unwrapped env's
own mask, a SyncVectorEnv twin of each AsyncVectorEnv, and the bare id in a fresh interpreter,
which must fail (Gymnasium 1.x has no entry-point plugins), so that the module-qualified id is
what makes the difference."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from morphq.experiment.config import load_config  # noqa: E402
from morphq.integrations.gym import ENV_ID, ActionMasks  # noqa: E402
from morphq.integrations.gym_registry import RUN_ID, shipped_ids  # noqa: E402

SRC = Path(__file__).resolve().parents[2] / "src"


def test_every_id_has_a_finite_step_limit_its_levels_own() -> None:
    for gid, (name, level) in shipped_ids().items():
        spec = gymnasium.spec(gid)
        assert spec.max_episode_steps == load_config(name).level_learning(level).max_steps, gid
    for gid in (ENV_ID, RUN_ID):
        assert gymnasium.spec(gid).max_episode_steps == 200


def test_action_masks_are_reachable_through_the_wrappers_make_adds() -> None:
    env = gymnasium.make("morphq/Paper-L1-v0")
    assert isinstance(env, ActionMasks)
    env.reset(seed=3)
    inner = env.unwrapped
    np.testing.assert_array_equal(env.action_masks(), inner.mdp.neighbors[inner.node] >= 0)
    np.testing.assert_array_equal(env.action_masks(), inner.action_masks())
    # the TimeLimit gymnasium.make adds sits inside, at the env's own limit
    assert env.get_wrapper_attr("_max_episode_steps") == inner.max_steps == 200
    env.close()


@pytest.mark.parametrize("context", ["spawn", "forkserver"])
def test_async_vector_envs_with_spawn_and_forkserver_workers(context: str) -> None:
    kwargs = {"num_envs": 2, "vectorization_mode": "async", "vector_kwargs": {"context": context}}
    venv = gymnasium.make_vec("morphq/Paper-L1-v0", **kwargs)
    twin = gymnasium.make_vec("morphq/Paper-L1-v0", num_envs=2, vectorization_mode="sync")
    try:
        obs, _ = venv.reset(seed=5)
        twin_obs, _ = twin.reset(seed=5)
        np.testing.assert_array_equal(obs, twin_obs)
        masks = np.stack(venv.call("action_masks"))
        np.testing.assert_array_equal(masks, np.stack(twin.call("action_masks")))
        actions = masks.argmax(axis=1)
        out, twin_out = venv.step(actions), twin.step(actions)
        for a, b in zip(out[:4], twin_out[:4], strict=True):
            np.testing.assert_array_equal(a, b)
    finally:
        venv.close()
        twin.close()


def _fresh(code: str) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )


def test_a_fresh_worker_given_only_the_qualified_id_finds_it() -> None:
    """What SB3's SubprocVecEnv worker does: ``gym.make(env_id)`` in a new interpreter."""
    ok = _fresh(
        """
        import gymnasium
        env = gymnasium.make("morphq.integrations.gym:morphq/Paper-L1-v0")
        env.reset(seed=0)
        print(env.spec.max_episode_steps, env.action_masks().tolist())
        """
    )
    assert ok.returncode == 0, ok.stderr
    steps, masks = ok.stdout.split(" ", 1)
    assert steps == "200" and masks.startswith("[")
    bare = _fresh('import gymnasium\ngymnasium.make("morphq/Paper-L1-v0")\n')
    assert bare.returncode != 0 and "NamespaceNotFound" in bare.stderr
