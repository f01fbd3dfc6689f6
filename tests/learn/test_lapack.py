"""morphq._lapack: numba's BLAS/LAPACK modules loaded without the scipy.linalg package.

Each check runs in a fresh interpreter (the loading depends on what is imported already)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src"


def run(code: str) -> str:
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout


def test_numbas_blas_and_lapack_work_without_the_scipy_linalg_package() -> None:
    out = run(
        "import ctypes, sys\n"
        "from morphq._lapack import load_blas_lapack\n"
        "assert load_blas_lapack() is True\n"
        "assert load_blas_lapack() is False  # once\n"
        "assert 'scipy.linalg' not in sys.modules\n"
        "assert {'scipy.linalg.cython_blas', 'scipy.linalg.cython_lapack'} <= set(sys.modules)\n"
        "from numba.extending import get_cython_function_address as address\n"
        "from numba.np.linalg import ensure_blas, ensure_lapack\n"
        "ensure_blas(); ensure_lapack()  # what numba's kernels run\n"
        "assert address('scipy.linalg.cython_lapack', 'dgesv') != 0\n"
        "p = ctypes.POINTER(ctypes.c_double)\n"
        "ddot = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.POINTER(ctypes.c_int), p,"
        " ctypes.POINTER(ctypes.c_int), p, ctypes.POINTER(ctypes.c_int))("
        "address('scipy.linalg.cython_blas', 'ddot'))\n"
        "x = (ctypes.c_double * 3)(1.0, 2.0, 3.0)\n"
        "n, one = ctypes.c_int(3), ctypes.c_int(1)\n"
        "print(ddot(n, x, one, x, one))\n"
        "assert 'scipy.linalg' not in sys.modules\n"
    )
    assert out.strip() == "14.0"


def test_a_later_import_of_scipy_linalg_is_complete() -> None:
    out = run(
        "import sys\n"
        "from morphq._lapack import load_blas_lapack\n"
        "load_blas_lapack()\n"
        "blas = sys.modules['scipy.linalg.cython_blas']\n"
        "import scipy.linalg\n"
        "import scipy.linalg.cython_lapack as lapack\n"
        "assert scipy.linalg.cython_blas is blas\n"
        "assert scipy.linalg.cython_lapack is lapack is sys.modules['scipy.linalg.cython_lapack']\n"
        "assert type(scipy.linalg.__loader__).__name__ == 'SourceFileLoader'\n"
        "assert scipy.linalg.__spec__.loader is scipy.linalg.__loader__\n"
        "assert not [f for f in sys.meta_path if 'morphq' in type(f).__module__]\n"
        "print(scipy.linalg.solve([[2.0, 0.0], [0.0, 4.0]], [1.0, 1.0]).tolist())\n"
    )
    assert out.strip() == "[0.5, 0.25]"


def test_nothing_is_done_once_scipy_linalg_is_imported() -> None:
    out = run(
        "import sys, scipy.linalg\n"
        "from morphq._lapack import load_blas_lapack\n"
        "n = len(sys.meta_path)\n"
        "print(load_blas_lapack(), len(sys.meta_path) == n)\n"
    )
    assert out.strip() == "False True"
