"""Test doubles shared by several test modules (imported as ``from doubles import ...``)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import load_config, with_overrides

#: Three small levels of the paper's configuration (fast), pauses every 20 episodes.
SMALL = (
    "grid.nodes=[60, 80, 120]",
    "learning.episodes=300",
    "learning.max_steps=60",
    "stopping.pause_every=20",
    "stopping.rollouts=200",
    "learning.learning_rate=0.2",
)


def small_config(*sets: str, **keyed: object) -> ExperimentConfig:
    """The paper's configuration with :data:`SMALL`, then ``sets`` (``"KEY=VALUE"``), then
    ``keyed`` (``**{"KEY": VALUE}``) applied."""
    return with_overrides(load_config(), [*SMALL, *sets, *(f"{k}={v}" for k, v in keyed.items())])


@dataclass
class Coefs:
    """The fields of morphq.aero.Coefficients that the learner reads."""

    cl: np.ndarray
    cl_pressure: np.ndarray
    cm: np.ndarray


def linear_cl(p: np.ndarray) -> np.ndarray:
    """Thin-airfoil-like cl of (n, 4) parameters: linear in camber and incidence, weakly in t."""
    t, m, _pos, a = np.asarray(p, dtype=np.float64).T
    return 2 * np.pi * np.radians(a + 1.65 * m) * (1 + 0.8 * t / 100)


class LinearAero:
    """Test double of AeroModel: cl = :func:`linear_cl`, cm = -0.025 m; counts evaluations."""

    def __init__(self) -> None:
        self.evaluations = 0

    def coefficients(self, params: np.ndarray) -> Coefs:
        p = np.asarray(params)
        self.evaluations += len(p)
        cl = linear_cl(p)
        return Coefs(cl, cl, -0.025 * p[:, 1])
