"""Benchmark of the command line's start-up: ``morphq --help``, one airfoil, ``morphq learn``.

    python benchmarks/bench_startup.py [--repeats 7]

Every command runs as a new process (``python -m morphq ...``, the interpreter this script runs
under; numba's cache and morphq's cache of cell shares (docs/startup.md) warm: one untimed run
first). For each it prints the median wall time and the median CPU time (user + system of the
child: less sensitive to a loaded machine than wall time). ``morphq learn`` (the paper's configuration, seed 0, ``--quiet``, a fresh run directory)
is also run in this process, through ``morphq.cli.main`` after one warm-up call, so the two sides
of the start-up cost, new process minus in-process, are measured in the same run.

Targets (issue 13): ``morphq aero --thickness 12 --camber 2 --alpha 2`` < 0.3 s; ``morphq --help``
< 0.2 s; ``morphq learn`` as a new process within 0.5 s of its in-process time.

The cold-cache table (issue 21) runs ``morphq learn --config tuned`` with an empty
``NUMBA_CACHE_DIR`` (every kernel compiled, :mod:`morphq.experiment.compiling`) and then again
with that cache (warm), ``--cold-repeats`` times, each in a new cache directory: the time to
the first line of output and to the end, and the CPU time of the command with its compile
child, medians. Targets: the first line within 1 s; cold within 3x of warm. ``--cold-only``
prints this table alone; with ``--against SRC`` it also runs another tree's ``src`` (say
main's), alternating with this one, so that both are measured under the same load.
``--compile-groups`` prints what that compile is made of: the CPU time of each kernel group's
compile alone (a new process and an empty cache each, numba's set-up excluded), and of the
groups ``learn --config tuned`` compiles (chosen by its size), medians of ``--cold-repeats``,
also for ``--against SRC``.

``--paths`` times each NumPy path a small run takes instead of a compiled kernel (the neighbour
table, the nearest node, the greedy policy, rollouts and Monte Carlo count, the doublet loads;
``morphq.experiment.compiling``) against that kernel at the sizes runs call them with,
alternating in this process, medians of ``--repeats``: what the size thresholds are set from.

``--tour CLONE`` runs the README's tour (its ``bash`` block after "## A tour", line by line)
in the checkout CLONE (``git clone . /tmp/x``; its ``src`` on PYTHONPATH), twice: with empty
numba and morphq caches (cold), then again (warm), and prints each command's time to its first
line of output and to its end (docs/startup.md, "The README's tour from a fresh clone").
``--learn-only CONFIG --against SRC`` prints only the alternating table of learn's two sides
(below) for that configuration.

The second table is the floor under any command that runs a compiled kernel, step by step, each
row a new process (``python -c CODE``, medians): the interpreter, NumPy, numba, the first kernel
loaded from numba's cache (numba then builds its typing and lowering registries, once per
process, whichever kernel comes first), and all of the modules ``morphq learn`` imports. The
start-up cost of ``morphq learn`` above the last row is its per-kernel cache loads and other
first-call work. ``--no-floor`` skips it. ``--against SRC`` adds a third table: learn's two sides
for this tree and another tree's ``src`` folder (say ``git archive main src | tar -x -C /tmp/main``,
then ``--against /tmp/main/src``), alternating so that both see the same load. Results and their
reading: docs/startup.md.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

COMMANDS: dict[str, list[str]] = {
    "help": ["--help"],
    "aero": ["aero", "--thickness", "12", "--camber", "2", "--alpha", "2"],
}


#: The floor, cumulatively: (what the row adds, the code of a new process).
FLOOR: tuple[tuple[str, str], ...] = (
    ("the interpreter (`python -c pass`)", "pass"),
    ("+ `import numpy`", "import numpy"),
    ("+ `import numba`", "import numpy, numba"),
    (
        "+ one cached kernel's first call (numba's registries)",
        "import numpy as np\nfrom morphq.learn.qlearning import greedy_policy\n"
        "greedy_policy(np.zeros((2, 2)), np.zeros((2, 2), dtype=bool))",
    ),
    (
        "+ every module `morphq learn` imports",
        "import numpy as np\nfrom morphq.learn.qlearning import greedy_policy\n"
        "greedy_policy(np.zeros((2, 2)), np.zeros((2, 2), dtype=bool))\n"
        "import morphq.cli, morphq.commands.learn, morphq.airfoil.problem\n"
        "import morphq.experiment.store.write, morphq.experiment.store.read, morphq.experiment.progress",
    ),
)


#: A child that runs ``morphq learn ARGS`` twice through ``morphq.cli.main`` and prints the wall
#: and CPU seconds of the second run (the in-process side, for ``--against``).
_IN_PROCESS = """
import contextlib, io, json, sys, time
from morphq.cli import main
for _ in range(2):
    c0, t0 = time.process_time(), time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):
        main(sys.argv[1:])
print(json.dumps([time.perf_counter() - t0, time.process_time() - c0]))
"""


def timed_child(
    args: list[str], env: dict[str, str], cwd: Path | None = None
) -> tuple[float, float, int]:
    """Seconds to the first line of output and to the end of ``python -m morphq args``, and
    its exit status."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-m", "morphq", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        env=env,
        cwd=cwd,
        text=True,
    )
    assert proc.stdout is not None
    first = None
    for _ in proc.stdout:
        if first is None:
            first = time.perf_counter() - t0
    status = proc.wait()
    end = time.perf_counter() - t0
    return end if first is None else first, end, status


def tour_commands(readme: Path) -> list[str]:
    """The shell lines of the README's tour (its first ``bash`` block after "## A tour")."""
    text = readme.read_text(encoding="utf-8")
    block = text.split("## A tour", 1)[1].split("```bash", 1)[1].split("```", 1)[0]
    return [line.split("   #", 1)[0].strip() for line in block.splitlines() if line.strip()]


def run_tour(clone: Path) -> None:
    """The tour in ``clone``, cold then warm: seconds to the first line and to the end."""
    rows: list[tuple[str, list[str]]] = []
    with tempfile.TemporaryDirectory() as tmp:
        env = {
            **os.environ,
            "PYTHONPATH": str(clone / "src"),
            "NUMBA_CACHE_DIR": str(Path(tmp) / "numba"),
            "MORPHQ_CACHE_DIR": str(Path(tmp) / "morphq"),
        }
        commands = tour_commands(clone / "README.md")
        for kind in ("cold", "warm"):
            # the warm pass starts from a clean checkout too (the outputs of the cold one gone,
            # numba's and morphq's caches kept): every command does the same work again
            subprocess.run(["git", "clean", "-fdxq"], cwd=clone, check=True)
            for k, line in enumerate(commands):
                if not line.startswith("morphq "):  # a shell line (printf): run, not timed
                    subprocess.run(line, shell=True, cwd=clone, env=env, check=True)
                    continue
                args = line.split()[1:]
                first, end, status = timed_child(args, env, clone)
                cells = [f"{first:.2f} s", f"{end:.2f} s"]
                if status:
                    cells[-1] += f" (exit {status})"
                if kind == "cold":
                    rows.append((line, cells))
                else:
                    rows[sum(1 for c in commands[:k] if c.startswith("morphq "))][1].extend(cells)
                print(f"{kind} {end:7.2f} s  {line}", file=sys.stderr, flush=True)
    print("\n| command | cold: first line | cold: end | warm: first line | warm: end |")
    print("| --- | --- | --- | --- | --- |")
    for line, cells in rows:
        print(f"| `{line}` | " + " | ".join(cells) + " |")
    print(f"\nload average at the end {os.getloadavg()[0]:.1f}")


def cold_and_warm(repeats: int, against: Path | None = None) -> None:
    """``morphq learn --config tuned`` with an empty numba cache, then warm; medians of the
    time to the first line, to the end, and of the CPU time (user + system of the command and
    of its compile child). With ``against`` (another tree's ``src``), that tree too,
    alternating with this one round by round, so that both see the same load."""
    import morphq

    trees: dict[str, Path | None] = {"this tree": None}
    if against is not None:
        trees = {"this tree": Path(morphq.__file__).resolve().parents[1], str(against): against}
    rows: dict[tuple[str, str], list[tuple[float, float, float]]] = {
        (t, k): [] for t in trees for k in ("cold", "warm")
    }
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(repeats):
            for i, (label, src) in enumerate(trees.items()):
                env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp) / f"numba-{i}-{r}")}
                if src is not None:
                    env["PYTHONPATH"] = str(src)
                out = str(Path(tmp) / f"run-{i}-{r}")
                cmd = ["learn", "--config", "tuned", "--out", out, "--force"]
                for kind in ("cold", "warm"):
                    before = resource.getrusage(resource.RUSAGE_CHILDREN)
                    first, end, status = timed_child(cmd, env)
                    after = resource.getrusage(resource.RUSAGE_CHILDREN)
                    if status:
                        raise RuntimeError(f"morphq {' '.join(cmd)} exited {status}")
                    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
                    rows[label, kind].append((first, end, cpu))
    print("\n| `morphq learn --config tuned` | numba cache | first line | end | CPU |")
    print("| --- | --- | --- | --- | --- |")
    med = {
        key: tuple(statistics.median(x[j] for x in v) for j in range(3)) for key, v in rows.items()
    }
    for (label, kind), (first, end, cpu) in med.items():
        what = "empty (every kernel compiled)" if kind == "cold" else "warm"
        name = kind if against is None else f"{label}: {kind}"
        print(f"| {name} | {what} | {first:.2f} s | {end:.2f} s | {cpu:.2f} s |")
    print()
    for label in trees:
        cold, warm = med[label, "cold"], med[label, "warm"]
        head = "" if against is None else f"{label}: "
        print(
            f"{head}cold / warm = {cold[1] / warm[1]:.1f} (target <= 3); first line "
            f"{max(cold[0], warm[0]):.2f} s at most (target <= 1 s); CPU cold - warm "
            f"{cold[2] - warm[2]:+.2f} s"
        )
    print(f"{repeats} repeats, load average {os.getloadavg()[0]:.1f}")


#: A child that compiles kernel groups (argv; those its tree has) after numba's set-up and
#: prints the CPU seconds of the compile alone (``--compile-groups``). ``@tuned``: the groups
#: ``morphq learn --config tuned`` compiles in that tree (its size's, where the tree chooses
#: them by size: ``compiling.run_size``).
_GROUP_CPU = """
import sys, time
import numpy as np, numba
numba.njit(lambda a: a[0])(np.zeros(1))  # numba's set-up (its registries), not counted
from morphq.experiment import compiling
groups = sys.argv[1:]
if groups == ["@tuned"]:
    from morphq.experiment.config import load_config
    config = load_config("tuned")
    if hasattr(compiling, "run_size"):
        nodes, neighbors = compiling.run_size(config)
        groups = compiling.groups_for(config.aero.model, nodes=nodes, neighbors=neighbors)
    else:
        groups = compiling.groups_for(config.aero.model)
c0 = time.process_time()
for group in groups:
    if group in compiling.KERNELS:
        compiling.warm(group)
print(time.process_time() - c0, "+".join(groups))
"""

#: The rows of ``--compile-groups``: every kernel ``morphq learn`` may compile, by group (a tree
#: without the ``policy`` or ``doublet_loads`` group compiles those kernels with ``learn`` and
#: ``doublet``), then what ``morphq learn --config tuned`` compiles (``@tuned``).
GROUP_ROWS: tuple[tuple[str, ...], ...] = (
    ("learn", "policy"),
    ("grid", "nearest"),
    ("doublet", "doublet_loads"),
    ("@tuned",),
)


def compile_groups(repeats: int, against: Path | None) -> None:
    """CPU seconds of each kernel group's compile, each in a new process with an empty numba
    cache, after numba's set-up; this tree and ``against`` alternately; medians."""
    import morphq

    trees = {"this tree": Path(morphq.__file__).resolve().parents[1]}
    if against is not None:
        trees[str(against)] = against
    cpu: dict[tuple[str, tuple[str, ...]], list[float]] = {}
    tuned: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(repeats):
            for label, src in trees.items():
                for j, row in enumerate(GROUP_ROWS):
                    cache = Path(tmp) / f"numba-{label.replace('/', '_')}-{j}-{r}"  # each empty
                    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": str(cache)}
                    proc = subprocess.run(
                        [sys.executable, "-c", _GROUP_CPU, *row],
                        env=env,
                        capture_output=True,
                        text=True,
                        check=True,
                    )
                    seconds, names = proc.stdout.split()[-2:]
                    cpu.setdefault((label, row), []).append(float(seconds))
                    tuned[label] = names
    rows = GROUP_ROWS[:-1]
    print(
        "\n| compile CPU (new process, empty cache, after numba's set-up) | "
        + " | ".join(" + ".join(row) for row in rows)
        + " | sum | `learn --config tuned` compiles | CPU |"
    )
    print("| --- " * (len(rows) + 4) + "|")
    for label in trees:
        meds = [statistics.median(cpu[label, row]) for row in rows]
        cells = " | ".join(f"{m:.2f} s" for m in meds)
        used = statistics.median(cpu[label, GROUP_ROWS[-1]])
        print(f"| {label} | {cells} | {sum(meds):.2f} s | {tuned[label]} | {used:.2f} s |")
    print(f"\n{repeats} repeats, load average {os.getloadavg()[0]:.1f}")


def _path_cases() -> list[tuple[str, Any, Any]]:
    """(what, NumPy's path, the compiled kernel) at the sizes a run calls them with."""
    import numpy as np

    from morphq.aero.panels import solve_unit_batch, surface_loads
    from morphq.aero.sections import naca4_geometries, section_nodes_of
    from morphq.grid import neighbor_kernels
    from morphq.grid.brute_force import k_nearest_one
    from morphq.grid.neighbors import directional_neighbors
    from morphq.grid.points import sample_nodes
    from morphq.learn import qlearning_kernels as qk
    from morphq.learn import qlearning_numpy as qn
    from morphq.learn.mdp import make_mdp

    rng = np.random.default_rng(0)
    box = (np.zeros(2), np.ones(2))
    cases: list[tuple[str, Any, Any]] = []
    for n in (100, 200, 400, 800, 1000, 2003):
        x = sample_nodes("halton", n, *box)
        cases.append(
            (
                f"neighbour table, {n} Halton nodes (2-D)",
                lambda x=x: directional_neighbors(x, *box, engine="numpy"),
                lambda x=x: directional_neighbors(x, *box, engine="numba"),
            )
        )
    for n, m, k in ((100, 10_000, 1), (181, 10_000, 1), (2003, 359, 1), (359, 2003, 4)):
        p, q = rng.random((n, 2)), rng.random((m, 2))
        numpy_way = (lambda p=p, q=q: k_nearest_one(p, q)) if k == 1 else None
        idx, d2 = np.empty((m, k), dtype=np.int64), np.empty((m, k))
        compiled = lambda p=p, q=q, i=idx, d=d2: neighbor_kernels.k_nearest_jit(p, q, i, d)  # noqa: E731
        cases.append((f"nearest {k} of {n} nodes, {m} queries", numpy_way, compiled))
    for n in (400, 2003, 20_000):
        x = sample_nodes("halton", n, *box)
        nb = directional_neighbors(x, *box)
        mdp = make_mdp(x[:, 0] + 0.3 * x[:, 1], nb, 0.6, 0.02)
        qv = np.round(rng.normal(size=nb.shape), 1)
        noted = rng.random(nb.shape) < 0.1
        out, out3 = np.empty(n, dtype=np.int64), np.empty((3, n), dtype=np.int64)
        work, starts = np.empty((2, n), dtype=np.int64), np.arange(n, dtype=np.int64)
        agent = mdp.agent(qv, noted)
        cases += [
            (
                f"greedy policy, {n} nodes",
                lambda q=qv, m=noted: qn.greedy_policy_np(q, m),
                lambda q=qv, m=noted, o=out: qk.greedy_policy_into(q, m, o),
            ),
            (
                f"{n} rollouts of 200 steps",
                lambda a=agent, s=starts: qn.rollout_outcomes_np(a, s, 200),
                lambda a=agent, s=starts, o=out3: qk.rollouts_into(a, s, 200, o),
            ),
            (
                f"Monte Carlo, 500 rollouts, {n} nodes",
                lambda a=agent, s=starts: qn.monte_carlo_successes_np(
                    a, s, 500, 200, np.random.default_rng(1)
                ),
                lambda a=agent, s=starts, w=work: qk.policy_successes_into(
                    a, s, 500, 200, np.random.default_rng(1), w
                ),
            ),
        ]
    for rows in (100, 400, 1000):
        sec = np.column_stack(
            [rng.uniform(8, 18, rows), rng.uniform(0, 5, rows), rng.uniform(20, 60, rows)]
        )
        _, _, geoms = naca4_geometries(np.column_stack([sec, np.zeros(rows)]))
        nodes = section_nodes_of(geoms / 100.0, 160, False, "standard")
        alpha = np.deg2rad(rng.uniform(-4, 8, geoms.shape[0]))
        unit = solve_unit_batch(nodes)
        mu = np.cos(alpha)[:, None] * unit[..., 0] + np.sin(alpha)[:, None] * unit[..., 1]
        if rows == 100:  # the solve, which stays compiled
            cases.append(
                (
                    f"doublet solve, {geoms.shape[0]} geometries, 160 panels",
                    lambda x=nodes: solve_unit_batch(x, kernel="numpy"),
                    lambda x=nodes: solve_unit_batch(x, kernel="numba"),
                )
            )
        cases.append(
            (
                f"doublet loads, {geoms.shape[0]} states, 160 panels",
                lambda x=nodes, m=mu, a=alpha: surface_loads(x, m, a, kernel="numpy"),
                lambda x=nodes, m=mu, a=alpha: surface_loads(x, m, a, kernel="numba"),
            )
        )
    return cases


def compare_paths(repeats: int) -> None:
    """Each NumPy path against its compiled kernel at a run's sizes, alternating call by call
    in this process (the kernels loaded first), medians of ``repeats`` rounds."""
    cases = _path_cases()
    for _, numpy_way, compiled in cases:  # load (or compile) the kernels, warm NumPy's path
        compiled()
        if numpy_way is not None:
            numpy_way()
    print("\n| call | NumPy | compiled | NumPy / compiled |")
    print("| --- | --- | --- | --- |")
    for what, numpy_way, compiled in cases:
        times: dict[str, list[float]] = {"numpy": [], "compiled": []}
        for _ in range(repeats):
            for name, fn in (("numpy", numpy_way), ("compiled", compiled)):
                if fn is None:
                    continue
                t0 = time.perf_counter()
                fn()
                times[name].append(time.perf_counter() - t0)
        c = statistics.median(times["compiled"])
        if times["numpy"]:
            n = statistics.median(times["numpy"])
            print(f"| {what} | {n * 1e3:.2f} ms | {c * 1e3:.2f} ms | {n / c:.1f} |")
        else:
            print(f"| {what} | (compiled: k > 1) | {c * 1e3:.2f} ms | |")
    print(f"\n{repeats} rounds, load average {os.getloadavg()[0]:.1f}")


def run_child(
    args: list[str], *, module: bool = True, src: Path | None = None
) -> tuple[float, float]:
    """Wall and CPU seconds of ``python -m morphq args`` (``python args``) as a new process,
    with ``src`` (a tree's ``src`` folder) as its PYTHONPATH if given."""
    env = None if src is None else {**os.environ, "PYTHONPATH": str(src)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    head = [sys.executable, "-m", "morphq"] if module else [sys.executable]
    subprocess.run([*head, *args], check=True, stdout=subprocess.DEVNULL, env=env)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def median_child(args: list[str], repeats: int, *, module: bool = True) -> tuple[float, float]:
    run_child(args, module=module)  # warm the numba cache and the OS file cache
    runs = [run_child(args, module=module) for _ in range(repeats)]
    return statistics.median(w for w, _ in runs), statistics.median(c for _, c in runs)


def print_floor(repeats: int) -> None:
    """The floor table: each step as a new process, medians, and what each row adds."""
    print("\n| the floor, cumulatively (new processes) | wall | CPU | CPU added |")
    print("| --- | --- | --- | --- |")
    last = 0.0
    for label, code in FLOOR:
        wall, cpu = median_child(["-c", code], repeats, module=False)
        print(f"| {label} | {wall:.3f} s | {cpu:.3f} s | {cpu - last:+.3f} s |")
        last = cpu


def compare_learn(other: Path, repeats: int, config: str = "paper") -> None:
    """``morphq learn --config config``'s two sides for this tree and ``other``, alternating
    round by round (so both see the same load), each side a child process; medians."""
    import morphq

    trees = {"this tree": Path(morphq.__file__).resolve().parents[1], str(other): other}
    results: dict[str, list[tuple[float, float, float, float]]] = {t: [] for t in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(repeats + 1):  # round 0 warms both trees' caches
            for i, (label, src) in enumerate(trees.items()):
                out = str(Path(tmp) / f"run-{i}-{r}")
                cmd = ["learn", "--seed", "0", "--out", out, "--force", "--quiet"]
                cmd += ["--config", config]
                wall, cpu = run_child(cmd, src=src)
                env = {**os.environ, "PYTHONPATH": str(src)}
                proc = subprocess.run(
                    [sys.executable, "-c", _IN_PROCESS, *cmd[:4], out + "-in", *cmd[5:]],
                    check=True,
                    capture_output=True,
                    text=True,
                    env=env,
                )
                in_wall, in_cpu = json.loads(proc.stdout.strip().splitlines()[-1])
                if r:
                    results[label].append((wall, cpu, in_wall, in_cpu))
    print(
        f"\n| `morphq learn --config {config} -q`, alternating | new process: wall | CPU |", end=""
    )
    print(" in-process: wall | CPU | new - in, CPU |")
    print("| --- | --- | --- | --- | --- | --- |")
    for label, rows in results.items():
        w, c, iw, ic = (statistics.median(x[k] for x in rows) for k in range(4))
        print(f"| {label} | {w:.3f} s | {c:.3f} s | {iw:.3f} s | {ic:.3f} s | {c - ic:+.3f} s |")


def in_process_learn(out: Path, repeats: int) -> tuple[float, float]:
    from morphq.cli import main

    args = ["learn", "--seed", "0", "--out", str(out), "--force", "--quiet"]
    with contextlib.redirect_stdout(io.StringIO()):
        main(args)  # warm: imports, compiled kernels loaded
    walls, cpus = [], []
    for _ in range(repeats):
        c0 = time.process_time()
        t0 = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):
            main(args)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--no-floor", action="store_true", help="skip the table of the floor")
    ap.add_argument("--cold-repeats", type=int, default=3, help="cold/warm pairs (default 3)")
    ap.add_argument("--cold-only", action="store_true", help="the cold-cache table alone")
    ap.add_argument(
        "--compile-groups",
        action="store_true",
        help="the compile CPU of each kernel group alone (with --against: both trees)",
    )
    ap.add_argument(
        "--learn-only",
        metavar="CONFIG",
        help="only learn's two sides for the configuration CONFIG (e.g. tuned), this tree and "
        "--against SRC alternately",
    )
    ap.add_argument(
        "--paths",
        action="store_true",
        help="each NumPy path against its compiled kernel at a run's sizes (--repeats rounds)",
    )
    ap.add_argument("--tour", type=Path, metavar="CLONE", help="time the README's tour in CLONE")
    ap.add_argument(
        "--against",
        type=Path,
        metavar="SRC",
        help="also run learn's two sides for another tree's src folder (e.g. an export of main), "
        "alternating with this tree's",
    )
    args = ap.parse_args()
    import morphq

    load = os.getloadavg()[0]
    print(
        f"morphq {morphq.__version__}, Python {platform.python_version()}, "
        f"{os.cpu_count()} cores, load average {load:.1f}, {args.repeats} repeats (medians)\n"
    )
    if args.tour is not None:
        run_tour(args.tour.resolve())
        return 0
    if args.compile_groups:
        compile_groups(args.cold_repeats, args.against)
        return 0
    if args.paths:
        compare_paths(args.repeats)
        return 0
    if args.learn_only:
        if args.against is None:
            ap.error("--learn-only needs --against SRC")
        compare_learn(args.against.resolve(), args.repeats, args.learn_only)
        print(f"\nload average at the end {os.getloadavg()[0]:.1f}")
        return 0
    if args.cold_only:
        cold_and_warm(args.cold_repeats, args.against)
        return 0
    print("| command | new process, wall | new process, CPU | target |")
    print("| --- | --- | --- | --- |")
    targets = {"help": 0.2, "aero": 0.3}
    for name, cmd in COMMANDS.items():
        wall, cpu = median_child(cmd, args.repeats)
        print(f"| `morphq {' '.join(cmd)}` | {wall:.3f} s | {cpu:.3f} s | < {targets[name]} s |")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cmd = ["learn", "--seed", "0", "--out", str(out), "--force", "--quiet"]
        wall, cpu = median_child(cmd, args.repeats)
        in_wall, in_cpu = in_process_learn(Path(tmp) / "run-in", args.repeats)
    print(f"| `morphq learn --seed 0 -q` | {wall:.3f} s | {cpu:.3f} s | in-process + 0.5 s |")
    print(f"| the same, in-process (`morphq.cli.main`) | {in_wall:.3f} s | {in_cpu:.3f} s | |")
    print(
        f"\nlearn: new process - in-process = {wall - in_wall:+.3f} s wall, "
        f"{cpu - in_cpu:+.3f} s CPU (target <= 0.5 s)"
    )
    cold_and_warm(args.cold_repeats)
    if not args.no_floor:
        print_floor(args.repeats)
    if args.against is not None:
        compare_learn(args.against.resolve(), args.repeats)
    print(f"\nload average at the end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
