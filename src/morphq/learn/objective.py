"""An objective function of the state, as the learner sees it: how it is called and checked.

The learner (:func:`morphq.learn.learn`) drives any objective ``f(points (n, N)) -> (n,)`` to a
target within a box; this module checks what an objective returns before it reaches the
learning kernels, with messages that name it, and imports one named by its path,
``"pkg.module:function"`` (:func:`load_objective`; ``morphq learn --objective``, and a
configuration's ``objective`` key, which the run directory records so that ``--resume`` finds it
again).
"""

from __future__ import annotations

import functools
import importlib
import os
import re
import sys
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array

__all__ = [
    "Objective",
    "ObjectiveImportError",
    "RequirementObjective",
    "check_objective",
    "check_objective_path",
    "evaluate_objective",
    "goal_objective",
    "load_objective",
    "objective_name",
]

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


# --------------------------------------------------------------------------- by name

_PATH = re.compile(r"^[A-Za-z_][\w]*(\.[A-Za-z_][\w]*)*:[A-Za-z_][\w]*(\.[A-Za-z_][\w]*)*$")


class ObjectiveImportError(ValueError):
    """An objective path that does not name an importable callable (the message says why)."""


def check_objective_path(path: str) -> str:
    """``path`` if it has the form ``pkg.module:function``, else raise ObjectiveImportError."""
    if not isinstance(path, str) or not _PATH.match(path):
        raise ObjectiveImportError(
            f"an objective is named pkg.module:function (a module on the Python path and a "
            f"callable in it), got {path!r}"
        )
    return path


def load_objective(path: str) -> Objective:
    """Import the objective ``"pkg.module:function"`` (``function`` may be dotted: ``Cls.method``).

    The current working directory is searched first, as ``python -m`` does, so that a module
    beside the user's files imports without installing it.

    Raises
    ------
    ObjectiveImportError
        If the path is malformed, the module does not import (the message names the
        module's own error), the name is missing in it, or it is not callable.

    Examples
    --------
    >>> load_objective("math:hypot")  # doctest: +ELLIPSIS
    <built-in function hypot>
    """
    module_name, _, attr = check_objective_path(path).partition(":")
    cwd = os.getcwd()
    added = cwd not in sys.path
    if added:
        sys.path.insert(0, cwd)
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # any error of the user's module: report it in one line
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise ObjectiveImportError(
            f"objective {path!r}: module {module_name!r} does not import "
            f"({type(exc).__name__}: {reason})"
        ) from None
    finally:
        if added:
            sys.path.remove(cwd)
    value: object = module
    for part in attr.split("."):
        if not hasattr(value, part):
            raise ObjectiveImportError(f"objective {path!r}: {module_name!r} has no {attr!r}")
        value = getattr(value, part)
    if not callable(value):
        raise ObjectiveImportError(
            f"objective {path!r} is a {type(value).__name__}, not a callable (n, N) -> (n,)"
        )
    return value


# --------------------------------------------------------------------------- two coefficients


class RequirementObjective:
    """An objective of two coefficients reduced to the one value the learner drives.

    For a goal with a second coefficient (``goal.second_coefficient``, docs/theory.md,
    "Requirement vectors") the objective returns an (n, 2) array, the first and the second
    coefficient at each state; this hands the learner ``target + d`` with
    ``d = sqrt((c1 - target)**2 + (second_weight * (c2 - second_target))**2)``, so that
    ``|target - value| = d``, the pseudogoals are ``d <= gr`` and eq. (10) on these values
    rewards getting closer to the requirement. The airfoil's objective returns (cl, cm) so.

    The wrapped objective's ``evaluations`` count and ``description`` are its own.
    """

    def __init__(self, objective: Objective, goal: Any) -> None:
        check_objective(objective)
        self.objective = objective
        self.goal = goal

    @property
    def evaluations(self) -> int:
        """The wrapped objective's count (AttributeError if it keeps none)."""
        return int(self.objective.evaluations)  # type: ignore[attr-defined]

    @property
    def description(self) -> str:
        """What the values are, for messages."""
        inner = getattr(self.objective, "description", None) or objective_name(self.objective)
        return f"distance to the requirement of {inner}"

    def remember(self, points: ArrayLike) -> None:
        """Passed to the wrapped objective (the airfoil's states of the levels before a resume)."""
        remember = getattr(self.objective, "remember", None)
        if remember is not None:
            remember(points)

    def __call__(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        name = objective_name(self.objective)
        raw = np.asarray(self.objective(points))
        if raw.dtype.kind not in "biuf":
            raise TypeError(f"objective {name} must return real numbers, got dtype {raw.dtype}")
        n = np.asarray(points).shape[0]
        if raw.shape != (n, 2):
            raise ValueError(
                f"objective {name} must return two values per state, ({n}, 2): "
                f"goal.second_coefficient = {self.goal.second_coefficient!r} asks for a "
                f"requirement on two coefficients, got shape {raw.shape}"
            )
        c = raw.astype(np.float64)
        d1 = np.abs(c[:, 0] - float(self.goal.target))
        d2 = float(self.goal.second_weight) * (c[:, 1] - float(self.goal.second_target))
        # sqrt of the sum of squares, not hypot: plain Python (docs/reference_controller.py)
        # computes the same floats with math.sqrt
        out: NDArray[np.float64] = float(self.goal.target) + np.sqrt(d1 * d1 + d2 * d2)
        return out


def goal_objective(objective: Objective, goal: Any) -> Objective:
    """The objective the learner drives for ``goal``: itself for one coefficient, a
    :class:`RequirementObjective` for two."""
    return RequirementObjective(objective, goal) if goal.second_coefficient else objective
