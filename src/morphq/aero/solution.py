"""What the two panel methods share: the solution of one section, and which kernel solves it.

:mod:`morphq.aero.panels` (doublet) and :mod:`morphq.aero.vortex` (vortex) each solve a batch
of geometries for the two unit free streams, by a compiled numba kernel or by their NumPy
reference. This module holds what is the same for both and needs neither numba nor SciPy, so
that one airfoil through ``morphq aero`` (or :func:`morphq.aero.polar.section_polar`) loads
neither:

* :data:`NUMPY_MAX_GEOMETRIES` and :func:`choose_kernel`, the rule of ``kernel="auto"``: fewer
  geometries than the threshold are solved by NumPy (``np.linalg.solve``), more by the
  compiled kernels. Loading numba, SciPy's LAPACK and the cached kernels costs about 1.2 s of
  CPU in a new process, and the NumPy path 4-10 ms more per geometry at 160 panels than the
  compiled one, so in a new process NumPy costs less up to 110-290 geometries
  (``python benchmarks/bench_single_airfoil.py``; docs/aero.md, "One airfoil without numba").
* :func:`incidences`, :func:`unit_combination` and :func:`solve_section`: one geometry at
  several incidences from one factorisation.
* :class:`SectionSolution`, the base of :class:`morphq.aero.panels.PanelSolution` and
  :class:`morphq.aero.vortex.VortexSolution`.

The learner's :class:`morphq.aero.model.AeroModel` asks for ``kernel="numba"`` whatever the batch
size, so its numbers do not depend on how many geometries a batch happens to hold.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "NUMPY_MAX_GEOMETRIES",
    "Kernel",
    "SectionSolution",
    "choose_kernel",
    "compiled_loads",
    "incidences",
    "run_compiled",
    "solve_section",
    "unit_combination",
]

#: "numba": the compiled kernels; "numpy": the NumPy reference; "auto": NumPy for fewer than
#: :data:`NUMPY_MAX_GEOMETRIES` geometries (no numba, no SciPy loaded), compiled otherwise.
Kernel = Literal["auto", "numba", "numpy"]

#: ``kernel="auto"`` solves batches of fewer geometries than this with NumPy. Measured at 160
#: panels (``python benchmarks/bench_single_airfoil.py``, docs/aero.md): the first compiled
#: solve in a new process costs about 1.2 s of CPU, the NumPy path 4-10 ms more per geometry,
#: so NumPy costs less in a new process up to 110-290 geometries; 16 keeps the loss in a warm
#: process (compiled path loaded, 8-20x faster) to about 0.1 s.
NUMPY_MAX_GEOMETRIES = 16


def choose_kernel(kernel: str, count: int) -> Literal["numba", "numpy"]:
    """The kernel that solves ``count`` geometries: ``kernel`` itself, or the rule of "auto".

    Raises
    ------
    ValueError
        For a kernel other than "auto", "numba" and "numpy".
    """
    if kernel == "auto":
        return "numpy" if count < NUMPY_MAX_GEOMETRIES else "numba"
    if kernel not in ("numba", "numpy"):
        raise ValueError(f"kernel must be 'auto', 'numba' or 'numpy', got {kernel!r}")
    return "numba" if kernel == "numba" else "numpy"


def run_compiled(x: NDArray[np.float64], width: int, kernels: str) -> NDArray[np.float64]:
    """Unit solutions (B, width, 2) by the compiled solver of the module ``kernels``.

    Imports it (numba, SciPy's LAPACK) on first use and runs its ``_solve_range`` through
    :func:`morphq.aero.batch.run_batched`, OpenBLAS held to one thread: the learner's path.
    """
    import importlib

    from morphq.aero.batch import run_batched
    from morphq.aero.blas_threads import single_threaded_blas

    module = importlib.import_module(kernels)
    with single_threaded_blas():
        return run_batched(x, width, module._solve_range)


def compiled_loads(
    nodes: NDArray[np.float64],
    strengths: NDArray[np.float64],
    alpha: NDArray[np.float64],
    width: int,
    kernel: str,
) -> bool:
    """Whether a method's loads go to its compiled loop: nodes (B, m, 2), ``strengths``
    (B, ``width``) and incidences (B,), and ``kernel`` (or the rule of "auto" on B rows)
    "numba"; any other shape takes the NumPy expressions."""
    rows = nodes.shape[0] if nodes.ndim == 3 else 0
    return (
        nodes.ndim == 3
        and strengths.shape == (rows, width)
        and alpha.shape == (rows,)
        and choose_kernel(kernel, rows) == "numba"
    )


def incidences(incidence_deg: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Incidences (k,) in degrees and in radians from a scalar or a sequence of degrees."""
    alpha_deg = np.atleast_1d(np.asarray(incidence_deg, dtype=np.float64))
    return alpha_deg, np.deg2rad(alpha_deg)


def unit_combination(unit: NDArray[np.float64], alpha: NDArray[np.float64]) -> NDArray[np.float64]:
    """Strengths (k, n) at the incidences alpha (k,) from the unit solutions (n, 2)."""
    return np.cos(alpha)[:, None] * unit[None, :, 0] + np.sin(alpha)[:, None] * unit[None, :, 1]


_Arr = NDArray[np.float64]


def solve_section(
    nodes: ArrayLike,
    incidence_deg: ArrayLike,
    unit_batch: Callable[[_Arr], _Arr],
    loads: Callable[[_Arr, _Arr, _Arr], tuple[_Arr, _Arr, _Arr, _Arr]],
) -> tuple[_Arr, _Arr, _Arr, tuple[_Arr, _Arr, _Arr, _Arr]]:
    """One geometry at several incidences from one factorisation, by a panel method.

    Parameters
    ----------
    nodes : array_like, shape (n + 1, 2)
    incidence_deg : array_like, shape (k,) or scalar
    unit_batch : callable
        ``unit_batch(nodes[None])`` gives the unit-free-stream strengths (1, m, 2).
    loads : callable
        ``loads(nodes[None], strengths, alpha)`` gives cl, cl_pressure, cm, cp.

    Returns
    -------
    nodes, incidence_deg, strengths, (cl, cl_pressure, cm, cp)
        The nodes as a float array, the incidences (k,), the strengths (k, m) and the loads.
    """
    x = np.asarray(nodes, dtype=np.float64)
    alpha_deg, alpha = incidences(incidence_deg)
    strength = unit_combination(unit_batch(x[None])[0], alpha)
    return x, alpha_deg, strength, loads(x[None], strength, alpha)


@dataclass(frozen=True)
class SectionSolution:
    """A panel method's solution of one geometry at one or more incidences.

    Attributes
    ----------
    nodes : ndarray, shape (n + 1, 2)
        Panel nodes, clockwise from the lower trailing edge.
    incidence_deg : ndarray, shape (k,)
    cp : ndarray, shape (k, m)
        Pressure coefficient (doublet: at the m = n panel midpoints; vortex: at the m = n + 1
        nodes).
    cl, cl_pressure, cm : ndarray, shape (k,)
        Lift from the circulation, lift from the integrated Cp, moment about c/4 (nose up).
    """

    nodes: NDArray[np.float64]
    incidence_deg: NDArray[np.float64]
    cp: NDArray[np.float64]
    cl: NDArray[np.float64]
    cl_pressure: NDArray[np.float64]
    cm: NDArray[np.float64]
