"""The D-share of each node: the volume of its Voronoi cell clipped to the box D.

The hierarchical controller is deterministic given the level-1 node nearest to the start shape,
so its exact end-to-end success (:func:`morphq.learn.verify.verify_controller`) weighs each
level-1 node by the fraction of D whose nearest node it is. :func:`cell_shares` computes those
fractions exactly (half-space intersection and convex hull with Qhull, any dimension >= 2;
interval lengths in 1-D); :func:`cell_shares_sampled` is its brute-force reference.

The Qhull shares of a node set are kept in the user cache directory (``$MORPHQ_CACHE_DIR``,
else ``$XDG_CACHE_HOME/morphq`` or ``~/.cache/morphq``, the directory of
:mod:`morphq.aero.xfoil`'s helper library), under ``cell_shares/``, keyed by the nodes, the box
and the versions of morphq, NumPy and SciPy: a second run over the same level-1 nodes (every
unscrambled-Halton run of a configuration, whatever its seed) reads the same numbers back
instead of importing ``scipy.spatial`` (about 0.4 s of a command-line start) and running
Qhull. A file is used only if its checksum matches; one that does not, or a directory that
cannot be written, just means the shares are computed. The directory is bounded: writing a file
removes all but the :data:`CACHE_FILES` most recently used ones (a study over thousands of
scrambled-Halton seeds leaves no more). ``MORPHQ_NO_CACHE=1`` turns the cache off (nothing read
or written); deleting the directory is always safe.

References
----------
Barber, Dobkin & Huhdanpaa, "The Quickhull algorithm for convex hulls", ACM TOMS 22(4):469-483,
1996 (Qhull).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_finite_array, check_int

__all__ = ["cell_shares", "cell_shares_sampled", "unit_coordinates"]


def unit_coordinates(
    points: NDArray[np.float64], lower: NDArray[np.float64], upper: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``points`` (n, N) mapped to the unit box by the box [lower, upper] (no checks)."""
    out: NDArray[np.float64] = (points - lower) / (upper - lower)
    return out


def _interior_point(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """Chebyshev centre of {x : a x + b <= 0}, or None when it has no interior."""
    from scipy.optimize import linprog

    norms = np.linalg.norm(a, axis=1)
    ndim = a.shape[1]
    c = np.zeros(ndim + 1)
    c[-1] = -1.0
    res = linprog(
        c,
        A_ub=np.hstack([a, norms[:, None]]),
        b_ub=-b,
        bounds=[(None, None)] * ndim + [(0.0, None)],
        method="highs",
    )
    if res.status != 0 or res.x[-1] <= 1e-13:
        return None
    out: NDArray[np.float64] = res.x[:-1]
    return out


def _cell_volumes(uk: NDArray[np.float64]) -> NDArray[np.float64]:
    """Volume of each distinct unit-cube node's Voronoi cell clipped to the cube (N >= 2)."""
    from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

    ndim = uk.shape[1]
    vols = np.zeros(uk.shape[0])
    eye = np.eye(ndim)
    box_a = np.vstack([-eye, eye])
    box_b = np.concatenate([np.zeros(ndim), -np.ones(ndim)])
    sq = np.einsum("ij,ij->i", uk, uk)
    m = uk.shape[0]
    neighbours: list[NDArray[np.int64]] | None = None
    if m >= ndim + 2:
        from scipy.spatial import Delaunay

        try:  # a cell is bounded by its Delaunay neighbours' bisectors (and the cube)
            indptr, indices = Delaunay(uk).vertex_neighbor_vertices
            neighbours = [indices[indptr[k] : indptr[k + 1]] for k in range(m)]
        except QhullError:  # degenerate (e.g. every node on one hyperplane): all nodes
            neighbours = None
    for k in range(m):
        others = np.arange(m) != k if neighbours is None else neighbours[k]
        a = np.vstack([uk[others] - uk[k], box_a])
        b = np.concatenate([-(sq[others] - sq[k]) / 2.0, box_b])
        inner = uk[k] + 1e-9 * (0.5 - uk[k])  # inside its own cell and inside the cube
        if not np.all(a @ inner + b < 0.0):
            found = _interior_point(a, b)
            if found is None:
                continue  # a cell without interior (measure zero)
            inner = found
        try:
            hs = HalfspaceIntersection(np.hstack([a, b[:, None]]), inner)
            vols[k] = ConvexHull(hs.intersections).volume
        except QhullError:
            found = _interior_point(a, b)
            if found is None:
                continue
            hs = HalfspaceIntersection(np.hstack([a, b[:, None]]), found)
            vols[k] = ConvexHull(hs.intersections).volume
    return vols


#: Bumped when the computation of the shares changes (old cache files are then not read).
_CACHE_FORMAT = 1

#: At most this many cache files are kept (the most recently used; a read refreshes a file's
#: modification time). The paper's level-1 shares take 2 kB, so the directory stays under 1 MB.
CACHE_FILES = 256


def cache_enabled() -> bool:
    """False when the environment variable ``MORPHQ_NO_CACHE`` is set (to anything but ``0``
    or the empty string)."""
    return os.environ.get("MORPHQ_NO_CACHE", "") in ("", "0")


def cache_dir() -> Path:
    """The user cache directory of morphq (``$MORPHQ_CACHE_DIR``, ``$XDG_CACHE_HOME/morphq``,
    ``~/.cache/morphq``), as :mod:`morphq.aero.xfoil` uses it."""
    env = os.environ.get("MORPHQ_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "morphq"


def _shares_key(uk: NDArray[np.float64]) -> str:
    """Digest of the unit-cube nodes (bytes and shape) and of what the volumes depend on."""
    import scipy

    from morphq._version import __version__

    h = hashlib.sha256(
        f"cell_shares {_CACHE_FORMAT} morphq {__version__} numpy {np.__version__} "
        f"scipy {scipy.__version__} {uk.shape}".encode()
    )
    h.update(np.ascontiguousarray(uk, dtype=np.float64).tobytes())
    return h.hexdigest()


def _checksum(key: str, vols: NDArray[np.float64]) -> str:
    return hashlib.sha256(key.encode() + np.ascontiguousarray(vols).tobytes()).hexdigest()


def _read_volumes(path: Path, key: str, m: int) -> NDArray[np.float64] | None:
    """The cached volumes (m,) if the file is there, well formed and its checksum matches."""
    try:
        with np.load(path, allow_pickle=False) as data:
            vols = np.asarray(data["volumes"])
            check = str(data["checksum"][()])
    except Exception:  # not there, not a zip, truncated, other members: not used
        return None
    if vols.dtype != np.float64 or vols.shape != (m,) or check != _checksum(key, vols):
        return None
    if not (np.all(np.isfinite(vols)) and np.all(vols >= 0.0)):
        return None
    return vols


def _write_volumes(path: Path, key: str, vols: NDArray[np.float64]) -> None:
    """Write atomically (a temporary file renamed); a directory that cannot be written: skip."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".npz", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as out:
                np.savez(out, volumes=vols, checksum=np.array(_checksum(key, vols)))
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        _prune(path.parent, CACHE_FILES)
    except OSError:
        pass


def _prune(folder: Path, keep: int) -> None:
    """Remove all but the ``keep`` most recently used ``*.npz`` files of ``folder``."""
    entries = []
    for entry in folder.glob("*.npz"):
        try:
            entries.append((entry.stat().st_mtime_ns, entry.name, entry))
        except OSError:  # removed meanwhile by another process
            continue
    entries.sort(reverse=True)
    for _, _, old in entries[keep:]:
        old.unlink(missing_ok=True)


def _cached_cell_volumes(uk: NDArray[np.float64], cache: bool) -> NDArray[np.float64]:
    """:func:`_cell_volumes`, read from and written to the cache directory when ``cache``."""
    if not (cache and cache_enabled()):
        return _cell_volumes(uk)
    key = _shares_key(uk)
    path = cache_dir() / "cell_shares" / f"{key}.npz"
    vols = _read_volumes(path, key, uk.shape[0])
    if vols is None:
        vols = _cell_volumes(uk)
        _write_volumes(path, key, vols)
    else:
        with contextlib.suppress(OSError):  # used: the newest for the pruning
            os.utime(path)
    return vols


def cell_shares(
    nodes: ArrayLike, lower: ArrayLike, upper: ArrayLike, *, cache: bool = True
) -> NDArray[np.float64]:
    """Fraction of the box D whose nearest node (normalised metric) is each node.

    Parameters
    ----------
    nodes : array_like, shape (n, N)
        Node coordinates in the units of D.
    lower, upper : array_like, shape (N,)
        The box D; distances are Euclidean in coordinates scaled to the unit cube, the metric
        of :func:`morphq.grid.nearest.nearest_nodes`.
    cache : bool
        Read and keep the Qhull volumes in the user cache directory (module docstring; also
        off when ``MORPHQ_NO_CACHE`` is set); the numbers are the same either way, bit for bit.

    Returns
    -------
    ndarray, shape (n,)
        The volume of each node's Voronoi cell clipped to D, over D's volume; the shares sum
        to 1 (to rounding). A node that repeats an earlier one gets 0 (ties go to the smaller
        index, as in the controller).

    Notes
    -----
    A cell is the intersection of the half-spaces ``(u_j - u_i) . x <= (|u_j|^2 - |u_i|^2)/2``
    over the node's Delaunay neighbours j (all other nodes when the triangulation is
    degenerate) with the unit cube; Qhull intersects them
    (:class:`scipy.spatial.HalfspaceIntersection`) and the convex hull of the vertices gives
    the volume. In 1-D the cells are intervals between midpoints.

    Examples
    --------
    >>> cell_shares([[0.25], [0.5]], [0.0], [1.0]).tolist()
    [0.375, 0.625]
    """
    lo = check_finite_array("lower", lower, ndim=1)
    hi = check_finite_array("upper", upper, ndim=1)
    pts = check_finite_array("nodes", nodes, ndim=2)
    if pts.shape[1] != lo.size or hi.size != lo.size or np.any(hi <= lo):
        raise ValueError(
            f"nodes must be (n, {lo.size}) with lower < upper of size {lo.size}, got nodes "
            f"{pts.shape}, lower {lo.shape}, upper {hi.shape}"
        )
    n, ndim = pts.shape
    u = unit_coordinates(pts, lo, hi)
    shares = np.zeros(n)
    if n == 0:
        return shares
    _, first = np.unique(u, axis=0, return_index=True)
    keep = np.sort(first)  # the first of each group of equal nodes
    if keep.size == 1:
        shares[keep[0]] = 1.0
        return shares
    uk = u[keep]
    if ndim == 1:
        order = np.argsort(uk[:, 0], kind="stable")
        x = uk[order, 0]
        mids = np.concatenate([[0.0], 0.5 * (x[1:] + x[:-1]), [1.0]])
        mids = np.clip(mids, 0.0, 1.0)
        shares[keep[order]] = np.diff(mids)
        return shares
    shares[keep] = _cached_cell_volumes(uk, cache)
    return shares


def cell_shares_sampled(
    nodes: ArrayLike, lower: ArrayLike, upper: ArrayLike, samples: int, rng: np.random.Generator
) -> NDArray[np.float64]:
    """Brute-force reference of :func:`cell_shares`: the fraction of ``samples`` uniform points
    of D whose nearest node (:func:`morphq.grid.nearest.nearest_nodes`) is each node."""
    from morphq.grid.nearest import nearest_nodes

    lo = check_finite_array("lower", lower, ndim=1)
    hi = check_finite_array("upper", upper, ndim=1)
    pts = check_finite_array("nodes", nodes, ndim=2)
    samples = check_int("samples", samples, 1, None)
    x = lo + rng.random((samples, lo.size)) * (hi - lo)
    idx = np.asarray(nearest_nodes(pts, x, lo, hi), dtype=np.int64).reshape(-1)
    return np.bincount(idx, minlength=pts.shape[0]) / samples
