"""AeroModel: the cached shell from airfoil states (t, m, p, incidence) to coefficients.

The learner asks for the coefficients of each node of a grid, often in large batches, and
asks again for nodes it has seen; :class:`AeroModel` validates the states once at this
boundary, converts the paper's units (percent of chord, degrees) to the panel code's
(fractions of chord, radians), solves only what its cache does not hold, and groups the
work so that every distinct geometry is factorised once, whatever its number of incidences.
It contains no formulas of its own: geometry is :mod:`morphq.aero.naca`, the doublet method
:mod:`morphq.aero.panels`, the vortex method :mod:`morphq.aero.vortex`, XFOIL
:mod:`morphq.aero.xfoil`.

The cache is keyed by the inputs rounded to ``decimals`` (9 by default) decimal places, with
the camber position dropped from the key of uncambered sections (it has no effect there); the
coefficients are computed from the rounded inputs, so a key always maps to the same numbers
whatever else was in the batch. The model is picklable, cache included, so it can be shipped
to Dask or multiprocessing workers.

References
----------
Lampton, Valasek & Kumar, J. Control Theory Appl. 9(3):431-439, 2011, Sec. 6.1 (the
environment); METHOD.md Sec. 2.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_int, check_range, fmt_interval
from morphq.aero.config import PARAMETER_LIMITS, PARAMETERS, AeroConfig
from morphq.aero.panels import solve_unit_batch, surface_loads
from morphq.aero.sections import naca4_geometries, section_nodes_of
from morphq.aero.solution import Kernel

__all__ = [
    "NUMPY_MAX_LOADS",
    "AeroModel",
    "Coefficients",
    "compiled_doublet_loads",
    "make_model",
    "validate_params",
    "vortex_coefficients",
]


_Key = tuple[float, float, float, float]

#: From this many distinct geometries a batch runs as a pipeline on the solver threads.
PIPELINE_MIN = 64

#: :func:`doublet_coefficients` computes the loads of up to this many states in one call with
#: NumPy's array expressions (:func:`morphq.aero.panels.surface_loads`, ``kernel="numpy"``),
#: of more with their compiled twin (``kernel="numba"``): the same numbers to the bit
#: (tested), about 21 against 2 us per state at 160 panels, so a call of 1000 states loses
#: about 20 ms, and a first run on a machine need not compile the loads (about 1.1 s of CPU,
#: issue 21) for a run whose levels hold fewer (the tuned configuration's 100-800 nodes).
NUMPY_MAX_LOADS = 1000


def compiled_doublet_loads(states: int) -> bool:
    """Whether :func:`doublet_coefficients` of ``states`` states computes their loads with the
    compiled kernel (:data:`NUMPY_MAX_LOADS`)."""
    return states > NUMPY_MAX_LOADS


@dataclass(frozen=True)
class Coefficients:
    """Aerodynamic coefficients of a batch of states, one entry per row of the input.

    Attributes
    ----------
    cl : ndarray, shape (n,)
        Lift coefficient. Doublet model: from the circulation, -2 mu_w / (V c); vortex model:
        from the circulation, -2 Gamma_ccw / (V c). XFOIL: its CL.
    cl_pressure : ndarray, shape (n,)
        Lift coefficient from integrating Cp (doublet, vortex); XFOIL's CL, which is itself
        integrated from its surface pressure.
    cm : ndarray, shape (n,)
        Pitching-moment coefficient about the quarter chord, nose up positive.
    cd : ndarray, shape (n,) or None
        Drag coefficient, only from viscous XFOIL (``reynolds > 0``) and NeuralFoil; None
        otherwise. NaN where XFOIL's viscous iteration did not converge (as are the other
        coefficients there).
    confidence : ndarray, shape (n,) or None
        NeuralFoil's ``analysis_confidence`` in [0, 1] (:mod:`morphq.aero.neuralfoil`); None
        for the other models.
    """

    cl: NDArray[np.float64]
    cl_pressure: NDArray[np.float64]
    cm: NDArray[np.float64]
    cd: NDArray[np.float64] | None = None
    confidence: NDArray[np.float64] | None = None

    def __len__(self) -> int:
        return int(self.cl.shape[0])


def validate_params(params: ArrayLike) -> NDArray[np.float64]:
    """Check a batch of states and return it as an ``(n, 4)`` float array.

    Parameters
    ----------
    params : array_like, shape (n, 4) or (4,)
        Rows (thickness % chord, max camber % chord, camber position % chord, incidence deg).

    Returns
    -------
    ndarray, shape (n, 4)

    Raises
    ------
    ValueError
        For NaN/inf, a wrong shape, or a value outside its range (thickness in [0.01, 40],
        camber in [0, 9.5], camber position in [10, 90] where camber > 0, incidence in
        [-30, 30]; :data:`morphq.experiment.config.PARAMETER_LIMITS`), naming the parameter, the range,
        the value and its row.
    TypeError
        If ``params`` is not numeric.
    """
    try:
        arr = np.asarray(params, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"params must be an array of real numbers: {exc}") from None
    if arr.ndim == 1 and arr.shape[0] == len(PARAMETERS):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != len(PARAMETERS):
        raise ValueError(
            f"params must have shape (n, 4) with columns ({', '.join(PARAMETERS)}), "
            f"got shape {arr.shape}"
        )
    for col, name in enumerate(PARAMETERS):
        low, high, low_open = PARAMETER_LIMITS[name]
        v = arr[:, col]
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(v) | (v < low) | (v > high) | ((v == low) if low_open else False)
        if name == "camber_pos":
            bad &= ~(arr[:, 1] == 0) | ~np.isfinite(v)  # only finite is asked without camber
        if np.any(bad):
            row = int(np.flatnonzero(bad)[0])
            value = float(v[row])
            if not np.isfinite(value):
                raise ValueError(
                    f"{name} must be a finite number in "
                    f"{fmt_interval(low, high, low_open, False)}, got {value} (params row {row})"
                )
            try:
                check_range(name, value, low, high, low_open=low_open)
            except ValueError as exc:
                raise ValueError(f"{exc} (params row {row})") from None
    return arr


class AeroModel:
    """Coefficients of NACA 4-digit states from a panel method or XFOIL, cached.

    Parameters
    ----------
    config : AeroConfig
        The model ("doublet", "vortex" or "xfoil"), panel count, trailing edge, Reynolds
        number.
    decimals : int
        Inputs are rounded to this many decimal places for the cache key and the computation.

    Attributes
    ----------
    evaluations : int
        Number of distinct aerodynamic evaluations actually computed (cache misses).

    Notes
    -----
    Use :func:`make_model` to build one. ``coefficients`` takes a batch; rows that share
    a geometry (t, m, p) share one factorisation (panel methods) or one XFOIL session.
    """

    def __init__(self, config: AeroConfig | None = None, *, decimals: int = 9) -> None:
        self.config = AeroConfig() if config is None else config
        if not isinstance(self.config, AeroConfig):
            raise TypeError(f"config must be an AeroConfig, got {type(self.config).__name__}")
        self.decimals = check_int("decimals", decimals, 0, 15)
        self.evaluations = 0
        self._cache: dict[_Key, tuple[float, ...]] = {}
        self._xfoil_budget: Any = None  # the run's XfoilBudget, made on first use
        self._kulfan: Any = None  # NeuralFoil's Kulfan fits by shape, made on first use

    def __repr__(self) -> str:
        return (
            f"AeroModel(model={self.config.model!r}, panels={self.config.panels}, "
            f"evaluations={self.evaluations}, cached={len(self._cache)})"
        )

    @property
    def cache_size(self) -> int:
        """Number of cached states."""
        return len(self._cache)

    def clear_cache(self) -> None:
        """Forget every cached result (``evaluations`` keeps counting)."""
        self._cache.clear()

    def _keys(self, params: NDArray[np.float64]) -> NDArray[np.float64]:
        keys = np.round(params, self.decimals) + 0.0  # + 0.0 turns -0.0 into 0.0
        keys[keys[:, 1] == 0.0, 2] = 0.0  # camber position is irrelevant without camber
        return keys

    def coefficients(self, params: ArrayLike) -> Coefficients:
        """Coefficients of a batch of states.

        Parameters
        ----------
        params : array_like, shape (n, 4) or (4,)
            Rows (thickness % chord, max camber % chord, camber position % chord,
            incidence deg); see :func:`validate_params` for the ranges.

        Returns
        -------
        Coefficients
            Arrays of shape (n,), in the order of the rows.

        Raises
        ------
        ValueError, TypeError
            See :func:`validate_params`.
        """
        arr = validate_params(params)
        keys = self._keys(arr)
        tuples: list[_Key] = [tuple(row) for row in keys.tolist()]
        missing = list(dict.fromkeys(k for k in tuples if k not in self._cache))
        if missing:
            values = self._compute(np.asarray(missing, dtype=np.float64))
            for key, value in zip(missing, values.tolist(), strict=True):
                self._cache[key] = tuple(value)
            self.evaluations += len(missing)
        out = np.array([self._cache[k] for k in tuples], dtype=np.float64).reshape(-1, 5)
        viscous = self.config.viscous
        return Coefficients(
            cl=out[:, 0].copy(),
            cl_pressure=out[:, 1].copy(),
            cm=out[:, 2].copy(),
            cd=out[:, 3].copy() if viscous else None,
            confidence=out[:, 4].copy() if self.config.model == "neuralfoil" else None,
        )

    def _compute(self, rows: NDArray[np.float64]) -> NDArray[np.float64]:
        """Columns (cl, cl_pressure, cm, cd, confidence) of distinct, validated rows."""
        cfg = self.config
        if cfg.model == "neuralfoil":
            from morphq.aero.neuralfoil import KulfanCache, neuralfoil_coefficients

            if self._kulfan is None:
                self._kulfan = KulfanCache()
            return neuralfoil_coefficients(rows, cfg, cache=self._kulfan)
        if cfg.model == "xfoil":
            from morphq.aero.xfoil import xfoil_coefficients
            from morphq.aero.xfoil_budget import XfoilBudget

            if self._xfoil_budget is None:  # one budget of timeouts for the model's lifetime
                self._xfoil_budget = XfoilBudget()
            four = xfoil_coefficients(rows, cfg, self._xfoil_budget)
        elif cfg.model == "vortex":
            four = vortex_coefficients(
                rows,
                cfg.panels,
                closed_trailing_edge=cfg.closed_trailing_edge,
                naca_style=cfg.naca_style,
                mach=cfg.mach,
            )
        else:
            four = doublet_coefficients(
                rows,
                cfg.panels,
                closed_trailing_edge=cfg.closed_trailing_edge,
                naca_style=cfg.naca_style,
            )
        return np.column_stack([four, np.full(four.shape[0], np.nan)])


def _panel_coefficients(
    rows: ArrayLike,
    panels: int,
    closed_trailing_edge: bool,
    unit_batch: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    loads: Callable[..., tuple[NDArray[np.float64], ...]],
    naca_style: str = "standard",
) -> NDArray[np.float64]:
    """Coefficients (n, 4) of validated states by a panel method, grouped by geometry.

    ``unit_batch(nodes)`` gives the unit-free-stream strengths (G, ., 2) of the distinct
    geometries (one factorisation each), ``loads(nodes, strengths, alpha)`` their cl,
    cl_pressure, cm and Cp; the fourth column (cd) is NaN. A large batch runs as a pipeline
    over chunks of geometries on the solver threads (:func:`morphq.aero.batch.map_chunks`:
    the nodes, the solve and the loads of each chunk on one thread), so that the NumPy parts
    use the cores too and their arrays stay in cache; every step is row by row, so each
    state's numbers are those of the whole batch in one piece (tested to the bit).
    """
    r, which, geoms = naca4_geometries(rows)
    out = np.full((r.shape[0], 4), np.nan)
    if r.shape[0] == 0:
        return out
    alpha = np.deg2rad(r[:, 3])
    cos_a, sin_a = np.cos(alpha), np.sin(alpha)
    # the rows of geometry g are order[first[g]:first[g + 1]]
    order = np.argsort(which, kind="stable")
    first = np.searchsorted(which[order], np.arange(geoms.shape[0] + 1))

    def part(g0: int, g1: int) -> None:
        nodes = section_nodes_of(geoms[g0:g1] / 100.0, panels, closed_trailing_edge, naca_style)
        unit = unit_batch(nodes)  # (g1 - g0, ., 2): one factorisation per geometry
        idx = order[first[g0] : first[g1]]
        w = which[idx] - g0
        strength = cos_a[idx][:, None] * unit[w, :, 0] + sin_a[idx][:, None] * unit[w, :, 1]
        cl, cl_p, cm, _ = loads(nodes[w], strength, alpha[idx])
        out[idx, 0], out[idx, 1], out[idx, 2] = cl, cl_p, cm

    if geoms.shape[0] < PIPELINE_MIN:
        part(0, geoms.shape[0])
        return out
    from morphq.aero.batch import map_chunks
    from morphq.aero.blas_threads import single_threaded_blas

    with single_threaded_blas():
        map_chunks(geoms.shape[0], part)
    return out


def doublet_coefficients(
    rows: ArrayLike,
    panels: int = 160,
    *,
    closed_trailing_edge: bool = False,
    naca_style: str = "standard",
    loads_kernel: Kernel = "auto",
) -> NDArray[np.float64]:
    """Doublet-method coefficients of validated states, grouped by geometry.

    Parameters
    ----------
    rows : array_like, shape (n, 4)
        Validated states (% chord, % chord, % chord, deg).
    panels : int
        Panels per section.
    closed_trailing_edge : bool
        NACA trailing-edge coefficient -0.1036 instead of -0.1015.
    naca_style : str
        "standard" or "xfoil" (:data:`morphq.aero.config.NACA_STYLES`).
    loads_kernel : {"auto", "numba", "numpy"}
        Who computes the loads: "auto" NumPy for up to :data:`NUMPY_MAX_LOADS` states, the
        compiled kernel for more; the same numbers to the bit either way (tested).

    Returns
    -------
    ndarray, shape (n, 4)
        Columns cl (circulation), cl_pressure, cm (c/4), and NaN for cd.
    """
    # the compiled loads are NumPy's to the bit (tested): a state's numbers do not depend on
    # the batch size that chooses between them
    if loads_kernel == "auto":
        loads_kernel = "numba" if compiled_doublet_loads(int(np.shape(rows)[0])) else "numpy"
    loads = functools.partial(surface_loads, kernel=loads_kernel)
    return _panel_coefficients(
        rows, panels, closed_trailing_edge, solve_unit_batch, loads, naca_style
    )


def vortex_coefficients(
    rows: ArrayLike,
    panels: int = 160,
    *,
    closed_trailing_edge: bool = False,
    naca_style: str = "standard",
    mach: float = 0.0,
) -> NDArray[np.float64]:
    """Vortex-method coefficients of validated states, grouped by geometry.

    Parameters and result as :func:`doublet_coefficients` (columns cl from the circulation,
    cl_pressure, cm about c/4, NaN for cd), by :mod:`morphq.aero.vortex`; ``mach`` > 0
    corrects Cp by Karman-Tsien (:func:`morphq.aero.vortex.vortex_loads`).
    """
    from morphq.aero.vortex import solve_vortex_unit_batch, vortex_loads

    # the compiled loads whatever the batch size, so that a state's numbers do not depend on it
    loads = functools.partial(vortex_loads, mach=mach, kernel="numba")
    return _panel_coefficients(
        rows, panels, closed_trailing_edge, solve_vortex_unit_batch, loads, naca_style
    )


def make_model(config: AeroConfig | None = None) -> AeroModel:
    """Build the aerodynamic model an experiment uses.

    Parameters
    ----------
    config : AeroConfig or None
        None gives the default: the doublet panel method, 160 panels, open trailing edge.

    Returns
    -------
    AeroModel
    """
    return AeroModel(config)
