"""The vortex kernel's helpers against plain NumPy (each compiled helper has a twin here)."""

from __future__ import annotations

import math

import numba
import numpy as np

from morphq.aero.naca import naca4_nodes
from morphq.aero.vortex_kernels import _tables_into, _te_tangents
from morphq.aero.vortex_numpy import _te_frame


@numba.njit(cache=False)
def _tables(nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    m = nodes.shape[0]
    lr = np.empty((m, m))
    ang = np.empty((m, m))
    px = nodes[:, 0].copy()
    pz = nodes[:, 1].copy()
    _tables_into(px, pz, lr, ang, np.empty((4, m)))
    return lr, ang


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


def test_trailing_edge_tangents_match_numpy() -> None:
    nodes = naca4_nodes(np.array([[0.15, 0.04, 0.3]]), 60)[0]
    sx, sz, l0, ln_ = _te_tangents(nodes)
    te = _te_frame(nodes)
    np.testing.assert_allclose(
        [sx / math.hypot(sx, sz), sz / math.hypot(sx, sz)], te["bis"], rtol=0, atol=1e-15
    )
    assert l0 == np.hypot(*(nodes[1] - nodes[0]))
    assert ln_ == np.hypot(*(nodes[-1] - nodes[-2]))
