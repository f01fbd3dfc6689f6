"""The vortex kernel's helpers against plain NumPy (each compiled helper has a twin here)."""

from __future__ import annotations

import math

import numba
import numpy as np

from morphq.aero.naca import naca4_nodes
from morphq.aero.vortex_kernels import Scratch, _tables_into, _te_tangents
from morphq.aero.vortex_numpy import te_frame


@numba.njit(cache=False)
def _tables(nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    m = nodes.shape[0]
    scratch = Scratch(np.empty((m, m)), np.empty((m, m)), np.empty((7, m)))
    scratch.work[0] = nodes[:, 0]
    scratch.work[1] = nodes[:, 1]
    _tables_into(scratch)
    return scratch.lr, scratch.ang


def test_node_pair_tables_match_numpy() -> None:
    nodes = naca4_nodes(np.array([[0.12, 0.02, 0.4]]), 80)[0]
    lr, ang = _tables(nodes)
    d = nodes[None, :, :] - nodes[:, None, :]  # [k, i]: P_i - P_k
    r2 = (d * d).sum(-1)
    off = ~np.eye(nodes.shape[0], dtype=bool)
    np.testing.assert_allclose(lr[off], 0.5 * np.log(r2[off]), rtol=0, atol=1e-15)
    assert np.all(np.diag(lr) == 0.0) and np.all(np.diag(ang) == 0.0)
    want = np.arctan2(d[..., 1], d[..., 0])
    diff = np.angle(np.exp(1j * (ang[off] - want[off])))  # the same direction, mod 2 pi
    np.testing.assert_allclose(diff, 0.0, rtol=0, atol=1e-14)
    assert np.all(np.abs(ang) <= math.pi)


def test_half_log_within_two_ulp_of_numpy() -> None:
    # the 7-term fit of atanh: near the reduction's switch points (m = 1, sqrt 2) and far apart
    from morphq.aero.vortex_kernels import _half_log_into

    rng = np.random.default_rng(11)
    wide = np.exp(rng.uniform(-80, 10, 200_000))
    near = np.concatenate([v * (1 + rng.uniform(-1e-6, 1e-6, 20_000)) for v in (1, 2**0.5, 2)])
    r2 = np.concatenate([wide, near, [1.0, 2.0, 0.5, 2**0.5]])
    out = np.empty_like(r2)
    _half_log_into(r2, np.empty_like(r2), out, r2.size)
    want = 0.5 * np.log(r2)
    ulps = np.abs(out - want) / np.spacing(np.maximum(np.abs(want), 1e-300))
    assert ulps.max() <= 2.0
    assert np.all(out[r2 == 1.0] == 0.0)


def test_trailing_edge_tangents_match_numpy() -> None:
    nodes = naca4_nodes(np.array([[0.15, 0.04, 0.3]]), 60)[0]
    sx, sz, l0, ln_ = _te_tangents(nodes)
    te = te_frame(nodes)
    np.testing.assert_allclose(
        [sx / math.hypot(sx, sz), sz / math.hypot(sx, sz)], te["bis"], rtol=0, atol=1e-15
    )
    assert l0 == np.hypot(*(nodes[1] - nodes[0]))
    assert ln_ == np.hypot(*(nodes[-1] - nodes[-2]))


def _eliminated_numpy(mat: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The twin of _eliminate_psi0 on vortex_system's (matrix, rhs) of one geometry."""
    n = mat.shape[0] - 1
    stream = mat[n, n] != 0.0  # not a sharp edge's bisector row
    red, r = mat[:, :n].copy(), rhs.copy()
    last = n + 1 if stream else n
    red[1:last] -= red[0]
    r[1:last] -= r[0]
    order = [n, *range(1, n)]  # node n's equation in node 0's place
    return red[order], r[order]


def test_psi0_elimination_matches_numpy() -> None:
    from morphq.aero.vortex import vortex_system_numba
    from morphq.aero.vortex_kernels import _eliminate_psi0
    from morphq.aero.vortex_numpy import vortex_system

    blunt = naca4_nodes(np.array([[0.12, 0.02, 0.4]]), 40)
    sharp = naca4_nodes(np.array([[0.09, 0.03, 0.3]]), 40, closed_trailing_edge=True)
    for nodes in (blunt, sharp):
        mat, rhs = vortex_system_numba(nodes)
        at, r = np.ascontiguousarray(mat[0].T), np.ascontiguousarray(rhs[0].T)
        _eliminate_psi0(at, r)
        n = at.shape[0] - 1
        want_m, want_r = _eliminated_numpy(mat[0], rhs[0])
        np.testing.assert_array_equal(at[:n, :n].T, want_m)
        np.testing.assert_array_equal(r[:, :n].T, want_r)
        # and the reduced system gives the reference solution
        ref_m, ref_r = vortex_system(nodes)
        gamma = np.linalg.solve(ref_m[0], ref_r[0])[:n]
        np.testing.assert_allclose(np.linalg.solve(want_m, want_r), gamma, rtol=0, atol=1e-10)
