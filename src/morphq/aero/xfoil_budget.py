"""XFOIL's timeouts: what one session may take, and the budget of timeouts a run may lose."""

from __future__ import annotations

import threading

from morphq._validate import check_range

__all__ = [
    "DEFAULT_BUDGET",
    "TIMEOUT_BASE",
    "TIMEOUT_PER_POINT",
    "XfoilBudget",
    "XfoilError",
    "allowance",
]

#: Seconds every airfoil of a session is allowed on top of its points.
TIMEOUT_BASE = 2.0
#: Seconds allowed per ALFA command: (viscous, inviscid).
TIMEOUT_PER_POINT = (3.0, 0.5)
#: Seconds of XFOIL timeouts one model (one learning run) may lose before giving up.
DEFAULT_BUDGET = 120.0


class XfoilError(ValueError):
    """XFOIL could not be run or gave no usable output.

    A ``ValueError`` so that the command line reports it in one line (exit status 2).
    """


class XfoilBudget:
    """Seconds of XFOIL timeouts a run may lose in total, shared by all its sessions.

    Parameters
    ----------
    seconds : float
        The budget, >= 0 (:data:`DEFAULT_BUDGET` by default).

    Attributes
    ----------
    spent : float
        Seconds lost to timeouts so far.
    timeouts : int
        Number of timeouts so far.

    Examples
    --------
    >>> b = XfoilBudget(10.0)
    >>> b.charge(4.0)
    >>> b.remaining
    6.0
    """

    def __init__(self, seconds: float = DEFAULT_BUDGET) -> None:
        self.seconds = check_range("xfoil budget", seconds, 0.0, 1e7)
        self.spent = 0.0
        self.timeouts = 0
        self._lock = threading.Lock()

    def __getstate__(self) -> dict[str, float]:
        return {"seconds": self.seconds, "spent": self.spent, "timeouts": self.timeouts}

    def __setstate__(self, state: dict[str, float]) -> None:
        self.seconds, self.spent = state["seconds"], state["spent"]
        self.timeouts = int(state["timeouts"])
        self._lock = threading.Lock()

    def __repr__(self) -> str:
        return f"XfoilBudget(seconds={self.seconds:g}, spent={self.spent:.3g}, timeouts={self.timeouts})"

    @property
    def remaining(self) -> float:
        """Seconds left."""
        return self.seconds - self.spent

    def charge(self, seconds: float) -> None:
        """Record a timeout of ``seconds``; XfoilError once the budget is overspent."""
        with self._lock:
            self.spent += seconds
            self.timeouts += 1
            if self.spent > self.seconds:
                raise XfoilError(
                    f"xfoil hung {self.timeouts} time(s), {self.spent:.0f} s lost to timeouts, "
                    f"over this run's budget of {self.seconds:g} s: giving up (see "
                    "morphq.aero.xfoil: a sick xfoil installation, or shapes it cannot solve)"
                )


def allowance(count: int, reynolds: float, timeout: float | None) -> float:
    """Seconds one airfoil of ``count`` ALFA commands may take (``timeout`` overrides)."""
    if timeout is not None:
        return timeout
    return TIMEOUT_BASE + TIMEOUT_PER_POINT[0 if reynolds > 0 else 1] * count
