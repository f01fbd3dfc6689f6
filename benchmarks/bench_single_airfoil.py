"""Benchmark behind ``kernel="auto"``: the NumPy path against the compiled one, by batch size.

    python benchmarks/bench_single_airfoil.py [--panels 160] [--repeats 5]
    python benchmarks/bench_single_airfoil.py --startup [--repeats 5]

Prints, measured in one run, (1) the CPU time of the first solve of one geometry in a new
process by each path (the compiled path imports numba and SciPy's LAPACK and loads the cached
kernels; the NumPy path imports nothing more), and (2) the median time of a warm solve of
B = 1, 4, 16, 64 geometries by each path, for the doublet and the vortex method. From these,
the batch size below which NumPy costs less in a new process,
``load / (numpy per geometry - compiled per geometry)``, which
:data:`morphq.aero.solution.NUMPY_MAX_GEOMETRIES` stays well below (docs/aero.md, "One
airfoil without numba").

With ``--startup`` it times instead, as new processes, the floor (``python -c pass``,
``python -c "import numpy"``) beside one airfoil through ``morphq aero`` by the doublet and
vortex methods, a NACA 5-digit section and a ``--coords`` file: median wall and CPU time.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

FIRST_SOLVE = """
import sys, time
import numpy as np
from morphq.aero.naca import naca4_nodes
x = naca4_nodes(np.array([[0.12, 0.02, 0.4]]), {panels})
c = time.process_time()
if sys.argv[1] == "doublet":
    from morphq.aero.panels import solve_unit_batch as f
else:
    from morphq.aero.vortex import solve_vortex_unit_batch as f
f(x, kernel=sys.argv[2])
print(time.process_time() - c)
"""


def first_solve_cpu(method: str, kernel: str, panels: int, repeats: int) -> float:
    """Median CPU seconds of the first solve of one geometry in a new process."""
    code = FIRST_SOLVE.format(panels=panels)
    runs = [
        float(
            subprocess.run(
                [sys.executable, "-c", code, method, kernel],
                check=True,
                capture_output=True,
                text=True,
            ).stdout
        )
        for _ in range(repeats)
    ]
    return statistics.median(runs)


def warm_seconds(solve: object, x: np.ndarray, kernel: str, repeats: int) -> float:
    solve(x, kernel=kernel)  # type: ignore[operator]
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        solve(x, kernel=kernel)  # type: ignore[operator]
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def startup(repeats: int) -> None:
    """Median wall and CPU seconds of each command as a new process, interleaved."""
    clarky = str(Path(__file__).resolve().parents[1] / "tests/data/airfoils/clarky.dat")
    aero = [sys.executable, "-m", "morphq", "aero"]
    naca = ["--thickness", "12", "--camber", "2", "--alpha", "2"]
    commands = {
        "`python -c pass`": [sys.executable, "-c", "pass"],
        '`python -c "import numpy"`': [sys.executable, "-c", "import numpy"],
        "`morphq aero --thickness 12 --camber 2 --alpha 2`": [*aero, *naca],
        "`morphq aero ... --model vortex`": [*aero, *naca, "--model", "vortex"],
        "`morphq aero --naca 23012 --alpha 2`": [*aero, "--naca", "23012", "--alpha", "2"],
        "`morphq aero --coords clarky.dat --alpha 2`": [*aero, "--coords", clarky, "--alpha", "2"],
    }
    print(f"load average {os.getloadavg()[0]:.1f}, {repeats} repeats (medians)\n")
    runs: dict[str, list[tuple[float, float]]] = {k: [] for k in commands}
    for _ in range(repeats + 1):  # the first round warms the caches, untimed
        for name, argv in commands.items():
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run(argv, check=True, stdout=subprocess.DEVNULL)
            wall = time.perf_counter() - t0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
            runs[name].append((wall, cpu))
    print("| command (new process) | wall | CPU |\n| --- | ---: | ---: |")
    for name, r in runs.items():
        wall = statistics.median(w for w, _ in r[1:])
        cpu = statistics.median(c for _, c in r[1:])
        print(f"| {name} | {wall:.3f} s | {cpu:.3f} s |")
    print(f"\nload average {os.getloadavg()[0]:.1f}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--panels", type=int, default=160)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--startup", action="store_true", help="time one airfoil as a new process")
    args = ap.parse_args()
    if args.startup:
        startup(args.repeats)
        return 0
    from morphq.aero.naca import naca4_nodes
    from morphq.aero.panels import solve_unit_batch
    from morphq.aero.solution import NUMPY_MAX_GEOMETRIES
    from morphq.aero.vortex import solve_vortex_unit_batch

    print(
        f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f}, {args.panels} panels, "
        f"{args.repeats} repeats (medians); NUMPY_MAX_GEOMETRIES = {NUMPY_MAX_GEOMETRIES}\n"
    )
    rng = np.random.default_rng(0)
    methods = {"doublet": solve_unit_batch, "vortex": solve_vortex_unit_batch}
    print("| method | batch | NumPy | compiled | NumPy / compiled |")
    print("| --- | ---: | ---: | ---: | ---: |")
    per_geometry: dict[str, tuple[float, float]] = {}
    for name, solve in methods.items():
        for b in (1, 4, 16, 64):
            secs = rng.uniform([0.05, 0.0, 0.2], [0.3, 0.06, 0.7], size=(b, 3))
            x = naca4_nodes(secs, args.panels)
            t_np = warm_seconds(solve, x, "numpy", args.repeats)
            t_nb = warm_seconds(solve, x, "numba", args.repeats)
            print(
                f"| {name} | {b} | {t_np * 1e3:.2f} ms | {t_nb * 1e3:.2f} ms | {t_np / t_nb:.1f} |"
            )
            if b == 64:
                per_geometry[name] = (t_np / b, t_nb / b)
    print(
        "\n| method | first solve in a new process, NumPy (CPU) | compiled (CPU) | break-even batch |"
    )
    print("| --- | ---: | ---: | ---: |")
    for name in methods:
        cold_np = first_solve_cpu(name, "numpy", args.panels, args.repeats)
        cold_nb = first_solve_cpu(name, "numba", args.panels, args.repeats)
        np_g, nb_g = per_geometry[name]
        even = (cold_nb - cold_np) / max(np_g - nb_g, 1e-12)
        print(f"| {name} | {cold_np:.3f} s | {cold_nb:.3f} s | {even:.0f} geometries |")
    print(f"\nload average {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
