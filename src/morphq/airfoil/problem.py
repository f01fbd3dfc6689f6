"""The paper's problem: learn to morph an airfoil to a goal coefficient.

The airfoil is one objective of the generic learner (:func:`morphq.learn.learn`): a state x is
a point of the box D over some of the airfoil's parameters (thickness, camber, camber position,
incidence; METHOD.md section 1), the others held fixed (:func:`full_parameters`), and the level
value c(x) is a coefficient (cl or cm about c/4) of the aerodynamic model at that shape
(:class:`AirfoilObjective`, METHOD.md section 2). :func:`run_experiment` is the paper's front
door: an :class:`~morphq.experiment.config.ExperimentConfig` (the paper's Table 3 is
``load_config("paper")``) and a seed in, an :class:`~morphq.learn.records.ExperimentResult` out.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array
from morphq.aero.config import PARAMETERS
from morphq.aero.model import make_model
from morphq.airfoil.config import ExperimentConfig, ProblemConfig
from morphq.learn.config import LearnerConfig
from morphq.learn.driver import learn
from morphq.learn.objective import Objective, check_objective, load_objective
from morphq.learn.records import END_TO_END_TRIALS, ExperimentResult, Observer, RunState

if TYPE_CHECKING:  # pragma: no cover
    from morphq.aero.model import AeroModel

__all__ = ["AirfoilObjective", "full_parameters", "run_experiment"]


def full_parameters(points: ArrayLike, problem: ProblemConfig) -> NDArray[np.float64]:
    """The (n, 4) parameter array of the aerodynamic model for state points.

    Parameters
    ----------
    points : array_like, shape (n, N)
        State points, columns in the order of ``problem.state``.
    problem : ProblemConfig
        Which parameters are state axes; the others take their fixed values.

    Returns
    -------
    ndarray, shape (n, 4)
        Columns in the order of :data:`morphq.aero.config.PARAMETERS`: thickness % chord, maximum
        camber % chord, location of maximum camber % chord, angle of attack in degrees
        (METHOD.md section 1).
    """
    x = check_finite_array("points", points, ndim=2)
    if x.shape[1] != problem.ndim:
        raise ValueError(
            f"points must have one column per state axis ({problem.ndim}: "
            f"{', '.join(problem.state)}), got {x.shape[1]}"
        )
    out = np.empty((x.shape[0], len(PARAMETERS)))
    for col, (param, where) in enumerate(
        zip(PARAMETERS, problem.full_state_columns(), strict=True)
    ):
        out[:, col] = float(getattr(problem, param)) if where is None else x[:, where]
    return out


class AirfoilObjective:
    """The level values of the airfoil problem: a coefficient of the model at each state.

    Parameters
    ----------
    aero : AeroModel
        Anything with ``coefficients(params (n, 4)) -> (.cl, .cm)`` and an ``evaluations``
        count (cache misses).
    config : ExperimentConfig
        Which parameters are state axes (``problem``), the coefficient (``goal.coefficient``)
        and the model's name for messages (``aero.model``).

    Notes
    -----
    ``evaluations`` counts the distinct states (as the model rounds them for its cache) this
    objective has evaluated, so the learner reports as a level's ``aero_evaluations`` the states
    no earlier level of the run evaluated: the cache misses of a fresh model, whatever the
    model's cache held before. A resumed run (whose model starts cold) reports the same counts
    as the uninterrupted run, once :meth:`remember` has been told the states of the levels
    before the resume. For a model without the cache's key function, ``evaluations`` is the
    model's own count. ``description`` (the coefficient's name) names the values in messages.
    """

    def __init__(self, aero: Any, config: ExperimentConfig) -> None:
        self.aero = aero
        self.config = config
        self.description = config.goal.coefficient
        self._keys = getattr(aero, "_keys", None)  # the model's cache key of each state
        self._seen: set[tuple[float, ...]] = set()
        self._count = 0

    @property
    def evaluations(self) -> int:
        """Distinct states evaluated so far (the model's count for a model without keys)."""
        if self._keys is None:
            return int(self.aero.evaluations)
        return self._count

    def _state_keys(self, points: NDArray[np.float64]) -> set[tuple[float, ...]]:
        params = full_parameters(points, self.config.problem)
        return {tuple(row) for row in np.asarray(self._keys(params)).tolist()}  # type: ignore[misc]

    def remember(self, points: ArrayLike) -> None:
        """Count the states ``points`` (n, N) as evaluated already (the levels before a resume)."""
        if self._keys is not None:
            self._seen |= self._state_keys(np.asarray(points, dtype=np.float64))

    def __call__(self, points: NDArray[np.float64]) -> NDArray[np.float64]:
        """The goal's coefficient at the states ``points`` (n, N): shape (n,), or (n, 2) with
        the second coefficient beside it for a requirement vector (which the learner reduces,
        :class:`morphq.learn.objective.RequirementObjective`).

        Raises
        ------
        ValueError
            If the model gives no finite coefficient at some state (e.g. viscous XFOIL points
            that did not converge), naming the first such shape.
        """
        config = self.config
        params = full_parameters(points, config.problem)
        coeffs = self.aero.coefficients(params)
        name = config.goal.coefficient
        raw = np.asarray(getattr(coeffs, name), dtype=np.float64)
        if config.goal.second_coefficient:  # a requirement vector: both coefficients
            second = np.asarray(getattr(coeffs, config.goal.second_coefficient), dtype=np.float64)
            raw = np.column_stack((raw, second))
        bad = np.flatnonzero(~np.isfinite(raw).reshape(raw.shape[0], -1).all(axis=1))
        if bad.size:  # e.g. viscous XFOIL points that did not converge
            i = int(bad[0])
            shape = ", ".join(f"{p} {v:g}" for p, v in zip(PARAMETERS, params[i], strict=True))
            raise ValueError(
                f"the {config.aero.model} model gave no finite {name} at {bad.size} of "
                f"{raw.shape[0]} nodes (first: node {i}, {shape}); the learner needs a value at "
                f"every node"
            )
        values = check_finite_array(f"aerodynamic {name}", raw, ndim=raw.ndim)
        if self._keys is not None:
            keys = self._state_keys(np.asarray(points, dtype=np.float64))
            self._count += len(keys - self._seen)
            self._seen |= keys
        return values


C = TypeVar("C", bound=LearnerConfig)


def run_experiment(
    config: C,
    seed: int = 0,
    *,
    observer: Observer | None = None,
    resume: RunState[C] | None = None,
    aero: AeroModel | None = None,
    end_to_end_trials: int = END_TO_END_TRIALS,
    objective: Objective | None = None,
) -> ExperimentResult[C]:
    """Run the multiresolution Q-learning experiment (Lampton, Valasek & Kumar 2011).

    Builds the objective from the aerodynamic model (:class:`AirfoilObjective`) and runs
    :func:`morphq.learn.learn` on it.

    Parameters
    ----------
    config : ExperimentConfig or LearnerConfig
        The experiment (the paper's Table 3 is ``morphq.experiment.config.load_config()``), or
        a learning problem of any objective (then ``objective`` is required).
    seed : int
        Seed >= 0 of all randomness (see :mod:`morphq.learn.driver`).
    observer : Observer, optional
        Receives ``level_started``, ``paused`` (with a :class:`RunState` to checkpoint) and
        ``level_finished``; methods it lacks are skipped.
    resume : RunState, optional
        A snapshot from an earlier run with the same config and seed; the run continues from
        it and ends exactly as the uninterrupted run would, in every field but wall times
        (``aero_evaluations`` counts the run's distinct states, whatever the model's cache).
    aero : AeroModel, optional
        The aerodynamic model; by default ``morphq.aero.make_model(config.aero)``. Anything
        with ``coefficients(params (n, 4)) -> (.cl, .cm)`` and an ``evaluations`` count works.
    end_to_end_trials : int
        Shapes drawn uniformly in D for the end-to-end success.
    objective : callable, optional
        Any objective function of the state, ``objective(points (n, N)) -> (n,)`` finite
        values, evaluated once per level on that level's nodes (in the units of D, columns in
        the order of ``problem.state``; it receives a copy). When given it replaces the
        aerodynamic model as the level values c(x) (default: the one ``config.objective``
        names by its import path, if any): pseudogoals, rewards (eq. 10),
        carry-over, stopping, checkpoints and the result are as for the airfoil, and
        ``aero_evaluations`` counts the states it evaluated. Required for a
        :class:`~morphq.learn.config.LearnerConfig`; pass the same one again to resume. To run in
        other processes (a process pool, Dask) it must be picklable: a module-level function
        or a ``functools.partial`` of one is, a lambda or a nested function is not.

    Returns
    -------
    ExperimentResult

    Raises
    ------
    TypeError
        If ``config`` is not an ExperimentConfig, ``resume`` not a RunState, ``objective`` not
        callable or its output not real numbers.
    ValueError
        For a bad seed, a resume state of another config or seed, both ``aero`` and
        ``objective``, no ``objective`` for a LearnerConfig, an objective whose
        output is not one finite value per state, or a goal that no level-1 node reaches
        (naming goal.target, goal.initial_range and the range of values seen).

    Examples
    --------
    >>> from morphq import load_config, run_experiment
    >>> result = run_experiment(load_config("tuned"), seed=0)  # doctest: +SKIP
    >>> result.end_to_end_success  # doctest: +SKIP
    1.0
    """
    if not isinstance(config, LearnerConfig):
        raise TypeError(
            f"config must be an ExperimentConfig or a LearnerConfig, got {type(config).__name__}"
        )
    if objective is None and config.objective:  # named by its import path (morphq learn)
        objective = load_objective(config.objective)
    if objective is not None:
        check_objective(objective)
        if aero is not None:
            raise ValueError(
                "pass either aero or objective to run_experiment, not both (an objective "
                "replaces the aerodynamic model)"
            )
    elif not isinstance(config, ExperimentConfig):
        raise ValueError(
            "a LearnerConfig (no airfoil, no [aero]) needs an objective function: pass "
            "run_experiment(config, objective=...) or morphq.learn.learn(objective, config, seed)"
        )
    else:
        airfoil = AirfoilObjective(make_model(config.aero) if aero is None else aero, config)
        if resume is not None:  # the states the levels before the resume evaluated
            for nodes in [*(lev.nodes for lev in resume.finished), resume.nodes]:
                airfoil.remember(nodes)
        objective = airfoil
    return learn(
        objective,
        config,
        seed,
        observer=observer,
        resume=resume,
        end_to_end_trials=end_to_end_trials,
    )
