"""The fuzz harness: run a morphq command on (damaged) inputs and check the CLI's promise.

The promise (issue 7): every command, on any input a user can produce, either exits 0 with a
result, or exits 2 with exactly one line on stderr and nothing written or overwritten; never a
traceback, a signal or a hang. :func:`run_cli` runs ``morphq.cli.main`` in this process (fast)
under an alarm; :func:`check_promise` checks one outcome against a snapshot of the files.

The corruptions (:func:`corrupt`) are the ones of the issue: truncation, bit flips, garbage,
a pickle, wrong JSON types, missing keys, arrays of the wrong shape or dtype.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import pickle
import signal
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: Seconds a single command may take in the fuzz suite before it counts as a hang.
HANG_S = float(os.environ.get("MORPHQ_FUZZ_HANG_S", "120"))


class Hang(BaseException):
    """Raised by the alarm when a command runs longer than HANG_S (never mapped to exit 2)."""


@dataclass
class Outcome:
    """What one command did."""

    argv: list[str]
    rc: int | None  # None: it raised (a traceback) or hung
    out: str
    err: str
    seconds: float
    raised: str = ""  # the exception type when it escaped main()

    @property
    def kind(self) -> str:
        """ok, error (exit 2, one line), or the violation."""
        if self.raised:
            return f"violation: {self.raised}"
        if self.rc == 0:
            return "ok"
        if self.rc == 2 and one_line(self.err):
            return "error"
        if self.rc == 1 and "Traceback" not in self.err and self.argv[:1] == ["tune"]:
            return "ok"  # tune: no feasible trial (a result, documented)
        return f"violation: exit {self.rc}, {self.err.count(chr(10))} stderr lines"


def one_line(err: str) -> bool:
    """Exactly one line on stderr, naming the command, no traceback."""
    return (
        err.endswith("\n")
        and err.count("\n") == 1
        and err.startswith("morphq")
        and "Traceback" not in err
    )


@contextlib.contextmanager
def _alarm(seconds: float) -> Iterator[None]:
    def on_alarm(signum: int, frame: Any) -> None:
        raise Hang(f"no answer within {seconds:g} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def run_cli(argv: Sequence[str], cwd: Path, hang_s: float = HANG_S) -> Outcome:
    """Run ``morphq ARGV`` in this process, in ``cwd``; capture its exit status and streams."""
    from morphq.cli import main

    out, err = io.StringIO(), io.StringIO()
    rc: int | None = None
    raised = ""
    old = Path.cwd()
    t0 = time.perf_counter()
    os.chdir(cwd)
    try:
        with _alarm(hang_s), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc = int(main(list(argv)))
            except SystemExit as exc:  # argparse's --help, or a usage error
                rc = int(exc.code) if isinstance(exc.code, int) else 2
    except Hang:
        raised = "hang"
    except BaseException as exc:  # a traceback: what the promise forbids
        raised = f"{type(exc).__name__}: {exc}"[:200]
    finally:
        os.chdir(old)
    return Outcome(list(argv), rc, out.getvalue(), err.getvalue(), time.perf_counter() - t0, raised)


def snapshot(root: Path) -> dict[str, str]:
    """Every file under ``root``: relative path -> sha256 (directories as 'dir')."""
    out: dict[str, str] = {}
    for p in sorted(root.rglob("*")):
        rel = str(p.relative_to(root))
        if p.is_symlink():
            out[rel] = "link:" + os.readlink(p)
        elif p.is_dir():
            out[rel] = "dir"
        elif p.is_file():
            out[rel] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def check_promise(outcome: Outcome, before: dict[str, str], after: dict[str, str]) -> str:
    """'' if ``outcome`` keeps the promise, else what broke it."""
    kind = outcome.kind
    if kind.startswith("violation"):
        return f"{kind}; stderr: {outcome.err[-300:]!r}"
    if kind == "error":
        if before != after:
            changed = sorted(set(before.items()) ^ set(after.items()))[:4]
            return f"exit 2 but files changed: {changed}"
        return ""
    leftovers = [k for k in after if k.endswith(".tmp") or k.endswith(".morphq.lock")]
    if leftovers:
        return f"exit 0 but left {leftovers}"
    return ""


# --------------------------------------------------------------------------------------------
# corruptions of a file's bytes


class _Trap:
    """Unpickling this creates ``path`` (a hostile checkpoint's payload)."""

    def __init__(self, path: str) -> None:
        self.path = path

    def __reduce__(self) -> tuple[Any, ...]:
        return (open, (self.path, "w"))


def truncate(data: bytes, keep: float) -> bytes:
    """The first ``keep`` fraction of ``data``."""
    return data[: int(len(data) * keep)]


def flip(data: bytes, positions: Sequence[int]) -> bytes:
    """``data`` with one bit flipped at each position (modulo the length)."""
    if not data:
        return data
    b = bytearray(data)
    for k, pos in enumerate(positions):
        b[pos % len(b)] ^= 1 << (k % 8)
    return bytes(b)


def trap_pickle(marker: Path) -> bytes:
    """A pickle whose loading creates ``marker``."""
    return pickle.dumps({"magic": "morphq-checkpoint", "x": _Trap(str(marker))})


def json_edit(data: bytes, edit: Callable[[Any], Any]) -> bytes:
    """``edit`` applied to the decoded JSON, re-encoded."""
    return json.dumps(edit(json.loads(data))).encode()


def npz_edit(data: bytes, edit: Callable[[dict[str, np.ndarray]], None]) -> bytes:
    """``edit`` applied to the arrays of an npz archive, re-saved."""
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    edit(arrays)
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()
