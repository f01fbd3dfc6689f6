"""The records of a controller's verification: its failures and its exact figures.

:func:`morphq.learn.verify.verify_controller` returns a :class:`Verification` (the exact
end-to-end success from uniform shapes in D, the share of D that fails in each way) with one
:class:`Failure` per place the controller's runs end without reaching the final goal range,
classified into :data:`FAILURE_KINDS` (see :mod:`morphq.learn.verify`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["FAILURE_KINDS", "Failure", "Verification"]

#: Failure classes of :func:`verify_controller`, in the order they are reported.
FAILURE_KINDS: tuple[str, ...] = (
    "straddling_cycle",
    "cycle",
    "dead_end",
    "no_action",
    "step_limit",
    "short",
)


@dataclass(frozen=True)
class Failure:
    """One way the controller fails, with the share of D that ends in it."""

    kind: str  # one of FAILURE_KINDS
    level: int  # 1-based level whose greedy rollout fails
    nodes: tuple[int, ...]  # where: the cycle's nodes, the dead-end node, or the last node
    entry: int  # node of that level where its rollout started
    share: float  # fraction of D (uniform shapes) whose controller run ends here
    starts: tuple[int, ...]  # the level-1 start nodes of those runs
    path: tuple[int, ...] = ()  # the failing level's rollout from ``entry``

    def to_dict(
        self, levels: Sequence[Any] | None = None, target: float | None = None
    ) -> dict[str, Any]:
        """JSON-ready fields; with the levels, also the coordinates and values of ``nodes``."""
        out: dict[str, Any] = {
            "kind": self.kind,
            "level": self.level,
            "nodes": list(self.nodes),
            "entry": self.entry,
            "share": self.share,
            "starts": len(self.starts),
        }
        if levels is not None:
            lev = levels[self.level - 1]
            out["coords"] = [[float(v) for v in lev.nodes[i]] for i in self.nodes]
            out["values"] = [float(lev.values[i]) for i in self.nodes]
        return out


@dataclass(frozen=True, eq=False)
class Verification:
    """The exact end-to-end figures of a controller (:func:`verify_controller`)."""

    end_to_end: float  # exact success from uniform shapes in D
    last_level: float  # exact share that succeeds through the last level's own policy
    shares: NDArray[np.float64]  # (v_1,) D-share of each level-1 node
    start_success: NDArray[np.bool_]  # (v_1,) controller succeeds from level-1 node i
    start_last_level: NDArray[np.bool_]  # (v_1,) ... and through the last level's policy
    failures: tuple[Failure, ...]  # largest share first
    level_success: tuple[float, ...]  # exact greedy success of each level over its non-goal nodes
    shares_sum: float = 1.0  # sum of the shares (1 to rounding; a check)
    extra: dict[str, Any] = field(default_factory=dict)

    def by_kind(self) -> dict[str, float]:
        """D-share of the failures of each kind (every kind of FAILURE_KINDS, 0 if none)."""
        out = dict.fromkeys(FAILURE_KINDS, 0.0)
        for f in self.failures:
            out[f.kind] += f.share
        return out

    def to_dict(
        self, levels: Sequence[Any] | None = None, max_failures: int = 20
    ) -> dict[str, Any]:
        """JSON-ready summary: the figures, the share per failure kind, the largest failures."""
        return {
            "end_to_end": self.end_to_end,
            "last_level": self.last_level,
            "failed_share": float(1.0 - self.end_to_end),
            "failing_starts": int(np.count_nonzero(~self.start_success)),
            "level_success": list(self.level_success),
            "failure_share": self.by_kind(),
            "failures": [f.to_dict(levels) for f in self.failures[:max_failures]],
            "failures_listed": min(len(self.failures), max_failures),
            "failures_total": len(self.failures),
        }
