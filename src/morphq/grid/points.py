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

from morphq._validate import check_int
from morphq.grid.box import MAX_NDIM, check_box
from morphq.grid.lattice import lattice_counts, lattice_nodes

__all__ = [
    "METHODS",
    "Method",
    "domain_nodes",
    "sample_nodes",
    "scipy_qmc",
    "unit_nodes",
]

Method = Literal["halton", "scrambled_halton", "sobol", "random", "lattice"]

#: The generator names accepted by :func:`sample_nodes`.
METHODS: tuple[str, ...] = ("halton", "scrambled_halton", "sobol", "random", "lattice")

# --------------------------------------------------------------------------- generators


def _as_seed(seed: Any) -> int | np.random.Generator | None:
    if seed is None or isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer):
        raise TypeError(
            f"seed must be an int, a numpy.random.Generator or None, got {seed!r} "
            f"({type(seed).__name__})"
        )
    return check_int("seed", seed, 0, None)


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
        engine: Any = scipy_qmc().Halton(ndim, scramble=True, rng=rng)
    else:
        engine = scipy_qmc().Sobol(ndim, scramble=True, rng=rng)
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


def scipy_qmc() -> Any:
    """:mod:`scipy.stats.qmc`, imported on first use (it takes a while to import)."""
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
