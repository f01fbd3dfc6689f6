"""Throughput of the two inviscid panel methods (doublet, vortex) against XFOIL on the same airfoils.

Run::

    python benchmarks/bench_aero.py                 # the same 2000 airfoils through all three (~60 s)
    python benchmarks/bench_aero.py --n 4000 --xfoil-n 500 --repeats 7

The airfoils are NACA 4-digit sections drawn with a fixed seed (thickness 10-18 %, camber 0-5 %,
camber position 20-60 %, one angle of attack each in -4..8 deg), 160 panels, open trailing
edge. The doublet and the vortex solvers each get the whole batch in one call of a fresh
(cache-free) :class:`morphq.aero.AeroModel`; XFOIL (inviscid, the same coordinates, one process per core,
40 airfoils per process) gets the same airfoils (or the first ``--xfoil-n`` of them, to save
time). All are medians over ``--repeats`` runs (at most 3 for XFOIL), measured in one run. The
cl agreement of both panel methods on the XFOIL subset is printed beside the ratios, and the
NumPy references of both matrices are timed against their numba kernels.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import subprocess
import sys
import time
from collections.abc import Callable

import numba
import numpy as np

from morphq import __version__
from morphq.aero.model import AeroModel, doublet_coefficients
from morphq.aero.naca import naca4_nodes
from morphq.aero.panels import influence_matrix, influence_matrix_numba
from morphq.aero.vortex import vortex_system, vortex_system_numba
from morphq.experiment.config import AeroConfig


def airfoils(n: int, seed: int = 2011) -> np.ndarray:
    """``n`` states (t, m, p, alpha) drawn uniformly from the benchmark box."""
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [
            rng.uniform(10, 18, n),
            rng.uniform(0, 5, n),
            rng.uniform(20, 60, n),
            rng.uniform(-4, 8, n),
        ]
    )


def median_time(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def xfoil_version() -> str:
    exe = shutil.which("xfoil")
    if exe is None:
        return "not installed"
    try:
        out = subprocess.run(
            [exe], input="QUIT\n", capture_output=True, text=True, timeout=20, check=False
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    for line in out.splitlines():
        if "Version" in line:
            return line.split("Version")[-1].strip()
    return "unknown"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=2000, help="airfoils for the panel methods")
    parser.add_argument(
        "--xfoil-n", type=int, default=None, help="airfoils for XFOIL (default: all --n)"
    )
    parser.add_argument("--panels", type=int, default=160)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)

    params = airfoils(args.n)
    config = AeroConfig(panels=args.panels)
    # compile (or load the cached) kernels outside the timing
    doublet_coefficients(params[:4], args.panels)

    def doublet() -> object:
        return AeroModel(config).coefficients(params)

    vconfig = AeroConfig(model="vortex", panels=args.panels)
    AeroModel(vconfig).coefficients(params[:4])

    def vortex() -> object:
        return AeroModel(vconfig).coefficients(params)

    # interleaved, so that both see the same load on a shared machine
    t_doublet_runs, t_vortex_runs = [], []
    for _ in range(args.repeats):
        t_doublet_runs.append(median_time(doublet, 1))
        t_vortex_runs.append(median_time(vortex, 1))
    t_doublet = statistics.median(t_doublet_runs)
    t_vortex = statistics.median(t_vortex_runs)
    rate_doublet = args.n / t_doublet
    rate_vortex = args.n / t_vortex
    cl_doublet = AeroModel(config).coefficients(params).cl
    cl_vortex = AeroModel(vconfig).coefficients(params).cl

    nodes = naca4_nodes(params[:64, :3] / 100, args.panels)
    t_numba = median_time(lambda: influence_matrix_numba(nodes), args.repeats)
    t_numpy = median_time(lambda: influence_matrix(nodes), max(1, args.repeats // 2))
    t_vnumba = median_time(lambda: vortex_system_numba(nodes), args.repeats)
    t_vnumpy = median_time(lambda: vortex_system(nodes), max(1, args.repeats // 2))

    print(
        f"morphq {__version__}, Python {platform.python_version()}, NumPy {np.__version__}, "
        f"numba {numba.__version__} ({numba.config.NUMBA_NUM_THREADS} threads), "
        f"{os.cpu_count()} CPUs, XFOIL {xfoil_version()}"
    )
    print(f"{args.panels} panels, one angle of attack per airfoil, median of {args.repeats}\n")
    print(f"{'what':<44} {'airfoils':>9} {'median s':>10} {'airfoils/s':>11}")
    print(
        f"{'doublet, AeroModel.coefficients (batched)':<44} {args.n:>9} {t_doublet:>10.4f} "
        f"{rate_doublet:>11.0f}"
    )
    print(
        f"{'  influence matrix, numba kernel':<44} {64:>9} {t_numba:>10.4f} {64 / t_numba:>11.0f}"
    )
    print(
        f"{'  influence matrix, NumPy reference':<44} {64:>9} {t_numpy:>10.4f} "
        f"{64 / t_numpy:>11.0f}"
    )
    print(
        f"{'vortex, AeroModel.coefficients (batched)':<44} {args.n:>9} {t_vortex:>10.4f} "
        f"{rate_vortex:>11.0f}"
    )
    print(f"{'  system matrix, numba kernel':<44} {64:>9} {t_vnumba:>10.4f} {64 / t_vnumba:>11.0f}")
    print(
        f"{'  system matrix, NumPy reference':<44} {64:>9} {t_vnumpy:>10.4f} {64 / t_vnumpy:>11.0f}"
    )
    vortex_ok = rate_vortex >= 5000
    print(f"vortex / doublet throughput: {rate_vortex / rate_doublet:.2f}")

    if shutil.which("xfoil") is None:
        print("\nxfoil is not installed: no comparison (apt-get install xfoil)")
        print(f"target: vortex >= 5000 airfoils/s ({'met' if vortex_ok else 'NOT met'})")
        return 0
    sub = params[: args.n if args.xfoil_n is None else args.xfoil_n]
    xconfig = AeroConfig(model="xfoil", panels=args.panels)
    AeroModel(xconfig).coefficients(sub[:2])  # builds the preload library once
    x_repeats = max(1, min(3, args.repeats))
    t_xfoil = median_time(lambda: AeroModel(xconfig).coefficients(sub), x_repeats)
    rate_xfoil = len(sub) / t_xfoil
    cl_xfoil = AeroModel(xconfig).coefficients(sub).cl
    print(
        f"{'XFOIL 6.99 inviscid, same coordinates':<44} {len(sub):>9} {t_xfoil:>10.4f} "
        f"{rate_xfoil:>11.0f}   (median of {x_repeats})"
    )
    ratio = rate_doublet / rate_xfoil
    ok = ~np.isnan(cl_xfoil)
    print(
        f"\nthroughput ratio doublet / XFOIL: {ratio:.1f}x, "
        f"vortex / XFOIL: {rate_vortex / rate_xfoil:.1f}x"
    )
    for label, cl in (("doublet", cl_doublet), ("vortex", cl_vortex)):
        diff = np.abs(cl[: len(sub)][ok] - cl_xfoil[ok])
        agree = diff <= np.maximum(0.01 * np.abs(cl_xfoil[ok]), 0.005)
        print(
            f"{label} cl agreement on the {int(ok.sum())} XFOIL points: max |dcl| = "
            f"{diff.max():.4f}, median |dcl| = {np.median(diff):.4f}, within max(1 %, 0.005): "
            f"{int(agree.sum())}/{int(ok.sum())}"
        )
    print(
        f"targets: doublet >= 2000 airfoils/s ({'met' if rate_doublet >= 2000 else 'NOT met'}), "
        f">= 10x XFOIL ({'met' if ratio >= 10 else 'NOT met'}); "
        f"vortex >= 5000 airfoils/s ({'met' if vortex_ok else 'NOT met'})"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
