"""Linear-strength vortex panel method with the stream-function condition (XFOIL's inviscid method).

Drela (1989), Sec. 2 (the inviscid formulation of XFOIL); Katz & Plotkin (2001), Sec. 11.3
(linear-strength vortex method) with the element of Sec. 10.4.2, written here in terms of the
stream function. Every function is a function of arrays; :mod:`morphq.aero.model` is the shell.

Conventions (what a reader cannot guess)
----------------------------------------
* **Geometry.** Unit chord, nodes ``P_0 .. P_n`` of shape ``(n + 1, 2)`` clockwise from the lower
  trailing edge (node 0) round the leading edge to the upper trailing edge (node n), as in
  :mod:`morphq.aero.panels`. Panel j runs from P_j to P_j+1 with unit tangent t_j and normal
  n_j = (-t_z, t_x) (outward for clockwise order).
* **Unknowns.** The vortex-sheet strength gamma_i *at the nodes* (counter-clockwise circulation
  per unit length positive), linear along each panel. With zero velocity inside the body the
  outer tangential velocity along the node order is -gamma: Cp_i = 1 - gamma_i^2 (unit free
  stream) and the surface speed is |gamma_i|.
* **Stream-function condition.** The body is a streamline: at every node,
  psi_panels(P_i) + psi_inf(P_i) = Psi_0, with Psi_0 a further unknown and
  psi_inf = z cos(a) - x sin(a) for a unit free stream at incidence a to the chord line.
  A panel's stream function is psi = -1/(2 pi) int gamma(xi) ln r dxi, integrated exactly
  (module notes below).
* **Kutta condition.** gamma_0 + gamma_n = 0 (equal speeds leaving the two trailing-edge nodes),
  which eliminates gamma_n: the system has n + 1 unknowns (gamma_0 .. gamma_n-1, Psi_0) and
  n + 1 equations (the nodes).
* **Blunt trailing edge** (gap >= :data:`SHARP_GAP` chords). As in XFOIL (Drela 1989): a base
  panel from P_n to P_0 carries a uniform source sigma and a uniform vortex gamma_b, set by the
  mean trailing-edge velocity q s, q = (gamma_0 - gamma_n)/2 and s = (t_n-1 - t_0)/2 the mean of
  the two trailing-edge tangents (pointing aft): sigma = q s . n_b (the flow leaves through
  the base) and gamma_b = -q s . t_b (the tangential jump), which fold into column 0. The
  source's stream function is measured from the direction into the body, so its branch cut
  runs aft from the base into the wake and never crosses the surface.
* **Sharp or cusped trailing edge** (gap below :data:`SHARP_GAP`). P_0 and P_n are moved to
  their midpoint (:func:`close_sharp_edge`; a gap of a fraction of the last panel otherwise
  leaves a nearly singular system whose lift depends on which equation is dropped: 0.4 % for
  NACA 2312 at a gap of 5e-5), so their two equations are the same; as in XFOIL the
  equation of node n is replaced by a zero
  velocity along the trailing-edge bisector at a point inside the body, a tenth of the shorter
  trailing-edge panel ahead of the trailing edge. No base panel. Cusps need nothing else.
* **Lift.** From the circulation (Kutta-Joukowski): cl = -2 Gamma_ccw / (V c) with
  Gamma_ccw = sum_j l_j (gamma_j + gamma_j+1)/2 + l_b gamma_b (the sources give no lift).
  From the pressure: Cp linear along each panel (the base panel included, as XFOIL's CLCALC),
  force -sum int Cp n dl, lift normal to the free stream; cm is the nose-up moment about
  (0.25, 0) of the same linear Cp.
* **Many incidences, one factorisation.** The matrix does not depend on the incidence; the
  right-hand side is cos(a) (-z) + sin(a) (x) (bisector row: -(b_x cos a + b_z sin a)), so
  each geometry is solved for the two unit right-hand sides and
  gamma(a) = cos(a) gamma_x + sin(a) gamma_z.

Notes (the panel integrals)
---------------------------
In panel coordinates (x along t_j from P_j, y along n_j) of a field point, x1 = x, x2 = x - l,
r1 = |P - P_j|, r2 = |P - P_j+1|, dtheta = atan2(y l, x1 x2 + y^2) (the angle the panel
subtends):

* I0 = int_0^l ln r dxi = x1 ln r1 - x2 ln r2 - l + y dtheta,
* I1 = int_0^l xi ln r dxi = x1 I0 - (r1^2 ln r1 - r2^2 ln r2)/2 + (r1^2 - r2^2)/4,

so a linear vortex panel adds -(I0 - I1/l)/(2 pi) to the coefficient of gamma_j and
-(I1/l)/(2 pi) to that of gamma_j+1; their x and y derivatives (for the bisector row) are
dI0 = (ln r1 - ln r2, dtheta), dI1 = (x1 (ln r1 - ln r2) - l + y dtheta, x1 dtheta -
y (ln r1 - ln r2)). A uniform source panel gives sigma/(2 pi) int phi dxi with phi the angle
of P - S(xi) from -n_b: int = G(x1) - G(x2), G(u) = u atan2(u, -y) + y ln r.

Implementations (their agreement is tested): the NumPy reference :func:`vortex_system`
(broadcast over nodes and panels) with ``np.linalg.solve``, and the compiled
:func:`solve_vortex_unit_batch` (``kernel="numba"``), one numba loop parallel over chunks of
geometries that fills each transposed matrix (Fortran order; ln r from a branch-free,
vectorised log, :func:`_half_log_into`), eliminates Psi_0 and factorises the n x n rest with
LAPACK's ``dgesv``, as :mod:`morphq.aero.panels` does for the doublet method, imported on first
use; :func:`solve_vortex` (one geometry) takes the NumPy path by default (``kernel="auto"``,
:mod:`morphq.aero.solution`).

References
----------
Drela, "XFOIL: An Analysis and Design System for Low Reynolds Number Airfoils", in Mueller
(ed.), Low Reynolds Number Aerodynamics, Lecture Notes in Engineering 54, Springer, 1989.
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
from morphq.aero.vortex_numpy import (
    close_sharp_edge,
    te_frame,
    vortex_system,
)

__all__ = [
    "VortexSolution",
    "karman_tsien",
    "solve_vortex",
    "solve_vortex_unit_batch",
    "trailing_edge_angle_deg",
    "vortex_loads",
    "vortex_system_numba",
]


def vortex_system_numba(nodes: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The same system as :func:`vortex_system`, from the compiled kernel (shape (B, n + 1, 2))."""
    from morphq.aero.vortex_kernels import system_kernel

    x = np.ascontiguousarray(close_sharp_edge(nodes))
    mat, rhs = system_kernel(x)
    return np.asarray(mat), np.asarray(rhs)


def _unknowns_to_gamma(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """(..., n + 1, 2) unknowns (gamma_0 .. gamma_n-1, Psi_0) -> gamma at all n + 1 nodes."""
    g = u.copy()
    g[..., -1, :] = -u[..., 0, :]
    return g


def solve_vortex_unit_batch(nodes: ArrayLike, kernel: Kernel = "numba") -> NDArray[np.float64]:
    """Node vorticity of many geometries for the two unit free streams.

    Parameters
    ----------
    nodes : array_like, shape (B, n + 1, 2)
        B geometries with the same node count, clockwise from the lower trailing edge.
    kernel : {"numba", "numpy", "auto"}
        "numba": one compiled loop parallel over geometries (LAPACK ``dgesv``); "numpy": the
        reference :func:`vortex_system` with ``np.linalg.solve``; "auto": "numpy" for fewer
        than :data:`morphq.aero.solution.NUMPY_MAX_GEOMETRIES` geometries (numba and SciPy are
        then not loaded), "numba" otherwise.

    Returns
    -------
    ndarray, shape (B, n + 1, 2)
        gamma[..., 0] for the free stream (1, 0) and gamma[..., 1] for (0, 1); at incidence a,
        gamma = cos(a) gamma[..., 0] + sin(a) gamma[..., 1]. gamma_n = -gamma_0 (Kutta).

    Raises
    ------
    ValueError
        For a wrong shape, non-finite nodes or a repeated consecutive point (a panel of
        zero length).
    """
    x = np.asarray(nodes, dtype=np.float64)
    if x.ndim != 3 or x.shape[-1] != 2 or x.shape[1] < 4:
        raise ValueError(f"nodes must have shape (B, n + 1, 2) with n >= 3, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError("nodes must be finite")
    seg = np.diff(x, axis=1)
    if np.any((seg[..., 0] == 0) & (seg[..., 1] == 0)):
        b, j = (int(v) for v in np.argwhere((seg[..., 0] == 0) & (seg[..., 1] == 0))[0])
        raise ValueError(f"nodes repeat a point (geometry {b}, nodes {j} and {j + 1})")
    x = np.ascontiguousarray(close_sharp_edge(x))
    if choose_kernel(kernel, x.shape[0]) == "numpy":
        with single_threaded_blas():
            m, rhs = vortex_system(x)
            return _unknowns_to_gamma(np.asarray(np.linalg.solve(m, rhs), dtype=np.float64))
    return _unknowns_to_gamma(run_compiled(x, x.shape[1], "morphq.aero.vortex_kernels"))


def karman_tsien(cp: ArrayLike, mach: float) -> NDArray[np.float64]:
    """The Karman-Tsien compressible Cp of an incompressible ``cp`` at free-stream ``mach``.

    ``cp / (beta + M^2 / (2 (1 + beta)) cp)`` with ``beta = sqrt(1 - M^2)``, as XFOIL corrects
    its inviscid Cp (``MACH``); the identity at M = 0.

    Examples
    --------
    >>> float(karman_tsien(-1.0, 0.0)), round(float(karman_tsien(-1.0, 0.5)), 4)
    (-1.0, -1.2345)
    """
    beta = math.sqrt(1.0 - mach * mach)
    bfac = 0.5 * mach * mach / (1.0 + beta)
    c = np.asarray(cp, dtype=np.float64)
    return np.asarray(c / (beta + bfac * c))


def vortex_loads(
    nodes: ArrayLike,
    gamma: ArrayLike,
    incidence_rad: ArrayLike,
    mach: float = 0.0,
    kernel: Kernel = "auto",
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Lift (two ways), moment about c/4 and Cp from the node vorticity.

    Parameters
    ----------
    nodes : array_like, shape (..., n + 1, 2)
    gamma : array_like, shape (..., n + 1)
        Node vorticity at the incidence (unit free stream).
    incidence_rad : array_like, shape (...)
    mach : float
        Free-stream Mach number: Cp is corrected by :func:`karman_tsien` (XFOIL's ``MACH``)
        before it is integrated, and cl is then cl_pressure (the circulation of the
        incompressible solution has no compressible counterpart).
    kernel : {"auto", "numba", "numpy"}
        "numba": the compiled loop :func:`morphq.aero.vortex_kernels.loads_into`, for nodes
        (B, n + 1, 2) with gamma (B, n + 1) and incidences (B,) (other shapes take NumPy);
        "numpy": the array expressions below, its twin; "auto": "numba" from
        :data:`morphq.aero.solution.NUMPY_MAX_GEOMETRIES` rows (the batched learner's path,
        where NumPy's temporaries cost 10x more), "numpy" below.

    Returns
    -------
    cl, cl_pressure, cm, cp
        cl from the circulation, cl_pressure and cm (about (0.25, 0), nose up) from Cp linear
        along every panel and the base panel; cp at the nodes, shape (..., n + 1).
    """
    x = close_sharp_edge(nodes)
    g = np.asarray(gamma, dtype=np.float64)
    a = np.asarray(incidence_rad, dtype=np.float64)
    if x.ndim == 3 and compiled_loads(x, g, a, x.shape[1], kernel):
        from morphq.aero.vortex_kernels import loads_into

        out = np.empty((x.shape[0], 3))
        cp_out = np.empty(g.shape)
        loads_into(x, np.ascontiguousarray(g), a, float(mach), out, cp_out)
        return out[:, 0], out[:, 1], out[:, 2], cp_out
    te = te_frame(x)
    seg = np.diff(x, axis=-2)
    length = np.hypot(seg[..., 0], seg[..., 1])
    q = 0.5 * (g[..., 0] - g[..., -1])
    circulation = (length * 0.5 * (g[..., :-1] + g[..., 1:])).sum(-1) + te["gap"] * te["c_vor"] * q
    cl = -2.0 * circulation
    cp = 1.0 - g * g
    if mach > 0:
        cp = karman_tsien(cp, mach)
    # closed contour P_0 .. P_n, P_0 (the base panel, of zero length when sharp)
    c = np.concatenate([x, x[..., :1, :]], axis=-2)
    cpc = np.concatenate([cp, cp[..., :1]], axis=-1)
    d = np.diff(c, axis=-2)
    cpa, cpb = cpc[..., :-1], cpc[..., 1:]
    avg = 0.5 * (cpa + cpb)
    fx = (avg * d[..., 1]).sum(-1)  # -Cp n l, n l = (-dz, dx)
    fz = (-avg * d[..., 0]).sum(-1)
    cl_p = fz * np.cos(a) - fx * np.sin(a)
    rx, rz = c[..., :-1, 0] - 0.25, c[..., :-1, 1]
    cross = rx * d[..., 0] + rz * d[..., 1]  # (A - ref) x (n l) with n l = (-dz, dx)
    l2 = (d * d).sum(-1)
    moment_ccw = -(cross * avg + l2 * (cpa / 6.0 + cpb / 3.0)).sum(-1)
    if mach > 0:
        cl = cl_p
    return cl, cl_p, -moment_ccw, cp


def trailing_edge_angle_deg(nodes: ArrayLike, span: float = 0.02) -> NDArray[np.float64]:
    """Trailing-edge angle (deg) between the upper and lower surfaces over the last ``span`` chords.

    The direction of each surface is the chord of the contour from its trailing-edge node to
    the first node at least ``span`` (chord fractions, along x) ahead of it: an average over
    the last 2 % of the chord by default, so that it does not depend on one short panel.
    Zero or negative for a cusp.
    """
    x = np.asarray(nodes, dtype=np.float64)
    if x.ndim == 2:
        return trailing_edge_angle_deg(x[None], span)[0]
    out = np.empty(x.shape[0])
    for b, p in enumerate(x):
        lo = int(np.argmax(p[:, 0] <= p[0, 0] - span))
        hi = len(p) - 1 - int(np.argmax(p[::-1, 0] <= p[-1, 0] - span))
        d_low = p[lo] - p[0]
        d_up = p[hi] - p[-1]
        ang = math.atan2(d_low[0] * d_up[1] - d_low[1] * d_up[0], float(d_low @ d_up))
        out[b] = math.degrees(abs(ang))
    return out


@dataclass(frozen=True)
class VortexSolution(SectionSolution):
    """The vortex method's solution of one geometry at one or more incidences.

    The attributes of :class:`~morphq.aero.solution.SectionSolution` (nodes, incidence_deg,
    cp at the nodes, cl, cl_pressure, cm), and:

    Attributes
    ----------
    gamma : ndarray, shape (k, n + 1)
        Node vorticity (unit free stream); the surface speed is |gamma|.
    sharp_trailing_edge : bool
        Whether the gap is below :data:`SHARP_GAP` (bisector condition, no base panel).
    """

    gamma: NDArray[np.float64]
    sharp_trailing_edge: bool


def solve_vortex(
    nodes: ArrayLike, incidence_deg: ArrayLike, kernel: Kernel = "auto", *, mach: float = 0.0
) -> VortexSolution:
    """Solve one geometry at several incidences with one factorisation.

    Parameters
    ----------
    nodes : array_like, shape (n + 1, 2)
        Unit-chord geometry, clockwise from the lower trailing edge.
    incidence_deg : array_like, shape (k,) or scalar
        Angles of attack, degrees.
    kernel : {"auto", "numba", "numpy"}
        See :func:`solve_vortex_unit_batch`; "auto" is NumPy for one geometry, so that a
        single airfoil loads neither numba nor SciPy (within 1e-12 of "numba", tested).
    mach : float
        Free-stream Mach number in [0, 0.5]: the Karman-Tsien correction of Cp, as XFOIL's
        ``MACH`` (:func:`vortex_loads`).

    Returns
    -------
    VortexSolution

    Examples
    --------
    >>> from morphq.aero.naca import naca4_coordinates
    >>> s = solve_vortex(naca4_coordinates(12, 0, 40, panels=160), [0.0, 4.0])
    >>> abs(float(s.cl[0])) < 1e-12, round(float(s.cl[1]), 3)
    (True, 0.483)
    """

    def unit(x: NDArray[np.float64]) -> NDArray[np.float64]:
        return solve_vortex_unit_batch(x, kernel=kernel)

    def loads(
        x: NDArray[np.float64], g: NDArray[np.float64], a: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        return vortex_loads(x, g, a, mach)

    x, alpha_deg, g, (cl, cl_p, cm, cp) = solve_section(nodes, incidence_deg, unit, loads)
    return VortexSolution(
        nodes=x,
        incidence_deg=alpha_deg,
        cp=cp,
        cl=cl,
        cl_pressure=cl_p,
        cm=cm,
        gamma=g,
        sharp_trailing_edge=bool(te_frame(x)["sharp"]),
    )
