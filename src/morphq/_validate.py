"""Small helpers that make every input check read alike.

Every check raises ``ValueError`` (bad value) or ``TypeError`` (wrong type) with a message
that names the parameter, what is allowed, and the value received, e.g.
``"thickness_pct must be in (0, 40], got 45"``. Validate at the boundary (configs, public
functions), never in inner loops.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "check_choice",
    "check_finite",
    "check_finite_array",
    "check_int",
    "check_range",
    "fmt_interval",
]


def fmt_interval(low: float | None, high: float | None, low_open: bool, high_open: bool) -> str:
    """Format an interval such as ``(0, 40]`` for an error message."""
    lo = "-inf" if low is None else f"{low:g}"
    hi = "inf" if high is None else f"{high:g}"
    return f"{'(' if low_open or low is None else '['}{lo}, {hi}{')' if high_open or high is None else ']'}"


def check_finite(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise if it is not a finite real number."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(f"{name} must be a real number, got {value!r} ({type(value).__name__})")
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{name} must be a finite number, got {x}")
    return x


def parse_finite(option: str, key: str, raw: str) -> float:
    """The text ``raw`` of item ``key`` of a NAME=VALUE option as a finite float.

    Examples
    --------
    >>> parse_finite("--goal", "cl", " 0.45")
    0.45
    >>> parse_finite("--goal", "cl", "inf")
    Traceback (most recent call last):
    ...
    ValueError: --goal: cl must be a finite number, got 'inf'
    """
    try:
        value = float(raw)
    except ValueError:
        raise ValueError(f"{option}: {key} must be a number, got {raw.strip()!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{option}: {key} must be a finite number, got {raw.strip()!r}")
    return value


def check_range(
    name: str,
    value: Any,
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    high_open: bool = False,
) -> float:
    """Return ``value`` as a float if it is finite and lies in the interval, else raise.

    Parameters
    ----------
    name : str
        Parameter name used in the message.
    value : float
        Value to check.
    low, high : float or None
        Bounds; None means unbounded on that side.
    low_open, high_open : bool
        Whether the bound itself is excluded.
    """
    x = check_finite(name, value)
    bad = (low is not None and (x < low or (low_open and x == low))) or (
        high is not None and (x > high or (high_open and x == high))
    )
    if bad:
        raise ValueError(
            f"{name} must be in {fmt_interval(low, high, low_open, high_open)}, got {x:g}"
        )
    return x


def check_int(name: str, value: Any, low: int | None = None, high: int | None = None) -> int:
    """Return ``value`` as an int if it is an integer within ``[low, high]``, else raise."""
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        lo = "-inf" if low is None else str(low)
        hi = "inf" if high is None else str(high)
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {v}")
    return v


def check_finite_array(name: str, value: ArrayLike, ndim: int | None = None) -> NDArray[np.float64]:
    """Return ``value`` as a float64 array, raising if it has NaN/inf or the wrong ``ndim``."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of real numbers: {exc}") from None
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must be a {ndim}-D array, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        raise ValueError(
            f"{name} must contain only finite numbers, got {bad} NaN or infinite value(s)"
        )
    return arr


def check_choice(name: str, value: Any, choices: tuple[str, ...]) -> None:
    """Raise ValueError unless ``value`` is one of ``choices`` (the message lists them)."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
