"""Output paths checked before the work starts, and run directories owned by one process.

:func:`morphq._output.check_out_path` refuses, with one line, an output path that cannot
become a directory (under a file, a name over the file system's limit, a dangling link, no
permission), so that a run fails before its work rather than after it. :func:`claim` makes
the directory and takes an exclusive lock on it (``fcntl.flock`` on ``<dir>/.morphq.lock``,
released by the kernel when the process ends, however it ends), so that a second run into the
same directory exits at once instead of racing the first and losing one of the results.

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp()) / "run"
>>> lock = claim(d)
>>> try:
...     claim(d)
... except DirectoryBusyError as exc:
...     print("busy")
busy
>>> lock.release()
"""

from __future__ import annotations

import contextlib
import errno
import os
from pathlib import Path
from types import TracebackType

from morphq._output import check_out_path

__all__ = [
    "LOCK_NAME",
    "DirectoryBusyError",
    "RunLock",
    "claim",
]

#: The lock file inside a claimed directory (removed on release).
LOCK_NAME = ".morphq.lock"

try:  # POSIX
    import fcntl
except ImportError:  # pragma: no cover - Windows: an atomic O_EXCL claim instead
    fcntl = None  # type: ignore[assignment]


class DirectoryBusyError(ValueError):
    """The directory is claimed by another running morphq process."""


def _make_dir(p: Path, what: str) -> bool:
    """Create ``p`` (and its parents); True if this call created it."""
    if p.is_dir():
        return False
    try:
        p.mkdir(parents=True)
    except FileExistsError:
        if not p.is_dir():
            raise ValueError(f"{what}: {str(p)!r} exists and is not a directory") from None
        return False
    except OSError as exc:
        raise ValueError(f"{what}: cannot create {str(p)!r}: {exc.strerror}") from None
    return True


class RunLock:
    """An exclusive claim on a directory, held until :meth:`release` or the process's end.

    Use :func:`claim` to take one. The lock is an ``flock`` on ``<dir>/.morphq.lock`` (the
    file holds the owner's process id, for the message a second process prints); the kernel
    drops it when the process dies, so a killed run never leaves a stale lock.
    """

    def __init__(self, directory: Path, fd: int, created: bool) -> None:
        self.directory = directory
        self.created = created  # whether claiming created the directory
        self._fd: int | None = fd

    @property
    def held(self) -> bool:
        """Whether this process still holds the lock."""
        return self._fd is not None

    def release(self) -> None:
        """Remove the lock file and drop the lock (idempotent)."""
        if self._fd is None:
            return
        with contextlib.suppress(OSError):
            os.unlink(self.directory / LOCK_NAME)
        with contextlib.suppress(OSError):
            os.close(self._fd)
        self._fd = None

    def __enter__(self) -> RunLock:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.release()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:  # noqa: SIM105 (at interpreter exit the contextlib module may be gone already)
            self.release()
        except Exception:
            pass


def _owner(path: Path) -> str:
    with contextlib.suppress(OSError, ValueError):
        pid = int(path.read_text(encoding="ascii").strip() or "x")
        return f" (pid {pid})"
    return ""


def claim(directory: str | Path, what: str = "--out") -> RunLock:
    """Create ``directory`` if needed and lock it for this process, or fail at once.

    Parameters
    ----------
    directory : str or Path
        The run (or study) directory.
    what : str
        How messages name the directory.

    Returns
    -------
    RunLock
        Held until released or until the process ends.

    Raises
    ------
    DirectoryBusyError
        If another process holds the directory (a ValueError, naming its process id).
    ValueError
        If the path cannot be a directory (see :func:`morphq._output.check_out_path`).
    """
    p = check_out_path(directory, what)
    created = _make_dir(p, what)
    lock_path = p / LOCK_NAME
    flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOFOLLOW", 0)
    for _ in range(100):  # retried only if the owner removed the file between open and lock
        if fcntl is None:  # pragma: no cover - Windows
            try:
                fd = os.open(lock_path, flags | os.O_EXCL, 0o644)
            except FileExistsError:
                raise DirectoryBusyError(
                    f"{what}: {str(p)!r} is in use by another morphq run{_owner(lock_path)}; "
                    f"wait for it to finish (or remove {LOCK_NAME} if none is running)"
                ) from None
            break
        try:
            fd = os.open(lock_path, flags, 0o644)
        except OSError as exc:
            raise ValueError(f"{what}: cannot lock {str(p)!r}: {exc.strerror}") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise DirectoryBusyError(
                    f"{what}: {str(p)!r} is in use by another morphq run{_owner(lock_path)}; "
                    "wait for it to finish, or choose another directory"
                ) from None
            raise ValueError(f"{what}: cannot lock {str(p)!r}: {exc.strerror}") from None
        try:
            same = os.fstat(fd).st_ino == os.stat(lock_path, follow_symlinks=False).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # the previous owner unlinked the file we locked: lock the new one
    else:  # pragma: no cover - pathological contention
        raise DirectoryBusyError(f"{what}: {str(p)!r} is contended by other processes")
    lock = RunLock(p, fd, created)
    try:
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode("ascii"))
    except OSError as exc:  # a full disk: no lock file, no directory left behind
        lock.release()
        if created:
            with contextlib.suppress(OSError):
                p.rmdir()
        raise ValueError(f"{what}: cannot lock {str(p)!r}: {exc.strerror}") from None
    return lock
