"""OpenBLAS on one thread for the length of a block (what threadpoolctl does, without it).

A panel method's system is small (160 x 160 at the default panel count), and OpenBLAS splitting
its factorisation over the cores costs far more than it saves: on this 2-core machine under
load, ``np.linalg.solve`` of one 160 x 160 system took 148 ms with OpenBLAS's threads and
0.85 ms on one thread (``OPENBLAS_NUM_THREADS=1``). The compiled batch solver also runs one
geometry per core, where OpenBLAS's own threads would oversubscribe them (the stacked NumPy solve
measured 8x slower). :func:`single_threaded_blas` holds every OpenBLAS loaded in the process (NumPy's,
and SciPy's, which numba's LAPACK uses) to one thread and restores their thread counts after.

It needs neither numba nor SciPy (:mod:`morphq.aero.solution` uses it for the NumPy path of
one airfoil). Where no OpenBLAS is found (another BLAS, not Linux) it does nothing.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import sys
from collections.abc import Iterator
from typing import Any

__all__ = ["single_threaded_blas"]

_NAMES = (
    ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
    ("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
    ("openblas_get_num_threads", "openblas_set_num_threads"),
    ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
)


#: Modules whose loading may bring another OpenBLAS into the process (SciPy's LAPACK may be
#: loaded without the ``scipy.linalg`` package: :mod:`morphq._lapack`).
_BRINGERS = ("scipy.linalg", "scipy.linalg.cython_lapack", "numba")


def _openblas_thread_controls() -> tuple[tuple[Any, Any], ...]:
    """(get, set) thread-count functions of every OpenBLAS loaded in this process (Linux).

    Looked up again only when SciPy's LAPACK or numba has been loaded since the last look
    (each may bring its own OpenBLAS), so the common call costs a dictionary lookup.
    """
    return _controls_when(tuple(name in sys.modules for name in _BRINGERS))


@functools.cache
def _controls_when(loaded: tuple[bool, ...]) -> tuple[tuple[Any, Any], ...]:
    del loaded  # only the cache key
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


@functools.cache
def _controls_of(paths: tuple[str, ...]) -> tuple[tuple[Any, Any], ...]:
    controls = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for get_name, set_name in _NAMES:
            if hasattr(lib, get_name) and hasattr(lib, set_name):
                get, set_ = getattr(lib, get_name), getattr(lib, set_name)
                get.restype, get.argtypes = ctypes.c_int, []
                set_.restype, set_.argtypes = None, [ctypes.c_int]
                controls.append((get, set_))
                break
    return tuple(controls)


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run the block with OpenBLAS on one thread, then restore its thread count.

    Examples
    --------
    >>> import numpy as np
    >>> with single_threaded_blas():
    ...     x = np.linalg.solve(np.eye(3), np.ones(3))
    >>> x.tolist()
    [1.0, 1.0, 1.0]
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
