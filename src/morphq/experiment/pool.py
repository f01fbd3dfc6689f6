"""The one worker pool: process pools whose workers never outlive the command that started them.

``morphq study``, ``morphq tune`` and ``morphq learn --goals`` run their units (seeds, trials,
goals) in a :class:`concurrent.futures.ProcessPoolExecutor` from :func:`process_pool`, or through
:func:`run_tasks`, which also takes a Dask cluster's executor and runs in this process for one
job, and hands every result back in this process as soon as its unit finishes (so that the
caller writes each finished unit at once and an interruption keeps it).
Left to itself, such a pool's workers keep computing (and writing run directories) when the
parent is killed, and a Ctrl-C waits for every running task. :func:`process_pool` gives a pool
whose workers

- ignore SIGINT (Ctrl-C reaches the whole process group; the parent alone handles it),
- are killed by the kernel when the parent dies, however it dies (``prctl(PR_SET_PDEATHSIG,
  SIGKILL)`` on Linux), and otherwise exit within a second of noticing that their parent is
  gone (a watchdog thread comparing ``os.getppid()``),
- are terminated when the ``with`` block is left by an exception (Ctrl-C, SIGTERM through
  :func:`sigterm_raises`, a failed run), instead of being waited for.

Examples
--------
>>> with process_pool(2) as pool:
...     list(pool.map(abs, [-1, -2]))
[1, 2]
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing
import os
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from types import FrameType
from typing import Any, TypeVar

R = TypeVar("R")

__all__ = ["Terminated", "process_pool", "run_tasks", "sigterm_raises", "terminate_pool"]

_PR_SET_PDEATHSIG = 1


class Terminated(KeyboardInterrupt):
    """Raised in the main thread by SIGTERM under :func:`sigterm_raises` (ends like Ctrl-C)."""


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(0.5)
        if os.getppid() != parent:
            os._exit(1)


def _worker_init(parent: int) -> None:
    """Initializer of every worker: ignore SIGINT, die with the parent."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            import ctypes

            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the line above
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()


def terminate_pool(pool: cf.ProcessPoolExecutor) -> None:
    """Cancel the pending tasks of ``pool`` and kill its worker processes now.

    The pool's manager thread, finding its workers killed, may try to fail futures that the
    shutdown has just cancelled; CPython 3.11 then raises ``InvalidStateError`` in that thread
    and prints its traceback. That error is expected here and is kept off stderr while the
    thread winds down.
    """
    processes = list((getattr(pool, "_processes", None) or {}).values())
    manager = getattr(pool, "_executor_manager_thread", None)
    previous = threading.excepthook

    def quiet(args: threading.ExceptHookArgs) -> None:
        if args.thread is manager and isinstance(args.exc_value, cf.InvalidStateError):
            return
        previous(args)

    threading.excepthook = quiet
    try:
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in processes:
            with contextlib.suppress(Exception):
                proc.kill()
        for proc in processes:
            with contextlib.suppress(Exception):
                proc.join(5)
        if isinstance(manager, threading.Thread):
            manager.join(5)
    finally:
        threading.excepthook = previous


@contextlib.contextmanager
def process_pool(jobs: int) -> Iterator[cf.ProcessPoolExecutor]:
    """A spawn-context process pool of ``jobs`` workers that die with this process.

    Leaving the block normally waits for the pool; leaving it by an exception (including
    KeyboardInterrupt) kills the workers at once.
    """
    _quiet_resource_tracker()
    ctx = multiprocessing.get_context("spawn")  # no fork of a process holding threads
    pool = cf.ProcessPoolExecutor(
        max_workers=jobs, mp_context=ctx, initializer=_worker_init, initargs=(os.getpid(),)
    )
    try:
        yield pool
    except BaseException:
        terminate_pool(pool)
        raise
    pool.shutdown(wait=True)


#: The resource tracker's warning when its parent was killed before releasing the pool's
#: semaphores (it removes them itself, so nothing is leaked; the warning is only noise).
_TRACKER_FILTER = "ignore:resource_tracker:UserWarning"


def _quiet_resource_tracker() -> None:
    """Start multiprocessing's resource tracker without its "leaked semaphore" warning.

    A parent killed by SIGKILL cannot release the pool's semaphores; the tracker, a process of
    its own, removes them when the parent's pipe closes, and warns "There appear to be N leaked
    semaphore objects to clean up at shutdown". The tracker takes its warning filters from the
    parent's ``-W`` options (:data:`sys.warnoptions`), so this adds one before it starts.
    """
    if _TRACKER_FILTER not in sys.warnoptions:
        sys.warnoptions.append(_TRACKER_FILTER)
        warnings.filterwarnings("ignore", message="resource_tracker", category=UserWarning)


def run_tasks(
    fn: Callable[..., R],
    tasks: Iterable[Sequence[Any]],
    on_result: Callable[[R], None],
    *,
    jobs: int = 1,
    executor: cf.Executor | None = None,
) -> None:
    """Run ``fn(*task)`` for every task; call ``on_result`` in this process as each finishes.

    Parameters
    ----------
    fn : callable
        Top-level and picklable (it runs in a worker process or on a Dask worker).
    tasks : iterable of argument tuples
        One unit of work each (a seed, a goal).
    on_result : callable
        Called with each result, in the order the units finish, in this process (it writes the
        unit's files, so that an interruption keeps every unit finished before it).
    jobs : int
        Worker processes (:func:`process_pool`); 1 runs the tasks here, in order.
    executor : concurrent.futures.Executor, optional
        Where to run them instead (a Dask cluster's ``client.get_executor()``).

    Notes
    -----
    SIGTERM raises :class:`Terminated` meanwhile (:func:`sigterm_raises`); on it, on Ctrl-C or
    on an error, a local pool's workers are killed at once and an executor's pending tasks are
    cancelled, and the exception propagates.
    """
    tasks = list(tasks)
    with sigterm_raises():
        if executor is None and jobs <= 1:
            for task in tasks:
                on_result(fn(*task))
            return
        with contextlib.ExitStack() as stack:
            pool = executor if executor is not None else stack.enter_context(process_pool(jobs))
            futures = [pool.submit(fn, *task) for task in tasks]
            try:
                for fut in cf.as_completed(futures):
                    on_result(fut.result())
            except BaseException:
                for fut in futures:
                    fut.cancel()
                raise


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise Terminated()


@contextlib.contextmanager
def sigterm_raises() -> Iterator[None]:
    """Within the block, SIGTERM raises :class:`Terminated` in the main thread.

    Outside the main thread (where handlers cannot be set) it does nothing.
    """
    try:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
