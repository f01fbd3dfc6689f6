"""What the compiled panel solvers share: LAPACK's dgesv, OpenBLAS's threads, the batching.

Used by :mod:`morphq.aero.panels` (doublet) and :mod:`morphq.aero.vortex` (vortex): numba's
binding of LAPACK's ``dgesv``, :func:`_single_threaded_blas` (OpenBLAS on one thread while the
geometries occupy the cores), :func:`run_batched` (a small batch on the calling thread, a large
one over the cores) and :func:`unit_combination` (the solution at an incidence from the two
unit free streams).
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import sys
from collections.abc import Callable, Iterator
from typing import Any, Literal

import numba
import numpy as np
import scipy.linalg.cython_lapack  # noqa: F401 - numba's LAPACK; loaded before its threads are set
from numpy.typing import ArrayLike, NDArray

Kernel = Literal["numba", "numpy"]

try:  # numba's own binding of LAPACK's dgesv (what np.linalg.solve uses inside numba)
    from numba.np.linalg import _LAPACK, ensure_lapack

    ensure_lapack()
    _dgesv = _LAPACK().numba_xgesv(numba.float64)
    _HAVE_DGESV = True
except Exception:  # pragma: no cover - a numba without it: fall back to np.linalg.solve
    _HAVE_DGESV = False
_KIND_DOUBLE = ord("d")

#: Below this many geometries the solve runs on the calling thread: waking the worker threads
#: (which then spin-wait while Python carries on) costs more than it saves.
PARALLEL_MIN = 8


@functools.cache
def _openblas_thread_controls() -> tuple[tuple[Any, Any], ...]:
    """(get, set) thread-count functions of every OpenBLAS loaded in this process (Linux).

    Found once: NumPy's and SciPy's (numba's LAPACK) are both loaded when this module is.
    """
    if not sys.platform.startswith("linux"):
        return ()
    try:
        with open("/proc/self/maps", encoding="utf-8") as maps:
            paths = tuple(
                sorted({ln.split()[-1] for ln in maps if "openblas" in ln and ".so" in ln})
            )
    except OSError:
        return ()
    return _controls_of(paths)


def _controls_of(paths: tuple[str, ...]) -> tuple[tuple[Any, Any], ...]:
    names = (
        ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
        ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
        ("openblas_get_num_threads", "openblas_set_num_threads"),
        ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
    )
    controls = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for get_name, set_name in names:
            if hasattr(lib, get_name) and hasattr(lib, set_name):
                get, set_ = getattr(lib, get_name), getattr(lib, set_name)
                get.restype, get.argtypes = ctypes.c_int, []
                set_.restype, set_.argtypes = None, [ctypes.c_int]
                controls.append((get, set_))
                break
    return tuple(controls)


@contextlib.contextmanager
def _single_threaded_blas() -> Iterator[None]:
    """Run the block with OpenBLAS on one thread, then restore its thread count.

    The batched solver already runs one geometry per core; letting OpenBLAS also split each
    160 x 160 factorisation over the cores oversubscribes them (measured: the stacked NumPy
    solve 8x slower on a loaded 2-core machine). This is what threadpoolctl does, without
    the dependency; where no OpenBLAS is found it does nothing.
    """
    controls = _openblas_thread_controls()
    saved = [get() for get, _ in controls]
    for _, set_ in controls:
        set_(1)
    try:
        yield
    finally:
        for (_, set_), n in zip(controls, saved, strict=True):
            set_(n)


def run_batched(
    x: NDArray[np.float64],
    width: int,
    serial: Callable[[NDArray[np.float64], int, int, NDArray[np.float64]], None],
    parallel: Callable[[NDArray[np.float64], int], Any],
) -> NDArray[np.float64]:
    """Unit solutions (B, width, 2) of the geometries x (B, ., 2) by a compiled solver.

    Below :data:`PARALLEL_MIN` geometries ``serial(x, 0, B, out)`` fills them on the calling
    thread; otherwise ``parallel(x, chunks)`` spreads chunks of them over the cores.
    """
    if x.shape[0] < PARALLEL_MIN:
        out = np.empty((x.shape[0], width, 2))
        serial(x, 0, x.shape[0], out)
        return out
    # one compiled loop: each thread builds and factorises its own geometries
    chunks = min(x.shape[0], 8 * numba.get_num_threads())
    return np.asarray(parallel(x, chunks))


def incidences(incidence_deg: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Incidences (k,) in degrees and in radians from a scalar or a sequence of degrees."""
    alpha_deg = np.atleast_1d(np.asarray(incidence_deg, dtype=np.float64))
    return alpha_deg, np.deg2rad(alpha_deg)


def unit_combination(unit: NDArray[np.float64], alpha: NDArray[np.float64]) -> NDArray[np.float64]:
    """Strengths (k, n) at the incidences alpha (k,) from the unit solutions (n, 2)."""
    return np.cos(alpha)[:, None] * unit[None, :, 0] + np.sin(alpha)[:, None] * unit[None, :, 1]
