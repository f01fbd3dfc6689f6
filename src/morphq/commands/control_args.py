"""The options ``morphq control`` and ``morphq fly`` share: ``--tol``, ``--no-learn``, ``--prefer``.

A module of its own so that ``morphq fly --help`` does not load ``morphq control``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = [
    "add_tolerance_option",
    "check_alpha",
    "check_reynolds",
    "check_tolerance_spread",
    "parse_tolerance",
]


def add_tolerance_option(p: Any) -> None:
    """The ``--no-learn``, ``--prefer``, ``--prefer-refine``, ``--prefer-route``, ``--re`` and
    ``--tol`` options of ``control`` and ``fly``."""
    p.add_argument(
        "--no-learn",
        action="store_true",
        help=(
            "refuse (exit 2) a requirement no learned goal's controller reaches, instead of "
            "learning it into the goal set's run directory"
        ),
    )
    p.add_argument(
        "--prefer",
        choices=("min-cd", "min-abs-cm", "min-travel"),
        default=None,
        help=(
            "once the requirement is met, move on to the shape within tolerance of least drag "
            "(at --re), least |cm|, or the shortest path in the state"
        ),
    )
    p.add_argument(
        "--prefer-refine",
        action="store_true",
        help=(
            "with --prefer: choose also among the shapes within tolerance of a goal learned with "
            "4x the nodes along the band (learned into the run where none is near yet, reused "
            "after)"
        ),
    )
    p.add_argument(
        "--prefer-route",
        choices=("any", "band"),
        default="any",
        help=(
            "with --prefer: any (default) lets the way to the preferred shape leave the band "
            "(the line says how many shapes on it miss the requirement); band moves on through "
            "shapes within tolerance only, so the requirement once met is kept"
        ),
    )
    p.add_argument(
        "--re",
        dest="reynolds",
        type=float,
        default=None,
        metavar="RE",
        help="Reynolds number in (0, 1e9] of --prefer min-cd on an inviscid run (NeuralFoil's "
        "drag); control refuses it without --prefer min-cd",
    )
    p.add_argument(
        "--alpha",
        type=float,
        default=None,
        metavar="DEG",
        help="the incidence whose goal set to use, of a run learned with --alpha (fly: the "
        "default of a segment without an alpha column)",
    )
    p.add_argument(
        "--tol",
        default=None,
        metavar="TOL",
        help=(
            "tolerance on each required coefficient: one number for all, or per coefficient, "
            "e.g. cl=0.005,cm=0.01 (default: the run's final goal range on each)"
        ),
    )


def parse_tolerance(
    text: str | None, names: Sequence[str] = ("cl", "cm")
) -> float | dict[str, float] | None:
    """``--tol``: ``None``, one number (``"0.005"``) or ``"cl=0.005,cm=0.01"`` (coefficients
    among ``names``: the run's own).

    Raises
    ------
    ValueError
        For a malformed item or a value that is not a finite number > 0.
    """
    from morphq._validate import parse_finite
    from morphq.airfoil.requirements import parse_requirement

    if text is None:
        return None
    given: float | dict[str, float]
    given = (
        parse_requirement(text, option="--tol", names=names)
        if "=" in text
        else parse_finite("--tol", "tolerance", text)
    )
    values = given.values() if isinstance(given, dict) else [given]
    if any(v <= 0 for v in values):
        raise ValueError(f"--tol takes tolerances > 0, got {text!r}")
    return given


def check_tolerance_spread(
    tol: float | dict[str, float] | None, ctl: Any, required: Sequence[str]
) -> None:
    """Refuse a ``--tol`` on a ``required`` coefficient at least as wide as that coefficient's
    whole spread over the run's level-1 shapes: every learned shape would meet it, so any
    start is "reached" (``--tol 5``, perhaps meant as 5 %, reported success after 0 moves).

    Raises
    ------
    ValueError
        One line naming the coefficient, its spread and the largest tolerance allowed.
    """
    if tol is None:
        return
    import numpy as np

    level = ctl.goals[0].levels[0]
    for name in (n for n in ctl.names if n in required):
        value = tol.get(name) if isinstance(tol, dict) else tol
        values = np.asarray(getattr(level, name, ()), dtype=np.float64)
        if value is None or values.size < 2:
            continue
        lo, hi = float(values.min()), float(values.max())
        if value >= hi - lo:
            raise ValueError(
                f"--tol {name}={value:g} is as wide as {name}'s whole spread over the run's "
                f"level-1 shapes ({lo:.4g} to {hi:.4g}): each of them would meet a requirement in that "
                f"range (allowed: "
                f"below {hi - lo:.4g})"
            )


def check_reynolds(reynolds: float | None, prefer: Sequence[str | None] | None = None) -> None:
    """``--re``: None, or a finite Reynolds number in (0, 1e9] (NeuralFoil's range); with
    ``prefer`` (``control``'s one preference), only beside ``--prefer min-cd``, whose drag
    it sets.

    Raises
    ------
    ValueError
        For a value that is not such a number, or ``--re`` with another preference.
    """
    if reynolds is None:
        return
    from morphq._validate import check_range

    check_range("--re", reynolds, 0.0, 1e9, low_open=True)
    if prefer is not None and "min-cd" not in prefer:
        given = ", ".join(f"--prefer {p}" for p in prefer if p) or "no --prefer"
        raise ValueError(
            f"--re sets the Reynolds number of --prefer min-cd's drag; it does nothing with "
            f"{given} (drop --re, or use --prefer min-cd)"
        )


def check_alpha(alpha: float | None) -> None:
    """``--alpha``: None or a finite incidence (one the run did not learn is refused with the
    incidences it did, by :meth:`~morphq.experiment.conditions.FlightConditions.at`).

    Raises
    ------
    ValueError
        For NaN or an infinity.
    """
    if alpha is not None:
        from morphq._validate import check_finite

        check_finite("--alpha", alpha)
