"""numba's threading layer for forked Gymnasium vector environments.

``gymnasium.vector.AsyncVectorEnv`` forks its workers by default. GNU OpenMP, numba's default
threading layer where TBB is missing, aborts a forked child that runs a parallel kernel after
its parent has; numba's ``"forksafe"`` layer (TBB where installed, else numba's own workqueue)
does not. Importing :mod:`morphq.integrations.gym` (or :mod:`morphq.integrations.gym_env`)
calls :func:`fork_safe_threading`, which selects that layer unless the program chose one or
numba's threads are already running.
"""

from __future__ import annotations

import os
import warnings
from typing import Any

__all__ = ["fork_safe_threading"]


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
