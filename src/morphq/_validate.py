"""Small helpers that make every input check read alike.

Every check raises ``ValueError`` (bad value) or ``TypeError`` (wrong type) with a message
that names the parameter, what is allowed, and the value received, e.g.
``"thickness_pct must be in (0, 40], got 45"``. Validate at the boundary (configs, public
functions), never in inner loops.
"""

from __future__ import annotations

import math
import os
import re
import stat
from collections.abc import Iterable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "check_choice",
    "check_distinct",
    "check_finite",
    "check_finite_array",
    "check_int",
    "check_range",
    "describe_path",
    "fmt_interval",
    "parse_finite",
    "parse_number",
    "read_input_text",
]

_T = TypeVar("_T")

#: A number as a person types it: ASCII digits, an optional sign, point and exponent (no
#: ``1_0``, no Arabic-Indic or full-width digits, which :func:`float` would accept), or the
#: words inf, infinity and nan (refused where a finite number is needed, with their own message).
_NUMBER = re.compile(
    r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|inf|infinity|nan)",
    re.ASCII | re.IGNORECASE,
)


def parse_number(raw: str) -> float:
    """The number ``raw`` (surrounding spaces ignored) as typed by a person, as a float.

    Raises
    ------
    ValueError
        For anything but ASCII digits with an optional sign, decimal point and exponent.

    Examples
    --------
    >>> parse_number(" -1.5e3 ")
    -1500.0
    >>> parse_number("1_0")
    Traceback (most recent call last):
    ...
    ValueError: not a number: '1_0'
    """
    text = str(raw).strip(" \t")
    if _NUMBER.fullmatch(text) is None:
        raise ValueError(f"not a number: {text!r}")
    return float(text)


def describe_path(path: str | Path) -> str:
    """What ``path`` is, in words, for the messages that refuse it (never just "not found").

    One of ``"missing"``, ``"missing (a parent is a file)"``, ``"a regular file"``,
    ``"a directory"``, ``"a FIFO (named pipe)"``, ``"a device"``, ``"a socket"``,
    ``"a symbolic link"``, ``"a dangling symbolic link"``, ``"a symbolic link loop"``.
    """
    p = Path(path)
    try:
        st = os.lstat(p)
    except FileNotFoundError:
        return "missing"
    except NotADirectoryError:
        return "missing (a parent is a file)"
    except OSError as exc:
        return f"unreadable ({exc.strerror})"
    if stat.S_ISLNK(st.st_mode):
        try:
            os.stat(p)
        except FileNotFoundError:
            return "a dangling symbolic link"
        except OSError as exc:
            if exc.errno == 40:  # ELOOP
                return "a symbolic link loop"
            return f"a symbolic link that cannot be followed ({exc.strerror})"
        return "a symbolic link"
    if stat.S_ISDIR(st.st_mode):
        return "a directory"
    if stat.S_ISFIFO(st.st_mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode):
        return "a device"
    if stat.S_ISSOCK(st.st_mode):
        return "a socket"
    return "a regular file" if stat.S_ISREG(st.st_mode) else "not a regular file"


def read_input_text(
    path: str | Path,
    what: str,
    max_bytes: int,
    max_lines: int | None = None,
    *,
    errors: str = "strict",
) -> str:
    """The UTF-8 text of the input file ``path`` (a byte-order mark is accepted), size-checked
    before it is read.

    ``what`` names the file in the messages (``"schedule file"``). A symbolic link to a regular
    file is followed. ``errors`` is the UTF-8 decoder's (``"replace"`` to read any bytes).

    Raises
    ------
    FileNotFoundError
        If ``path`` is missing (or a dangling link).
    ValueError
        If it is not a regular file (a directory, FIFO, device, link loop: named), is over
        ``max_bytes`` bytes or ``max_lines`` lines (the limits stated), or is not UTF-8.
    """
    p = Path(path)
    kind = describe_path(p)
    if kind == "a symbolic link":
        kind = (
            "a regular file" if p.is_file() else f"a symbolic link to {describe_path(p.resolve())}"
        )
    if kind.startswith("missing") or kind == "a dangling symbolic link":
        raise FileNotFoundError(
            f"{what} {str(p)!r} not found" + ("" if kind == "missing" else f" ({kind})")
        )
    if kind != "a regular file":
        raise ValueError(f"{what} {str(p)!r} is {kind}, not a regular file")
    size = p.stat().st_size
    if size > max_bytes:
        raise ValueError(f"{what} {str(p)!r} is {size} bytes; at most {max_bytes} bytes are read")
    try:
        with p.open("rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        raise ValueError(f"{what} {str(p)!r} cannot be read: {exc.strerror}") from None
    if len(data) > max_bytes:
        raise ValueError(
            f"{what} {str(p)!r} is over {max_bytes} bytes; at most {max_bytes} bytes are read"
        )
    try:
        text = data.decode("utf-8-sig", errors=errors)
    except UnicodeDecodeError:
        raise ValueError(f"{what} {str(p)!r} is not UTF-8 text") from None
    if max_lines is not None:
        lines = text.count("\n") + (0 if text.endswith("\n") or not text else 1)
        if lines > max_lines:
            raise ValueError(
                f"{what} {str(p)!r} has {lines} lines; at most {max_lines} lines are read"
            )
    return text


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
        value = parse_number(raw)
    except ValueError:
        raise ValueError(
            f"{option}: {key} must be a number (digits, sign, point, exponent), got {raw.strip()!r}"
        ) from None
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
        if high is None or low is None:  # one bound: "> 0", as check_int's ">= 0"
            bound = f"{'>' if low_open else '>='} {low:g}" if high is None else ""
            bound = bound or f"{'<' if high_open else '<='} {high:g}"
            raise ValueError(f"{name} must be {bound}, got {x:g}")
        raise ValueError(
            f"{name} must be in {fmt_interval(low, high, low_open, high_open)}, got {x:g}"
        )
    return x


def check_int(name: str, value: Any, low: int | None = None, high: int | None = None) -> int:
    """Return ``value`` as an int if it is an integer within ``[low, high]``, else raise.

    A bound of None is none on that side; with one bound the message says ``>= low`` (or
    ``<= high``), e.g. ``"--seed must be an integer >= 0, got -1"``.
    """
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    v = int(value)
    if (low is not None and v < low) or (high is not None and v > high):
        if low is None or high is None:  # one bound: ">= 0", as every command's --seed says
            bound = f">= {low}" if high is None else f"<= {high}"
            raise ValueError(f"{name} must be an integer {bound}, got {v}")
        raise ValueError(f"{name} must be an integer in [{low}, {high}], got {v}")
    return v


def check_distinct(values: Iterable[_T], message: str) -> tuple[_T, ...]:
    """Return ``values`` as a tuple if none of them repeats, else raise ValueError(message).

    ``message`` is the caller's whole line, e.g. ``"seeds must not repeat, got '1,1'"``.
    """
    items = tuple(values)
    if len(set(items)) != len(items):
        raise ValueError(message)
    return items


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
