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
(``objective=`` with a :class:`~morphq.learn.config.LearnerConfig`).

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

The code: :mod:`~morphq.integrations.gym_env` (the class and the Gymnasium API),
:mod:`~morphq.integrations.gym_build` (the level an env is built from and its checked MDP),
:mod:`~morphq.integrations.gym_render` (the ``"ansi"`` text and the frames),
:mod:`~morphq.integrations.gym_registry` (the ids) and
:mod:`~morphq.integrations.gym_threading` (numba's fork-safe threading layer); this module
re-exports the public names and registers the ids. The modules import one way
(``gym_threading``, ``gym_build``, ``gym_render`` <- ``gym_env`` <- ``gym_masks``,
``gym_registry`` <- ``gym``):
none imports this module.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011. Towers et al.,
"Gymnasium: a standard interface for reinforcement learning environments", 2024.
"""

from __future__ import annotations

# gym_env first: it names the missing optional dependency, and selects numba's fork-safe
# threading layer (gym_threading)
from morphq.integrations.gym_env import MorphingAirfoilEnv, Observation

# isort: split
from morphq.integrations.gym_build import RENDER_MODES
from morphq.integrations.gym_masks import ActionMasks
from morphq.integrations.gym_registry import ENV_ID, register_envs
from morphq.integrations.gym_threading import fork_safe_threading

__all__ = [
    "ENV_ID",
    "RENDER_MODES",
    "ActionMasks",
    "MorphingAirfoilEnv",
    "Observation",
    "fork_safe_threading",
]

register_envs()
