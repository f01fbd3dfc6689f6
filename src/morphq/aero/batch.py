"""What the compiled panel solvers share: LAPACK's dgesv, OpenBLAS's threads, the batching.

Used by :mod:`morphq.aero.panels` (doublet) and :mod:`morphq.aero.vortex` (vortex): numba's
binding of LAPACK's ``dgesv`` and :func:`run_batched` (a small batch on the calling thread, a
large one over the cores). OpenBLAS is held to one thread while the geometries occupy the cores
by :func:`morphq.aero.blas_threads.single_threaded_blas`; :mod:`morphq.aero.solution` has what
the two methods share in NumPy.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Literal

import numba
import numpy as np
from numpy.typing import NDArray

from morphq._lapack import load_blas_lapack

# numba's LAPACK (SciPy's cython_lapack) without the scipy.linalg package, loaded before
# OpenBLAS's threads are looked up (morphq.aero.blas_threads)
load_blas_lapack()

__all__ = ["HAVE_DGESV", "KIND_DOUBLE", "PARALLEL_MIN", "Kernel", "dgesv", "run_batched"]

Kernel = Literal["numba", "numpy"]

try:  # numba's own binding of LAPACK's dgesv (what np.linalg.solve uses inside numba)
    from numba.np.linalg import _LAPACK, ensure_lapack

    ensure_lapack()
    #: numba's binding of LAPACK's dgesv, called from the compiled solvers
    dgesv = _LAPACK().numba_xgesv(numba.float64)
    HAVE_DGESV = True
except Exception:  # pragma: no cover - a numba without it: fall back to np.linalg.solve
    HAVE_DGESV = False
#: the kind argument of numba's LAPACK bindings for float64
KIND_DOUBLE = ord("d")

#: Below this many geometries the solve runs on the calling thread: waking the worker threads
#: (which then spin-wait while Python carries on) costs more than it saves.
PARALLEL_MIN = 8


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
