"""An objective function of the state, as the learner sees it: how it is called and checked.

The learner (:func:`morphq.learn.learn`) drives any objective ``f(points (n, N)) -> (n,)`` to a
target within a box; this module checks what an objective returns before it reaches the
learning kernels, with messages that name it.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array

__all__ = ["Objective", "check_objective", "evaluate_objective", "objective_name"]

#: An objective function of the state: ``(n, N)`` states in, ``(n,)`` finite values out.
Objective = Callable[[NDArray[np.float64]], ArrayLike]


def check_objective(objective: Any) -> None:
    """Raise TypeError unless ``objective`` is callable (the message names what it got)."""
    if not callable(objective):
        raise TypeError(
            f"objective must be a callable (n, N) -> (n,), got {type(objective).__name__}"
        )


def objective_name(objective: Any) -> str:
    """A short, quoted name of an objective for messages: ``'f'``, ``'<lambda>'``, ...

    A ``functools.partial`` is named after the function it wraps, a callable instance after its
    class.
    """
    if isinstance(objective, functools.partial):
        inner = objective_name(objective.func).strip("'")
        return f"'functools.partial({inner})'"
    name = getattr(objective, "__qualname__", None) or getattr(objective, "__name__", None)
    if not isinstance(name, str):
        name = f"{type(objective).__qualname__} instance"
    return f"'{name}'"


def evaluate_objective(objective: Objective, points: ArrayLike) -> NDArray[np.float64]:
    """Evaluate an objective on a set of states and check its output.

    Parameters
    ----------
    objective : callable
        ``objective(points (n, N)) -> (n,)`` real values.
    points : array_like, shape (n, N)
        The states (finite), in the units of the box D.

    Returns
    -------
    ndarray, shape (n,), float64
        The objective's values, one per row of ``points``.

    Raises
    ------
    TypeError
        If ``objective`` is not callable or returns something other than real numbers.
    ValueError
        If ``points`` is not a finite 2-D array, or the output does not have shape (n,) or holds
        NaN or infinite values (the message names the objective and the first bad state).
        Exceptions raised by the objective itself propagate unchanged.

    Notes
    -----
    The objective receives a fresh C-contiguous float64 copy of ``points``, so it cannot change
    the caller's nodes.
    """
    check_objective(objective)
    x = np.array(check_finite_array("points", points, ndim=2), dtype=np.float64, order="C")
    name = objective_name(objective)
    out = objective(x)
    raw = np.asarray(out)
    if raw.dtype.kind not in "biuf":
        raise TypeError(
            f"objective {name} must return real numbers, got an array of dtype {raw.dtype} "
            f"({type(out).__name__})"
        )
    n = x.shape[0]
    if raw.shape != (n,):
        raise ValueError(
            f"objective {name} must return one value per state, shape ({n},) for states of "
            f"shape {x.shape}, got shape {raw.shape}"
        )
    values = raw.astype(np.float64)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        i = int(bad[0])
        raise ValueError(
            f"objective {name} must return finite values, got {bad.size} NaN or infinite "
            f"value(s) (first: {values[i]} at state {x[i].tolist()})"
        )
    return values
