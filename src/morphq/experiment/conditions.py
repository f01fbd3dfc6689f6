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

        Raises
        ------
        FileNotFoundError, ValueError
            If the directory is not a finished run, or lists a goal set that is not one.
        """
        from morphq.experiment.goalset import CONDITIONS_KIND, condition_dir_name
        from morphq.experiment.store.layout import SUMMARY_NAME
        from morphq.experiment.store.read import read_summary

        run = Path(run_dir)
        path = run / SUMMARY_NAME
        doc = read_summary(path) if path.is_file() else None
        if not isinstance(doc, dict) or doc.get("kind") != CONDITIONS_KIND:
            ctl = MorphController.from_run(run)
            # an objective's run has no incidence: one condition, at 0
            return cls({float(getattr(ctl.config.problem, "incidence", 0.0)): ctl}, run)
        controllers = {}
        for entry in doc.get("conditions", []):
            alpha = float(entry["alpha"])
            if entry.get("dir") != condition_dir_name(alpha):
                raise ValueError(
                    f"{str(path)!r} lists a goal set {entry.get('dir')!r} for incidence "
                    f"{alpha:g}; it must be {condition_dir_name(alpha)!r}"
                )
            controllers[alpha] = MorphController.from_run(run / condition_dir_name(alpha))
        return cls(controllers, run)


def load_controllers(run_dir: str | Path, alphas: Sequence[float | None]) -> list[MorphController]:
    """The controller of each segment's incidence (None: the run's only one)."""
    conditions = FlightConditions.from_run(run_dir)
    return [conditions.at(a) for a in alphas]
