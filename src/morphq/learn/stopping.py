"""The stopping criteria of a level, tested at every pause (paper Sec. 5; METHOD.md section 5).

1. **Direct policy comparison** (Sec. 5.1): ``delta_pi``, the fraction of the level's non-goal
   nodes whose greedy action (eq. 6) differs between this pause and the previous one; met when
   ``delta_pi < policy_change`` (5 %). The first pause has no previous policy: it only stores
   pi_1, its ``delta_pi`` is NaN and the criterion is not met.
2. **Performance test** (Sec. 5.2, eq. (8)): the greedy success rate; met when
   ``success >= success threshold`` (98 %; the paper writes "above", METHOD.md says "at
   least"). Two estimators:

   - ``monte_carlo``: ``rollouts`` greedy rollouts from non-goal nodes drawn uniformly, the
     paper's; reported with its 95 % Wilson score interval;
   - ``exact``: greedy rollouts are deterministic, so the success over *every* non-goal node
     is the exact value the Monte Carlo test estimates; its interval is the point itself.

The level stops when both are met, or at its episode budget.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011. Wilson, "Probable
inference, the law of succession, and statistical inference", JASA 22:209-212, 1927.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np
from numpy.typing import NDArray

from morphq._validate import check_int, check_range
from morphq.learn.config import StoppingConfig
from morphq.learn.qlearning_python import SUCCESS

__all__ = [
    "SuccessEstimate",
    "exact_success",
    "level_converged",
    "monte_carlo_success",
    "policy_change",
    "policy_change_met",
    "success_from_wins",
    "success_met",
    "wilson_interval",
]


_Z95 = NormalDist().inv_cdf(0.975)  # 1.959963984540054


@dataclass(frozen=True)
class SuccessEstimate:
    """A greedy success rate with its confidence interval."""

    success: float  # fraction of successful greedy rollouts, in [0, 1]
    low: float  # lower end of the 95 % interval (== success for "exact")
    high: float  # upper end of the 95 % interval
    trials: int  # rollouts made (the number of non-goal nodes for "exact")
    method: str  # "monte_carlo" or "exact"


def policy_change(
    previous: NDArray[np.int64], current: NDArray[np.int64], nongoal: NDArray[np.int64]
) -> float:
    """Fraction of the non-goal nodes whose greedy action changed, delta_pi (Sec. 5.1).

    Parameters
    ----------
    previous, current : ndarray of int64, shape (n,)
        Greedy actions at two successive pauses (:func:`morphq.learn.qlearning.greedy_policy`).
    nongoal : ndarray of int64
        Indices of the non-goal nodes.

    Returns
    -------
    float
        In [0, 1]; 0 when there is no non-goal node.
    """
    if previous.shape != current.shape:
        raise ValueError(
            f"previous and current policies must have the same shape, got {previous.shape} "
            f"and {current.shape}"
        )
    if nongoal.size == 0:
        return 0.0
    return float(np.count_nonzero(previous[nongoal] != current[nongoal]) / nongoal.size)


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    Notes
    -----
    With p = k/n and z the two-sided normal quantile,
    ``(p + z^2/(2n) +- z sqrt(p(1-p)/n + z^2/(4n^2))) / (1 + z^2/n)`` (Wilson 1927). Unlike the
    normal approximation it stays inside [0, 1] and is sensible at p = 0 or 1 (at 500 of 500
    successes the lower end is 0.9924).
    """
    n = check_int("trials", trials, 1, None)
    k = check_int("successes", successes, 0, n)
    check_range("confidence", confidence, 0.0, 1.0, low_open=True, high_open=True)
    z = _Z95 if confidence == 0.95 else NormalDist().inv_cdf(0.5 + confidence / 2.0)
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denom
    low = 0.0 if k == 0 else max(0.0, centre - half)  # exact ends at k = 0 and k = n
    high = 1.0 if k == n else min(1.0, centre + half)
    return low, high


def monte_carlo_success(
    q: NDArray[np.float64],
    noted: NDArray[np.bool_],
    neighbors: NDArray[np.int64],
    goal: NDArray[np.bool_],
    nongoal: NDArray[np.int64],
    rollouts: int,
    max_steps: int,
    rng: np.random.Generator,
) -> SuccessEstimate:
    """The Monte Carlo performance test (Sec. 5.2, eq. (8)) with its 95 % Wilson interval.

    ``rollouts`` greedy rollouts (:func:`morphq.learn.qlearning.rollout_outcomes`) from non-goal
    nodes drawn uniformly with ``rng``; a success reaches a pseudogoal within ``max_steps``
    without choosing a move that has no neighbour.
    """
    from morphq.learn.qlearning import monte_carlo_successes  # numba: not for reading a run

    rollouts = check_int("rollouts", rollouts, 1, None)
    if nongoal.size == 0:
        return SuccessEstimate(1.0, 1.0, 1.0, 0, "monte_carlo")
    wins = monte_carlo_successes(q, noted, neighbors, goal, nongoal, rollouts, max_steps, rng)
    return success_from_wins(wins, rollouts)


def success_from_wins(wins: int, rollouts: int) -> SuccessEstimate:
    """The Monte Carlo estimate from a count of successful rollouts, with its Wilson interval."""
    low, high = wilson_interval(wins, rollouts)
    return SuccessEstimate(wins / rollouts, low, high, rollouts, "monte_carlo")


def exact_success(
    q: NDArray[np.float64],
    noted: NDArray[np.bool_],
    neighbors: NDArray[np.int64],
    goal: NDArray[np.bool_],
    nongoal: NDArray[np.int64],
    max_steps: int,
) -> SuccessEstimate:
    """The success rate of the greedy policy over every non-goal node (the exact value).

    A greedy rollout is deterministic given its start, so this is the expectation of the
    Monte Carlo test's estimate. No random numbers are drawn.
    """
    from morphq.learn.qlearning import rollout_outcomes  # numba: not for reading a run

    if nongoal.size == 0:
        return SuccessEstimate(1.0, 1.0, 1.0, 0, "exact")
    outcome, _, _ = rollout_outcomes(q, noted, neighbors, goal, nongoal, max_steps)
    s = float(np.count_nonzero(outcome == SUCCESS) / nongoal.size)
    return SuccessEstimate(s, s, s, int(nongoal.size), "exact")


def policy_change_met(delta_pi: float, threshold: float) -> bool:
    """Criterion 1: ``delta_pi < threshold``; never met at the first pause (delta_pi is NaN)."""
    return bool(not math.isnan(delta_pi) and delta_pi < threshold)


def success_met(success: float, threshold: float) -> bool:
    """Criterion 2: ``success >= threshold``."""
    return bool(success >= threshold)


def level_converged(delta_pi: float, success: float, config: StoppingConfig) -> bool:
    """Both criteria met: the level stops (Sec. 5: "Both ... must be met")."""
    return policy_change_met(delta_pi, config.policy_change) and success_met(
        success, config.success
    )
