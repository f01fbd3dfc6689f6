"""What the compiled panel solvers share: LAPACK's dgesv, OpenBLAS's threads, the batching.

Used by :mod:`morphq.aero.panels` (doublet) and :mod:`morphq.aero.vortex` (vortex): numba's
binding of LAPACK's ``dgesv`` and :func:`run_batched` (a small batch on the calling thread, a
large one over the cores). OpenBLAS is held to one thread while the geometries occupy the cores
by :func:`morphq.aero.blas_threads.single_threaded_blas`; :mod:`morphq.aero.solution` has what
the two methods share in NumPy.
"""

from __future__ import annotations

import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import Literal

import numba
import numpy as np
from numpy.typing import NDArray

from morphq._lapack import load_blas_lapack

# numba's LAPACK (SciPy's cython_lapack) without the scipy.linalg package, loaded before
# OpenBLAS's threads are looked up (morphq.aero.blas_threads)
load_blas_lapack()

__all__ = [
    "HAVE_DGESV",
    "KIND_DOUBLE",
    "PARALLEL_MIN",
    "Kernel",
    "dgesv",
    "map_chunks",
    "run_batched",
]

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
) -> NDArray[np.float64]:
    """Unit solutions (B, width, 2) of the geometries x (B, ., 2) by a compiled solver.

    Below :data:`PARALLEL_MIN` geometries ``serial(x, 0, B, out)`` fills them on the calling
    thread; otherwise chunks of them run on :func:`solver_threads`, ``serial`` releasing the
    GIL (``nogil=True``). Threads rather than a ``prange`` loop: the same speed, and a
    ``parallel=True`` kernel costs its own compile (about 5 s of an empty cache's 20, issue 21)
    on top of the serial one it calls. Each geometry is solved by the same code either way, so
    the result does not depend on the path.
    """
    out = np.empty((x.shape[0], width, 2))
    if x.shape[0] < PARALLEL_MIN or _ON_SOLVER_THREAD.flag:
        serial(x, 0, x.shape[0], out)  # a small batch, or one chunk of map_chunks' work
        return out
    nb = x.shape[0]
    chunks = min(nb, 8 * numba.get_num_threads())
    bounds = [(c * nb // chunks, (c + 1) * nb // chunks) for c in range(chunks)]
    list(solver_threads().map(lambda b: serial(x, b[0], b[1], out), bounds))
    return out


def map_chunks(count: int, work: Callable[[int, int], None], size: int = 128) -> None:
    """``work(lo, hi)`` over chunks of ``range(count)`` (about ``size`` each) on the solver
    threads, or ``work(0, count)`` on the calling thread below :data:`PARALLEL_MIN`.

    For a whole pipeline per chunk (geometry, solve, loads), where :func:`run_batched`
    parallelises the solve alone: a :func:`run_batched` inside ``work`` then solves its
    chunk on the thread it runs on. ``work`` must give each index the same result whatever
    chunk holds it, so that the outcome does not depend on the split; it returns None.
    """
    if count < PARALLEL_MIN or _ON_SOLVER_THREAD.flag:
        work(0, count)
        return
    chunks = min(count, max(2 * numba.get_num_threads(), -(-count // size)))
    bounds = [(c * count // chunks, (c + 1) * count // chunks) for c in range(chunks)]
    list(solver_threads().map(lambda b: work(b[0], b[1]), bounds))


class _Flag(threading.local):
    flag = False


#: True on the solver threads (:func:`solver_threads`), False elsewhere.
_ON_SOLVER_THREAD = _Flag()


def _mark_solver_thread() -> None:
    _ON_SOLVER_THREAD.flag = True


_POOL: list[ThreadPoolExecutor] = []


def solver_threads() -> ThreadPoolExecutor:
    """The threads the compiled solvers run on: ``numba.get_num_threads()`` of them, made on
    first use and again in a forked child (whose copy of the parent's pool has no threads)."""
    if not _POOL:
        _POOL.append(
            ThreadPoolExecutor(
                numba.get_num_threads(),
                thread_name_prefix="morphq-solve",
                initializer=_mark_solver_thread,
            )
        )
    return _POOL[0]


os.register_at_fork(after_in_child=_POOL.clear)
