"""Test doubles shared by several test modules (imported as ``from doubles import ...``)."""

from __future__ import annotations

import errno
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import load_config, with_overrides
from morphq.learn.config import (
    BoxConfig,
    GoalConfig,
    GridConfig,
    LearnerConfig,
    LearningConfig,
    MultiresConfig,
    StoppingConfig,
)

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


@dataclass
class Level:
    """The fields of one learned level that the controller and its verification read."""

    nodes: np.ndarray
    values: np.ndarray
    neighbors: np.ndarray
    q: np.ndarray
    noted: np.ndarray
    goal: np.ndarray
    goal_range: float = 0.0
    region: np.ndarray | None = None


def chain_level(xs: list[float], greedy: list[int], goal_range: float, target: float) -> Level:
    """Nodes on a line with c = x, neighbours along the line, Q making ``greedy`` the policy."""
    n = len(xs)
    nb = np.array([[i - 1 if i > 0 else -1, i + 1 if i < n - 1 else -1] for i in range(n)])
    q = np.zeros((n, 2))
    q[np.arange(n), greedy] = 1.0
    values = np.array(xs, dtype=float)
    return Level(
        nodes=values[:, None],
        values=values,
        neighbors=nb.astype(np.int64),
        q=q,
        noted=np.zeros((n, 2), dtype=bool),
        goal=np.abs(values - target) <= goal_range,
        goal_range=goal_range,
        region=np.array([[min(xs)], [max(xs)]]),
    )


def objective_config(
    lower: list[float],
    upper: list[float],
    target: float,
    *,
    initial_range: float,
    nodes: tuple[int, ...] = (181, 359, 2003),
    method: str = "halton",
    shrink: float = 0.2,
    learning: LearningConfig | None = None,
    stopping: StoppingConfig | None = None,
    axis_names: tuple[str, ...] = (),
) -> LearnerConfig:
    """The LearnerConfig of a test problem (the tables spelled out once, here)."""
    return LearnerConfig(
        problem=BoxConfig(state=axis_names, lower=tuple(lower), upper=tuple(upper)),
        goal=GoalConfig(target=target, initial_range=initial_range),
        grid=GridConfig(method=method, nodes=nodes),  # type: ignore[arg-type]
        multiresolution=MultiresConfig(levels=len(nodes), shrink=shrink),
        learning=LearningConfig() if learning is None else learning,
        stopping=StoppingConfig() if stopping is None else stopping,
    )


def plane(x: np.ndarray) -> np.ndarray:
    """c(x) = x0 + x1, a module-level objective importable by its path ``doubles:plane``."""
    return np.asarray(x, dtype=np.float64).sum(axis=1)


#: A goal set's tiny configuration (TOML): two levels of 40 and 60 nodes, 400 episodes.
TINY_GOALS = """\
name = "tiny_goals"
[grid]
nodes = [40, 60]
[multiresolution]
levels = 2
carry_over = "zero"
[learning]
learning_rate = 1.0
discount = 0.97
episodes = 400
[stopping]
pause_every = 50
rollouts = 100
[aero]
panels = 40
"""


def full_disk_under(monkeypatch: Any, root: Path) -> None:
    """Make every file moved into place under ``root`` fail as on a full disk
    (``os.replace`` raises ENOSPC: the last step of :mod:`morphq._output`'s writes; numba's
    cache and SQLite, elsewhere, still write)."""
    real = os.replace

    def full(src: Any, dst: Any, *args: Any, **kwargs: Any) -> None:
        if Path(dst).is_relative_to(root):
            raise OSError(errno.ENOSPC, "No space left on device")
        real(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "replace", full)
