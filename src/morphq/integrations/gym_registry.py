"""Gymnasium ids of morphq's environments: one per shipped configuration and level, and a saved run.

``"morphq/<Config>-L<j>-v0"`` is level j of ``run_experiment(load_config(<config>), seed)``:
``<Config>`` is the shipped configuration's name in CamelCase (``paper`` -> ``Paper``,
``three_params`` -> ``ThreeParams``), j runs over its levels. Level 1 is built directly from
the configuration (:class:`~morphq.integrations.gym.MorphingAirfoilEnv`, ``node_seed=seed``);
a refined level covers the region that learning the level below found, so the first
``make`` of a level above 1 learns the run (``run_experiment(config, seed)``, about a second
for the paper) and keeps it for the life of the process: the next envs of the same
configuration and seed, and vector envs forked after one was made, reuse it.

``"morphq/Run-v0"`` builds the env of a saved run directory
(``gymnasium.make("morphq/Run-v0", run_dir="runs/paper", level=3)``,
:meth:`~morphq.integrations.gym.MorphingAirfoilEnv.from_run`).

Every id is registered with a finite ``max_episode_steps``, the level's
``learning.max_steps`` (``gymnasium.make`` adds a ``TimeLimit`` of it; the env truncates at the
same step itself), and returns its env inside :class:`~morphq.integrations.gym_masks.ActionMasks`,
so that ``gymnasium.make(...).action_masks()`` works as sb3-contrib's ``MaskablePPO`` expects.
:data:`ENV_ID` and :data:`RUN_ID` take the configuration or the run as keyword arguments, so
their registered limit is the paper's (200): with a configuration or run of another step limit
pass ``max_episode_steps=`` to ``gymnasium.make``.

Workers of a vector env find the ids when the spec travels with them:
``gymnasium.make_vec(id, vectorization_mode="async")`` pickles the registered spec, so spawn and
forkserver workers need no import. A worker that is given only the id string (SB3's
``make_vec_env`` with ``SubprocVecEnv``) must import the module that registers it: give the id
as ``"morphq.integrations.gym:morphq/Paper-L1-v0"`` (Gymnasium imports the module before the
lookup). Gymnasium 1.0 removed the ``gymnasium.envs`` entry-point plugins that would let a bare
id register itself in a fresh interpreter.

Every id takes the keyword arguments ``seed`` (the experiment seed, default 0),
``render_mode``, ``observe_node`` and ``reward_scale``; ``aero`` (an aerodynamic model) where
the level is built from the configuration.

Examples
--------
>>> import gymnasium, morphq.integrations.gym
>>> env = gymnasium.make("morphq/Paper-L3-v0", seed=0)  # doctest: +SKIP
>>> env.unwrapped.mdp.n  # doctest: +SKIP
2003
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import TYPE_CHECKING, Any

from morphq._validate import check_int
from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import load_config, shipped_configs

if TYPE_CHECKING:  # pragma: no cover
    from morphq.integrations.gym_env import MorphingAirfoilEnv
    from morphq.learn.records import ExperimentResult

__all__ = [
    "ENV_ID",
    "RUN_ID",
    "env_id",
    "learned_run",
    "make_level_env",
    "make_run_env",
    "register_envs",
    "shipped_ids",
]

#: The id of the environment class (``gymnasium.make(ENV_ID, config=...)``).
ENV_ID = "morphq/MorphingAirfoil-v0"
#: The id of a saved run's level.
RUN_ID = "morphq/Run-v0"


def _camel(name: str) -> str:
    return "".join(part[:1].upper() + part[1:] for part in name.split("_"))


def env_id(config: str, level: int) -> str:
    """The Gymnasium id of level ``level`` of the shipped configuration ``config``.

    >>> env_id("three_params", 2)
    'morphq/ThreeParams-L2-v0'
    """
    return f"morphq/{_camel(config)}-L{level}-v0"


def shipped_ids() -> dict[str, tuple[str, int]]:
    """Every registered id of a shipped configuration: id -> (configuration name, level)."""
    out = {}
    for name in shipped_configs():
        for level in range(1, load_config(name).multiresolution.levels + 1):
            out[env_id(name, level)] = (name, level)
    return out


@functools.lru_cache(maxsize=8)
def learned_run(config: ExperimentConfig, seed: int) -> ExperimentResult:
    """``run_experiment(config, seed)``, learned once per process (the last 8 kept): the run
    whose levels above 1 the shipped ids' environments are."""
    from morphq.airfoil.problem import run_experiment

    return run_experiment(config, seed)


def make_level_env(
    config: str | ExperimentConfig = "paper",
    level: int = 1,
    *,
    seed: int = 0,
    aero: Any = None,
    render_mode: str | None = None,
    observe_node: bool = False,
    reward_scale: float = 1.0,
) -> MorphingAirfoilEnv:
    """Level ``level`` of ``run_experiment(config, seed)`` as an environment.

    Parameters
    ----------
    config : str or ExperimentConfig
        A shipped configuration's name (``"paper"``), a TOML file, or a configuration.
    level : int
        1 .. ``config.multiresolution.levels``.
    seed : int
        The experiment seed (level 1's nodes for the randomised generators; the learned run
        that places the refined levels).
    aero : AeroModel, optional
        The aerodynamic model (default: the configuration's); with a level above 1 the run is
        learned with it and not kept.
    render_mode, observe_node, reward_scale
        As :class:`~morphq.integrations.gym.MorphingAirfoilEnv`.
    """
    from morphq.integrations.gym_env import MorphingAirfoilEnv

    cfg = config if isinstance(config, ExperimentConfig) else load_config(config)
    level = check_int("level", level, 1, cfg.multiresolution.levels)
    seed = check_int("seed", seed, 0, None)
    kwargs: dict[str, Any] = {
        "render_mode": render_mode,
        "observe_node": observe_node,
        "reward_scale": reward_scale,
    }
    if level == 1:
        return MorphingAirfoilEnv(cfg, aero=aero, node_seed=seed, **kwargs)
    if aero is not None:
        from morphq.airfoil.problem import run_experiment

        result = run_experiment(cfg, seed, aero=aero)
    else:
        result = learned_run(cfg, seed)
    return MorphingAirfoilEnv.from_result(result, level, **kwargs)


def make_run_env(
    run_dir: str | Path,
    level: int = 1,
    *,
    render_mode: str | None = None,
    observe_node: bool = False,
    reward_scale: float = 1.0,
) -> MorphingAirfoilEnv:
    """Level ``level`` of the run saved in ``run_dir`` (``morphq learn --out run_dir``)."""
    from morphq.integrations.gym_env import MorphingAirfoilEnv

    return MorphingAirfoilEnv.from_run(
        run_dir,
        level,
        render_mode=render_mode,
        observe_node=observe_node,
        reward_scale=reward_scale,
    )


def _max_steps(name: str, level: int) -> int:
    return int(load_config(name).level_learning(level).max_steps)


def register_envs() -> None:
    """Register :data:`ENV_ID`, :func:`shipped_ids` and :data:`RUN_ID` with Gymnasium (once),
    each with a finite ``max_episode_steps`` and the :class:`ActionMasks` wrapper outermost."""
    import gymnasium
    from gymnasium.envs.registration import WrapperSpec

    masks = (WrapperSpec("ActionMasks", "morphq.integrations.gym_masks:ActionMasks", {}),)
    paper_steps = _max_steps("paper", 1)
    specs: list[tuple[str, str, dict[str, Any], int]] = [
        (ENV_ID, "morphq.integrations.gym:MorphingAirfoilEnv", {}, paper_steps),
        *(
            (
                gid,
                "morphq.integrations.gym_registry:make_level_env",
                {"config": name, "level": level},
                _max_steps(name, level),
            )
            for gid, (name, level) in shipped_ids().items()
        ),
        (RUN_ID, "morphq.integrations.gym_registry:make_run_env", {}, paper_steps),
    ]
    for gid, entry_point, kwargs, steps in specs:
        if gid not in gymnasium.registry:
            gymnasium.register(
                id=gid,
                entry_point=entry_point,
                kwargs=kwargs,
                max_episode_steps=steps,
                additional_wrappers=masks,
            )
