"""Aerodynamic requirements: one coefficient's value (the paper), or cl and cm together.

A *requirement* is a mapping from coefficient names to values, ``{"cl": 0.45}`` or the trim
requirement ``{"cl": 0.5, "cm": -0.05}``. Eq. (10) of Lampton, Valasek & Kumar (2011) rewards
a move by how much closer it brings the coefficient to its goal, ``|g - c(s)| - |g - c(s')|``.
For a requirement vector the distance generalises to

    d(s) = sqrt((c1(s) - g1)**2 + (w * (c2(s) - g2))**2),

with the weight w converting the second coefficient into the first one's units (so that the
goal range gr keeps its meaning: a pseudogoal has d <= gr), and the reward is
``r = d(s) - d(s')``; with one coefficient d = |c1 - g1| and this is eq. (10) itself
(docs/theory.md, "Requirement vectors").

The learner (:mod:`morphq.learn.driver`) works on one value per node and a target g. A requirement
vector is handed to it unchanged in form (:class:`morphq.learn.objective.RequirementObjective`,
for the airfoil's (cl, cm) and any objective of two coefficients): the node value is ``g1 + d(s)``, so that
``|g1 - value| = d(s)``, the pseudogoals are ``d <= gr`` and eq. (10) on these values is the
reward above. The paper's configuration (one coefficient) never takes this path: its node
values are the coefficient itself, bit for bit.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import parse_finite

__all__ = [
    "COEFFICIENTS",
    "parse_requirement",
    "requirement_distance",
]

#: The coefficients a requirement may name.
COEFFICIENTS: tuple[str, ...] = ("cl", "cm")


def requirement_distance(
    cl: ArrayLike,
    cm: ArrayLike,
    requirement: Mapping[str, float],
    *,
    first: str = "cl",
    weight: float = 1.0,
) -> NDArray[np.float64]:
    """Distance of coefficients to a requirement, in the first coefficient's units.

    Parameters
    ----------
    cl, cm : array_like, shape (n,)
        Lift and pitching-moment coefficients.
    requirement : mapping
        ``{name: value}`` for one or two of ``"cl"``, ``"cm"``.
    first : {"cl", "cm"}
        The requirement's first coefficient (the learned goal's ``goal.coefficient``); the
        other one, if required, is scaled by ``weight``.
    weight : float
        Scale of the second coefficient into the first's units, > 0.

    Returns
    -------
    ndarray, shape (n,)
        ``|c1 - g1|`` for one coefficient, ``sqrt((c1 - g1)**2 + (weight * (c2 - g2))**2)``
        for two.
    """
    coeffs = {"cl": np.asarray(cl, dtype=np.float64), "cm": np.asarray(cm, dtype=np.float64)}
    d1 = np.abs(coeffs[first] - float(requirement[first]))
    others = [k for k in requirement if k != first]
    if not others:
        return d1
    (second,) = others
    d2 = weight * (coeffs[second] - float(requirement[second]))
    # sqrt of the sum of squares, not hypot: plain Python (docs/reference_controller.py)
    # computes the same floats with math.sqrt
    out: NDArray[np.float64] = np.sqrt(d1 * d1 + d2 * d2)
    return out


def parse_requirement(
    text: str, *, option: str = "--goal", names: Sequence[str] = COEFFICIENTS
) -> dict[str, float]:
    """Parse ``"cl=0.45"`` or ``"cl=0.5,cm=-0.05"`` into a requirement.

    ``names`` are the coefficients a requirement may name (default the airfoil's cl and cm; a
    custom objective's run names its own, e.g. ``("c",)``).

    Raises
    ------
    ValueError
        For an unknown coefficient name, a repeated one, or a value that is not a finite number.
    """
    out: dict[str, float] = {}
    for item in str(text).split(","):
        key, sep, raw = item.partition("=")
        key = key.strip().lower()
        if not sep or not key:
            raise ValueError(f"{option} takes NAME=VALUE items such as cl=0.45, got {text!r}")
        if key not in names:
            raise ValueError(f"{option}: unknown coefficient {key!r}; allowed: {', '.join(names)}")
        if key in out:
            raise ValueError(f"{option}: {key} given twice in {text!r}")
        value = parse_finite(option, key, raw)
        out[key] = value
    return out
