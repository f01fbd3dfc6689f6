"""Goal sets learned at several flight conditions (``morphq learn --goals ... --alpha 0,2,4,6``).

A run directory of ``"kind": "flight_conditions"`` holds one goal set per incidence,
``alpha_<a>/`` (:func:`morphq.experiment.goalset.write_conditions`); :class:`FlightConditions`
reads it as one :class:`~morphq.experiment.control.MorphController` per incidence, and
:meth:`FlightConditions.at` gives the one of a segment's incidence (``morphq fly`` with an
``alpha`` column). :func:`load_controllers` reads either kind of run.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from morphq.experiment.control import MorphController

__all__ = ["FlightConditions", "load_controllers"]


class FlightConditions:
    """One goal set's controller per incidence (degrees), sharing their state axes."""

    def __init__(self, controllers: dict[float, MorphController], path: Path | None = None):
        if not controllers:
            raise ValueError("flight conditions need at least one goal set")
        self.controllers = dict(sorted(controllers.items()))
        self.path = path
        first = next(iter(self.controllers.values()))
        self.state_names = first.state_names
        self.names = first.names

    @property
    def incidences(self) -> tuple[float, ...]:
        """The incidences learned, ascending."""
        return tuple(self.controllers)

    def at(self, alpha: float | None) -> MorphController:
        """The controller learned at incidence ``alpha`` (to 1e-9; None: the only one).

        Raises
        ------
        ValueError
            For an incidence not learned (naming those that were).
        """
        learned = ", ".join(f"{a:g}" for a in self.incidences)
        if alpha is None:
            if len(self.controllers) == 1:
                return next(iter(self.controllers.values()))
            raise ValueError(
                f"this run learned goal sets at incidences {learned} deg: name a segment's "
                "incidence (an alpha column, or --alpha)"
            )
        for a, ctl in self.controllers.items():
            if abs(a - float(alpha)) <= 1e-9:
                return ctl
        raise ValueError(
            f"incidence {float(alpha):g} deg was not learned by this run (learned: {learned}); "
            f"learn it with morphq learn --goals ... --alpha"
        )

    @classmethod
    def from_run(cls, run_dir: str | Path) -> FlightConditions:
        """Read a run of goal sets at several incidences, or any run as one condition.

        The summary of a run of goal sets at incidences is cross-checked against the
        directories it lists: each entry's ``alpha_<a>`` must hold a goal set (itself checked,
        :func:`~morphq.experiment.goalset_summary.read_goal_set`) of the run's configuration
        and seed at that very incidence, and the entries must be the run's incidences, once
        each, so that an edited summary or a goal set copied over another cannot make ``fly``
        use one incidence's tables for another.

        Raises
        ------
        FileNotFoundError, ValueError
            If the directory is not a finished run, or lists a goal set that is not one (one
            line, naming the summary and the entry).
        """
        from morphq.experiment.goalset_targets import CONDITIONS_KIND
        from morphq.experiment.store.layout import SUMMARY_NAME
        from morphq.experiment.store.read import read_summary

        run = Path(run_dir)
        path = run / SUMMARY_NAME
        doc = read_summary(path) if path.is_file() else None
        if not isinstance(doc, dict) or doc.get("kind") != CONDITIONS_KIND:
            # (an unfinished goal set or run at incidences: from_run says how to finish it)
            ctl = MorphController.from_run(run)
            # an objective's run has no incidence: one condition, at 0
            return cls({float(getattr(ctl.config.problem, "incidence", 0.0)): ctl}, run)
        config, seed, alphas = _checked_summary(doc, path)
        controllers = {}
        for alpha in alphas:
            controllers[alpha] = _condition(run, path, config, seed, alpha)
        return cls(controllers, run)


#: Most incidences in one run.
MAX_CONDITIONS = 1000


def _checked_summary(doc: dict[str, Any], path: Path) -> tuple[Any, int, list[float]]:
    """The configuration, seed and incidences of a conditions summary, its entries checked."""
    import math

    from morphq.airfoil.config import ExperimentConfig
    from morphq.experiment.config import config_from_dict
    from morphq.experiment.goalset import condition_dir_name

    where = repr(str(path))
    seed = doc.get("seed")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ValueError(f"{where} is not a summary of goal sets at incidences: no integer seed")
    entries = doc.get("conditions")
    if not isinstance(entries, list) or not 0 < len(entries) <= MAX_CONDITIONS:
        raise ValueError(
            f"{where} must list 1 to {MAX_CONDITIONS} goal sets under conditions; the summary "
            "was edited or damaged"
        )
    if not isinstance(doc.get("config"), dict):
        raise ValueError(f"{where} is not a summary of goal sets at incidences: no configuration")
    try:
        config = config_from_dict(doc["config"], base=ExperimentConfig())
    except (ValueError, TypeError, KeyError, AttributeError, RecursionError) as exc:
        reason = " ".join(str(exc).split())
        raise ValueError(f"{where} holds an invalid configuration: {reason}") from None
    alphas: list[float] = []
    for entry in entries:
        alpha = entry.get("alpha") if isinstance(entry, dict) else None
        if (
            isinstance(alpha, bool)
            or not isinstance(alpha, int | float)
            or not math.isfinite(alpha)
        ):
            raise ValueError(f"{where} lists a goal set without a finite incidence: {entry!r}")
        alpha = float(alpha)
        if entry.get("dir") != condition_dir_name(alpha):
            raise ValueError(
                f"{where} lists a goal set {entry.get('dir')!r} for incidence "
                f"{alpha:g}; it must be {condition_dir_name(alpha)!r}"
            )
        if any(abs(a - alpha) <= 1e-9 for a in alphas):
            raise ValueError(f"{where} lists incidence {alpha:g} twice; the summary was edited")
        alphas.append(alpha)
    recorded = doc.get("incidences")
    if recorded is not None and recorded != alphas:
        raise ValueError(
            f"{where} lists goal sets at {', '.join(f'{a:g}' for a in alphas)} deg, the run "
            f"learned {recorded!r}; the summary was edited or damaged"
        )
    return config, int(seed), alphas


def _without_goals(config: Any) -> dict[str, Any]:
    """A configuration as a dict, without its goal values (trimmed or extended per set)."""
    from morphq.experiment.config import config_to_dict

    out = config_to_dict(config)
    goal = dict(out.get("goal", {}))
    for key in ("targets", "second_targets"):
        goal.pop(key, None)
    out["goal"] = goal
    return out


def _condition(run: Path, path: Path, config: Any, seed: int, alpha: float) -> MorphController:
    """The goal set ``alpha_<a>`` of a conditions run, checked to be that incidence's."""
    from morphq.experiment.goalset import condition_config, condition_dir_name
    from morphq.experiment.store.layout import SUMMARY_NAME
    from morphq.experiment.store.read import read_summary

    sub = run / condition_dir_name(alpha)
    ctl = MorphController.from_run(sub)  # a goal set, every entry cross-checked
    got = float(getattr(ctl.config.problem, "incidence", float("nan")))
    if not abs(got - alpha) <= 1e-9:
        raise ValueError(
            f"{str(sub)!r} (listed in {str(path)!r} for incidence {alpha:g} deg) holds the goal "
            f"set of incidence {got:g} deg; the run was edited or damaged"
        )
    sub_seed = read_summary(sub / SUMMARY_NAME).get("seed")
    if sub_seed != seed or _without_goals(ctl.config) != _without_goals(
        condition_config(config, alpha)
    ):
        raise ValueError(
            f"{str(sub)!r} (listed in {str(path)!r}) holds a goal set of another configuration "
            f"or seed than the run's (seed {seed}); the run was edited or damaged"
        )
    return ctl


def load_controllers(run_dir: str | Path, alphas: Sequence[float | None]) -> list[MorphController]:
    """The controller of each segment's incidence (None: the run's only one)."""
    conditions = FlightConditions.from_run(run_dir)
    return [conditions.at(a) for a in alphas]
