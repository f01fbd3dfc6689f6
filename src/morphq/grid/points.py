"""Node generators for a box of R^N, and scaling to and from the unit cube.

Each level j of the multiresolution learner has a box region R_j and v_j nodes from a point
generator scaled into it (Lampton, Valasek & Kumar 2011, Sec. 3; METHOD.md section 3). This
module makes those nodes; :mod:`morphq.grid.regions` sizes the regions and
:mod:`morphq.grid.coverage` measures how well the nodes cover their box.

Generators (``method``)
-----------------------
``"halton"``
    The paper's unscrambled Halton sequence (``scipy.stats.qmc.Halton(scramble=False)``), bases
    2, 3, 5, 7, 11, 13, ... (the first N primes), one per axis. It is deterministic: ``seed`` is
    ignored. **Start index**: point 0 of the sequence is the radical inverse of the integer 0,
    i.e. the origin corner ``lower`` itself; ``skip`` drops the first ``skip`` points, so row r
    of the result is sequence point ``skip + r`` (base 2: 0, 1/2, 1/4, 3/4, ...; base 3: 0, 1/3,
    2/3, 1/9, ...). This matches MATLAB's ``haltonset`` with its default ``Skip = 0``.
``"scrambled_halton"``
    Halton with scipy's random permutation scrambling, seeded by ``seed``; it does not start
    at the origin.
``"sobol"``
    Scrambled Sobol' (``scipy.stats.qmc.Sobol(scramble=True)``: linear matrix scrambling plus a
    digital shift), seeded by ``seed``. The balance properties of Sobol' points hold for powers
    of 2; scipy's warning about other counts is suppressed here, since level sizes are given.
``"random"``
    Independent uniform points (Monte Carlo): ``np.random.default_rng(seed).random((n, N))``.
``"lattice"``
    The regular lattice of the earlier uniform method (the paper's ref. [6]): m nodes per axis,
    equally spaced including both faces, so the spacing along axis k is (upper_k - lower_k)/(m - 1),
    proportional to the box's extent; m is chosen so that m**N is closest to n (see
    :func:`lattice_counts`). **The count m**N may differ from n**: the caller reads it from the
    result's shape (or asks :func:`lattice_counts` first). Deterministic; ``seed`` is ignored and
    ``skip`` must be 0.

Extending a level
-----------------
For every sequence method, ``sample_nodes(method, n, ..., seed=s)`` followed by
``sample_nodes(method, m, ..., seed=s, skip=n)`` equals the first n + m rows of
``sample_nodes(method, n + m, ..., seed=s)`` exactly (for ``"random"`` too, given an integer
seed; a ``Generator`` passed as ``seed`` is consumed by the call, so pass a fresh one). So a
level's node set can be grown without moving the nodes it already has. The lattice cannot be
extended this way.

Duplicates
----------
None of the generators repeats a point (the sequences are injective on their first 2**32 or
more points, the lattice by construction, and random points coincide with probability zero).
:func:`morphq.grid.neighbors.directional_neighbors` rejects coincident nodes unless asked not to.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011. Halton, Numer. Math. 2,
1960. Owen, "Randomly permuted (t,m,s)-nets and (t,s)-sequences", 1995 (scrambling).
"""

from __future__ import annotations

import math
import warnings
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array, check_int

__all__ = [
    "METHODS",
    "Method",
    "check_box",
    "denormalize",
    "domain_nodes",
    "lattice_counts",
    "lattice_nodes",
    "normalize",
    "sample_nodes",
    "unit_nodes",
]

Method = Literal["halton", "scrambled_halton", "sobol", "random", "lattice"]

#: The generator names accepted by :func:`sample_nodes`.
METHODS: tuple[str, ...] = ("halton", "scrambled_halton", "sobol", "random", "lattice")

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


def _check_points(name: str, points: ArrayLike, ndim: int | None = None) -> NDArray[np.float64]:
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


def _as_seed(seed: Any) -> int | np.random.Generator | None:
    if seed is None or isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise TypeError(
            f"seed must be an int, a numpy.random.Generator or None, got {seed!r} "
            f"({type(seed).__name__})"
        )
    return check_int("seed", seed, 0, None)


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
    x = _check_points("points", points, lo.size)
    return (x - lo) / (hi - lo)


def denormalize(unit: ArrayLike, lower: ArrayLike, upper: ArrayLike) -> NDArray[np.float64]:
    """Map unit-cube points into the box: ``lower + u * (upper - lower)``, clipped to the box.

    The clip only removes rounding: for u in [0, 1], ``lower + u * (upper - lower)`` can exceed
    ``upper`` by one unit in the last place. ``normalize(denormalize(u))`` equals u to within a
    few ulps (it is not exact in floating point).
    """
    lo, hi = check_box(lower, upper)
    u = _check_points("unit", unit, lo.size)
    return np.clip(lo + u * (hi - lo), lo, hi)


# --------------------------------------------------------------------------- generators


def lattice_counts(n: int, lower: ArrayLike, upper: ArrayLike) -> tuple[int, ...]:
    """Nodes per axis of the regular lattice closest to ``n`` nodes in the box.

    The spacing is proportional to the box's extents (equal in normalised coordinates), so every
    axis gets the same count m >= 2, and the lattice has m**N nodes. m is the integer, among
    ``floor(n**(1/N))`` and ``ceil(n**(1/N))`` (and at least 2), whose m**N is closest to n; a
    tie goes to the larger m.

    Examples: n = 181 in 2-D gives m = 13 (169 nodes; 14**2 = 196 is farther), n = 2003 in 2-D
    gives m = 45 (2025 nodes), n = 20000 in 4-D gives m = 12 (20736 nodes).

    Returns
    -------
    tuple of int, length N
        The count along each axis (all equal).
    """
    lo, _hi = check_box(lower, upper)
    n = check_int("n", n, 2, None)
    ndim = lo.size
    root = n ** (1.0 / ndim)
    best: tuple[int, int] | None = None  # (|m**N - n|, -m)
    for m in {max(2, math.floor(root) + d) for d in (-1, 0, 1, 2)}:
        key = (abs(m**ndim - n), -m)
        if best is None or key < best:
            best = key
    assert best is not None
    return (-best[1],) * ndim


def lattice_nodes(counts: ArrayLike, lower: ArrayLike, upper: ArrayLike) -> NDArray[np.float64]:
    """The regular lattice with ``counts[k]`` equally spaced nodes along axis k, faces included.

    Node coordinates along axis k are ``lower_k + i * (upper_k - lower_k) / (counts[k] - 1)``,
    i = 0..counts[k]-1 (the last one is exactly ``upper_k``). Rows are in C order: the last axis
    varies fastest.

    Returns
    -------
    ndarray, shape (prod(counts), N)
    """
    lo, hi = check_box(lower, upper)
    c = np.atleast_1d(np.asarray(counts))
    if c.shape != lo.shape:
        raise ValueError(f"counts must have one entry per axis ({lo.size}), got shape {c.shape}")
    ms = [check_int(f"counts[{k}]", v, 2, None) for k, v in enumerate(c.tolist())]
    axes = [
        np.concatenate([lo[k] + np.arange(m - 1) * ((hi[k] - lo[k]) / (m - 1)), [hi[k]]])
        for k, m in enumerate(ms)
    ]
    grids = np.meshgrid(*axes, indexing="ij")
    return np.stack([g.ravel() for g in grids], axis=1)


def unit_nodes(
    method: Method,
    n: int,
    ndim: int,
    *,
    seed: int | np.random.Generator | None = None,
    skip: int = 0,
) -> NDArray[np.float64]:
    """Points of a generator in the unit cube [0, 1)^N (the lattice: [0, 1]^N).

    See :func:`sample_nodes`, which scales these into a box, for the parameters.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(map(repr, METHODS))}, got {method!r}")
    n = check_int("n", n, 2, None)
    ndim = check_int("ndim", ndim, 1, MAX_NDIM)
    skip = check_int("skip", skip, 0, None)
    rng = _as_seed(seed)
    if method == "lattice":
        if skip:
            raise ValueError(f"skip must be 0 for the lattice (it cannot be extended), got {skip}")
        ones = np.ones(ndim)
        return lattice_nodes(lattice_counts(n, 0 * ones, ones), 0 * ones, ones)
    if method == "random":
        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        chunk = max(1, 1_000_000 // ndim)
        left = skip
        while left > 0:  # discard the first `skip` points, in bounded memory
            gen.random((min(left, chunk), ndim))
            left -= chunk
        return gen.random((n, ndim))
    if method == "halton":
        return halton_unit(n, ndim, skip)
    if method == "scrambled_halton":
        engine: Any = _qmc().Halton(ndim, scramble=True, rng=rng)
    else:
        engine = _qmc().Sobol(ndim, scramble=True, rng=rng)
    if skip:
        engine.fast_forward(skip)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*balance properties of Sobol.*")
        out: NDArray[np.float64] = engine.random(n)
    return out


def _primes(count: int) -> list[int]:
    """The first ``count`` primes (the Halton bases)."""
    out: list[int] = []
    k = 2
    while len(out) < count:
        if all(k % p for p in out if p * p <= k):
            out.append(k)
        k += 1
    return out


def halton_unit(n: int, ndim: int, skip: int = 0) -> NDArray[np.float64]:
    """Points ``skip .. skip + n - 1`` of the unscrambled Halton sequence in [0, 1)^ndim.

    The radical inverse in base p_k (the k-th prime) of the point index, accumulated digit by
    digit as ``scipy.stats.qmc.Halton(scramble=False)`` does (``x += digit * b; b /= p``), so
    the points are SciPy's bit for bit (tested) without importing ``scipy.stats``, which costs
    a command-line start about half a second.
    """
    out = np.empty((n, ndim))
    for k, base in enumerate(_primes(ndim)):
        q = np.arange(skip, skip + n, dtype=np.int64)
        x = np.zeros(n)
        b = 1.0 / base
        while q.any():
            x += (q % base) * b
            b /= base
            q //= base
        out[:, k] = x
    return out


def _qmc() -> Any:
    from scipy.stats import qmc

    return qmc


def sample_nodes(
    method: Method,
    n: int,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    seed: int | np.random.Generator | None = None,
    skip: int = 0,
) -> NDArray[np.float64]:
    """Generate n nodes of a point generator scaled into the box ``[lower, upper]``.

    Parameters
    ----------
    method : {"halton", "scrambled_halton", "sobol", "random", "lattice"}
        The generator (see the module docstring for each one's definition and start index).
    n : int
        Number of nodes, >= 2. For ``"lattice"`` the lattice closest to n nodes is made, which
        may have a different count (:func:`lattice_counts`); read it from the result's shape.
    lower, upper : array_like, shape (N,)
        The box; ``lower < upper`` on every axis. N is the dimension.
    seed : int, numpy.random.Generator or None
        Seed of the randomised generators (``"scrambled_halton"``, ``"sobol"``, ``"random"``);
        ignored by ``"halton"`` and ``"lattice"``. The same int seed gives the same nodes. None
        draws fresh entropy (not reproducible).
    skip : int
        Number of leading points of the sequence to drop, >= 0: row r is sequence point
        ``skip + r``. ``skip=n`` continues a set of n nodes (same seed). Must be 0 for the
        lattice.

    Returns
    -------
    ndarray, shape (n, N), float64
        Nodes in ``[lower, upper]`` (closed: scaled with :func:`denormalize`). Unscrambled Halton
        with ``skip=0`` starts at ``lower`` exactly.

    Raises
    ------
    ValueError
        For an unknown method, n < 2, skip < 0 (or != 0 for the lattice), or a bad box.
    TypeError
        For a seed that is neither an int, a Generator nor None.

    Notes
    -----
    Lampton, Valasek & Kumar (2011), Sec. 3 use Halton's sequence; METHOD.md section 3 adds the
    other generators.
    """
    lo, hi = check_box(lower, upper)
    unit = unit_nodes(method, n, lo.size, seed=seed, skip=skip)  # validates every argument
    if method == "lattice":  # built in the box, so that spacings and faces are exact
        return lattice_nodes(lattice_counts(n, lo, hi), lo, hi)
    return np.clip(lo + unit * (hi - lo), lo, hi)


def domain_nodes(
    method: Method,
    n: int,
    region: ArrayLike,
    lower: ArrayLike,
    upper: ArrayLike,
    *,
    seed: np.random.Generator | int | None = None,
) -> NDArray[np.float64]:
    """The first n points of one sequence over the domain D that fall in a region of it.

    Parameters
    ----------
    method : {"halton", "scrambled_halton", "sobol", "random"}
        The generator over D (the lattice cannot be used: it is no sequence).
    n : int
        Number of nodes, >= 2.
    region : array_like, shape (2, N)
        The region's lower and upper bounds, inside D (closed).
    lower, upper : array_like, shape (N,)
        The domain D.
    seed : int, numpy.random.Generator or None
        As for :func:`sample_nodes`; a Generator is not consumed (a copy of it is used), so the
        same generator state gives the same sequence whatever the region.

    Returns
    -------
    ndarray, shape (n, N)
        The points of ``sample_nodes(method, K, lower, upper, seed=seed)`` that lie in the
        region, in sequence order, for the smallest K that yields n of them.

    Notes
    -----
    ``grid.placement = "domain"`` (ours, not the paper's). The points of a low-discrepancy
    sequence that fall in a sub-box are themselves equidistributed in it, so the node set is
    as even as the generator scaled into the region; but two regions that overlap share the
    points of their overlap, so runs for nearby goals (whose regions overlap) evaluate the
    aerodynamic model once for the nodes they share.
    """
    import copy

    if method == "lattice":
        raise ValueError("domain_nodes needs a sequence generator, got method 'lattice'")
    lo, hi = check_box(lower, upper)
    box = np.asarray(region, dtype=np.float64)
    if box.shape != (2, lo.size):
        raise ValueError(f"region must have shape (2, {lo.size}), got {box.shape}")
    n = check_int("n", n, 2, None)
    fraction = float(np.prod((box[1] - box[0]) / (hi - lo)))
    if not fraction > 0:
        raise ValueError(f"region must have a positive extent on every axis, got {box.tolist()}")
    total = max(2 * n, math.ceil(1.3 * n / fraction) + 16)
    while True:
        gen = copy.deepcopy(seed) if isinstance(seed, np.random.Generator) else seed
        points = sample_nodes(method, total, lo, hi, seed=gen)
        inside = np.all((points >= box[0]) & (points <= box[1]), axis=1)
        if np.count_nonzero(inside) >= n:
            return points[inside][:n]
        total *= 2
