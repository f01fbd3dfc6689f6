"""Atomic file writes: a reader sees the old file or the new one, never a torn one.

Every file morphq writes (the run directory's files, checkpoints, studies, figures, exports) goes
through :func:`atomic_write`: to a temporary file in the target's directory, then moved over
the target with :func:`os.replace`.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO

__all__ = ["atomic_write", "write_text"]


@contextlib.contextmanager
def atomic_write(path: str | Path, *, fsync: bool = False) -> Iterator[IO[bytes]]:
    """Open a temporary file next to ``path`` for binary writing; move it over ``path`` on success.

    Parameters
    ----------
    path : str or Path
        The target file. Its directory must exist.
    fsync : bool
        Flush the file to the disk before the move (survives a power loss, not only a killed
        process; slower).

    Notes
    -----
    The temporary file is created in the target's directory, so :func:`os.replace` is an atomic
    rename on POSIX and Windows. If the block raises (including KeyboardInterrupt), the temporary
    file is removed and the target is left as it was.
    """
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            yield handle
            handle.flush()
            if fsync:
                os.fsync(handle.fileno())
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text(path: str | Path, text: str, fsync: bool = False) -> None:
    """Write ``text`` as UTF-8 to ``path`` atomically (:func:`atomic_write`)."""
    with atomic_write(path, fsync=fsync) as handle:
        handle.write(text.encode("utf-8"))
