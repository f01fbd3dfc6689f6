"""The Optuna side of tuning: the optional import, the per-trial seeded sampler, the study.

:func:`~morphq.experiment.studies.tuning.tune_nodes` describes the method; this module holds what it
asks of Optuna: :func:`require_optuna` (the optional dependency, with its install command),
:func:`trial_sampler` (a fresh TPE sampler seeded from ``(sampler_seed, k)`` before each trial,
which makes a resumed study suggest what an uninterrupted one would), :func:`open_study` (a new
study, or a stored one that must tune the same thing) and :func:`complete_trials`.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from morphq.experiment.studies.trials import trial_constraints

__all__ = ["STUDY_ATTR", "complete_trials", "open_study", "require_optuna", "trial_sampler"]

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
