"""AeroModel: validation at the boundary, caching, batching, pickling."""

from __future__ import annotations

import pickle
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphq.aero import AeroModel, Coefficients, make_model
from morphq.aero.config import AeroConfig
from morphq.aero.naca import naca4_coordinates
from morphq.aero.panels import solve_doublet


def test_batch_matches_single_geometry_solves() -> None:
    params = np.array(
        [[12, 2, 40, 2], [12, 2, 40, -4], [15, 0, 40, 3], [10, 4.5, 25, 8], [12, 2, 40, 6]],
        dtype=float,
    )
    c = make_model().coefficients(params)
    assert isinstance(c, Coefficients) and len(c) == 5 and c.cd is None
    for row, cl, clp, cm in zip(params, c.cl, c.cl_pressure, c.cm, strict=True):
        s = solve_doublet(naca4_coordinates(*row[:3], panels=160), row[3], kernel="numpy")
        assert cl == pytest.approx(s.cl[0], rel=1e-10)
        assert clp == pytest.approx(s.cl_pressure[0], rel=1e-10)
        assert cm == pytest.approx(s.cm[0], rel=1e-9)


def test_cache_counts_distinct_evaluations() -> None:
    model = make_model()
    model.coefficients([[12, 1, 40, 2], [12, 1, 40, 2], [12, 1, 40, 3]])
    assert model.evaluations == 2
    model.coefficients([[12, 1, 40, 2], [12, 1 + 1e-12, 40, 2]])  # same key after rounding
    assert model.evaluations == 2
    # camber position does not matter without camber: one key for both
    model.coefficients([[12, 0, 20, 2], [12, 0, 70, 2]])
    assert model.evaluations == 3
    assert model.cache_size == 3


def test_cached_values_independent_of_batch_composition() -> None:
    a = make_model().coefficients([[11, 3, 35, 1.5]]).cl
    b = make_model().coefficients([[14, 1, 60, 4], [11, 3, 35, 1.5], [11, 3, 35, 7]]).cl
    assert a[0] == b[1]


def test_model_pickles_with_its_cache() -> None:
    model = make_model(AeroConfig(panels=80))
    first = model.coefficients([[12, 2, 40, 2]])
    clone = pickle.loads(pickle.dumps(model))
    assert clone.evaluations == 1 and clone.config == model.config
    again = clone.coefficients([[12, 2, 40, 2]])
    assert clone.evaluations == 1
    assert again.cl[0] == first.cl[0]


def test_panel_count_and_trailing_edge_from_config() -> None:
    open_ = make_model(AeroConfig(panels=80)).coefficients([12, 2, 40, 2])
    closed = make_model(AeroConfig(panels=80, closed_trailing_edge=True)).coefficients(
        [12, 2, 40, 2]
    )
    ref = solve_doublet(naca4_coordinates(12, 2, 40, panels=80, closed_trailing_edge=True), 2.0)
    assert closed.cl[0] == pytest.approx(ref.cl[0], rel=1e-10)
    assert open_.cl[0] != pytest.approx(closed.cl[0], rel=1e-4)


def test_empty_batch() -> None:
    c = make_model().coefficients(np.empty((0, 4)))
    assert c.cl.shape == (0,)


@pytest.mark.parametrize(
    ("row", "match"),
    [
        ([0, 2, 40, 2], r"thickness must be in \[0.01, 40\], got 0 \(params row 1\)"),
        ([40.5, 2, 40, 2], r"thickness must be in \[0.01, 40\], got 40.5"),
        ([12, 9.6, 40, 2], r"camber must be in \[0, 9.5\], got 9.6"),
        ([12, -0.1, 40, 2], r"camber must be in \[0, 9.5\], got -0.1"),
        ([12, 2, 95, 2], r"camber_pos must be in \[10, 90\], got 95"),
        ([12, 2, 40, 31], r"incidence must be in \[-30, 30\], got 31"),
        ([12, np.nan, 40, 2], r"camber must be a finite number in \[0, 9.5\], got nan"),
        ([12, 2, np.inf, 2], r"camber_pos must be a finite number in \[10, 90\], got inf"),
        ([12, 0, np.nan, 2], r"camber_pos must be a finite number in \[10, 90\], got nan"),
        ([-np.inf, 2, 40, 2], r"thickness must be a finite number in \[0.01, 40\], got -inf"),
    ],
)
def test_bad_params_name_parameter_range_and_value(row: list[float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        make_model().coefficients([[12, 2, 40, 2], row])


def test_camber_position_free_without_camber() -> None:
    c = make_model().coefficients([[12, 0, 0, 2], [12, 0, 40, 2]])
    assert c.cl[0] == c.cl[1]


def test_bad_shape_and_type() -> None:
    with pytest.raises(ValueError, match=r"params must have shape \(n, 4\).*got shape \(2, 3\)"):
        make_model().coefficients(np.ones((2, 3)))
    with pytest.raises(TypeError, match="params must be an array of real numbers"):
        make_model().coefficients([["a", 1, 2, 3]])
    with pytest.raises(TypeError, match="config must be an AeroConfig"):
        AeroModel({"model": "doublet"})  # type: ignore[arg-type]


def test_section_polar_doublet() -> None:
    from morphq.aero import section_polar

    p = section_polar([4.0, -2.0, 4.0], section=(12, 2, 40))
    ref = solve_doublet(naca4_coordinates(12, 2, 40), [4.0, -2.0])
    np.testing.assert_allclose(p.cl, [ref.cl[0], ref.cl[1], ref.cl[0]], rtol=1e-12)
    assert p.cp.shape == (3, 160) and p.cp_x.shape == (160,) and p.cd is None
    assert p.name == "NACA 4-digit t=12% m=2% p=40%" and p.panels == 160
    with pytest.raises(ValueError, match="give either a NACA section"):
        section_polar([2.0])
    with pytest.raises(ValueError, match=r"alpha must be in \[-30, 30\], got 31"):
        section_polar([31.0], section=(12, 0, 40))


@pytest.mark.xfoil
def test_section_polar_xfoil_cp_matches_doublet_on_closed_te() -> None:
    from morphq.aero import section_polar

    cfg = AeroConfig(model="xfoil", closed_trailing_edge=True)
    xf = section_polar([3.0], cfg, section=(12, 2, 40))
    db = section_polar([3.0], AeroConfig(closed_trailing_edge=True), section=(12, 2, 40))
    assert xf.cp.shape == (1, 161)
    # XFOIL gives Cp at the nodes, the doublet method at panel midpoints: compare midpoints
    mid = 0.5 * (xf.cp[0, :-1] + xf.cp[0, 1:])
    err = np.abs(mid - db.cp[0])
    # 0.03 near the suction peak, where averaging two nodes is cruder than the panels
    assert err.max() < 0.05 and np.median(err) < 0.005


def test_validation_comparison_logic() -> None:
    from morphq.aero.validate import Comparison, validation_grid

    grid = validation_grid()
    assert grid.shape == (910, 4)  # 5 thicknesses x (1 + 5 cambers x 5 positions) x 7 angles
    params = np.array([[12, 2, 40, 0], [12, 2, 40, 4], [12, 0, 40, 0.5]], dtype=float)
    comp = Comparison(
        params=params,
        cl_doublet=np.array([0.2600, 0.7500, 0.0600]),
        cl_xfoil=np.array([0.2609, 0.7400, 0.0601]),
        panels=160,
        closed_trailing_edge=False,
    )
    # 0.0009 < 0.005 (absolute floor); 0.01 > 1 % of 0.74; 0.0001 near cl = 0
    assert comp.agrees.tolist() == [True, False, True]
    table = comp.markdown()
    assert "| all | 3 |" in table and "2/3 |" in table


@pytest.mark.xfoil
def test_validate_command_on_a_small_grid(capsys: pytest.CaptureFixture[str]) -> None:
    from morphq.aero.validate import compare_with_xfoil, validation_grid

    grid = validation_grid(thickness=(12,), camber=(0, 3), camber_pos=(30,), incidence=(-4, 6))
    comp = compare_with_xfoil(grid)
    assert comp.agrees.all() and len(comp.params) == 4


def test_section_figure() -> None:
    from morphq.aero import section_polar
    from morphq.plotting.aero import plot_section

    polar = section_polar([0.0, 4.0], section=(12, 2, 40))
    fig = plot_section(polar)
    cp_ax, geo_ax = fig.axes
    assert len(cp_ax.get_lines()) == 2 + 1  # two Cp curves and the zero line
    assert cp_ax.yaxis_inverted()  # suction up
    np.testing.assert_array_equal(cp_ax.get_lines()[1].get_ydata(), polar.cp[1])
    np.testing.assert_array_equal(geo_ax.get_lines()[0].get_xdata(), polar.nodes[:, 0])


def test_section_figure_into_given_axes() -> None:
    from matplotlib.figure import Figure

    from morphq.aero import section_polar
    from morphq.plotting.aero import plot_section

    fig = Figure()
    a, b = fig.subplots(1, 2)
    assert plot_section(section_polar([2.0], section=(10, 0, 40)), axes=(a, b)) is fig
    assert len(a.get_lines()) == 2 and len(b.get_lines()) == 2


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_results_follow_rows_whatever_the_order(seed: int) -> None:
    rng = np.random.default_rng(seed)
    geoms = np.column_stack([rng.uniform(5, 30, 4), rng.uniform(0, 6, 4), rng.uniform(15, 80, 4)])
    rows = np.column_stack([geoms[rng.integers(0, 4, 12)], rng.uniform(-10, 10, 12)])
    perm = rng.permutation(12)
    a = AeroModel(AeroConfig(panels=40)).coefficients(rows)
    b = AeroModel(AeroConfig(panels=40)).coefficients(rows[perm])
    np.testing.assert_array_equal(a.cl[perm], b.cl)
    np.testing.assert_array_equal(a.cm[perm], b.cm)


@pytest.mark.parametrize("model", ["doublet", "vortex"])
def test_pipelined_batch_is_the_serial_batch_to_the_bit(model: str) -> None:
    # from PIPELINE_MIN geometries a batch runs in chunks on the solver threads: each
    # state's numbers must be those of a small batch on the calling thread
    from morphq.aero.model import PIPELINE_MIN

    rng = np.random.default_rng(20)
    k = 3 * PIPELINE_MIN
    rows = np.column_stack(
        [rng.uniform(8, 18, k), rng.uniform(0, 5, k), rng.uniform(20, 60, k), rng.uniform(-4, 8, k)]
    )
    rows[k // 2 :, :3] = rows[: k - k // 2, :3]  # geometries shared by two incidences
    config = AeroConfig(model=model, panels=60)
    whole = AeroModel(config).coefficients(rows)
    small = [AeroModel(config).coefficients(rows[i : i + 7]) for i in range(0, k, 7)]
    for name in ("cl", "cl_pressure", "cm"):
        np.testing.assert_array_equal(
            getattr(whole, name), np.concatenate([getattr(c, name) for c in small])
        )


def test_map_chunks_covers_every_index_once_and_nests() -> None:
    import threading

    from morphq.aero.batch import map_chunks, run_batched

    seen = np.zeros(1000, dtype=int)
    threads: set[int] = set()
    main = threading.get_ident()

    def work(lo: int, hi: int) -> None:
        seen[lo:hi] += 1
        me = threading.get_ident()
        threads.add(me)
        where: set[int] = set()

        def serial(x: object, a: int, b: int, out: np.ndarray) -> None:
            where.add(threading.get_ident())
            out[a:b] = 1.0

        assert np.all(run_batched(np.zeros((20, 3, 2)), 3, serial) == 1.0)
        if me != main:  # inside a chunk, run_batched solves on the chunk's thread (no deadlock)
            assert where == {me}

    map_chunks(1000, work, size=64)
    np.testing.assert_array_equal(seen, 1)
    assert main not in threads  # the chunks ran on the solver threads
    map_chunks(3, work)  # below PARALLEL_MIN: on the calling thread
    assert main in threads


def test_doublet_loads_by_call_size_are_the_same_bits_either_way(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # up to NUMPY_MAX_LOADS states a call's loads are NumPy's, above it the compiled loop's
    # (issue 21: a first run need not compile them); a state's numbers are the same bits
    from morphq.aero import model as aero_model
    from morphq.aero import panels

    assert not aero_model.compiled_doublet_loads(aero_model.NUMPY_MAX_LOADS)
    assert aero_model.compiled_doublet_loads(aero_model.NUMPY_MAX_LOADS + 1)
    rng = np.random.default_rng(21)
    k = 3 * aero_model.PIPELINE_MIN  # the pipelined path too
    rows = np.column_stack(
        [rng.uniform(8, 18, k), rng.uniform(0, 5, k), rng.uniform(20, 60, k), rng.uniform(-4, 8, k)]
    )
    seen: list[str] = []
    loads = panels.surface_loads

    def spy(*args: Any, kernel: Any = "auto") -> Any:
        seen.append(kernel)
        return loads(*args, kernel=kernel)

    monkeypatch.setattr(aero_model, "surface_loads", spy)
    auto = aero_model.doublet_coefficients(rows, 60)
    assert set(seen) == {"numpy"}
    for kernel in ("numba", "numpy"):
        seen.clear()
        got = aero_model.doublet_coefficients(rows, 60, loads_kernel=kernel)
        assert set(seen) == {kernel}
        np.testing.assert_array_equal(got, auto)
    monkeypatch.setattr(aero_model, "NUMPY_MAX_LOADS", k - 1)
    seen.clear()
    np.testing.assert_array_equal(aero_model.doublet_coefficients(rows, 60), auto)
    assert set(seen) == {"numba"}
