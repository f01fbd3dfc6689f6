"""Benchmark: time and memory to build the directional-neighbour table against n and N.

Run:  python benchmarks/bench_neighbors.py            (about a minute on 2 cores)
      python benchmarks/bench_neighbors.py --quick    (smaller sizes, a few seconds)

Prints the numba compile time (a fresh process with an empty cache), the cache-load time (first
call in this process), then for each dimension N and node count n the median (and minimum) wall
time of ``morphq.grid.neighbors.directional_neighbors`` over repeats (first call excluded; validation
and the duplicate check included; the minimum is the better estimate on a loaded machine), the
peak Python-heap memory of one call (tracemalloc; numpy's
arrays are traced, numba's few per-node scratch arrays are not) per node, and the growth
exponent b of t ~ n**b fitted over each N's sizes. Nodes: unscrambled Halton in the unit cube
(also random nodes at the three target sizes). The targets of issue 3 are checked at the end,
then nodes filling a small region of the domain (a refined level).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable

import numpy as np

import morphq
from morphq.grid.neighbors import directional_neighbors
from morphq.grid.points import sample_nodes

TARGETS = {(2000, 2): 0.020, (20000, 4): 1.0, (100000, 2): 5.0}

FULL = {
    1: [1000, 10000, 100000],
    2: [500, 2000, 10000, 30000, 100000],
    3: [1000, 5000, 20000, 50000],
    4: [1000, 5000, 20000, 50000],
    6: [1000, 5000, 20000],
}
QUICK = {1: [1000, 10000], 2: [500, 2000, 20000], 3: [1000, 5000], 4: [1000, 5000, 20000]}

_COMPILE_SNIPPET = """
import time, numpy as np
from morphq.grid import neighbors
z = np.random.default_rng(0).random((50, 2))
t0 = time.perf_counter(); neighbors.directional_neighbors(z, [0, 0], [1, 1])
t1 = time.perf_counter(); neighbors._PARALLEL_MIN_NODES = 0
neighbors.directional_neighbors(z, [0, 0], [1, 1])
t2 = time.perf_counter(); neighbors.directional_neighbors(z, [0, 0], [1, 1], algorithm="scan")
t3 = time.perf_counter(); print(t1 - t0, t2 - t1, t3 - t2)
"""


def compile_times() -> tuple[float, float, float]:
    """Seconds to compile the cell kernel (serial, parallel) and the scan kernel, in a fresh
    process with an empty numba cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = subprocess.run(
            [sys.executable, "-c", _COMPILE_SNIPPET],
            env=env,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.split()
    return float(out[0]), float(out[1]), float(out[2])


def timings(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """(median, min) wall time over ``repeats`` calls."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def median_time(fn: Callable[[], object], repeats: int) -> float:
    return timings(fn, repeats)[0]


def peak_bytes(fn: Callable[[], object]) -> int:
    tracemalloc.start()
    tracemalloc.reset_peak()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def repeats_for(seconds: float) -> int:
    return 3 if seconds > 0.5 else 7 if seconds > 0.05 else 15


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes")
    parser.add_argument("--algorithm", choices=("cells", "scan"), default="cells")
    args = parser.parse_args()
    sizes = QUICK if args.quick else FULL

    import numba
    import scipy

    print(
        f"morphq {morphq.__version__}, python {platform.python_version()}, numpy "
        f"{np.__version__}, scipy {scipy.__version__}, numba {numba.__version__}; "
        f"{os.cpu_count()} CPUs, numba threads {numba.get_num_threads()}; "
        f"algorithm {args.algorithm}"
    )
    c_serial, c_parallel, c_scan = compile_times()
    z = np.random.default_rng(0).random((50, 2))
    t0 = time.perf_counter()
    directional_neighbors(z, [0, 0], [1, 1], algorithm=args.algorithm)
    load = time.perf_counter() - t0
    print(
        f"compile (empty cache, fresh process): cells serial {c_serial:.2f} s, cells parallel "
        f"{c_parallel:.2f} s, scan {c_scan:.2f} s; first call here (cache load, serial "
        f"kernel): {load * 1e3:.0f} ms"
    )
    print()
    print(
        f"{'N':>2} {'n':>7} {'median ms':>10} {'min ms':>8} {'repeats':>7} {'peak MB':>8} "
        f"{'B/node':>7}"
    )
    results: dict[tuple[int, int], float] = {}
    for ndim, ns in sizes.items():
        lower, upper = np.zeros(ndim), np.ones(ndim)
        logs = []
        for n in ns:
            pts = sample_nodes("halton", n, lower, upper)

            def call(pts: np.ndarray = pts, lower: np.ndarray = lower) -> object:
                return directional_neighbors(pts, lower, lower + 1.0, algorithm=args.algorithm)

            first = median_time(call, 1)
            t, tmin = timings(call, repeats_for(first))
            mem = peak_bytes(call)
            results[(n, ndim)] = t
            logs.append((np.log(n), np.log(t)))
            print(
                f"{ndim:>2} {n:>7} {t * 1e3:>10.2f} {tmin * 1e3:>8.2f} {repeats_for(first):>7} "
                f"{mem / 1e6:>8.1f} {mem / n:>7.0f}"
            )
        if len(logs) >= 2:
            x, y = np.array(logs).T
            slope = np.polyfit(x, y, 1)[0]
            print(f"   growth exponent over n (N = {ndim}): t ~ n^{slope:.2f}")
    print()
    print("targets (issue 3): median ms, Halton and random nodes")
    for (n, ndim), limit in TARGETS.items():
        lower = np.zeros(ndim)
        row = []
        for method in ("halton", "random"):
            pts = sample_nodes(method, n, lower, lower + 1.0, seed=0)  # type: ignore[arg-type]

            def call(pts: np.ndarray = pts, lower: np.ndarray = lower) -> object:
                return directional_neighbors(pts, lower, lower + 1.0, algorithm=args.algorithm)

            call()
            row.append(median_time(call, 5))
        ok = "met" if max(row) < limit else "MISSED"
        print(
            f"  n = {n:>6}, N = {ndim}: halton {row[0] * 1e3:8.2f} ms, random "
            f"{row[1] * 1e3:8.2f} ms, target < {limit * 1e3:.0f} ms: {ok}"
        )
    print()
    print("refined levels: Halton nodes in a small cube of D = [0, 1]^N, normalised by D")
    for n, ndim, frac in ((2003, 2, 0.01), (20000, 4, 1e-4)):
        lower = np.zeros(ndim)
        sub = sample_nodes("halton", n, lower + 0.3, lower + 0.3 + frac ** (1 / ndim))

        def call(pts: np.ndarray = sub, lower: np.ndarray = lower) -> object:
            return directional_neighbors(pts, lower, lower + 1.0, algorithm=args.algorithm)

        call()
        t = median_time(call, 5)
        print(f"  n = {n:>6}, N = {ndim}, region {frac:g} of D's volume: {t * 1e3:8.2f} ms")
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
