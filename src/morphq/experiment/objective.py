"""Multiresolution Q-learning against any objective function of the state.

The method of Lampton, Valasek & Kumar (2011) never uses the airfoil except through the value
c(x) of the goal's coefficient at each node: pseudogoals are ``|c - g| <= gr`` (Sec. 4), the
reward of a move is eq. (10), ``r = |g - c(s)| - |g - c(s')|``, and the grids, the neighbour
graph, the stopping tests and the multiresolution schedule are all geometric. So the same
learner drives *any* function ``c: R^N -> R`` to a target value inside a box D, and
:func:`morphq.learn.learn` takes it (and :func:`morphq.airfoil.run_experiment` as ``objective=``).

- :func:`learn_objective` is the front door: an objective, a box, a target and a goal range in,
  an :class:`~morphq.learn.records.ExperimentResult` out.
- :func:`objective_config` builds the :class:`~morphq.experiment.config.ExperimentConfig` it runs (with
  ``problem.kind = "objective"``: free axis names, any finite box), for use with
  ``run_experiment`` directly (observers, checkpoints, :func:`morphq.experiment.store.write.write_run`).
- :func:`evaluate_objective` calls an objective on a set of states and checks its output (one
  finite real value per state); it is what ``run_experiment`` calls on each level's nodes.

An objective is called once per level, on all that level's nodes at once: ``objective(points)``
with ``points`` a fresh float64 array of shape (n, N) in the units of D, columns in the order of
the axes. Make it vectorised over the rows.

Picklability. ``run_experiment`` itself never pickles the objective, so any callable works in
one process. To run experiments in other processes (``concurrent.futures.ProcessPoolExecutor``,
a Dask cluster) the objective travels with the task and must be picklable: a module-level
function, a ``functools.partial`` of one (``functools.partial(np.sum, axis=1)``) or an instance
of a module-level class is; a ``lambda`` or a function defined inside another function is not.
:func:`morphq.experiment.study.run_study` runs configurations only (the airfoil); map
:func:`learn_objective` over an executor yourself for a study of an objective (docs/extending.md).

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011.
"""

from __future__ import annotations

import typing
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from morphq._validate import check_finite_array, check_int, check_range
from morphq.experiment.config import (
    ExperimentConfig,
    GoalConfig,
    GridConfig,
    LearningConfig,
    MultiresConfig,
    ProblemConfig,
    StoppingConfig,
)
from morphq.learn.config import MAX_NODES, Generator
from morphq.learn.driver import learn
from morphq.learn.objective import Objective, check_objective, evaluate_objective, objective_name
from morphq.learn.records import END_TO_END_TRIALS, ExperimentResult, Observer, RunState

__all__ = [
    "Objective",
    "evaluate_objective",
    "learn_objective",
    "objective_config",
    "objective_name",
]


def _axis_names(axis_names: Sequence[str] | None, ndim: int) -> tuple[str, ...]:
    if axis_names is None:
        return tuple(f"x{k}" for k in range(ndim))
    if isinstance(axis_names, str):
        raise TypeError(f"axis_names must be a sequence of names, got the string {axis_names!r}")
    names = tuple(axis_names)
    if len(names) != ndim:
        raise ValueError(
            f"axis_names must give one name per axis of the box ({ndim}), got {len(names)}: "
            f"{list(names)}"
        )
    for name in names:
        if not isinstance(name, str):
            raise TypeError(f"axis_names entries must be strings, got {name!r}")
    return names


def objective_config(
    lower: ArrayLike,
    upper: ArrayLike,
    target: float,
    *,
    initial_range: float,
    shrink: float = 0.2,
    nodes: Sequence[int] = (181, 359, 2003),
    method: Generator = "halton",
    learning: LearningConfig | None = None,
    stopping: StoppingConfig | None = None,
    multiresolution: MultiresConfig | None = None,
    axis_names: Sequence[str] | None = None,
    name: str = "objective",
) -> ExperimentConfig:
    """The experiment configuration of a general objective over the box ``[lower, upper]``.

    Parameters
    ----------
    lower, upper : array_like, shape (N,)
        The box D (finite, ``lower < upper`` on every axis), in the objective's units.
    target : float
        Goal value g of the objective.
    initial_range : float
        Goal range gr_1 > 0 of level 1: level-1 pseudogoals have ``|c - g| <= gr_1``.
    shrink : float
        Goal-range factor gf in (0, 1): ``gr_{j+1} = gf * gr_j`` (the paper: 0.2).
    nodes : sequence of int
        Nodes v_j of each level (each >= 2); its length is the number of levels M.
    method : {"halton", "scrambled_halton", "sobol", "random", "lattice"}
        Point generator of every level.
    learning, stopping : LearningConfig, StoppingConfig, optional
        Q-learning and stopping settings (default: the paper's Table 3).
    multiresolution : MultiresConfig, optional
        Margin, carry-over and IDW settings; its ``levels`` and ``shrink`` are replaced by
        ``len(nodes)`` and ``shrink``. Default: the paper's.
    axis_names : sequence of str, optional
        Names of the N axes (default ``x0, x1, ...``), recorded in the results.
    name : str
        A label recorded in the results.

    Returns
    -------
    ExperimentConfig
        With ``problem.kind = "objective"`` (``goal.coefficient`` and ``[aero]`` unused).

    Raises
    ------
    ValueError, TypeError
        For a bad box, goal, node list, generator or axis names, naming the parameter.
    """
    lo = check_finite_array("lower", lower, ndim=1)
    hi = check_finite_array("upper", upper, ndim=1)
    if lo.size == 0 or lo.shape != hi.shape:
        raise ValueError(
            f"lower and upper must have one value per axis (at least one), got "
            f"{lo.size} and {hi.size} values"
        )
    if not np.all(lo < hi):
        k = int(np.flatnonzero(~(lo < hi))[0])
        raise ValueError(
            f"lower must be below upper on every axis, got {lo[k]:g} >= {hi[k]:g} on axis {k}"
        )
    axes = _axis_names(axis_names, lo.size)
    methods = typing.get_args(Generator)
    if method not in methods:
        raise ValueError(f"method must be one of {', '.join(map(repr, methods))}, got {method!r}")
    check_range("target", target)
    check_range("initial_range", initial_range, 0.0, None, low_open=True)
    check_range("shrink", shrink, 0.0, 1.0, low_open=True, high_open=True)
    if isinstance(nodes, int | np.integer):
        raise TypeError(f"nodes must be a sequence of node counts (one per level), got {nodes!r}")
    counts = tuple(check_int("nodes entries", n, 2, MAX_NODES) for n in nodes)
    if not counts:
        raise ValueError("nodes must list the node count of every level, got []")
    for label, value, cls in (
        ("learning", learning, LearningConfig),
        ("stopping", stopping, StoppingConfig),
        ("multiresolution", multiresolution, MultiresConfig),
    ):
        if value is not None and not isinstance(value, cls):
            raise TypeError(f"{label} must be a {cls.__name__}, got {type(value).__name__}")
    mr = MultiresConfig() if multiresolution is None else multiresolution
    return ExperimentConfig(
        name=name,
        problem=ProblemConfig(
            kind="objective",
            state=axes,
            lower=tuple(float(v) for v in lo),
            upper=tuple(float(v) for v in hi),
        ),
        goal=GoalConfig(target=float(target), initial_range=float(initial_range)),
        grid=GridConfig(method=method, nodes=counts),
        multiresolution=MultiresConfig(
            levels=len(counts),
            shrink=float(shrink),
            margin=mr.margin,
            carry_over=mr.carry_over,
            idw_neighbors=mr.idw_neighbors,
        ),
        learning=LearningConfig() if learning is None else learning,
        stopping=StoppingConfig() if stopping is None else stopping,
    )


def learn_objective(
    objective: Objective,
    lower: ArrayLike,
    upper: ArrayLike,
    target: float,
    *,
    initial_range: float,
    shrink: float = 0.2,
    nodes: Sequence[int] = (181, 359, 2003),
    method: Generator = "halton",
    learning: LearningConfig | None = None,
    stopping: StoppingConfig | None = None,
    multiresolution: MultiresConfig | None = None,
    seed: int = 0,
    axis_names: Sequence[str] | None = None,
    name: str = "objective",
    observer: Observer | None = None,
    resume: RunState | None = None,
    end_to_end_trials: int | None = None,
) -> ExperimentResult[ExperimentConfig]:
    """Learn, by multiresolution Q-learning, to drive ``objective`` to ``target`` within a box.

    Builds :func:`objective_config` from the arguments and runs
    :func:`morphq.learn.learn` on ``objective``: level 1 covers D with
    ``nodes[0]`` nodes; level j's pseudogoals are the nodes with
    ``|objective(x) - target| <= initial_range * shrink**(j-1)``; the reward of a move is
    eq. (10) of Lampton, Valasek & Kumar (2011) with the objective as c; the stopping tests,
    regions and carry-over are the airfoil's.

    Parameters
    ----------
    objective : callable
        ``objective(points (n, N)) -> (n,)`` finite real values, vectorised over the rows (see
        the module docstring; picklable if the call is to run in another process).
    lower, upper, target, initial_range, shrink, nodes, method, learning, stopping, \
multiresolution, axis_names, name
        See :func:`objective_config`.
    seed : int
        Seed >= 0 of all randomness; the same seed gives the same result.
    observer, resume, end_to_end_trials
        Passed to :func:`~morphq.learn.learn` (``resume`` must come from a run of
        the same arguments and seed).

    Returns
    -------
    ExperimentResult
        Each level's ``values`` are the objective at its nodes; ``aero_evaluations`` counts the
        states the objective was evaluated at.

    Raises
    ------
    TypeError, ValueError
        For bad arguments (see :func:`objective_config`), an objective that is not callable or
        returns other than one finite value per state, or a goal that no level-1 node reaches.

    Examples
    --------
    >>> import functools, numpy as np
    >>> from morphq.experiment.objective import learn_objective
    >>> result = learn_objective(functools.partial(np.sum, axis=1), [0, 0], [1, 1], 1.0,
    ...                          initial_range=0.1, nodes=(50, 100))  # doctest: +SKIP
    """
    check_objective(objective)
    config = objective_config(
        lower,
        upper,
        target,
        initial_range=initial_range,
        shrink=shrink,
        nodes=nodes,
        method=method,
        learning=learning,
        stopping=stopping,
        multiresolution=multiresolution,
        axis_names=axis_names,
        name=name,
    )
    return learn(
        objective,
        config,
        seed,
        observer=observer,
        resume=resume,
        end_to_end_trials=END_TO_END_TRIALS if end_to_end_trials is None else end_to_end_trials,
    )
