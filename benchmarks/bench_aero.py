"""Throughput of the two inviscid panel methods (doublet, vortex) and XFOIL on the same airfoils.

Run::

    python benchmarks/bench_aero.py                 # 2000 airfoils, XFOIL on 200 of them (~1 min)
    python benchmarks/bench_aero.py --n 4000 --xfoil-n 1000 --repeats 7
    python benchmarks/bench_aero.py --parts         # the pipeline on/off, the vortex matrix's parts
    python benchmarks/bench_aero.py --against /work/main/src   # vortex unit solve A/B, one process
    python benchmarks/bench_aero.py --against git:61f33db --against git:876ac52   # kernels tried

The airfoils are NACA 4-digit sections drawn with a fixed seed (thickness 10-18 %, camber 0-5 %,
camber position 20-60 %, one angle of attack each in -4..8 deg), 160 panels, open trailing
edge. The doublet and the vortex solvers each get the whole batch in one call of a fresh
(cache-free) :class:`morphq.aero.AeroModel`, interleaved so that both see the same load;
XFOIL (inviscid, the same coordinates, one process per core, 40 airfoils per process) gets the
first ``--xfoil-n`` of them. All are medians over ``--repeats`` runs (at most 3 for XFOIL),
measured in one run, each printed with its CPU time per airfoil (user + system of all threads,
which a shared machine's load affects less than the wall time) and the 1-minute load average
at that moment. The targets of issue 20 (vortex >= 20x XFOIL, doublet >= 25x XFOIL, the vortex
unit solve within 1.5x of its own LU on one thread) are checked on the wall-clock medians and,
beside them, on the CPU time per airfoil. The cl agreement of both panel methods on
the XFOIL subset is printed beside the ratios, and a breakdown on one thread says where a
vortex airfoil's time goes: the compiled matrix, the LU of the n x n system (LAPACK ``dgesv``,
the same for both methods) and the rest; and the doublet model's CPU time per airfoil beside
that of its unit solve (matrix and LU), the difference being what it does around the solve.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import shutil
import statistics
import subprocess
import sys
import time
import types
from collections.abc import Callable
from typing import Any

import numba
import numpy as np

from morphq import __version__
from morphq.aero.config import AeroConfig
from morphq.aero.model import AeroModel, doublet_coefficients
from morphq.aero.naca import naca4_nodes
from morphq.aero.panels import influence_matrix, influence_matrix_numba
from morphq.aero.vortex import vortex_system_numba
from morphq.aero.vortex_numpy import vortex_system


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
    return statistics.median(timed(fn)[0] for _ in range(repeats))


def timed(fn: Callable[[], object]) -> tuple[float, float, float]:
    """(wall s, CPU s of all threads and child processes, 1-minute load average) of one call."""

    def cpu() -> float:
        child = resource.getrusage(resource.RUSAGE_CHILDREN)
        return time.process_time() + child.ru_utime + child.ru_stime

    t0, c0 = time.perf_counter(), cpu()
    fn()
    return time.perf_counter() - t0, cpu() - c0, os.getloadavg()[0]


def medians(runs: list[tuple[float, float, float]]) -> tuple[float, float, float]:
    """Medians of (wall, CPU, load) over runs."""
    return (
        statistics.median(r[0] for r in runs),
        statistics.median(r[1] for r in runs),
        statistics.median(r[2] for r in runs),
    )


def lu_of(nodes: np.ndarray) -> Callable[[], object]:
    """One n x n ``dgesv`` per geometry of ``nodes``, on the reduced system of the first (Psi_0
    eliminated and node n's equation first, as in the kernel), through numba's binding, the one
    the kernel calls, into a work matrix allocated once (the matrix copied in first, ~8 us).
    (SciPy's
    ``lapack.dgesv`` allocates its copy each call, and page faults made that 160-330 us.)"""
    from morphq.aero.batch import HAVE_DGESV, KIND_DOUBLE

    mat, rhs = vortex_system_numba(nodes[:1])
    n = mat.shape[1] - 1
    order = [n, *range(1, n)]
    a = np.ascontiguousarray((mat[0, :, :-1] - mat[0, :1, :-1])[order].T)  # Fortran order
    r = np.ascontiguousarray((rhs[0] - rhs[0, :1])[order].T)
    k = nodes.shape[0]
    if not HAVE_DGESV:  # pragma: no cover - a numba without the binding
        from scipy.linalg import lapack

        af, rf = a.T, r.T
        return lambda: [lapack.dgesv(af, rf) for _ in range(k)]
    from morphq.aero.batch import dgesv

    @numba.njit
    def lus(a: np.ndarray, r: np.ndarray, count: int) -> float:  # pragma: no cover - compiled
        w, b = np.empty_like(a), np.empty_like(r)
        ipiv = np.empty(n, dtype=np.int32)
        for _ in range(count):
            w[:] = a
            b[:] = r
            dgesv(KIND_DOUBLE, n, 2, w.ctypes, n, ipiv.ctypes, b.ctypes, n)
        return b[0, 0]

    return lambda: lus(a, r, k)


def one_thread_breakdown(nodes: np.ndarray, repeats: int) -> tuple[float, float, float]:
    """CPU us per geometry on one thread: the vortex unit solve (the kernel's ``_solve_range``
    on this thread: matrix, Psi_0 out, dgesv) and one n x n dgesv in it, the minimum of each
    over ``repeats`` passes that alternate them, and the median over the passes of the ratio
    within each (solve / LU: a pass slowed by the shared machine slows both).

    (``solve_vortex_unit_batch`` would add its checks and hand 8 chunks to the solver threads,
    made with as many threads as numba had when they were first used: two here, not one.)"""
    from morphq.aero import vortex_kernels
    from morphq.aero.blas_threads import single_threaded_blas

    k = nodes.shape[0]
    out = np.empty((k, nodes.shape[1], 2))
    lu = lu_of(nodes)
    solves, lus = [], []
    with single_threaded_blas():
        vortex_kernels._solve_range(nodes, 0, k, out)
        lu()
        for _ in range(repeats):
            solves.append(timed(lambda: vortex_kernels._solve_range(nodes, 0, k, out))[1])
            lus.append(timed(lu)[1])
    ratio = statistics.median(s / lu_ for s, lu_ in zip(solves, lus, strict=True))
    return 1e6 * min(solves) / k, 1e6 * min(lus) / k, ratio


def kernel_module(spec: str) -> types.ModuleType:
    """The vortex kernels of ``spec``: another checkout's ``src``, a ``vortex_kernels.py`` file, or
    ``git:REV`` (that revision's file in this repository), compiled without numba's cache (cached
    under another module's name, the kernels would be loaded back by that checkout's own import,
    which cannot rebuild them: it crashed)."""
    if spec.startswith("git:"):
        rev = f"{spec[4:]}:src/morphq/aero/vortex_kernels.py"
        done = subprocess.run(
            ["git", "show", rev], capture_output=True, text=True, cwd=os.path.dirname(__file__)
        )
        if done.returncode != 0:
            raise SystemExit(f"--against: git show {rev}: {done.stderr.strip()}")
        path, text = rev, done.stdout
    else:
        path = (
            spec
            if spec.endswith(".py")
            else os.path.join(spec, "morphq", "aero", "vortex_kernels.py")
        )
        try:
            with open(path, encoding="utf-8") as fh:
                text = fh.read()
        except OSError as exc:
            raise SystemExit(f"--against: cannot read {path}: {exc.strerror}") from None
    module = types.ModuleType(f"vortex_kernels_{abs(hash(spec))}")
    module.__file__ = path
    exec(compile(text.replace("cache=True", "cache=False"), path, "exec"), module.__dict__)
    return module


def kernel_parts(module: types.ModuleType, nodes: np.ndarray) -> tuple[Callable[[], object], ...]:
    """(system matrix, unit solve) of every geometry of ``nodes`` with ``module``'s kernels."""
    k, m = nodes.shape[0], nodes.shape[1]
    system_t_into = module._system_t_into
    if hasattr(module, "scratch_for"):
        scratch = module.scratch_for(m)
    else:
        scratch = module.Scratch(np.empty((m, m)), np.empty((m, m)), np.empty((7, m)))
    at, rhs, out = np.empty((m, m)), np.empty((2, m)), np.empty((k, m, 2))

    @numba.njit
    def matrices(nodes: np.ndarray, at: np.ndarray, rhs: np.ndarray, scratch: Any) -> float:
        for b in range(nodes.shape[0]):  # pragma: no cover - compiled
            system_t_into(nodes[b], at, rhs, scratch)
        return at[1, 2]

    return (
        lambda: matrices(nodes, at, rhs, scratch),
        lambda: module._solve_range(nodes, 0, k, out),
    )


def vortex_against(specs: list[str], nodes: np.ndarray, repeats: int) -> None:
    """Print the vortex system matrix and unit solve (``_solve_range``: matrix, Psi_0 out,
    dgesv) of this checkout and of each of ``specs`` (:func:`kernel_module`), and the LU alone,
    interleaved in this process on one thread: CPU us per geometry, min and median."""
    from morphq.aero import vortex_kernels
    from morphq.aero.blas_threads import single_threaded_blas

    k = nodes.shape[0]
    parts: dict[str, Callable[[], object]] = {}
    for label, module in [("this checkout", vortex_kernels)] + [
        (spec, kernel_module(spec)) for spec in specs
    ]:
        matrix, solve = kernel_parts(module, nodes)
        parts[f"matrix, {label}"] = matrix
        parts[f"unit solve, {label}"] = solve
    parts["LU (dgesv, n x n)"] = lu_of(nodes)
    saved = numba.get_num_threads()
    numba.set_num_threads(1)
    runs: dict[str, list[tuple[float, float, float]]] = {label: [] for label in parts}
    try:
        with single_threaded_blas():
            for fn in parts.values():
                fn()  # compile
            for _ in range(repeats):
                for label, fn in parts.items():
                    runs[label].append(timed(fn))
    finally:
        numba.set_num_threads(saved)
    cpu = {label: [1e6 * r[1] / k for r in rs] for label, rs in runs.items()}
    loads = [r[2] for rs in runs.values() for r in rs]
    print(
        f"\nvortex kernels on one thread, {k} geometries, {repeats} interleaved passes, "
        f"load {min(loads):.1f}-{max(loads):.1f}: CPU us per geometry (min, median; / LU)"
    )
    lu_min, lu_med = (
        min(cpu["LU (dgesv, n x n)"]),
        statistics.median(cpu["LU (dgesv, n x n)"]),
    )
    for label, c in cpu.items():
        lo, med = min(c), statistics.median(c)
        print(f"{label:<50} {lo:7.1f} {med:7.1f}   {lo / lu_min:.2f}x {med / lu_med:.2f}x")


def doublet_breakdown(params: np.ndarray, config: AeroConfig, repeats: int) -> tuple[float, float]:
    """CPU us per airfoil: the doublet model's whole batch, and its unit solve (matrix, LU)
    alone on the same nodes, alternating, from the pass of the fastest batch.

    The unit solve is the part the paper configuration pins bit for bit. The batch runs it in
    chunks of its own pipeline (geometry, solve, loads per chunk), so the two figures do not
    subtract to what the batch does around the solve: the alone figure came out larger.
    """
    from morphq.aero.panels import solve_unit_batch

    k = params.shape[0]
    nodes = naca4_nodes(params[:, :3] / 100, config.panels, config.closed_trailing_edge)
    totals, units = [], []
    for _ in range(repeats):  # alternating, so that a slow moment slows both (and the
        # difference, taken within each pass, cannot come out negative from two moments)
        totals.append(timed(lambda: AeroModel(config).coefficients(params))[1])
        units.append(timed(lambda: solve_unit_batch(nodes))[1])
    best = min(range(repeats), key=lambda r: totals[r])
    return 1e6 * totals[best] / k, 1e6 * units[best] / k


def pipeline_on_off(params: np.ndarray, repeats: int) -> None:
    """Print each method's batch with the pipeline on and off (``PIPELINE_MIN`` above the
    batch), interleaved in this process: wall and CPU us per airfoil, medians."""
    from morphq.aero import model

    saved = model.PIPELINE_MIN
    runs: dict[tuple[str, str], list[tuple[float, float, float]]] = {}
    try:
        for _ in range(repeats):
            for name in ("doublet", "vortex"):
                cfg = AeroConfig(model=name)
                for mode, threshold in (("on", saved), ("off", 10**9)):
                    model.PIPELINE_MIN = threshold
                    runs.setdefault((name, mode), []).append(
                        timed(lambda cfg=cfg: AeroModel(cfg).coefficients(params))
                    )
    finally:
        model.PIPELINE_MIN = saved
    k = params.shape[0]
    print(f"\npipeline on / off, {k} airfoils, medians of {repeats} interleaved")
    for (name, mode), r in runs.items():
        wall, cpu, load = medians(r)
        print(
            f"{name:<8} pipeline {mode:<3} {1e6 * wall / k:7.0f} us wall {1e6 * cpu / k:7.0f} "
            f"CPU us per airfoil, load {load:.1f}"
        )


def vortex_matrix_parts(nodes: np.ndarray, repeats: int) -> None:
    """Print the CPU us per geometry, one thread, of the vortex system matrix and its parts."""
    import math

    from morphq.aero import vortex_kernels as vk
    from morphq.aero.panel_kernels import atan2_kernel

    m = nodes.shape[1]
    pairs = m * (m - 1) // 2
    fm = {"fastmath": True, "error_model": "numpy"}

    @numba.njit(**fm)
    def tables(nodes: np.ndarray, transposed: bool) -> float:  # pragma: no cover
        lr, ang, work = np.empty((m, m)), np.empty((m, m)), np.empty((7, m))
        scratch = vk.Scratch(lr, ang, work)
        px, pz = work[0], work[1]
        for b in range(nodes.shape[0]):
            px[:] = nodes[b, :, 0]
            pz[:] = nodes[b, :, 1]
            if transposed:
                vk._tables_into(scratch)
                continue
            r2, tmp, theta, half = work[3], work[4], work[5], work[6]
            for i in range(m):  # the same, without the strided stores of the column
                count = m - 1 - i
                for k in range(count):
                    dx, dz = px[i] - px[i + 1 + k], pz[i] - pz[i + 1 + k]
                    r2[k] = dx * dx + dz * dz
                    theta[k] = atan2_kernel(dz, dx)
                vk._half_log_into(r2, tmp, half, count)
                for k in range(count):
                    lr[i, i + 1 + k] = half[k]
                    a = theta[k]
                    ang[i, i + 1 + k] = a - math.pi if a > 0.0 else a + math.pi
        return lr[1, 2] + ang[1, 2]

    @numba.njit(**fm)
    def system(nodes: np.ndarray) -> float:  # pragma: no cover
        scratch = vk.Scratch(np.empty((m, m)), np.empty((m, m)), np.empty((7, m)))
        at, rhs = np.empty((m, m)), np.empty((2, m))
        for b in range(nodes.shape[0]):
            vk._system_t_into(nodes[b], at, rhs, scratch)
        return at[1, 2]

    @numba.njit(**fm)
    def panel_rows(nodes: np.ndarray) -> float:  # pragma: no cover
        scratch = vk.Scratch(np.empty((m, m)), np.empty((m, m)), np.empty((7, m)))
        px, pz, prev = scratch.work[0], scratch.work[1], scratch.work[2]
        at = np.empty((m, m))
        for b in range(nodes.shape[0]):
            px[:] = nodes[b, :, 0]
            pz[:] = nodes[b, :, 1]
            prev[:] = 0.0
            if b == 0:  # the tables of the first geometry: the rows' arithmetic is the same
                vk._tables_into(scratch)
            for j in range(m - 1):
                vk._panel_row(scratch, j, at[j])
        return at[1, 2]

    @numba.njit(**fm)
    def logs(r2: np.ndarray, count: int) -> float:  # pragma: no cover
        work, out = np.empty(r2.shape[0]), np.empty(r2.shape[0])
        for _ in range(count):
            vk._half_log_into(r2, work, out, r2.shape[0])
        return out[1]

    @numba.njit(**fm)
    def atans(y: np.ndarray, x: np.ndarray, count: int) -> float:  # pragma: no cover
        out = np.empty(y.shape[0])
        for _ in range(count):
            for k in range(y.shape[0]):
                out[k] = atan2_kernel(y[k], x[k])
        return out[1]

    k = nodes.shape[0]
    rng = np.random.default_rng(0)
    r2 = rng.uniform(1e-4, 1.0, pairs)
    y, x = rng.normal(size=pairs), rng.normal(size=pairs)
    parts = {
        "system matrix (_system_t_into)": lambda: system(nodes),
        "  ln r and direction tables": lambda: tables(nodes, True),
        "  the same without the strided stores of the column": lambda: tables(nodes, False),
        f"  {pairs} half-logarithms": lambda: logs(r2, k),
        f"  panel rows, {(m - 1) * m} panel-node pairs": lambda: panel_rows(nodes),
        f"  {pairs} atan2": lambda: atans(y, x, k),
    }
    saved = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        for fn in parts.values():
            fn()  # compile
        print(f"\nvortex system matrix on one thread, CPU us per geometry (minimum of {repeats})")
        for label, fn in parts.items():
            best = min(timed(fn)[1] for _ in range(repeats))
            print(f"{label:<50} {1e6 * best / k:7.1f}   load {os.getloadavg()[0]:.1f}")
    finally:
        numba.set_num_threads(saved)
    glibc = libmvec_parts(y, x, r2, repeats)
    if glibc is None:
        print("(no C compiler or libmvec: glibc's vector atan2 and log not measured)")
    else:
        for label, us in ((f"  {pairs} atan2", glibc[0]), (f"  {pairs} half-logarithms", glibc[1])):
            print(f"{label + ', glibc libmvec':<50} {us:7.1f}")


_LIBMVEC_C = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}
__attribute__((noinline)) static void atans(int n, double *y, double *x, double *o) {
#pragma omp simd
    for (int i = 0; i < n; i++) o[i] = atan2(y[i], x[i]);
}
__attribute__((noinline)) static void logs(int n, double *r2, double *o) {
#pragma omp simd
    for (int i = 0; i < n; i++) o[i] = 0.5 * log(r2[i]);
}
int main(int argc, char **argv) {
    int n = atoi(argv[1]), reps = atoi(argv[2]), count = atoi(argv[3]);
    double *y = malloc(n * sizeof *y), *x = malloc(n * sizeof *x), *r2 = malloc(n * sizeof *r2);
    double *o = malloc(n * sizeof *o);
    FILE *f = fopen(argv[4], "rb"); /* y, x and r2 as the numba parts have them */
    if (!f || fread(y, sizeof *y, n, f) != (size_t)n || fread(x, sizeof *x, n, f) != (size_t)n
        || fread(r2, sizeof *r2, n, f) != (size_t)n)
        return 1;
    fclose(f);
    double best_a = 1e9, best_l = 1e9;
    for (int r = 0; r < reps; r++) {
        double t0 = now();
        for (int k = 0; k < count; k++) atans(n, y, x, o);
        double t1 = now();
        for (int k = 0; k < count; k++) logs(n, r2, o);
        double t2 = now();
        if (t1 - t0 < best_a) best_a = t1 - t0;
        if (t2 - t1 < best_l) best_l = t2 - t1;
    }
    printf("%.9f %.9f\n", best_a / count, best_l / count);
    return 0;
}
"""


def libmvec_parts(
    y: np.ndarray, x: np.ndarray, r2: np.ndarray, repeats: int
) -> tuple[float, float] | None:
    """CPU us of atan2(y, x) and of ln(r2) / 2 over the arrays by glibc's vector library
    (libmvec: ``cc -O2 -mavx2 -mfma -ffast-math -fopenmp-simd`` makes the loops call
    ``_ZGVdN4vv_atan2`` and ``_ZGVdN4v_log``), minimum of ``repeats``; None without a C
    compiler or libmvec (not x86-64 Linux)."""
    import tempfile

    cc = shutil.which("cc")
    if cc is None or platform.machine() != "x86_64" or not sys.platform.startswith("linux"):
        return None
    with tempfile.TemporaryDirectory() as tmp:
        src, exe = os.path.join(tmp, "mv.c"), os.path.join(tmp, "mv")
        with open(src, "w", encoding="utf-8") as fh:
            fh.write(_LIBMVEC_C)
        flags = ["-O2", "-mavx2", "-mfma", "-ffast-math", "-fopenmp-simd"]
        built = subprocess.run([cc, *flags, src, "-o", exe, "-lm"], capture_output=True)
        if built.returncode != 0:
            return None
        with open(exe, "rb") as fh:
            if b"_ZGVdN4vv_atan2" not in fh.read():  # the loops did not call libmvec
                return None
        data = os.path.join(tmp, "data")
        np.concatenate([y, x, r2]).astype(np.float64).tofile(data)
        done = subprocess.run(
            [exe, str(y.shape[0]), str(repeats), "200", data],
            capture_output=True,
            text=True,
            check=True,
        )
    atan_s, log_s = (float(v) for v in done.stdout.split())
    return 1e6 * atan_s, 1e6 * log_s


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


def row(
    label: str, count: int, wall: float, cpu: float | None = None, load: float | None = None
) -> str:
    extra = "" if cpu is None else f" {1e6 * cpu / count:>12.0f} {load:>5.1f}"
    return f"{label:<44} {count:>9} {wall:>10.4f} {count / wall:>11.0f}{extra}"


def met(ok: bool) -> str:
    return "met" if ok else "NOT met"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=2000, help="airfoils for the panel methods")
    parser.add_argument("--xfoil-n", type=int, default=200, help="airfoils for XFOIL (<= --n)")
    parser.add_argument("--panels", type=int, default=160)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--parts",
        action="store_true",
        help="instead: the pipeline on and off, and the vortex system matrix's parts",
    )
    parser.add_argument(
        "--against",
        metavar="SRC",
        action="append",
        help="instead: the vortex system matrix and unit solve of this checkout and of SRC's "
        "(another checkout's src directory, a vortex_kernels.py file, or git:REV), interleaved "
        "in one process on one thread; repeatable",
    )
    args = parser.parse_args(argv)
    if args.against:
        nodes = naca4_nodes(airfoils(args.n)[:256, :3] / 100, args.panels)  # as --parts
        vortex_against(args.against, nodes, max(args.repeats, 15))
        return 0
    if args.parts:
        params = airfoils(args.n)
        AeroModel(AeroConfig()).coefficients(params[:200])
        AeroModel(AeroConfig(model="vortex")).coefficients(params[:200])
        pipeline_on_off(params, max(args.repeats, 7))
        nodes = naca4_nodes(params[:256, :3] / 100, args.panels)
        vortex_matrix_parts(nodes, max(args.repeats, 7))
        return 0

    params = airfoils(args.n)
    config = AeroConfig(panels=args.panels)
    vconfig = AeroConfig(model="vortex", panels=args.panels)
    # compile (or load the cached) kernels outside the timing, both paths (serial, parallel)
    doublet_coefficients(params[:4], args.panels)
    for cfg in (config, vconfig):
        AeroModel(cfg).coefficients(params[:4])
        AeroModel(cfg).coefficients(params[:64])

    # interleaved, so that both see the same load on a shared machine
    runs: dict[str, list[tuple[float, float, float]]] = {"doublet": [], "vortex": []}
    for _ in range(args.repeats):
        runs["doublet"].append(timed(lambda: AeroModel(config).coefficients(params)))
        runs["vortex"].append(timed(lambda: AeroModel(vconfig).coefficients(params)))
    t_doublet, c_doublet, l_doublet = medians(runs["doublet"])
    t_vortex, c_vortex, l_vortex = medians(runs["vortex"])
    rate_doublet = args.n / t_doublet
    rate_vortex = args.n / t_vortex
    cl_doublet = AeroModel(config).coefficients(params).cl
    cl_vortex = AeroModel(vconfig).coefficients(params).cl

    nodes = naca4_nodes(params[:64, :3] / 100, args.panels)
    t_numba = median_time(lambda: influence_matrix_numba(nodes), args.repeats)
    t_numpy = median_time(lambda: influence_matrix(nodes), max(1, args.repeats // 2))
    t_vnumba = median_time(lambda: vortex_system_numba(nodes), args.repeats)
    t_vnumpy = median_time(lambda: vortex_system(nodes), max(1, args.repeats // 2))
    solve_us, lu_us, lu_ratio = one_thread_breakdown(nodes, max(args.repeats, 9))
    total_d, unit_d = doublet_breakdown(params, config, args.repeats)

    print(
        f"morphq {__version__}, Python {platform.python_version()}, NumPy {np.__version__}, "
        f"numba {numba.__version__} ({numba.config.NUMBA_NUM_THREADS} threads, "
        f"{numba.threading_layer()}), {os.cpu_count()} CPUs, XFOIL {xfoil_version()}"
    )
    print(f"{args.panels} panels, one angle of attack per airfoil, median of {args.repeats}\n")
    print(
        f"{'what':<44} {'airfoils':>9} {'median s':>10} {'airfoils/s':>11} "
        f"{'CPU us/airf.':>12} {'load':>5}"
    )
    print(row("doublet, AeroModel.coefficients (batched)", args.n, t_doublet, c_doublet, l_doublet))
    print(row("  influence matrix, numba kernel", 64, t_numba))
    print(row("  influence matrix, NumPy reference", 64, t_numpy))
    print(row("vortex, AeroModel.coefficients (batched)", args.n, t_vortex, c_vortex, l_vortex))
    print(row("  system matrix, numba kernel", 64, t_vnumba))
    print(row("  system matrix, NumPy reference", 64, t_vnumpy))
    print(
        f"\nvortex on one thread: {solve_us:.0f} CPU us per airfoil for the unit solve, of which "
        f"{lu_us:.0f} ({100 * lu_us / solve_us:.0f} %) are the LU (dgesv, "
        f"n = {args.panels}, with a copy of the matrix) and {solve_us - lu_us:.0f} the system "
        f"matrix and the rest (minima of {max(args.repeats, 9)} alternating passes); unit solve / "
        f"LU {lu_ratio:.2f}x (median of the passes' ratios), {solve_us / lu_us:.2f}x (minima)"
    )
    print(
        f"doublet: {total_d:.0f} CPU us per airfoil for the batch (the fastest of {args.repeats} "
        f"passes); its unit solve alone (influence matrix and LU, solve_unit_batch on the same "
        f"nodes, in the same pass) {unit_d:.0f}: the batch runs the solve in its own chunks, so "
        "the two do not subtract to what the batch does around the solve"
    )
    print(f"vortex / doublet throughput: {rate_vortex / rate_doublet:.2f}")

    targets = f"target: vortex unit solve <= 1.5x its LU ({met(lu_ratio <= 1.5)})"
    if shutil.which("xfoil") is None:
        print("\nxfoil is not installed: no comparison (apt-get install xfoil)")
        print(targets)
        return 0
    sub = params[: min(args.n, args.xfoil_n)]
    xconfig = AeroConfig(model="xfoil", panels=args.panels)
    AeroModel(xconfig).coefficients(sub[:2])  # builds the preload library once
    x_repeats = max(1, min(3, args.repeats))
    t_xfoil, c_xfoil, l_xfoil = medians(
        [timed(lambda: AeroModel(xconfig).coefficients(sub)) for _ in range(x_repeats)]
    )
    rate_xfoil = len(sub) / t_xfoil
    cl_xfoil = AeroModel(xconfig).coefficients(sub).cl
    print(
        row("XFOIL 6.99 inviscid, same coordinates", len(sub), t_xfoil, c_xfoil, l_xfoil)
        + f"   (median of {x_repeats}; CPU includes the xfoil processes)"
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
    cpu_x = c_xfoil / len(sub)
    print(
        f"CPU per airfoil: XFOIL / doublet {cpu_x / (c_doublet / args.n):.1f}x, XFOIL / vortex "
        f"{cpu_x / (c_vortex / args.n):.1f}x"
    )
    print(
        f"targets: doublet >= 25x XFOIL ({met(ratio >= 25)}), vortex >= 20x XFOIL "
        f"({met(rate_vortex / rate_xfoil >= 20)}); {targets.removeprefix('target: ')}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
