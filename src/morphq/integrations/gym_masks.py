"""The wrapper every registered id ends in: ``action_masks()`` on what ``gymnasium.make`` returns.

:func:`morphq.integrations.gym_registry.register_envs` registers each id with this wrapper as
its one ``additional_wrappers`` entry, outside the ``PassiveEnvChecker``, ``OrderEnforcing`` and
``TimeLimit`` that ``gymnasium.make`` adds.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from numpy.typing import NDArray

from morphq.integrations.gym_env import Observation

__all__ = ["ActionMasks"]


class ActionMasks(
    gymnasium.Wrapper[Observation, np.int64, Observation, np.int64],
    gymnasium.utils.RecordConstructorArgs,
):
    """Forward :meth:`MorphingAirfoilEnv.action_masks` to the outermost wrapper.

    Gymnasium 1.x wrappers do not forward attributes, so without it the mask of
    :meth:`MorphingAirfoilEnv.action_masks` sits under ``PassiveEnvChecker``,
    ``OrderEnforcing`` and ``TimeLimit``; sb3-contrib's ``MaskablePPO`` (and a user) calls
    ``env.action_masks()`` on the env it is given.
    """

    def __init__(self, env: gymnasium.Env[Observation, np.int64]) -> None:
        gymnasium.utils.RecordConstructorArgs.__init__(self)
        gymnasium.Wrapper.__init__(self, env)

    def action_masks(self) -> NDArray[np.bool_]:
        """The wrapped env's :meth:`MorphingAirfoilEnv.action_masks`."""
        masks: NDArray[np.bool_] = self.env.get_wrapper_attr("action_masks")()
        return masks
