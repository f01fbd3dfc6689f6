"""Benchmark of ``morphq plot RUN``: a paper run's ten figures, against the 4 s target.

    python benchmarks/bench_plot.py [--repeats 5] [--run DIR] [--jobs N] [--no-figures]
                                    [--against SRC]

A fresh paper run is learned first (``python -m morphq learn --out TMP -q``, seed 0), unless
``--run`` names one. ``morphq plot RUN -q`` then runs ``--repeats`` times as a new process
(``python -m morphq``, the interpreter this script runs under, its default ``--jobs``: the
cores, at most 4), one untimed run first; the medians of its wall time and of its CPU time
(user + system of the process and its workers) are printed beside the target (issue 21): the
ten figures in <= 4 s of wall time on a quiet 2-core machine, hence well under 8 s of CPU.

``--against SRC`` measures another source tree's ``morphq plot`` on the same run in the same
loop, one run of each in turn (``PYTHONPATH=SRC``; e.g. ``git archive main src | tar -x -C
/tmp/main``, then ``--against /tmp/main/src``): both sides of the comparison at one load.

The per-figure table (skipped by ``--no-figures``) draws each figure in this process, twice
per repeat, both sides of the ratio in one run: CPU seconds to build the figure, to write it
with :func:`morphq.plotting.writing.save_figure` (laid out and drawn once) and with
Matplotlib's ``Figure.savefig`` (which draws a figure with a layout engine twice), medians,
and the figure's draws per write for each. Results: docs/startup.md, "``morphq plot``".
"""

from __future__ import annotations

import argparse
import io
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_WALL = 4.0  # seconds, a quiet 2-core machine (issue 21)


def plot_child(
    run: Path, out: Path, jobs: int | None, src: Path | None = None
) -> tuple[float, float]:
    """Wall and CPU seconds of ``python -m morphq plot RUN --out OUT -q`` as a new process
    (with ``PYTHONPATH=src`` when given)."""
    extra = [] if jobs is None else ["--jobs", str(jobs)]
    env = None if src is None else {**os.environ, "PYTHONPATH": str(src)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "morphq", "plot", str(run), "--out", str(out), "-q", *extra]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def per_figure(run: Path, repeats: int) -> None:
    """CPU seconds of each figure: build, save_figure, savefig (medians); draws per write."""
    from matplotlib.figure import Figure

    from morphq.plotting.figures import figure_makers
    from morphq.plotting.source import as_run
    from morphq.plotting.writing import save_figure

    draws = [0]
    original = Figure.draw

    def counting(self: Figure, renderer: object) -> None:
        draws[0] += 1
        original(self, renderer)  # type: ignore[arg-type]

    Figure.draw = counting  # type: ignore[method-assign]
    makers = figure_makers(as_run(run))
    rows: dict[str, dict[str, list[float]]] = {stem: {} for stem, _ in makers}
    counts: dict[str, tuple[int, int]] = {}
    for _ in range(repeats):
        for stem, make in makers:
            seen = []
            for way in ("save_figure", "savefig"):
                t0 = time.process_time()
                fig = make()
                t1 = time.process_time()
                draws[0] = 0
                if way == "savefig":
                    fig.savefig(io.BytesIO(), format="png", dpi=150)
                else:
                    save_figure(fig, io.BytesIO(), "png", 150)
                t2 = time.process_time()
                seen.append(draws[0])
                rows[stem].setdefault("build", []).append(t1 - t0)
                rows[stem].setdefault(way, []).append(t2 - t1)
            counts[stem] = (seen[0], seen[1])
    Figure.draw = original  # type: ignore[method-assign]
    print(f"\nper figure, one process, CPU s (medians of {repeats}), png at dpi 150:")
    print("| figure | build | save_figure | savefig | draws per write (save_figure / savefig) |")
    print("| --- | --- | --- | --- | --- |")
    total = {"build": 0.0, "save_figure": 0.0, "savefig": 0.0}
    for stem, cols in rows.items():
        med = {k: statistics.median(v) for k, v in cols.items()}
        for k in total:
            total[k] += med[k]
        a, b = counts[stem]
        print(
            f"| {stem} | {med['build']:.2f} | {med['save_figure']:.2f} | {med['savefig']:.2f} "
            f"| {a} / {b} |"
        )
    print(
        f"| all ({len(rows)}) | {total['build']:.2f} | {total['save_figure']:.2f} | "
        f"{total['savefig']:.2f} | |"
    )
    print(
        f"build + write: {total['build'] + total['save_figure']:.2f} s with save_figure, "
        f"{total['build'] + total['savefig']:.2f} s with savefig"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--run", type=Path, help="an existing run (default: learn a fresh one)")
    parser.add_argument("--jobs", type=int, help="morphq plot --jobs (default: its own)")
    parser.add_argument("--no-figures", action="store_true", help="skip the per-figure table")
    parser.add_argument(
        "--against", type=Path, metavar="SRC", help="another source tree, measured in turn"
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run = args.run
        if run is None:
            run = Path(tmp) / "run"
            cmd = [sys.executable, "-m", "morphq", "learn", "--out", str(run), "-q"]
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        sides: dict[str, Path | None] = {"this tree": None}
        if args.against is not None:
            sides[str(args.against)] = args.against
        for i, src in enumerate(sides.values()):  # OS file cache, numba's cache
            plot_child(run, Path(tmp) / f"warm{i}", args.jobs, src)
        runs: dict[str, list[tuple[float, float]]] = {name: [] for name in sides}
        for k in range(args.repeats):  # one run of each side in turn
            for i, (name, src) in enumerate(sides.items()):
                runs[name].append(plot_child(run, Path(tmp) / f"f{k}-{i}", args.jobs, src))
        load = os.getloadavg()
        print(
            f"morphq plot RUN (a paper run, {os.cpu_count()} cores, load average "
            f"{load[0]:.2f} {load[1]:.2f} {load[2]:.2f}), medians of {args.repeats}:"
        )
        for name, timed in runs.items():
            wall = statistics.median(w for w, _ in timed)
            cpu = statistics.median(c for _, c in timed)
            if len(runs) > 1:
                print(f" {name}:")
            print(f"  wall {wall:.2f} s   (target <= {TARGET_WALL:g} s on a quiet 2-core machine)")
            print(f"  CPU  {cpu:.2f} s   (user + system, the process and its workers)")
            print("  every run: " + ", ".join(f"{w:.2f} s wall / {c:.2f} s CPU" for w, c in timed))
        if not args.no_figures:
            per_figure(run, max(1, min(args.repeats, 3)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
