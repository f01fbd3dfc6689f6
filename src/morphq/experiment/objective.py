"""An objective named by its import path, ``"pkg.module:function"``.

The learner drives any objective function of the state to a target inside a box
(:func:`morphq.learn.learn` with a :class:`~morphq.learn.config.LearnerConfig`). From the
command line (``morphq learn --objective pkg.module:function``) the function comes from the
user's own code: :func:`load_objective` imports it (the current directory first on the path,
as ``python -m`` does) and the run directory records the path, so that ``--resume`` and the
figures find it again.

An objective is called once per level, on all that level's nodes at once: ``objective(points)``
with ``points`` a fresh float64 array of shape (n, N) in the units of D, columns in the order of
the axes, returning n finite values. To run in other processes it must be picklable: a
module-level function or a ``functools.partial`` of one is, a lambda or a nested function is
not.
"""

from __future__ import annotations

import importlib
import os
import re
import sys

from morphq.learn.objective import Objective

__all__ = ["ObjectiveImportError", "check_objective_path", "load_objective"]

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
