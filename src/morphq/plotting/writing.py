"""Writing a run's or a study's figures to files: in parallel, with a line per figure.

:func:`write_figures` draws each figure of a list of (file stem, drawing function) and writes
it atomically to ``out/<stem>.<fmt>``. With ``jobs > 1`` the figures are shared out over that
many forked worker processes (Matplotlib draws one figure at a time per process), each worker
inheriting the run already read, the most expensive figures first (``cost``) so that the
workers finish together; the files are the same either way. ``progress`` gets one line per
figure as it is written. :func:`render_figures` draws the same way into memory, PNG bytes for
a page that embeds them (``morphq report``).

:func:`save_figure` writes one figure. A PNG is drawn once: ``Figure.savefig`` draws a figure
with a layout engine twice (a dry run to lay it out, then the drawing), which is a third to
half of a figure's time here; the canvas is drawn once instead (laid out as it is drawn) and
its pixels encoded by :func:`png_bytes` (RGB when opaque, rows unfiltered, zlib level 3), the
same pixels as ``savefig`` writes. :func:`write_figure` writes one to a file atomically: the
writer of every figure file morphq writes (``morphq plot``, ``aero --plot``, ``nodes --plot``).
"""

from __future__ import annotations

import functools
import multiprocessing
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import IO, Any

from matplotlib.figure import Figure

__all__ = [
    "default_jobs",
    "png_bytes",
    "render_figures",
    "save_figure",
    "write_figure",
    "write_figures",
]

#: zlib level of the PNGs written: level 3 encodes in about half the time of the default 6.
PNG_COMPRESSION = 3

Maker = tuple[str, Callable[[], Figure]]

#: the figures of the pool's workers: set before they are forked, read in them
_MAKERS: list[Maker] = []


def default_jobs() -> int:
    """Worker processes ``morphq plot`` uses by default: the cores, at most 4, or one where
    the cores are busy (:func:`morphq.experiment.compiling.idle_core`).

    On a quiet 2-core machine two workers draw a paper run's ten figures in 3.6-3.9 s against
    5.9-6.2 s for one; on cores busy with other work they were slower than one (docs/cli.md).
    """
    from morphq.experiment.compiling import idle_core

    return max(1, min(4, os.cpu_count() or 1)) if idle_core() else 1


def save_figure(
    fig: Figure, target: str | Path | IO[bytes], fmt: str = "png", dpi: int = 150
) -> None:
    """Write ``fig`` to ``target`` (a path or a binary file) as ``fmt`` at ``dpi``.

    A PNG is laid out and drawn once (see the module docstring); pdf and svg go through
    ``savefig``. The figure is left drawn at ``dpi``.
    """
    if fmt != "png":
        fig.savefig(target, format=fmt, dpi=dpi)
        return
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig.set_dpi(dpi)
    canvas = FigureCanvasAgg(fig)
    canvas.draw()  # executes the layout engine, then draws: once
    data = png_bytes(canvas.buffer_rgba(), dpi)
    if isinstance(target, (str, Path)):
        Path(target).write_bytes(data)
    else:
        target.write(data)


def write_figure(
    fig: Figure,
    path: str | Path,
    fmt: str | None = None,
    dpi: int = 150,
    *,
    what: str | None = None,
) -> Path:
    """Write ``fig`` to the file ``path`` as ``fmt`` at ``dpi`` (:func:`save_figure`), atomically.

    ``fmt`` defaults to the path's suffix (lower case, without the dot). A failed write (a full
    device) leaves the file as it was (:func:`morphq._output.atomic_write`); its one line starts
    with the option ``what`` the path came from, if given, and names the path. Returns the path.
    """
    from morphq._output import atomic_write

    path = Path(path)
    if fmt is None:
        fmt = path.suffix[1:].lower()
    with atomic_write(path, what=what) as handle:
        save_figure(fig, handle, fmt, dpi)
    return path


def png_bytes(rgba: Any, dpi: float) -> bytes:
    """A PNG file of the pixels ``rgba`` (rows, columns, 4 bytes), ``dpi`` in its pHYs chunk.

    RGB when every pixel is opaque (the same pixels in three bytes, not four), else RGBA; the
    rows unfiltered (filter type 0) and zlib level :data:`PNG_COMPRESSION`: Pillow's encoder
    tries every filter on every row, which took two thirds of a figure's encoding time and made
    the files about 8 % larger. Software is named as Matplotlib's ``savefig`` names it.
    """
    import struct
    import zlib

    import matplotlib
    import numpy as np

    pixels = np.asarray(rgba, dtype=np.uint8)
    height, width = pixels.shape[:2]
    opaque = bool((pixels[..., 3] == 255).all())
    if opaque:
        pixels = pixels[..., :3]
    rows = np.zeros((height, 1 + width * pixels.shape[2]), dtype=np.uint8)  # column 0: filter 0
    rows[:, 1:] = pixels.reshape(height, -1)

    def chunk(kind: bytes, body: bytes) -> bytes:
        crc = zlib.crc32(body, zlib.crc32(kind))
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", crc)

    per_metre = round(dpi / 0.0254)
    software = f"Matplotlib version{matplotlib.__version__}, https://matplotlib.org/"
    return b"".join(
        [
            b"\x89PNG\r\n\x1a\n",
            chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2 if opaque else 6, 0, 0, 0)),
            chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)),
            chunk(b"tEXt", b"Software\0" + software.encode("latin-1")),
            chunk(b"IDAT", zlib.compress(rows.data, PNG_COMPRESSION)),
            chunk(b"IEND", b""),
        ]
    )


def _draw_one(index: int, out: str, fmt: str, dpi: int) -> tuple[int, str, float]:
    t0 = time.perf_counter()
    stem, make = _MAKERS[index]
    path = write_figure(make(), Path(out) / f"{stem}.{fmt}", fmt, dpi)
    return index, str(path), time.perf_counter() - t0


def _render_one(index: int, dpi: int) -> tuple[int, tuple[bytes, tuple[float, float]], float]:
    import io

    t0 = time.perf_counter()
    fig = _MAKERS[index][1]()
    buf = io.BytesIO()
    save_figure(fig, buf, "png", dpi)
    width, height = (float(x) for x in fig.get_size_inches())
    return index, (buf.getvalue(), (width, height)), time.perf_counter() - t0


def write_figures(
    makers: Sequence[Maker],
    out: Path,
    *,
    fmt: str = "png",
    dpi: int = 150,
    jobs: int = 1,
    progress: Callable[[str], None] | None = None,
    cost: Callable[[str], float] | None = None,
) -> list[Path]:
    """Draw and write every figure of ``makers`` into ``out``; return the paths in order.

    ``progress(line)`` is called with a first line, ``drawing n figures into OUT with P
    processes``, then once per figure written, ``[k/n] STEM (s)`` (k counts the figures
    written so far, s is the seconds that figure took to draw and write), and with the total
    time at the end. ``cost(stem)``, the expected seconds of a figure, orders the work: the
    dearest first (longest-processing-time-first), so that no worker is left drawing a big
    figure alone at the end.
    """
    out.mkdir(parents=True, exist_ok=True)  # a bad --out fails here, before any line
    n = len(makers)
    workers = max(1, min(jobs, n))
    if progress is not None:
        progress(
            f"drawing {n} figures into {out} with "
            + (f"{workers} processes" if workers > 1 else "1 process")
        )
    t0 = time.perf_counter()
    done = 0

    def report(index: int, seconds: float) -> None:
        nonlocal done
        done += 1
        if progress is not None:
            progress(f"[{done}/{n}] {makers[index][0]} ({seconds:.1f} s)")

    task = functools.partial(_draw_one, out=str(out), fmt=fmt, dpi=dpi)
    paths = [Path(p) for p in _share_out(makers, task, workers, cost, report)]
    if progress is not None:
        progress(f"{n} figures in {time.perf_counter() - t0:.1f} s")
    return paths


def render_figures(
    makers: Sequence[Maker],
    *,
    dpi: int = 150,
    jobs: int = 1,
    on_figure: Callable[[str], None] | None = None,
    cost: Callable[[str], float] | None = None,
) -> list[tuple[bytes, tuple[float, float]]]:
    """Draw every figure of ``makers`` as PNG bytes at ``dpi``, in memory (for a page that
    embeds them): (the PNG file's bytes, the figure's width and height in inches), in the
    order of ``makers``.

    The same pixels as :func:`write_figures` writes, and drawn the same way: over ``jobs``
    forked workers, the dearest first by ``cost``. ``on_figure(stem)`` is called as each
    figure is done.
    """

    def report(index: int, seconds: float) -> None:
        if on_figure is not None:
            on_figure(makers[index][0])

    task = functools.partial(_render_one, dpi=dpi)
    return _share_out(makers, task, max(1, min(jobs, len(makers))), cost, report)


def _share_out(
    makers: Sequence[Maker],
    task: Callable[[int], tuple[int, Any, float]],
    workers: int,
    cost: Callable[[str], float] | None,
    report: Callable[[int, float], None],
) -> list[Any]:
    """``task(i)`` of every figure ``i`` of ``makers``, in this process or over ``workers``
    forked ones (they find the makers in :data:`_MAKERS`); each result in the order of
    ``makers``, and ``report(i, seconds)`` as each is done."""
    results: list[Any] = [None] * len(makers)

    def done(index: int, result: Any, seconds: float) -> None:
        results[index] = result
        report(index, seconds)

    _MAKERS[:] = list(makers)
    try:
        if workers <= 1 or "fork" not in multiprocessing.get_all_start_methods():
            for i in range(len(makers)):
                done(*task(i))
        else:
            _prepare_fork()
            context = multiprocessing.get_context("fork")
            with ProcessPoolExecutor(workers, mp_context=context, initializer=_worker) as pool:
                futures = [pool.submit(task, i) for i in _work_order(makers, cost)]
                for future in as_completed(futures):
                    done(*future.result())
    finally:
        _MAKERS.clear()
        import gc

        gc.unfreeze()
    return results


def _work_order(makers: Sequence[Maker], cost: Callable[[str], float] | None) -> list[int]:
    """Indices of ``makers`` in the order the workers get them: the dearest first (ties and
    no ``cost``: as given)."""
    order = list(range(len(makers)))
    if cost is not None:
        order.sort(key=lambda i: -cost(makers[i][0]))  # a stable sort
    return order


#: a worker's garbage-collector thresholds (``gc.set_threshold``): a figure allocates some
#: 40 000 objects, kept until it is written, for which the default (700, 10, 10) runs about 60
#: collections, a full one every other figure, that find little; about 3 % of the figures' time
WORKER_GC = (20_000, 20, 100)


def _worker() -> None:
    import gc

    gc.set_threshold(*WORKER_GC)


def _prepare_fork() -> None:
    """What every worker needs, done once before forking rather than once per worker: the
    canvas, the fonts and the mathtext parser loaded (a tiny figure drawn and encoded: about
    0.15 s per process), and the parent's objects moved out of the garbage collector's reach
    (``gc.freeze``), so that a worker's collections neither scan them nor copy their pages."""
    import gc
    import io

    fig = Figure(figsize=(1.0, 1.0), layout="constrained")
    ax = fig.add_subplot()
    ax.set_yscale("log")
    ax.plot([1.0, 2.0], [1.0, 10.0], label="$c_l$ δπ ±")
    ax.legend(fontsize="small")
    ax.set_title("x", fontsize="medium")
    save_figure(fig, io.BytesIO(), "png", 20)
    gc.freeze()
