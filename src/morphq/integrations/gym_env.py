"""The Gymnasium environment class: one level's node graph as ``reset``/``step``.

:class:`MorphingAirfoilEnv` is the Gymnasium API (spaces, ``reset``, ``step``, ``render``,
``action_masks``) over a level's :class:`~morphq.learn.mdp.GridMDP`; what it is built from (a
configuration's level 1, a learned level) is :mod:`morphq.integrations.gym_build`. The
conventions (observations, actions, rewards, boundaries, seeding, the SB3 keys) are described
in :mod:`morphq.integrations.gym`, which re-exports the class and registers it with Gymnasium.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011. Towers et al.,
"Gymnasium: a standard interface for reinforcement learning environments", 2024.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, SupportsFloat

import numpy as np
from numpy.typing import ArrayLike, NDArray

try:
    import gymnasium
    from gymnasium import spaces
except ImportError as exc:  # pragma: no cover - depends on the installation
    raise ImportError(
        "morphq.integrations.gym needs the optional dependency gymnasium: pip install 'morphq[gym]'"
    ) from exc

from morphq._validate import check_int
from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.results import load_result
from morphq.integrations.gym_build import (
    RENDER_MODES,
    EnvLevel,
    check_env_options,
    config_level,
    learned_level,
    level_mdp,
)
from morphq.integrations.gym_render import Renderer, ansi_text
from morphq.integrations.gym_threading import fork_safe_threading

if TYPE_CHECKING:  # pragma: no cover
    from morphq.learn.records import ExperimentResult

__all__ = ["MorphingAirfoilEnv", "Observation"]

Observation = NDArray[np.float64] | dict[str, Any]

fork_safe_threading()


class MorphingAirfoilEnv(gymnasium.Env[Observation, np.int64]):
    """One level of the multiresolution learner as a Gymnasium environment.

    Parameters
    ----------
    config : ExperimentConfig, optional
        The experiment (default: the paper's Table 3, :func:`morphq.experiment.config.load_config`).
        Level 1's nodes, goal range ``goal.initial_range``, target and step limit
        ``learning.max_steps`` (level 1's entry if a list) come from it.
    level : int
        Must be 1 here (see :meth:`from_run` and :meth:`from_result` for refined levels).
    aero : AeroModel, optional
        The aerodynamic model (default ``morphq.aero.make_model(config.aero)``).
    objective : callable, optional
        An objective ``(n, N) -> (n,)`` replacing the aerodynamic model
        (:func:`morphq.learn.objective.evaluate_objective`); required for a
        :class:`~morphq.learn.config.LearnerConfig` (no airfoil).
    render_mode : {None, "ansi", "rgb_array", "human"}
        ``"ansi"``: :meth:`render` returns a one-line text description of the state;
        ``"rgb_array"``: a (320, 720, 3) uint8 picture of the airfoil and the node graph;
        ``"human"``: that picture in a window, redrawn at every reset and step.
    observe_node : bool
        Also observe the node index (a ``Dict`` observation ``{"state", "node"}``).
    node_seed : int
        The experiment seed whose level-1 nodes to build (only the randomised generators
        ``scrambled_halton``, ``sobol``, ``random`` depend on it), as ``run_experiment(config,
        node_seed)`` does.
    reward_scale : float
        Every reward is eq. (10) times this (default 1; > 0). DQN needs about 100.

    Attributes
    ----------
    mdp : GridMDP
        The level's MDP (values, neighbour table, eq. (10) rewards, pseudogoal mask).
    nodes : ndarray, shape (n, N)
    region : ndarray, shape (2, N)
        The level's region R_j (the bounds of the observation box).
    level, target, goal_range, max_steps
        The level (1-based), g, gr_j and the step limit.
    q, noted : ndarray, shape (n, 2N), or None
        The learned action values and noted boundaries, when built from a learned level.
    node : int or None
        The current node (None before :meth:`reset`).

    Raises
    ------
    TypeError
        For a config that is not an ExperimentConfig or an objective that is not callable.
    ValueError
        For ``level != 1``, both ``aero`` and ``objective``, a missing objective for a
        LearnerConfig, an unknown render mode, a reward scale that is not a positive
        finite number, or a level whose nodes are all pseudogoals or hold none.

    Examples
    --------
    >>> import gymnasium, morphq.integrations.gym
    >>> env = gymnasium.make("morphq/Paper-L1-v0", reward_scale=100.0)  # doctest: +SKIP
    >>> obs, info = env.reset(seed=0)  # doctest: +SKIP
    >>> env.unwrapped.action_masks()  # doctest: +SKIP
    array([ True,  True,  True,  True])
    """

    metadata: dict[str, Any] = {"render_modes": list(RENDER_MODES), "render_fps": 4}  # noqa: RUF012

    def __init__(
        self,
        config: ExperimentConfig | None = None,
        level: int = 1,
        *,
        aero: Any = None,
        objective: Callable[[NDArray[np.float64]], ArrayLike] | None = None,
        render_mode: str | None = None,
        observe_node: bool = False,
        node_seed: int = 0,
        reward_scale: float = 1.0,
    ) -> None:
        spec = config_level(config, level, aero=aero, objective=objective, node_seed=node_seed)
        self._setup(spec, render_mode, observe_node, reward_scale)

    # ----------------------------------------------------------------------- constructors

    @classmethod
    def from_run(
        cls,
        run_dir: str | Path,
        level: int,
        *,
        render_mode: str | None = None,
        observe_node: bool = False,
        reward_scale: float = 1.0,
    ) -> MorphingAirfoilEnv:
        """The environment of level ``level`` of a saved run (``level_<j>.npz``).

        Reads the run with :func:`morphq.experiment.results.load_result`; the nodes, coefficients, neighbour
        table, region, learned ``q`` and ``noted`` are the stored ones, the goal range the one
        recorded in summary.json (the stored pseudogoal mask must agree with it).

        Raises
        ------
        FileNotFoundError
            If ``run_dir`` holds no finished run.
        ValueError
            For a level the run does not have, or stored arrays that disagree.
        """
        return cls.from_result(
            load_result(run_dir),
            level,
            render_mode=render_mode,
            observe_node=observe_node,
            reward_scale=reward_scale,
        )

    @classmethod
    def from_result(
        cls,
        result: ExperimentResult,
        level: int,
        *,
        render_mode: str | None = None,
        observe_node: bool = False,
        reward_scale: float = 1.0,
    ) -> MorphingAirfoilEnv:
        """The environment of level ``level`` of a learned :class:`~morphq.learn.records.ExperimentResult`."""
        return cls._of_level(
            learned_level(result.config, result.levels, level),
            render_mode,
            observe_node,
            reward_scale,
        )

    @classmethod
    def _of_level(cls, spec: EnvLevel, *options: Any) -> MorphingAirfoilEnv:
        """The environment of a learned level (``options``: render mode, observe_node, scale)."""
        env = cls.__new__(cls)
        env._setup(spec, *options)
        return env

    def _setup(
        self,
        spec: EnvLevel,
        render_mode: str | None,
        observe_node: bool,
        reward_scale: float = 1.0,
    ) -> None:
        reward_scale = check_env_options(render_mode, observe_node, reward_scale)
        mdp = level_mdp(spec)
        self.config = spec.config
        self.level = spec.level
        self.mdp = mdp
        self.nodes = np.ascontiguousarray(spec.nodes, dtype=np.float64)
        self.region = np.asarray(spec.region, dtype=np.float64)
        self.target = mdp.target
        self.goal_range = mdp.goal_range
        self.max_steps = spec.config.level_learning(spec.level).max_steps
        self.q = None if spec.q is None else np.asarray(spec.q, dtype=np.float64)
        self.noted = None if spec.noted is None else np.asarray(spec.noted, dtype=np.bool_)
        self.render_mode = render_mode
        self.observe_node = observe_node
        self.reward_scale = reward_scale
        self.node: int | None = None
        self.path: list[int] = []
        self._steps = 0
        self._done = True
        self._renderer: Any = None
        box = spaces.Box(
            low=np.minimum(self.region[0], self.nodes.min(axis=0)),
            high=np.maximum(self.region[1], self.nodes.max(axis=0)),
            dtype=np.float64,
        )
        self.observation_space: spaces.Space[Any] = (
            spaces.Dict({"state": box, "node": spaces.Discrete(mdp.n)}) if observe_node else box
        )
        self.action_space: spaces.Space[np.int64] = spaces.Discrete(mdp.n_actions)

    # ----------------------------------------------------------------------- the Gymnasium API

    def _observation(self, node: int) -> Observation:
        state = self.nodes[node].copy()
        if self.observe_node:
            return {"state": state, "node": np.int64(node)}
        return state

    def _info(self, node: int, boundary: bool) -> dict[str, Any]:
        goal = bool(self.mdp.goal[node])
        return {
            "node": node,
            "value": float(self.mdp.values[node]),
            "goal": goal,
            "is_success": goal,
            "boundary": boundary,
            "steps": self._steps,
        }

    @property
    def steps(self) -> int:
        """Calls of :meth:`step` in this episode."""
        return self._steps

    def action_masks(self) -> NDArray[np.bool_]:
        """The moves that have a neighbour from the current node, shape ``(2N,)``.

        sb3-contrib's ``MaskablePPO`` calls this before each action; a masked move is a
        boundary (``info["boundary"]``, reward 0, the state unchanged). Before :meth:`reset`
        every move is allowed.
        """
        if self.node is None:
            return np.ones(self.mdp.n_actions, dtype=np.bool_)
        return np.asarray(self.mdp.neighbors[self.node] >= 0, dtype=np.bool_)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Observation, dict[str, Any]]:
        """Start an episode at a uniformly drawn non-goal node.

        Parameters
        ----------
        seed : int, optional
            Seeds the env's ``np_random`` (Gymnasium's convention: once, at the first reset).
        options : dict, optional
            ``{"node": i}`` starts at non-goal node i instead of drawing one (no draw is made).

        Returns
        -------
        observation, info
            ``info`` holds ``node``, ``value`` (c at the node), ``goal`` and ``is_success``
            (False), ``boundary`` (False) and ``steps`` (0).

        Raises
        ------
        ValueError
            For an unknown option, or a start node out of range or a pseudogoal.
        """
        super().reset(seed=seed)
        options = {} if options is None else dict(options)
        unknown = sorted(set(options) - {"node"})
        if unknown:
            raise ValueError(f"reset options must be among 'node', got {', '.join(unknown)}")
        if "node" in options:
            node = check_int("options['node']", options["node"], 0, self.mdp.n - 1)
            if self.mdp.goal[node]:
                raise ValueError(
                    f"options['node'] must be a non-goal node, got {node}, a pseudogoal"
                )
        else:
            nongoal = self.mdp.nongoal
            node = int(nongoal[self.np_random.integers(0, nongoal.size)])
        self.node = node
        self.path = [node]
        self._steps = 0
        self._done = False
        if self.render_mode == "human":
            self._render_human()
        return self._observation(node), self._info(node, False)

    def step(self, action: Any) -> tuple[Observation, SupportsFloat, bool, bool, dict[str, Any]]:
        """Move to the neighbour in direction ``action``.

        Returns
        -------
        observation, reward, terminated, truncated, info
            ``reward`` is eq. (10) of the move times ``reward_scale`` (0 at a boundary);
            ``terminated`` (and ``info["is_success"]``) when the node reached is a pseudogoal; ``truncated`` when this was the ``max_steps``-th step of
            the episode without reaching one; ``info["boundary"]`` when the move had no
            neighbour (the state is unchanged).

        Raises
        ------
        gymnasium.error.ResetNeeded
            Before :meth:`reset` or after the episode ended.
        TypeError, ValueError
            For an action that is not an integer in ``[0, 2N)``.
        """
        if self._done or self.node is None:
            raise gymnasium.error.ResetNeeded(
                "call reset() before step() (and again once an episode has ended)"
            )
        a = check_int("action", action, 0, self.mdp.n_actions - 1)
        s = self.node
        target = int(self.mdp.neighbors[s, a])
        boundary = target < 0
        if boundary:
            node, reward, terminated = s, 0.0, False
        else:
            node = target
            reward = float(self.mdp.rewards[s, a])
            if self.reward_scale != 1.0:
                reward *= self.reward_scale
            terminated = bool(self.mdp.goal[node])
        self._steps += 1
        truncated = not terminated and self._steps >= self.max_steps
        self.node = node
        if not boundary:
            self.path.append(node)
        self._done = terminated or truncated
        if self.render_mode == "human":
            self._render_human()
        return self._observation(node), reward, terminated, truncated, self._info(node, boundary)

    def _render_human(self) -> None:
        if self._renderer is None:
            self._renderer = Renderer(self, human=True)
        self._renderer.show()

    def close(self) -> None:
        """Release the figure of the ``"rgb_array"`` and ``"human"`` render modes."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def render(self) -> Any:
        """The current state as the render mode asks.

        Returns
        -------
        str, ndarray or None
            ``"ansi"``: a one-line description; ``"rgb_array"``: a (320, 720, 3) uint8 frame
            (the airfoil at the current node on the left, the node graph with the episode's
            path and the current node on the right); ``"human"`` and no render mode: None
            (``"human"`` draws at every reset and step).
        """
        if self.render_mode == "rgb_array":
            if self._renderer is None:
                self._renderer = Renderer(self)
            return self._renderer.rgb_array()
        if self.render_mode == "human":
            self._render_human()
            return None
        if self.render_mode != "ansi":
            return None
        return ansi_text(self)
