"""Writing a run's or a study's figures to files: in parallel, with a line per figure.

:func:`write_figures` draws each figure of a list of (file stem, drawing function) and writes
it atomically to ``out/<stem>.<fmt>``. With ``jobs > 1`` the figures are shared out over that
many forked worker processes (Matplotlib draws one figure at a time per process, and a run's
ten figures take 1 to 2 s each to draw and encode), each worker inheriting the run already read;
the files are the same either way. ``progress`` gets one line per figure as it is written.
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

from matplotlib.figure import Figure

__all__ = ["default_jobs", "write_figures"]

Maker = tuple[str, Callable[[], Figure]]

#: the figures of the pool's workers: set before they are forked, read in them
_MAKERS: list[Maker] = []


def default_jobs() -> int:
    """Worker processes ``morphq plot`` uses by default: the cores, at most 4."""
    return max(1, min(4, os.cpu_count() or 1))


def _draw_one(index: int, out: str, fmt: str, dpi: int) -> tuple[int, str, float]:
    from morphq.experiment.store.output import atomic_write

    t0 = time.perf_counter()
    stem, make = _MAKERS[index]
    fig = make()
    path = Path(out) / f"{stem}.{fmt}"
    with atomic_write(path) as handle:
        fig.savefig(handle, format=fmt, dpi=dpi)
    return index, str(path), time.perf_counter() - t0


def write_figures(
    makers: Sequence[Maker],
    out: Path,
    *,
    fmt: str = "png",
    dpi: int = 150,
    jobs: int = 1,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """Draw and write every figure of ``makers`` into ``out``; return the paths in order.

    ``progress(line)`` is called with a first line, ``drawing n figures into OUT``, then once
    per figure written, ``[k/n] STEM (s)``, and with the total time at the end.
    """
    out.mkdir(parents=True, exist_ok=True)  # a bad --out fails here, before any line
    n = len(makers)
    if progress is not None:
        progress(f"drawing {n} figures into {out} ({max(1, min(jobs, n))} process(es))")
    paths: list[Path | None] = [None] * n
    _MAKERS[:] = list(makers)
    t0 = time.perf_counter()
    done = 0

    def report(index: int, path: str, seconds: float) -> None:
        nonlocal done
        done += 1
        paths[index] = Path(path)
        if progress is not None:
            progress(f"[{done}/{n}] {makers[index][0]} ({seconds:.1f} s)")

    try:
        if jobs <= 1 or n <= 1 or "fork" not in multiprocessing.get_all_start_methods():
            for i in range(n):
                report(*_draw_one(i, str(out), fmt, dpi))
        else:
            context = multiprocessing.get_context("fork")
            with ProcessPoolExecutor(min(jobs, n), mp_context=context) as pool:
                futures = [pool.submit(_draw_one, i, str(out), fmt, dpi) for i in range(n)]
                for future in as_completed(futures):
                    report(*future.result())
    finally:
        _MAKERS.clear()
    if progress is not None:
        progress(f"{n} figures in {time.perf_counter() - t0:.1f} s")
    return [p for p in paths if p is not None]
