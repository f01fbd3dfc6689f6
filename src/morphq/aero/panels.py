"""Constant-strength doublet panel method with the Dirichlet boundary condition (pure numerics).

Katz & Plotkin (2001), Sec. 11.4 (the constant-strength doublet method with the Dirichlet
condition), using the constant-strength doublet element of Sec. 10.3. Every function here is a
function of arrays; :mod:`morphq.aero.model` is the cached shell around them.

Conventions (what a reader cannot guess)
----------------------------------------
* **Geometry.** Unit chord, leading edge at (0, 0), chord line along +x; nodes ``(n + 1, 2)``
  run clockwise from the lower trailing edge (node 0) round the leading edge to the upper
  trailing edge (node n), as produced by :func:`morphq.aero.naca.naca4_nodes`. Panel j runs from
  node j to node j + 1, with unit tangent t_j along that direction and outward unit normal
  n_j = (-t_z, t_x) (the tangent turned +90 deg, outward for clockwise order). Collocation points
  are the panel midpoints.
* **Doublet element.** A panel of constant strength mu induces the potential
  phi(P) = -mu / (2 pi) * theta(P), where theta(P) in (-pi, pi] is the signed angle subtended by
  the panel at P, from (node_j - P) to (node_j+1 - P). This is Katz & Plotkin's element
  (phi = -mu/(2 pi) [atan(z/(x - x2)) - atan(z/(x - x1))] in panel coordinates) evaluated with a
  single ``atan2`` of the cross and dot products, which needs no branch bookkeeping. The
  potential jumps by -mu across the panel in the direction of its normal. The self-influence,
  at the midpoint seen from inside the body (theta = -pi), is +1/2.
* **Dirichlet condition.** At each collocation point, just inside the surface, the total
  potential (perturbation + free stream) is zero:
  ``sum_j A_ij mu_j + A_iw mu_w = -(x_i cos(a) + z_i sin(a))`` for a free stream of unit speed
  at incidence a (the geometry is not rotated). Then the total potential just outside is
  ``-mu``: the surface speed is ``|d mu / d s|`` and Cp = 1 - (d mu / d s)^2.
* **Wake and Kutta condition.** One semi-infinite wake panel from the trailing-edge point (the
  midpoint of the first and last node; the trailing edge itself when it is closed) to
  x = +infinity along the chord line, of strength mu_w = mu_upper_TE - mu_lower_TE =
  mu[n-1] - mu[0] (Katz & Plotkin's Kutta condition), which folds into the first and last
  columns. A straight constant-strength wake induces the velocity of a point vortex at its
  start whatever its direction, so running it along the chord rather than the free stream only
  moves the branch cut of the potential, which changes mu by a constant and not the flow
  (Katz & Plotkin's "far downstream" finite wake panel, taken to its limit).
* **Open trailing edge.** The standard NACA section (and many coordinate files) leave a small
  gap between node 0 and node n. The doublet sheet is closed through it by extending the two
  trailing-edge panels to the gap's midpoint w, where the wake starts: the segment node n -> w
  carries mu[n-1] and w -> node 0 carries mu[0], so the corner vortices at node 0 and node n
  vanish and the three at w (mu[n-1], -mu[0], -mu_w) cancel by the Kutta condition, exactly as
  at a closed trailing edge, where the two segments have zero length. A single constant-
  strength base panel with its own unknown, or an open sheet, leaves a free vortex pair at the
  gap that defeats the Kutta condition (cl then depends erratically on the gap width).
* **Lift from the circulation.** The clockwise circulation is Gamma = phi_upper_TE -
  phi_lower_TE = -(mu[n-1] - mu[0]) = -mu_w, so by Kutta-Joukowski cl = 2 Gamma / (V c) =
  **-2 mu_w / (V c)** (V = 1, c = 1): positive lift for positive incidence.
* **Lift and moment from the pressure.** The tangential speed d mu / d s at the collocation
  points from second-order finite differences of mu in arc length (one-sided at the two
  trailing-edge panels); the force coefficient is -sum Cp_j n_j l_j, lift is its component
  normal to the free stream, and cm is the nose-up moment about the quarter chord (0.25, 0).
  The two lifts agree to discretisation error (tested).
* **Many incidences, one factorisation.** The matrix does not depend on the incidence, and the
  right-hand side is cos(a) (-x) + sin(a) (-z): each geometry is solved once for the two unit
  right-hand sides, and mu(a) = cos(a) mu_x + sin(a) mu_z for any number of incidences.

Implementations (their agreement is tested): the NumPy reference :func:`influence_matrix`
(broadcast over collocation points and panels, ``np.arctan2``) with NumPy's stacked
``np.linalg.solve``; and the compiled path of :func:`solve_unit_batch`, one numba loop
(``parallel=True`` over chunks of geometries, ``cache=True``) in which each thread fills a reused
work matrix row by row with panel j's influence on all collocation points (the transpose, i.e.
the matrix in LAPACK's Fortran order; the loop vectorises thanks to a branch-free ``atan2``,
:func:`atan2_kernel`) and factorises it with LAPACK's ``dgesv`` through numba's own binding (falling
back to numba's ``np.linalg.solve`` if that binding is missing). OpenBLAS is held to one thread
during the call, since the geometries already occupy the cores. The compiled kernels (and
numba, SciPy's LAPACK) are imported on first use: ``kernel="auto"`` (the default of
:func:`solve_doublet`, one geometry) takes the NumPy path, so that one airfoil loads neither
(:mod:`morphq.aero.solution`); the learner's :class:`morphq.aero.model.AeroModel` always asks for
the compiled kernels.

References
----------
Katz & Plotkin, *Low-Speed Aerodynamics*, 2nd ed., Cambridge University Press, 2001.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.aero.blas_threads import single_threaded_blas
from morphq.aero.solution import (
    Kernel,
    SectionSolution,
    choose_kernel,
    compiled_loads,
    run_compiled,
    solve_section,
)

__all__ = [
    "PanelSolution",
    "collocation_points",
    "influence_matrix",
    "influence_matrix_numba",
    "solve_doublet",
    "solve_unit_batch",
    "surface_loads",
    "surface_speed",
]

_INV_2PI = 1.0 / (2.0 * math.pi)

#: Geometries per batch chunk: bounds memory at chunk * n^2 * 8 bytes (33 MB at 160 panels).
CHUNK = 160


def collocation_points(nodes: ArrayLike) -> NDArray[np.float64]:
    """Panel midpoints, shape ``(..., n, 2)``, of nodes of shape ``(..., n + 1, 2)``."""
    x = np.asarray(nodes, dtype=np.float64)
    return 0.5 * (x[..., :-1, :] + x[..., 1:, :])


def _wake_origin(nodes: NDArray[np.float64]) -> NDArray[np.float64]:
    return 0.5 * (nodes[..., 0, :] + nodes[..., -1, :])


def _subtended(
    p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Signed angle at points p from (a - p) to (b - p), in (-pi, pi]; broadcasts."""
    da = a - p
    db = b - p
    cross = da[..., 0] * db[..., 1] - da[..., 1] * db[..., 0]
    dot = da[..., 0] * db[..., 0] + da[..., 1] * db[..., 1]
    return np.asarray(np.arctan2(cross, dot), dtype=np.float64)


def influence_matrix(nodes: ArrayLike) -> NDArray[np.float64]:
    """Doublet influence matrix with the Kutta wake folded in (NumPy reference).

    Parameters
    ----------
    nodes : array_like, shape (..., n + 1, 2)
        Surface panel nodes, clockwise from the lower trailing edge (module docstring).

    Returns
    -------
    ndarray, shape (..., n, n)
        A[i, j] = potential at collocation point i (inside the body) of panel j at unit
        strength, -theta_ij / (2 pi), with A[i, i] = 1/2; plus, for an open trailing edge, the
        two half-base segments (node n -> w and w -> node 0) in columns n - 1 and 0; plus the
        wake's influence A_iw added to column n - 1 and subtracted from column 0
        (mu_w = mu[n-1] - mu[0]).

    Notes
    -----
    Katz & Plotkin (2001), Sec. 11.4; the element of Sec. 10.3. The open-trailing-edge
    treatment is described in the module docstring.
    """
    x = np.asarray(nodes, dtype=np.float64)
    n = x.shape[-2] - 1
    col = collocation_points(x)[..., :, None, :]  # (..., n, 1, 2)
    a = -_subtended(col, x[..., None, :-1, :], x[..., None, 1:, :]) * _INV_2PI
    diag = np.arange(n)
    a[..., diag, diag] = 0.5
    w = _wake_origin(x)[..., None, :]  # (..., 1, 2)
    p = col[..., 0, :]  # (..., n, 2)
    a[..., :, 0] -= _subtended(p, w, x[..., None, 0, :]) * _INV_2PI  # half-base w -> node 0
    a[..., :, n - 1] -= _subtended(p, x[..., None, n, :], w) * _INV_2PI  # node n -> w
    # semi-infinite wake along +x: theta_w = angle from (w - P) to (1, 0)
    dw = w - p
    aw = -np.arctan2(-dw[..., 1], dw[..., 0]) * _INV_2PI
    a[..., :, n - 1] += aw
    a[..., :, 0] -= aw
    return a


def influence_matrix_numba(nodes: ArrayLike) -> NDArray[np.float64]:
    """The same matrix as :func:`influence_matrix`, from a compiled kernel parallel over geometries.

    Parameters
    ----------
    nodes : array_like, shape (B, n + 1, 2) or (n + 1, 2)

    Returns
    -------
    ndarray, shape (B, n, n) or (n, n)
    """
    from morphq.aero.panel_kernels import influence_kernel

    x = np.ascontiguousarray(nodes, dtype=np.float64)
    if x.ndim == 2:
        return np.asarray(influence_kernel(x[None])[0])
    return np.asarray(influence_kernel(x))


def solve_unit_batch(
    nodes: ArrayLike, kernel: Kernel = "numba", chunk: int = CHUNK
) -> NDArray[np.float64]:
    """Doublet strengths of many geometries for the two unit free streams.

    Parameters
    ----------
    nodes : array_like, shape (B, n + 1, 2)
        Surface panel nodes of B geometries with the same panel count.
    kernel : {"numba", "numpy", "auto"}
        "numba": one compiled loop, parallel over geometries, each thread building its matrix
        and solving it by LU (LAPACK through numba); "numpy": the reference, the broadcast
        :func:`influence_matrix` and NumPy's stacked ``np.linalg.solve``; "auto": "numpy" for
        fewer than :data:`morphq.aero.solution.NUMPY_MAX_GEOMETRIES` geometries (numba and
        SciPy are then not loaded), "numba" otherwise.
    chunk : int
        Geometries per stacked solve of the "numpy" path (bounds memory).

    Returns
    -------
    ndarray, shape (B, n, 2)
        ``mu[..., 0]`` for the free stream (1, 0) and ``mu[..., 1]`` for (0, 1); the strengths
        at incidence a are cos(a) mu[..., 0] + sin(a) mu[..., 1].
    """
    x = np.ascontiguousarray(nodes, dtype=np.float64)
    if choose_kernel(kernel, x.shape[0]) == "numba":
        return run_compiled(x, x.shape[1] - 1, "morphq.aero.panel_kernels")
    out = np.empty((x.shape[0], x.shape[1] - 1, 2))
    with single_threaded_blas():
        for start in range(0, x.shape[0], chunk):
            part = x[start : start + chunk]
            rhs = -collocation_points(part)  # columns: -x_i, -z_i
            out[start : start + chunk] = np.linalg.solve(influence_matrix(part), rhs)
    return out


def _arc_derivative(s: NDArray[np.float64], f: NDArray[np.float64]) -> NDArray[np.float64]:
    """df/ds at the points s (last axis), second order, one-sided at both ends."""
    h = np.diff(s, axis=-1)
    h1, h2 = h[..., :-1], h[..., 1:]
    d = np.empty_like(f)
    d[..., 1:-1] = (
        -h2 / (h1 * (h1 + h2)) * f[..., :-2]
        + (h2 - h1) / (h1 * h2) * f[..., 1:-1]
        + h1 / (h2 * (h1 + h2)) * f[..., 2:]
    )
    a, b = h[..., 0], h[..., 1]
    d[..., 0] = (
        -(2 * a + b) / (a * (a + b)) * f[..., 0]
        + (a + b) / (a * b) * f[..., 1]
        - a / (b * (a + b)) * f[..., 2]
    )
    a, b = h[..., -1], h[..., -2]  # mirrored at the far end
    d[..., -1] = (
        (2 * a + b) / (a * (a + b)) * f[..., -1]
        - (a + b) / (a * b) * f[..., -2]
        + a / (b * (a + b)) * f[..., -3]
    )
    return d


def surface_speed(nodes: ArrayLike, mu: ArrayLike) -> NDArray[np.float64]:
    """Tangential velocity at the collocation points, along the node order (clockwise).

    Parameters
    ----------
    nodes : array_like, shape (..., n + 1, 2)
    mu : array_like, shape (..., n)
        Doublet strengths (unit free stream).

    Returns
    -------
    ndarray, shape (..., n)
        Q_t = d(phi_outside)/ds = -d mu / d s (the outer total potential is -mu).
    """
    x = np.asarray(nodes, dtype=np.float64)
    length = np.hypot(*np.moveaxis(np.diff(x, axis=-2), -1, 0))
    s = np.cumsum(length, axis=-1) - 0.5 * length
    return -_arc_derivative(s, np.asarray(mu, dtype=np.float64))


def surface_loads(
    nodes: ArrayLike, mu: ArrayLike, incidence_rad: ArrayLike, kernel: Kernel = "auto"
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Lift (two ways), moment and Cp from the doublet strengths.

    Parameters
    ----------
    nodes : array_like, shape (..., n + 1, 2)
        Unit-chord surface geometry (module docstring).
    mu : array_like, shape (..., n)
        Doublet strengths at the incidence (unit free stream).
    incidence_rad : array_like, shape (...)
        Incidence of the free stream to the chord line, radians.
    kernel : {"auto", "numba", "numpy"}
        "numba": the compiled loop :func:`morphq.aero.panel_kernels.loads_into`, for nodes
        (B, n + 1, 2) with mu (B, n) and incidences (B,) (other shapes take NumPy), the
        same numbers to the bit (tested; the paper configuration's loads); "numpy": the
        array expressions below, its twin; "auto": "numba" from
        :data:`morphq.aero.solution.NUMPY_MAX_GEOMETRIES` rows (the batched learner's path:
        2 instead of 24 CPU us per airfoil at 160 panels), "numpy" below.

    Returns
    -------
    cl, cl_pressure, cm, cp
        cl = -2 mu_w from the circulation; cl_pressure from integrating Cp; cm about (0.25, 0),
        nose up positive; cp of shape (..., n) at the collocation points.

    Notes
    -----
    An open trailing edge's two half-base segments carry the Cp of the surface panel they
    extend (their force is nearly along the chord).
    """
    x = np.asarray(nodes, dtype=np.float64)
    m = np.asarray(mu, dtype=np.float64)
    a = np.asarray(incidence_rad, dtype=np.float64)
    if x.ndim == 3 and x.shape[1] >= 4 and compiled_loads(x, m, a, x.shape[1] - 1, kernel):
        from morphq.aero.panel_kernels import loads_into

        out = np.empty((x.shape[0], 3))
        cp_out = np.empty(m.shape)
        loads_into(
            np.ascontiguousarray(x), np.ascontiguousarray(m), np.cos(a), np.sin(a), out, cp_out
        )
        return out[:, 0], out[:, 1], out[:, 2], cp_out
    cl = -2.0 * (m[..., -1] - m[..., 0])
    cp = 1.0 - surface_speed(x, m) ** 2
    # contour w -> node 0 ... node n -> w, Cp extended onto the half-base segments
    w = _wake_origin(x)[..., None, :]
    c = np.concatenate([w, x, w], axis=-2)
    cp_all = np.concatenate([cp[..., :1], cp, cp[..., -1:]], axis=-1)
    d = np.diff(c, axis=-2)  # panel vectors t * l
    # force -Cp n l with n l = (-dz, dx)
    fx = cp_all * d[..., 1]
    fz = -cp_all * d[..., 0]
    col = collocation_points(c)
    cx, cz = fx.sum(-1), fz.sum(-1)
    cl_p = cz * np.cos(a) - cx * np.sin(a)
    moment = ((col[..., 0] - 0.25) * fz - col[..., 1] * fx).sum(-1)  # counter-clockwise
    return cl, cl_p, -moment, cp


@dataclass(frozen=True)
class PanelSolution(SectionSolution):
    """The doublet method's solution of one geometry at one or more incidences.

    The attributes of :class:`~morphq.aero.solution.SectionSolution` (nodes, incidence_deg,
    cp at the collocation points, cl, cl_pressure, cm), and:

    Attributes
    ----------
    collocation : ndarray, shape (n, 2)
        Panel midpoints, where mu and Cp are given.
    mu : ndarray, shape (k, n)
        Doublet strengths (unit free stream, Katz & Plotkin's sign).
    """

    collocation: NDArray[np.float64]
    mu: NDArray[np.float64]


def solve_doublet(
    nodes: ArrayLike, incidence_deg: ArrayLike, kernel: Kernel = "auto"
) -> PanelSolution:
    """Solve one geometry at several incidences with one factorisation.

    Parameters
    ----------
    nodes : array_like, shape (n + 1, 2)
        Unit-chord geometry, clockwise from the lower trailing edge.
    incidence_deg : array_like, shape (k,) or scalar
        Angles of attack, degrees.
    kernel : {"auto", "numba", "numpy"}
        See :func:`solve_unit_batch`; "auto" is NumPy for one geometry, so that a single
        airfoil loads neither numba nor SciPy (within 1e-12 of "numba", tested).

    Returns
    -------
    PanelSolution
    """

    def unit(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return solve_unit_batch(x, kernel=kernel)

    x, alpha_deg, mu, (cl, cl_p, cm, cp) = solve_section(nodes, incidence_deg, unit, surface_loads)
    return PanelSolution(
        nodes=x,
        incidence_deg=alpha_deg,
        cp=cp,
        cl=cl,
        cl_pressure=cl_p,
        cm=cm,
        collocation=collocation_points(x),
        mu=mu,
    )
