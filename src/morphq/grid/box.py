"""The box of R^N that nodes live in: its check, and scaling to and from the unit cube.

Every grid module takes a box as ``lower, upper`` arrays; :func:`check_box` is their one check
and :func:`normalize`/:func:`denormalize` the one map to and from [0, 1]^N
(:mod:`morphq.grid.points` re-exports them).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array

__all__ = ["MAX_NDIM", "check_box", "check_points", "denormalize", "normalize"]

#: Largest dimension accepted (scipy's Halton has bases for far more; this is a sanity bound).
MAX_NDIM = 64


# --------------------------------------------------------------------------- validation


def check_box(
    lower: ArrayLike,
    upper: ArrayLike,
    ndim: int | None = None,
    *,
    names: tuple[str, str] = ("lower", "upper"),
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate a box ``[lower, upper]`` of R^N and return both bounds as float64 (N,) arrays.

    Parameters
    ----------
    lower, upper : array_like, shape (N,)
        Bounds of the box; a scalar is taken as a 1-D box.
    ndim : int, optional
        Required N (for instance the number of columns of a point array).
    names : (str, str)
        Parameter names used in error messages.

    Raises
    ------
    ValueError
        If the bounds are not finite, have different or wrong lengths, or ``lower >= upper`` on
        some axis.
    """
    lo = np.atleast_1d(check_finite_array(names[0], lower))
    hi = np.atleast_1d(check_finite_array(names[1], upper))
    if lo.ndim != 1 or hi.ndim != 1:
        raise ValueError(
            f"{names[0]} and {names[1]} must be 1-D arrays, got shapes {lo.shape} and {hi.shape}"
        )
    if lo.size == 0:
        raise ValueError(f"{names[0]} must have at least one axis, got an empty array")
    if lo.shape != hi.shape:
        raise ValueError(
            f"{names[0]} and {names[1]} must have the same length, got {lo.size} and {hi.size}"
        )
    if ndim is not None and lo.size != ndim:
        raise ValueError(
            f"{names[0]} and {names[1]} must have one value per axis ({ndim}), got {lo.size}"
        )
    if lo.size > MAX_NDIM:
        raise ValueError(f"the box must have at most {MAX_NDIM} axes, got {lo.size}")
    bad = np.flatnonzero(~(lo < hi))
    if bad.size:
        k = int(bad[0])
        raise ValueError(
            f"{names[0]} must be below {names[1]} on every axis, got "
            f"{names[0]}[{k}] = {lo[k]:g} >= {names[1]}[{k}] = {hi[k]:g}"
        )
    extent = hi - lo
    if not np.all(np.isfinite(extent)):
        raise ValueError(f"the box [{names[0]}, {names[1]}] is too large: its extent overflows")
    return lo, hi


def check_points(name: str, points: ArrayLike, ndim: int | None = None) -> NDArray[np.float64]:
    """Validate an (n, N) point array (a 1-D array is taken as n points of a 1-D box)."""
    arr = check_finite_array(name, points)
    if arr.ndim == 1 and ndim in (None, 1):
        arr = arr[:, None]
    if arr.ndim != 2:
        raise ValueError(f"{name} must be an (n, N) array, got shape {arr.shape}")
    if ndim is not None and arr.shape[1] != ndim:
        raise ValueError(
            f"{name} must have one column per axis of the box ({ndim}), got {arr.shape[1]}"
        )
    return arr


# --------------------------------------------------------------------------- scaling


def normalize(points: ArrayLike, lower: ArrayLike, upper: ArrayLike) -> NDArray[np.float64]:
    """Map points of the box ``[lower, upper]`` to the unit cube: ``(x - lower) / (upper - lower)``.

    This is the normalisation of METHOD.md section 4 (coordinates scaled by the domain's
    extents). It is computed in exactly this order, once, by every function that compares
    normalised coordinates, so that exact ties stay exact.

    Parameters
    ----------
    points : array_like, shape (n, N)
    lower, upper : array_like, shape (N,)

    Returns
    -------
    ndarray, shape (n, N), float64
    """
    lo, hi = check_box(lower, upper)
    x = check_points("points", points, lo.size)
    return (x - lo) / (hi - lo)


def denormalize(unit: ArrayLike, lower: ArrayLike, upper: ArrayLike) -> NDArray[np.float64]:
    """Map unit-cube points into the box: ``lower + u * (upper - lower)``, clipped to the box.

    The clip only removes rounding: for u in [0, 1], ``lower + u * (upper - lower)`` can exceed
    ``upper`` by one unit in the last place. ``normalize(denormalize(u))`` equals u to within a
    few ulps (it is not exact in floating point).
    """
    lo, hi = check_box(lower, upper)
    u = check_points("unit", unit, lo.size)
    return np.clip(lo + u * (hi - lo), lo, hi)
