"""numba's kernels compiled once per machine, up front, in parallel, and said so.

numba compiles a kernel the first time a process calls it and keeps the machine code in its
on-disk cache (``cache=True``; ``NUMBA_CACHE_DIR``), so a command's first run on a machine
pays every kernel's compile, 10 to 20 s, and later runs load them in milliseconds. Left to
happen on first call, that compile is silent and is booked as the time of whatever called the
kernel (a level, a neighbour table). :func:`prepare_kernels` does it before the work instead:

- it looks in numba's cache for each kernel a command needs (:data:`KERNELS`, grouped by the
  module that holds them) and returns at once when every one is there; which kernels a run
  needs depends on its size (:func:`groups_for`, :func:`run_size`): a small level's neighbour
  table, nearest nodes, greedy policy, rollouts and loads are NumPy array operations, as fast
  there as the kernels and with the same results, so a run of the tuned configuration
  compiles only the episodes and the panel solve;
- otherwise it prints one line, ``compiling morphq's kernels for this machine, once, about
  N s``, and compiles the missing groups by calling each with a tiny input of the types the
  real work passes (:func:`warm`), split between a child process and this one so that both
  end about together (:func:`split`; numba compiles one function at a time per process);
- the work then finds every kernel loaded (a cached group is loaded here too: numba's first
  load in a process builds its registries, a few tenths of a second), so its reported times
  are the work's.

``python -m morphq.experiment.compiling [GROUP ...]`` compiles the groups given (all of them
by default) and prints the seconds each took.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterable
from typing import Any, TextIO

import numpy as np

__all__ = [
    "KERNELS",
    "CompileClock",
    "cold_groups",
    "groups_for",
    "idle_core",
    "prepare_for",
    "prepare_kernels",
    "run_size",
    "split",
    "warm",
]

#: group -> (module, the compiled kernels a command calls); callees compile with them
KERNELS: dict[str, tuple[str, tuple[str, ...]]] = {
    "learn": ("morphq.learn.qlearning_kernels", ("run_episodes_jit",)),
    "policy": (
        "morphq.learn.qlearning_kernels",
        ("greedy_policy_into", "rollouts_into", "policy_successes_into"),
    ),
    "grid": ("morphq.grid.neighbor_kernels", ("cell_kernel_serial",)),
    "nearest": ("morphq.grid.neighbor_kernels", ("k_nearest_jit",)),
    "doublet": ("morphq.aero.panel_kernels", ("_solve_range",)),
    "doublet_loads": ("morphq.aero.panel_kernels", ("loads_into",)),
    "vortex": ("morphq.aero.vortex_kernels", ("_solve_range", "loads_into")),
}

#: CPU seconds each group takes to compile on the 2-core machine the project is developed on
#: (``python -m morphq.experiment.compiling``, after numba's set-up below; measured at load
#: average 5, docs/startup.md; doublet and vortex with their compiled loads, re-measured at
#: load 1 against learn; doublet again with the recursive pairwise sum, ``bench_startup.py
#: --compile-groups``, load 1.6; the learn and doublet groups split into learn + policy and
#: doublet + doublet_loads, each group alone in a new process, medians of 3 at load 7-8, the
#: earlier groups' figures within 0.15 s of these): what the split between the two processes
#: and the notice's estimate are computed from.
SECONDS: dict[str, float] = {
    "learn": 0.9,
    "policy": 1.1,
    "grid": 1.45,
    "nearest": 0.35,
    "doublet": 1.5,
    "doublet_loads": 1.3,
    "vortex": 4.9,
}

#: numba's set-up in a process, paid by its first compile (its typing and lowering registries)
SETUP = 0.6

#: A compile child's start before that: the interpreter, NumPy's and numba's imports
CHILD_START = 0.5


def groups_for(
    model: str | None,
    *,
    learning: bool = True,
    nodes: int | None = None,
    neighbors: int = 2,
) -> tuple[str, ...]:
    """The kernel groups a run with aerodynamic model ``model`` uses (None: no model's).

    ``nodes``: the most nodes a level of the run can have (None: any number, every kernel
    the run may call); the neighbour table, the greedy policy and rollouts and the doublet
    loads of a level of that size may be NumPy's and need no kernel
    (:func:`morphq.grid.neighbors.compiled_table`,
    :func:`morphq.learn.qlearning.compiled_policy`,
    :func:`morphq.aero.model.compiled_doublet_loads`; chosen by the size of each call, so
    the groups here are those the run's calls choose). ``neighbors``: the old nodes the Q of
    a new node is interpolated from (1 or 0: the nearest-node search is NumPy's,
    :func:`morphq.grid.nearest.compiled_search`). ``learning=False``: the node set's
    neighbour table only (``morphq nodes``).
    """
    from morphq.grid.neighbors import compiled_table

    large = nodes is None
    groups = []
    if learning:
        from morphq.learn.qlearning import compiled_policy

        groups.append("learn")
        if large or compiled_policy(nodes or 0):
            groups.append("policy")
    if large or compiled_table(nodes or 0):
        groups.append("grid")
    if learning and neighbors > 1:
        groups.append("nearest")
    if model in ("doublet", "vortex"):
        groups.append(model)
    if model == "doublet":
        from morphq.aero.model import compiled_doublet_loads

        if large or compiled_doublet_loads(nodes or 0):
            groups.append("doublet_loads")
    return tuple(groups)


def run_size(config: Any) -> tuple[int, int]:
    """(nodes, neighbors) of a run of the learner ``config`` for :func:`groups_for`: the most
    nodes a level can have (the largest ``grid.nodes``, plus ``refine.max_nodes`` when the
    refinement may add them) and the old nodes a carried-over Q is interpolated from (0 for
    ``carry_over = "zero"``). A level's model calls evaluate at most its nodes."""
    nodes = max(config.grid.nodes)
    if config.refine.enabled:
        nodes += config.refine.max_nodes
    mr = config.multiresolution
    return nodes, 0 if mr.carry_over == "zero" else mr.idw_neighbors


def prepare_for(
    config: Any, *, quiet: bool = False, stream: TextIO | None = None, any_size: bool = False
) -> float:
    """:func:`prepare_kernels` for a run of the experiment ``config``: the kernels its size
    needs (:func:`run_size`) and its model's solver; ``any_size``: every kernel a run of the
    configuration at any size may call (``morphq tune``, whose trials choose the sizes)."""
    aero = getattr(config, "aero", None)  # an airfoil experiment's model; none for an objective
    model = None if aero is None else aero.model
    if any_size:
        return prepare_kernels(groups_for(model), stream, quiet=quiet)
    nodes, neighbors = run_size(config)
    return prepare_kernels(groups_for(model, nodes=nodes, neighbors=neighbors), stream, quiet=quiet)


def _cached(dispatcher: Any) -> bool | None:
    """Whether numba's cache holds machine code of ``dispatcher`` for this source and numba
    (None: its cache cannot be read, so nothing is claimed)."""
    try:
        return bool(dispatcher._cache._cache_file._load_index())
    except Exception:  # numba's internals differ: say nothing rather than guess
        return None


def cold_groups(groups: Iterable[str]) -> list[str]:
    """The groups of ``groups`` with a kernel missing from numba's cache."""
    import importlib

    out = []
    for group in groups:
        module_name, names = KERNELS[group]
        module = importlib.import_module(module_name)
        if any(_cached(getattr(module, name)) is False for name in names):
            out.append(group)
    return out


def _tiny_mdp() -> tuple[Any, ...]:
    """A three-node chain with a goal at its end: q, noted, neighbours, rewards, goal, starts."""
    neighbors = np.array([[-1, 1], [0, 2], [1, -1]], dtype=np.int64)
    q = np.zeros((3, 2))
    noted = np.zeros((3, 2), dtype=bool)
    rewards = np.full((3, 2), -1.0)
    goal = np.array([False, False, True])
    starts = np.array([0, 1], dtype=np.int64)
    return q, noted, neighbors, rewards, goal, starts


def warm(group: str) -> None:
    """Call every kernel of ``group`` once on a tiny input of the types the real work passes
    (through the same wrappers), so that numba compiles and caches them."""
    if group in ("learn", "policy"):
        from morphq.learn import qlearning_kernels as kernels
        from morphq.learn.config import LevelLearning
        from morphq.learn.qlearning_python import Agent, Episodes

        q, noted, neighbors, rewards, goal, starts = _tiny_mdp()
        rng = np.random.default_rng(0)
        agent = Agent(q, noted, neighbors, goal)
        if group == "learn":  # through the typed entry, as a run calls it
            from morphq.learn.qlearning import run_episodes

            lc = LevelLearning(
                learning_rate=0.5, discount=0.9, epsilon=0.5, max_steps=4, episodes=2
            )
            run_episodes(agent, Episodes(rewards, starts, 2, lc), rng)
        else:  # the kernels themselves: the entries take NumPy's path for a tiny level
            work = np.empty((3, 3), dtype=np.int64)
            kernels.greedy_policy_into(q, noted, work[0])
            kernels.rollouts_into(agent, starts, 4, work[:, :2])
            kernels.policy_successes_into(agent, starts, 2, 4, rng, work[:2])
    elif group == "grid":
        from morphq.grid.neighbors import directional_neighbors

        nodes = np.array([[0.1, 0.2], [0.5, 0.5], [0.9, 0.7]])
        directional_neighbors(nodes, np.zeros(2), np.ones(2), engine="numba")
    elif group == "nearest":
        from morphq.grid.nearest import k_nearest

        nodes = np.array([[0.1, 0.2], [0.5, 0.5], [0.9, 0.7]])
        k_nearest(nodes, nodes[:1], 2)  # k > 1: the compiled brute force
    elif group == "doublet":
        from morphq.aero.model import doublet_coefficients

        # the model's own path, as a run calls it (a small call: NumPy's loads)
        doublet_coefficients(np.array([[12.0, 2.0, 40.0, 2.0]]), 16)
    elif group == "doublet_loads":  # the loads alone (the solve may compile in the other process)
        from morphq.aero.panels import surface_loads
        from morphq.aero.sections import naca4_geometries, section_nodes_of

        _, _, geoms = naca4_geometries(np.array([[12.0, 2.0, 40.0, 2.0]]))
        nodes = section_nodes_of(geoms / 100.0, 16, False, "standard")
        surface_loads(nodes, np.full((1, 16), 0.1), np.zeros(1), kernel="numba")
    elif group == "vortex":
        from morphq.aero.model import vortex_coefficients

        vortex_coefficients(np.array([[12.0, 2.0, 40.0, 2.0]]), 16)  # the solve and the loads
    else:
        raise ValueError(f"unknown kernel group {group!r}; allowed: {', '.join(KERNELS)}")


def split(cold: Iterable[str]) -> tuple[list[str], list[str]]:
    """The cold groups ``cold`` as (here, there): those this process compiles and those a child
    process compiles at the same time, the split whose longer side ends first.

    Each side's seconds are its groups' :data:`SECONDS` plus numba's :data:`SETUP`, the child's
    also its :data:`CHILD_START`; every split is tried (there are at most five groups). No
    child when it would not end sooner (one small group).
    """
    cold = list(cold)
    best: tuple[float, list[str], list[str]] | None = None
    for mask in range(2 ** len(cold)):
        there = [g for i, g in enumerate(cold) if mask >> i & 1]
        here = [g for i, g in enumerate(cold) if not mask >> i & 1]
        span = max(_side(here), _side(there, CHILD_START))
        if best is None or span < best[0] - 1e-9:
            best = (span, here, there)
    assert best is not None
    return best[1], best[2]


def idle_core() -> bool:
    """Whether a core is likely free for another process: the load average below the cores.

    For a compile child, and for ``morphq plot``'s drawing workers
    (:func:`morphq.plotting.writing.default_jobs`). On cores busy with other work a child only
    adds its start (a compile child also numba's set-up, about 1.1 s of CPU) to the same
    queue, so the work runs here. The bar is the cores, not the cores
    less one, because the load average also counts the command's own recent work (a
    benchmark's earlier runs: about 1 on a quiet machine), which is not competing now.
    """
    try:
        load = os.getloadavg()[0]
    except (AttributeError, OSError):  # no load average (Windows): assume a free core
        return True
    return load < (os.cpu_count() or 1)


def _side(groups: list[str], start: float = 0.0) -> float:
    """Seconds a process takes to compile ``groups`` (none: nothing)."""
    return start + SETUP + sum(SECONDS[g] for g in groups) if groups else 0.0


def prepare_kernels(
    groups: Iterable[str], stream: TextIO | None = None, *, quiet: bool = False
) -> float:
    """Compile the kernels of ``groups`` that numba's cache lacks, load the others; return the
    seconds it took.

    Prints the one-time notice on ``stream`` (stderr by default) first, unless ``quiet``.
    The cold groups are split between this process and a child (``python -m
    morphq.experiment.compiling GROUP ...``) that compile at the same time (:func:`split`); a
    child that fails leaves its groups to compile here.
    """
    groups = list(groups)
    cold = cold_groups(groups)
    t0 = time.perf_counter()
    here, there = split(cold) if idle_core() else (cold, [])
    child = None
    if there:  # first, so that it starts while this process loads and compiles its share
        child = subprocess.Popen(
            [sys.executable, "-m", "morphq.experiment.compiling", *there],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    try:
        if cold and not quiet:
            # the quiet machine's seconds, stretched when the cores are shared with other work
            cores = os.cpu_count() or 1
            stretch = max(1.0, (os.getloadavg()[0] + 1 + bool(there)) / cores)
            estimate = stretch * max(_side(here), _side(there, CHILD_START))
            out = sys.stderr if stream is None else stream
            print(
                f"compiling morphq's kernels for this machine, once, about {estimate:.0f} s",
                file=out,
            )
            out.flush()
        for group in groups:  # the cached ones: loaded now, not inside the first timed call
            if group not in cold:
                warm(group)
        for group in here:
            warm(group)
        if child is not None and child.wait() != 0:
            for group in there:
                warm(group)
    finally:
        if child is not None and child.poll() is None:
            child.kill()
            child.wait()
    return time.perf_counter() - t0


class CompileClock:
    """Seconds numba spends compiling while the clock runs (a context manager).

    ``with CompileClock() as clock: work()`` then ``clock.seconds`` is the part of ``work``'s
    time that was numba compiling, to keep out of the time reported as the work's, and
    ``clock.compiles`` the number of kernels compiled (outermost compiles only: a kernel's
    callees compile inside it).
    """

    def __init__(self) -> None:
        self.seconds = 0.0
        self.compiles = 0
        self._depth = 0
        self._t0 = 0.0
        self._listener: Any = None

    def __enter__(self) -> CompileClock:
        from numba.core import event

        clock = self

        class _Listener(event.Listener):
            def on_start(self, ev: Any) -> None:
                if clock._depth == 0:
                    clock._t0 = time.perf_counter()
                    clock.compiles += 1
                clock._depth += 1

            def on_end(self, ev: Any) -> None:
                clock._depth -= 1
                if clock._depth == 0:
                    clock.seconds += time.perf_counter() - clock._t0

        self._listener = _Listener()
        event.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc: object) -> None:
        from numba.core import event

        event.unregister("numba:compile", self._listener)


def main(argv: list[str] | None = None) -> int:
    """Compile the groups named in ``argv`` (all by default); print each one's seconds."""
    names = argv if argv else list(KERNELS)
    for group in names:
        t0 = time.perf_counter()
        warm(group)
        print(f"{group}: {time.perf_counter() - t0:.2f} s")
    return 0


if __name__ == "__main__":  # pragma: no cover - the child of prepare_kernels
    raise SystemExit(main(sys.argv[1:]))
