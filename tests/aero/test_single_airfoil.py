"""One airfoil by NumPy (``kernel="auto"``) against the compiled kernels, and the learner's path.

The NumPy path of :func:`solve_doublet` and :func:`solve_vortex` (what ``morphq aero`` and
:func:`section_polar` use for one airfoil, so that neither numba nor SciPy is loaded) must give
the compiled path's numbers to rounding; the learner's :class:`AeroModel` must stay on the
compiled kernels whatever the size of its batch, so its numbers do not depend on it.
"""

from __future__ import annotations

import numpy as np
import pytest
from conformal import karman_trefftz

from morphq.aero.config import AeroConfig
from morphq.aero.model import AeroModel, doublet_coefficients, vortex_coefficients
from morphq.aero.naca import naca4_coordinates, naca4_nodes
from morphq.aero.panels import solve_doublet, solve_unit_batch, surface_loads
from morphq.aero.polar import section_polar
from morphq.aero.solution import NUMPY_MAX_GEOMETRIES, choose_kernel
from morphq.aero.vortex import solve_vortex, solve_vortex_unit_batch, vortex_loads

ALPHAS = np.array([-6.0, -2.0, 0.0, 2.0, 5.0, 10.0])


def _geometries() -> list[np.ndarray]:
    return [
        naca4_coordinates(12, 2, 40, panels=160),
        naca4_coordinates(6, 6, 70, panels=120, closed_trailing_edge=True),
        naca4_coordinates(30, 0, 40, panels=200),
        karman_trefftz(160, 4.0, -0.1, 0.1, 0.0).nodes,  # cusped trailing edge
    ]


@pytest.mark.parametrize("solve", [solve_doublet, solve_vortex], ids=["doublet", "vortex"])
def test_numpy_path_agrees_with_the_compiled_path(solve: object) -> None:
    for x in _geometries():
        fast = solve(x, ALPHAS, kernel="numba")  # type: ignore[operator]
        one = solve(x, ALPHAS)  # type: ignore[operator]
        # measured: the coefficients within 1.1e-12, Cp pointwise within 4.2e-10 (its largest
        # differences at the cusp and the leading edge, where the systems are least well
        # conditioned; the compiled kernels' own tests allow 1e-10 on the strengths)
        for name in ("cl", "cl_pressure", "cm"):
            np.testing.assert_allclose(
                getattr(one, name), getattr(fast, name), rtol=0, atol=2e-12, err_msg=name
            )
        np.testing.assert_allclose(one.cp, fast.cp, rtol=0, atol=1e-9)
        assert np.ptp(fast.cl) > 0.5  # the comparison is not of zeros


def test_auto_picks_numpy_for_few_geometries_only() -> None:
    assert choose_kernel("auto", 1) == "numpy"
    assert choose_kernel("auto", NUMPY_MAX_GEOMETRIES - 1) == "numpy"
    assert choose_kernel("auto", NUMPY_MAX_GEOMETRIES) == "numba"
    assert choose_kernel("numba", 1) == "numba" and choose_kernel("numpy", 10**6) == "numpy"
    with pytest.raises(ValueError, match="kernel must be 'auto', 'numba' or 'numpy', got 'fast'"):
        choose_kernel("fast", 1)


def test_auto_batch_is_the_chosen_kernel_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    secs = rng.uniform([0.05, 0.0, 0.2], [0.3, 0.06, 0.7], size=(NUMPY_MAX_GEOMETRIES, 3))
    x = naca4_nodes(secs, 60)
    for batch in (solve_unit_batch, solve_vortex_unit_batch):
        np.testing.assert_array_equal(batch(x[:3], kernel="auto"), batch(x[:3], kernel="numpy"))
        np.testing.assert_array_equal(batch(x, kernel="auto"), batch(x, kernel="numba"))


@pytest.mark.parametrize(
    ("coefficients", "unit_batch", "loads"),
    [
        (doublet_coefficients, solve_unit_batch, surface_loads),
        (vortex_coefficients, solve_vortex_unit_batch, vortex_loads),
    ],
    ids=["doublet", "vortex"],
)
def test_the_learners_model_stays_compiled_for_one_state(
    coefficients: object, unit_batch: object, loads: object
) -> None:
    # one state, the smallest batch the learner can ask for: the compiled kernel's numbers,
    # bit for bit, not the NumPy path's
    row = np.array([[12.0, 2.0, 40.0, 2.0]])
    got = coefficients(row, 160)  # type: ignore[operator]
    x = naca4_nodes(row[:, :3] / 100.0, 160)
    unit = unit_batch(x, kernel="numba")  # type: ignore[operator]
    a = np.deg2rad(row[:, 3])
    strength = np.cos(a)[:, None] * unit[:, :, 0] + np.sin(a)[:, None] * unit[:, :, 1]
    cl, cl_p, cm, _ = loads(x, strength, a, kernel="numba")  # type: ignore[operator]
    np.testing.assert_array_equal(got[:, :3], np.column_stack([cl, cl_p, cm]))
    model = AeroModel(
        AeroConfig(model="vortex" if coefficients is vortex_coefficients else "doublet")
    )
    np.testing.assert_array_equal(model.coefficients(row[0]).cl, cl)


def test_section_polar_is_the_numpy_path() -> None:
    polar = section_polar(ALPHAS, section=(12, 2, 40))
    ref = solve_doublet(naca4_coordinates(12, 2, 40), ALPHAS, kernel="numpy")
    np.testing.assert_array_equal(polar.cl, ref.cl)
    fast = solve_doublet(naca4_coordinates(12, 2, 40), ALPHAS, kernel="numba")
    np.testing.assert_allclose(polar.cm, fast.cm, rtol=0, atol=1e-12)
