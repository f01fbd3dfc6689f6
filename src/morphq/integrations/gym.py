"""A Gymnasium environment over one level's node graph: the learner's MDP for any agent.

:class:`MorphingAirfoilEnv` exposes the MDP that :mod:`morphq.learn.mdp` builds for a level of the
multiresolution learner (Lampton, Valasek & Kumar 2011, Secs. 2-4; METHOD.md sections 1, 4, 5)
through the Gymnasium API (``reset``/``step``), so that other agents (deep RL libraries,
hand-written controllers) can be run, compared and trained on exactly the graph, rewards and
goals that the paper's tabular learner sees.

- **States** are the level's nodes; the **observation** is the node's state vector, in the
  problem's units (``Box`` over the level's region R_j, columns in the order of
  ``problem.state``), or with ``observe_node=True`` a ``Dict`` of that vector (``"state"``) and
  the node index (``"node"``, ``Discrete(n)``).
- **Actions** are ``Discrete(2N)``, the directional moves in the column order of the
  neighbour table (:func:`morphq.grid.neighbors.directional_neighbors`): ``2k`` left along axis k,
  ``2k + 1`` right.
- **Reward** of a move s -> s' is eq. (10), ``|g - c(s)| - |g - c(s')|``, read from
  :func:`morphq.learn.mdp.make_mdp`'s reward table; there are no formulas here.
- An episode starts at a non-goal node drawn uniformly with the env's ``np_random`` (``reset``;
  ``options={"node": i}`` starts at node i instead); it is **terminated** on reaching a
  pseudogoal (``|c - g| <= gr_j``, :func:`morphq.learn.mdp.pseudogoal_mask`) and **truncated** after
  ``learning.max_steps`` calls of ``step`` (the level's entry when it is a per-level list).
- A **boundary** move (no neighbour in that direction) leaves the state unchanged, with
  reward 0 and ``info["boundary"] = True``, and counts as a step. The paper's learner
  (:mod:`morphq.learn.qlearning`) instead *notes* the boundary and chooses again, at no step's cost;
  a greedy rollout that picks an unnoted boundary fails. An agent here learns the same from
  the zero reward and the unchanged state, but its step count includes those calls.

Construction: ``MorphingAirfoilEnv(config)`` builds level 1 exactly as
:func:`morphq.airfoil.problem.run_experiment` does (the same nodes for the same ``node_seed``, the
same coefficients and neighbour table); a refined level j > 1 covers a region that learning
level j-1 found, so it comes from a learned run: :meth:`MorphingAirfoilEnv.from_run` (a run
directory, ``level_<j>.npz``) or :meth:`MorphingAirfoilEnv.from_result` (an
:class:`~morphq.learn.records.ExperimentResult` in memory). Those also carry the learned ``q`` and
``noted`` tables, for a greedy agent. Any objective of the state can replace the airfoil
(``objective=``, as in :mod:`morphq.experiment.objective`).

Seeding: ``reset(seed=s)`` seeds the env's ``np_random``; the same seed and the same actions
give the same episode. The nodes themselves do not depend on it (``node_seed`` selects them,
for the randomised generators only).

For the deep RL libraries (Stable-Baselines3, sb3-contrib):

- ``info["is_success"]`` is True on the step that reaches a pseudogoal, False otherwise (the
  key SB3's ``Monitor`` and Gymnasium's wrappers read for goal tasks);
- :meth:`MorphingAirfoilEnv.action_masks` gives the moves that have a neighbour (sb3-contrib's
  ``MaskablePPO`` convention), so a masked agent never spends a step on a boundary;
- ``reward_scale`` multiplies every reward: eq. (10) rewards are differences of |g - c|, about
  0.01 per move on the paper's grid, too small for DQN's Huber loss and default learning rate
  to learn from; ``reward_scale=100`` makes them order one (the SB3 example in
  ``experiments/sb3_baselines.py`` uses it for DQN). It changes no decision of the env;
- ``render_mode="rgb_array"`` returns a (320, 720, 3) picture of the current airfoil and the
  level's node graph with the episode's path (:mod:`morphq.integrations.gym_render`), which SB3's
  ``make_vec_env`` and Gymnasium's video recorder ask for; ``"human"`` draws it in a window;
- the env is safe in ``gymnasium.vector.AsyncVectorEnv`` with the default start method (fork):
  importing this module selects numba's fork-safe threading layer (``"forksafe"``: TBB where
  installed, else numba's own workqueue) unless the program chose one or numba's threads are
  already running (then it warns; use ``context="spawn"`` or set ``NUMBA_THREADING_LAYER``).
  GNU OpenMP, numba's default where TBB is missing, aborts a forked child that runs a parallel
  kernel after its parent has.

Importing this module registers with Gymnasium the id ``"morphq/MorphingAirfoil-v0"`` (this
class; ``gymnasium.make("morphq/MorphingAirfoil-v0", config=...)``), one id per shipped
configuration and level such as ``"morphq/Paper-L3-v0"`` (level j of
``run_experiment(load_config("paper"), seed)``; levels above 1 are learned once per process
and seed), and ``"morphq/Run-v0"`` for a saved run (``gymnasium.make("morphq/Run-v0",
run_dir="runs/paper", level=3)``): :mod:`morphq.integrations.gym_registry`. It needs the
optional dependency ``gymnasium`` (``pip install morphq[gym]``); ``import morphq`` does not
import it.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011. Towers et al.,
"Gymnasium: a standard interface for reinforcement learning environments", 2024.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable, Sequence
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

from morphq._validate import check_finite, check_int
from morphq.aero.model import make_model
from morphq.airfoil.problem import AirfoilObjective
from morphq.experiment.config import ExperimentConfig
from morphq.experiment.runload import load_run
from morphq.grid.neighbors import directional_neighbors
from morphq.grid.points import sample_nodes
from morphq.learn.mdp import GridMDP, make_mdp
from morphq.learn.objective import check_objective, evaluate_objective

if TYPE_CHECKING:  # pragma: no cover
    from morphq.learn.records import ExperimentResult

__all__ = ["ENV_ID", "MorphingAirfoilEnv", "fork_safe_threading"]

#: Gymnasium id under which this module registers the environment.
ENV_ID = "morphq/MorphingAirfoil-v0"

Observation = NDArray[np.float64] | dict[str, Any]

RENDER_MODES = ("ansi", "rgb_array", "human")


def fork_safe_threading() -> str | None:
    """Select numba's fork-safe threading layer if numba has not started its threads yet.

    Returns
    -------
    str or None
        The layer requested (``"forksafe"``), or None when the choice was left alone: the
        program set ``NUMBA_THREADING_LAYER`` / ``numba.config.THREADING_LAYER`` itself, or a
        parallel kernel already ran (then, if that layer is GNU OpenMP's, a ``UserWarning``
        says that forked vector envs will abort and what to do).
    """
    import numba
    import numba.core.config
    from numba.np.ufunc import parallel

    config: Any = numba.core.config

    if parallel._is_initialized:
        layer = numba.threading_layer()
        if layer == "omp" and config.THREADING_LAYER not in ("forksafe", "safe"):
            warnings.warn(
                "numba's parallel kernels already run on GNU OpenMP, which aborts in forked "
                "children: for gymnasium.vector.AsyncVectorEnv import morphq.integrations.gym "
                "before anything of morphq runs, pass context='spawn', or set "
                "NUMBA_THREADING_LAYER=workqueue",
                UserWarning,
                stacklevel=2,
            )
        return None
    if os.environ.get("NUMBA_THREADING_LAYER") or config.THREADING_LAYER != "default":
        return None
    config.THREADING_LAYER = "forksafe"
    return "forksafe"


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
        (:func:`morphq.experiment.objective.evaluate_objective`); required when
        ``config.problem.kind == "objective"``.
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
        For ``level != 1``, both ``aero`` and ``objective``, a missing objective for a problem
        of kind "objective", an unknown render mode, a reward scale that is not a positive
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

    mdp: GridMDP
    nodes: NDArray[np.float64]
    region: NDArray[np.float64]
    level: int
    target: float
    goal_range: float
    max_steps: int
    q: NDArray[np.float64] | None
    noted: NDArray[np.bool_] | None
    node: int | None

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
        config = ExperimentConfig() if config is None else config
        if not isinstance(config, ExperimentConfig):
            raise TypeError(f"config must be an ExperimentConfig, got {type(config).__name__}")
        level = check_int("level", level, 1, config.multiresolution.levels)
        if level != 1:
            raise ValueError(
                f"level must be 1 for an environment built from a configuration (level {level} "
                "covers a region found by learning the level before it): use "
                "MorphingAirfoilEnv.from_run(run_dir, level) or from_result(result, level)"
            )
        node_seed = check_int("node_seed", node_seed, 0, None)
        if objective is not None:
            check_objective(objective)
            if aero is not None:
                raise ValueError("pass either aero or objective, not both")
        elif config.problem.kind == "objective":
            raise ValueError(
                "problem.kind = 'objective' needs an objective function: pass objective=..."
            )
        lower = np.asarray(config.problem.lower, dtype=np.float64)
        upper = np.asarray(config.problem.upper, dtype=np.float64)
        # level 1's node generator, as run_experiment seeds it (morphq.learn.driver docstring)
        children = np.random.SeedSequence(node_seed).spawn(2 + config.multiresolution.levels)
        nodes = sample_nodes(
            config.grid.method,
            config.grid.nodes[0],
            lower,
            upper,
            seed=np.random.default_rng(children[2]),
        )
        if objective is not None:
            values = evaluate_objective(objective, nodes)
        else:
            if aero is None:
                aero = make_model(config.aero)
            values = AirfoilObjective(aero, config)(nodes)
        neighbors = directional_neighbors(nodes, lower, upper)
        self._setup(
            config,
            1,
            nodes,
            values,
            neighbors,
            np.stack([lower, upper]),
            config.goal_ranges()[0],
            None,
            None,
            render_mode,
            observe_node,
            reward_scale,
        )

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

        Reads the run with :func:`morphq.experiment.rundir.load_run`; the nodes, coefficients, neighbour
        table, region, learned ``q`` and ``noted`` are the stored ones, the goal range the one
        recorded in summary.json (the stored pseudogoal mask must agree with it).

        Raises
        ------
        FileNotFoundError
            If ``run_dir`` holds no finished run.
        ValueError
            For a level the run does not have, or stored arrays that disagree.
        """
        run = load_run(run_dir)
        return cls._of_level(run.config, run.levels, level, render_mode, observe_node, reward_scale)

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
            result.config, result.levels, level, render_mode, observe_node, reward_scale
        )

    @classmethod
    def _of_level(
        cls,
        config: ExperimentConfig,
        levels: Sequence[Any],
        level: int,
        render_mode: str | None,
        observe_node: bool,
        reward_scale: float = 1.0,
    ) -> MorphingAirfoilEnv:
        """The environment of one learned level (a LevelResult, or a run directory's LevelData)."""
        level = check_int("level", level, 1, len(levels))
        lev = levels[level - 1]
        goal_range = lev.goal_range
        if not np.isfinite(goal_range):  # a run directory whose summary lacks it
            goal_range = config.goal_ranges()[level - 1]
        env = cls.__new__(cls)
        env._setup(
            config,
            level,
            lev.nodes,
            lev.values,
            lev.neighbors,
            lev.region,
            goal_range,
            lev.q,
            lev.noted,
            render_mode,
            observe_node,
            reward_scale,
            stored_goal=lev.goal,
        )
        return env

    def _setup(
        self,
        config: ExperimentConfig,
        level: int,
        nodes: NDArray[np.float64],
        values: NDArray[np.float64],
        neighbors: NDArray[np.int64],
        region: NDArray[np.float64],
        goal_range: float,
        q: NDArray[np.float64] | None,
        noted: NDArray[np.bool_] | None,
        render_mode: str | None,
        observe_node: bool,
        reward_scale: float = 1.0,
        stored_goal: NDArray[np.bool_] | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(
                f"render_mode must be None, 'ansi', 'rgb_array' or 'human', got {render_mode!r}"
            )
        if not isinstance(observe_node, bool):
            raise TypeError(f"observe_node must be True or False, got {observe_node!r}")
        reward_scale = check_finite("reward_scale", reward_scale)
        if reward_scale <= 0:
            raise ValueError(f"reward_scale must be a number > 0, got {reward_scale:g}")
        mdp = make_mdp(values, neighbors, config.goal.target, goal_range)
        if stored_goal is not None and not np.array_equal(mdp.goal, stored_goal):
            raise ValueError(
                f"level {level}'s stored pseudogoals disagree with |c - g| <= gr for "
                f"g = {config.goal.target:g}, gr = {goal_range:g}"
            )
        if not mdp.goal.any():
            raise ValueError(
                f"no node of level {level} is a pseudogoal (|c - {config.goal.target:g}| <= "
                f"{goal_range:g}); c spans [{mdp.values.min():.6g}, {mdp.values.max():.6g}]"
            )
        if mdp.nongoal.size == 0:
            raise ValueError(f"every node of level {level} is a pseudogoal: no episode can start")
        self.config = config
        self.level = level
        self.mdp = mdp
        self.nodes = np.ascontiguousarray(nodes, dtype=np.float64)
        self.region = np.asarray(region, dtype=np.float64)
        self.target = mdp.target
        self.goal_range = mdp.goal_range
        self.max_steps = config.level_learning(level).max_steps
        self.q = None if q is None else np.asarray(q, dtype=np.float64)
        self.noted = None if noted is None else np.asarray(noted, dtype=np.bool_)
        self.render_mode = render_mode
        self.observe_node = observe_node
        self.reward_scale = reward_scale
        self.node = None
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
        from morphq.integrations.gym_render import Renderer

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
            from morphq.integrations.gym_render import Renderer

            if self._renderer is None:
                self._renderer = Renderer(self)
            return self._renderer.rgb_array()
        if self.render_mode == "human":
            self._render_human()
            return None
        if self.render_mode != "ansi":
            return None
        if self.node is None:
            return f"level {self.level}: not reset"
        s = self.node
        axes = ", ".join(
            f"{name}={v:.6g}"
            for name, v in zip(self.config.problem.state, self.nodes[s], strict=True)
        )
        what = "c" if self.config.problem.kind == "objective" else self.config.goal.coefficient
        tag = " (pseudogoal)" if self.mdp.goal[s] else ""
        return (
            f"level {self.level} step {self._steps}: node {s} ({axes}) {what} = "
            f"{self.mdp.values[s]:.6g}, goal {self.target:g} +- {self.goal_range:g}{tag}\n"
        )


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="morphq.integrations.gym:MorphingAirfoilEnv")

from morphq.integrations.gym_registry import register_envs  # noqa: E402 - after the class

register_envs()
