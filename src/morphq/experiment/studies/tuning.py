"""Tuning the nodes per level with Optuna: fewest episodes and evaluations that still converge.

:func:`tune_nodes` searches the node count of every level (``grid.nodes``) for the
configuration that reaches the goal at the lowest cost. Each Optuna trial suggests one node
count per level (an integer drawn log-uniformly within that level's bounds), runs the
configuration once per seed with :func:`morphq.experiment.studies.study.run_one` (in this process or a process
pool; the runs are pure, so the pool changes nothing but the wall time), and scores the
*median over seeds* of the per-seed cost

.. math:: c(s) = \\sum_k w_k \\, F_k(s),

where :math:`F_k(s)` are whole-run figures of seed :math:`s`'s summary (``total_episodes``,
``aero_evaluations``, ...) and :math:`w_k` their weights; the default objective
``"episodes+evaluations"`` is ``total_episodes + aero_evaluations``, the two costs
docs/reproduction.md weighs a configuration by.

Feasibility (what docs/reproduction.md calls a good configuration): a trial is feasible when,
on every seed, every configured level ran and stopped with ``stop_reason == "converged"``
(both stopping criteria met, not the episode budget) and the end-to-end success is at least
``min_success``. Infeasible trials are handled with Optuna's constraints API (the
``constraints_func`` of :class:`optuna.samplers.TPESampler`), not with a penalty: each trial
records two constraint values, the shortfall ``min_success - min over seeds of end-to-end
success`` and the fraction of (seed, level) pairs that did not converge; the trial is feasible
when both are <= 0. TPE then ranks every feasible trial above every infeasible one and
infeasible ones by their total violation, while the recorded cost stays the real, finite cost
(a penalty would hide it and flatten what the sampler learns from failures). The best trial
is the feasible trial of least cost (the lowest trial number among ties), computed here from
the recorded trials.

Other numeric settings can be searched along with the nodes (``knobs``): a scalar
``section.key`` of the configuration, drawn uniformly within given bounds (an integer for an
integer setting, a float for a float one).

Determinism: the trials are a function of ``sampler_seed``, the seeds, the bounds and the
configuration. Before each trial a fresh ``TPESampler`` is seeded from ``(sampler_seed, k)``,
``k`` the number of complete trials so far; since TPE otherwise depends only on the complete
trials' parameters, values and constraints, a study interrupted and resumed from its storage
suggests exactly the trials an uninterrupted one would. Trials run one at a time; running
several ``tune_nodes`` processes on one storage (Optuna's distributed optimisation) runs trials
in parallel, and then each suggestion depends on which trials happened to finish first, so the
result is no longer reproducible. ``jobs`` parallelises the seeds *within* a trial and keeps
determinism.

What this asks of Optuna is here too: :func:`require_optuna` (the optional dependency, with its
install command), :func:`trial_sampler` (a fresh TPE sampler seeded from ``(sampler_seed, k)``
before each trial, which makes a resumed study suggest what an uninterrupted one would),
:func:`open_study` (a new study, or a stored one that must tune the same thing) and
:func:`complete_trials`; the trial records, costs and checks of the bounds and knobs are
:mod:`morphq.experiment.studies.trials`.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from morphq._validate import check_distinct, check_int, check_range
from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import with_overrides
from morphq.experiment.pool import process_pool
from morphq.experiment.studies.study import run_one
from morphq.experiment.studies.trials import (
    TrialRecord,
    TuningResult,
    TuningSettings,
    check_bounds,
    check_knobs,
    cost_ceiling,
    objective_weights,
    trial_constraints,
    trial_cost,
    trial_record,
)

__all__ = [
    "STUDY_ATTR",
    "complete_trials",
    "open_study",
    "require_optuna",
    "trial_sampler",
    "tune_nodes",
]


#: Key of the study user attribute that records what a study tunes (checked on resume).
STUDY_ATTR = "morphq_tuning"


def require_optuna() -> Any:
    """Import and return the ``optuna`` module.

    Raises
    ------
    ImportError
        If Optuna is not installed, naming the install command ``pip install 'morphq[tune]'``.
    """
    try:
        import optuna
    except ImportError:
        raise ImportError(
            "tuning needs Optuna, which is not installed: pip install 'morphq[tune]'"
        ) from None
    return optuna


def has_set_constraint(optuna: Any) -> bool:
    """Whether this Optuna takes constraints from ``Trial.set_constraint`` (Optuna >= 5)."""
    return hasattr(optuna.trial.Trial, "set_constraint")


def trial_sampler(optuna: Any, sampler_seed: int, k: int, startup_trials: int) -> Any:
    """The TPE sampler of the trial after ``k`` complete ones, seeded from ``(sampler_seed, k)``."""
    seed = int(np.random.SeedSequence([sampler_seed, k]).generate_state(1)[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return optuna.samplers.TPESampler(
            seed=seed,
            n_startup_trials=startup_trials,
            multivariate=True,
            constant_liar=False,  # a stale RUNNING trial must not change the suggestions
            # Optuna >= 5 takes constraints from Trial.set_constraint (constraints_func is
            # deprecated there); older versions only through constraints_func
            constraints_func=None if has_set_constraint(optuna) else trial_constraints,
        )


def open_study(
    optuna: Any, storage: str | None, name: str, spec: Mapping[str, Any], sampler: Any
) -> Any:
    """Create the study ``name`` in ``storage``, or load it if it tunes exactly ``spec``.

    Raises
    ------
    ValueError
        If the stored study holds trials not made by morphq, or tunes something else (the
        message names the keys of ``spec`` that differ).
    """
    study = optuna.create_study(
        storage=storage,
        study_name=name,
        direction="minimize",
        sampler=sampler,
        load_if_exists=True,
    )
    stored = study.user_attrs.get(STUDY_ATTR)
    if stored is None:
        if study.get_trials(deepcopy=False):
            raise ValueError(
                f"study {name!r} in {storage or 'memory'} holds trials not made by "
                f"morphq tune; choose another study_name"
            )
        study.set_user_attr(STUDY_ATTR, dict(spec))
    elif stored != spec:
        diff = [k for k in spec if stored.get(k) != spec[k]]
        raise ValueError(
            f"study {name!r} in {storage or 'memory'} tunes a different {', '.join(diff)}; "
            f"resume it with the same settings or choose another study_name"
        )
    return study


def complete_trials(study: Any) -> list[Any]:
    """The study's complete trials (not copied)."""
    from optuna.trial import TrialState

    return list(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))


def _trial_config(
    config: ExperimentConfig,
    nodes: Sequence[int],
    knobs: Mapping[str, float | int] | Sequence[tuple[str, float | int]] = (),
) -> ExperimentConfig:
    items = knobs.items() if isinstance(knobs, Mapping) else knobs
    overrides = [f"grid.nodes=[{', '.join(str(int(n)) for n in nodes)}]"]
    overrides += [f"{key}={value!r}" for key, value in items]
    return with_overrides(config, overrides)


def tune_nodes(
    config: ExperimentConfig,
    *,
    seeds: Sequence[int],
    trials: int,
    bounds: Sequence[Sequence[int]],
    knobs: Mapping[str, Sequence[float]] | None = None,
    objective: str | Mapping[str, float] = "episodes+evaluations",
    min_success: float = 0.98,
    jobs: int = 1,
    sampler_seed: int = 0,
    storage: str | None = None,
    study_name: str | None = None,
    startup_trials: int = 10,
    on_trial: Callable[[TrialRecord, TuningResult], None] | None = None,
) -> TuningResult:
    """Search the nodes per level that minimise the median cost over ``seeds``.

    Parameters
    ----------
    config : ExperimentConfig
        The configuration tuned; every trial is this configuration with other ``grid.nodes``.
    seeds : sequence of int
        Every trial runs once per seed; its cost is the median over seeds.
    trials : int
        Number of complete trials the study should hold, >= 1. A study resumed from
        ``storage`` runs only the trials it is missing (none if it has enough).
    bounds : sequence of (lo, hi)
        Inclusive node-count bounds per level (one pair per level, ``2 <= lo <= hi``); a
        level's count is drawn log-uniformly between them (``lo == hi`` fixes it).
    knobs : mapping, optional
        Other settings searched with the nodes, ``{"section.key": (lo, hi)}``: scalar numeric
        settings of ``config`` (not ``grid.nodes`` or ``multiresolution.levels``), drawn
        uniformly in ``[lo, hi]``, as integers for an integer setting
        (``{"learning.discount": (0.9, 0.99)}``).
    objective : str or mapping
        ``"episodes+evaluations"`` (default: ``total_episodes + aero_evaluations``),
        ``"episodes"``, ``"evaluations"``, or weights ``{figure: w >= 0}`` on
        :data:`COST_FIGURES` (the cost of a seed is the weighted sum of its figures).
    min_success : float
        Least end-to-end success, in [0, 1], every seed must reach for a feasible trial.
    jobs : int
        Worker processes running a trial's seeds (1: in this process). Results do not depend
        on it.
    sampler_seed : int
        Seed of the TPE sampler (>= 0); same seed, seeds, bounds and configuration give the
        same trials.
    storage : str, optional
        An Optuna storage URL (``"sqlite:///study.db"``) keeping the study, so it can be
        interrupted and resumed; None keeps it in memory.
    study_name : str, optional
        Name of the study in ``storage`` (default ``"morphq-tune-<config.name>"``).
    startup_trials : int
        Trials drawn at random before TPE starts modelling (TPE's ``n_startup_trials``).
    on_trial : callable, optional
        Called as ``on_trial(record, result_so_far)`` after each trial run in this call.

    Returns
    -------
    TuningResult
        Every complete trial and the best feasible one (None if none is feasible).

    Raises
    ------
    ValueError
        For bad bounds, knobs, seeds, trials, objective, or a stored study of the same name
        that tunes something else (another configuration, seeds, bounds, knobs, objective,
        min_success or sampler seed).
    ImportError
        If Optuna is not installed (``pip install 'morphq[tune]'``).
    """
    st = _settings(
        config,
        seeds=seeds,
        trials=trials,
        bounds=bounds,
        knobs=knobs,
        objective=objective,
        min_success=min_success,
        jobs=jobs,
        sampler_seed=sampler_seed,
        storage=storage,
        study_name=study_name,
        startup_trials=startup_trials,
    )
    optuna = require_optuna()
    verbosity = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    try:
        # the workers are killed when the tuning stops on an exception
        with contextlib.ExitStack() as pool_stack:
            study = open_study(
                optuna,
                storage,
                st.study_name,
                st.spec(),
                trial_sampler(optuna, st.sampler_seed, 0, st.startup_trials),
            )
            pool = pool_stack.enter_context(process_pool(st.jobs)) if st.jobs > 1 else None
            while (k := len(complete_trials(study))) < st.n_trials:
                study.sampler = trial_sampler(optuna, st.sampler_seed, k, st.startup_trials)
                frozen = _run_trial(optuna, study, st, pool)
                if on_trial is not None:
                    on_trial(trial_record(frozen), _result(st, complete_trials(study)))
            return _result(st, complete_trials(study))
    finally:
        optuna.logging.set_verbosity(verbosity)


@dataclass(frozen=True)
class _Settings(TuningSettings):
    """The checked arguments of one :func:`tune_nodes` call: the study's settings, and how
    many trials, workers and random start-up trials this call runs."""

    n_trials: int
    jobs: int
    startup_trials: int


def _settings(
    config: ExperimentConfig,
    *,
    seeds: Sequence[int],
    trials: int,
    bounds: Sequence[Sequence[int]],
    knobs: Mapping[str, Sequence[float]] | None,
    objective: str | Mapping[str, float],
    min_success: float,
    jobs: int,
    sampler_seed: int,
    storage: str | None,
    study_name: str | None,
    startup_trials: int,
) -> _Settings:
    """Check :func:`tune_nodes`'s arguments (its Raises: ValueError)."""
    bounds_t = check_bounds(bounds, config.multiresolution.levels)
    knobs_t = check_knobs(config, knobs)
    seeds_t = tuple(check_int("seeds entries", s, 0, None) for s in seeds)
    if not seeds_t:
        raise ValueError("seeds must list at least one seed, got none")
    check_distinct(seeds_t, f"seeds must not repeat, got {list(seeds_t)}")
    name = study_name if study_name is not None else f"morphq-tune-{config.name}"
    settings = _Settings(
        config=config,
        seeds=seeds_t,
        n_trials=check_int("trials", trials, 1, 1_000_000),
        bounds=bounds_t,
        knobs=knobs_t,
        weights=objective_weights(objective),
        min_success=check_range("min_success", min_success, 0.0, 1.0),
        jobs=check_int("jobs", jobs, 1, 256),
        sampler_seed=check_int("sampler_seed", sampler_seed, 0, 2**63 - 1),
        storage=storage,
        study_name=name,
        startup_trials=check_int("startup_trials", startup_trials, 0, 1_000_000),
    )
    if not isinstance(name, str) or not name:
        raise ValueError(f"study_name must be a non-empty string, got {study_name!r}")
    return settings


def _result(st: _Settings, complete: Sequence[Any]) -> TuningResult:
    """The tuning result of the complete trials: the best is the feasible one of least cost."""
    records = tuple(trial_record(t) for t in sorted(complete, key=lambda t: t.number))
    feasible = [r for r in records if r.feasible]
    best = min(feasible, key=lambda r: (r.cost, r.number)) if feasible else None
    return TuningResult(
        **st.settings(),
        trials=records,
        best_number=None if best is None else best.number,
        best_nodes=None if best is None else best.nodes,
        best_knobs=None if best is None else dict(best.knobs),
        best_cost=None if best is None else best.cost,
        best_config=None if best is None else _trial_config(st.config, best.nodes, best.knobs),
    )


def _run_trial(optuna: Any, study: Any, st: _Settings, pool: cf.Executor | None) -> Any:
    """Ask the study for one trial, run it on every seed, tell the cost; the frozen trial.

    A trial interrupted by any exception (KeyboardInterrupt too) is told as failed.
    """
    trial = study.ask()
    try:
        nodes = [
            trial.suggest_int(f"nodes_{j + 1}", lo, hi, log=True)
            for j, (lo, hi) in enumerate(st.bounds)
        ]
        values: dict[str, float | int] = {
            key: (
                trial.suggest_int(key, int(lo), int(hi))
                if isinstance(lo, int)
                else trial.suggest_float(key, lo, hi)
            )
            for key, (lo, hi) in st.knobs.items()
        }
        attrs = _trial_attrs(
            st.config,
            nodes,
            values,
            st.seeds,
            st.config.multiresolution.levels,
            st.weights,
            st.min_success,
            pool,
            complete_trials(study),
        )
        for key, value in attrs.items():
            trial.set_user_attr(key, value)
        if has_set_constraint(optuna):
            trial.set_constraint("success_shortfall", attrs["success_shortfall"])
            trial.set_constraint("unconverged_fraction", attrs["unconverged_fraction"])
        return study.tell(trial, float(np.median(attrs["costs"])))
    except BaseException:
        study.tell(trial, state=optuna.trial.TrialState.FAIL, skip_if_finished=True)
        raise


def _trial_attrs(
    config: ExperimentConfig,
    nodes: Sequence[int],
    knobs: Mapping[str, float | int],
    seeds: Sequence[int],
    levels: int,
    weights: Mapping[str, float],
    min_success: float,
    pool: cf.Executor | None,
    done: Sequence[Any],
) -> dict[str, Any]:
    """User attributes of a trial: reused from a complete trial of the same values, else run."""
    for t in done:
        ua = t.user_attrs
        if list(ua.get("nodes", ())) == list(nodes) and ua.get("knobs", {}) == dict(knobs):
            return dict(ua)  # runs are deterministic: the same settings, the same runs
    cfg = _trial_config(config, nodes, knobs)
    if pool is None:
        summaries = [run_one(cfg, s) for s in seeds]
    else:
        summaries = list(pool.map(run_one, [cfg] * len(seeds), seeds))
    ev = trial_cost(summaries, levels, weights, cost_ceiling(cfg, weights))
    e2e = [0.0 if v is None else v for v in ev["end_to_end"]]
    ev["nodes"] = [int(n) for n in nodes]
    ev["knobs"] = dict(knobs)
    ev["success_shortfall"] = float(min_success - min(e2e))
    if not all(math.isfinite(c) for c in ev["costs"]):
        raise ValueError(f"the cost of nodes {list(nodes)} is not finite: {ev['costs']}")
    return ev
