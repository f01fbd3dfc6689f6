"""The one output writer: every file a command writes is checked before the work, then written
atomically.

Every command that writes a file (``fly --csv/--animate/--frame``, ``export --out/--shapes``,
``control --write-dat``, ``report --out``, ``nodes --out/--plot``, ``plot``, ``aero
--csv/--plot/--plot-polar``, ``tune --storage``, the run directories of ``learn``, ``study``
and ``tune``, ``python -m morphq.aero.validate --csv/--reference``) goes through this module,
so that a command added later inherits its guarantees (``tests/cli/test_cli_outputs.py`` tries
each against an empty name, a FIFO, a path under a file, ``/proc``...). It sits below every
layer (it needs only :mod:`morphq._validate`), so that ``aero`` writes through it too:

- :func:`check_output` runs **before any work**: it refuses, with one line naming what the path
  really is, an existing path that is not a regular file (a device such as ``/dev/full`` or
  ``/dev/null``, a FIFO, a directory, a symbolic link, even one to a regular file), a parent
  that is missing, not a directory or not writable, an over-long name, one of the files a morphq
  run directory is made of (``fly RUN --csv RUN/history.csv``), and a suffix whose format
  the command cannot write (``fly --frame f.jpg``: the frame is PNG), naming the formats allowed.
  A directory "writable" means one in which a file could just be created (``root`` passes
  :func:`os.access` on ``/proc`` too). :func:`check_out_path` is the same check for an output
  directory (the run directories, ``export --shapes``), which may not exist yet.
- :func:`atomic_write` writes to a temporary file in the target's directory and moves it over
  the target with :func:`os.replace` (a reader sees the old file or the new one, never a torn
  one); it checks the target again just before the move, so that nothing but a regular file is
  ever replaced (renaming over ``/dev/null`` as root would replace the system's device).
  :func:`atomic_path` is the same for a library that wants a file name rather than a handle;
  :func:`write_files` writes a set of files into a directory, all of them or none.
- :func:`csv_text` makes CSV text whose text cells cannot run as spreadsheet formulas
  (:func:`safe_cell`: a cell starting with ``=``, ``+``, ``-``, ``@``, a tab or a carriage
  return that is not a number gets a leading ``'``, as OWASP recommends).

Examples
--------
>>> import tempfile, pathlib
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> check_output(d, "--out", formats={"csv": "CSV"})
Traceback (most recent call last):
...
ValueError: --out: ... is a directory; give a file name
>>> write_text(d / "a.csv", csv_text([["segment", "cl"], ["=1+1", 0.5]]))
>>> (d / "a.csv").read_text()
"segment,cl\\n'=1+1,0.5\\n"
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import re
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from morphq._validate import describe_path

__all__ = [
    "DIRECTORY_RECORDS",
    "NAME_MAX",
    "PATH_MAX",
    "RUN_FILE",
    "Additions",
    "atomic_path",
    "atomic_write",
    "check_not_input",
    "check_out_path",
    "check_output",
    "check_path_text",
    "csv_text",
    "directory_records",
    "not_found",
    "safe_cell",
    "write_files",
    "write_text",
]

#: Longest file name (bytes) on the common file systems (ext4, xfs, btrfs, APFS, NTFS).
NAME_MAX = 255
#: Longest path accepted (bytes); Linux's PATH_MAX is 4096.
PATH_MAX = 4000


def check_path_text(path: str | Path, what: str = "--out") -> Path:
    """``path`` as a Path, refused with one line if it is empty, holds NUL, is over 4000
    bytes, or has a name over 255 bytes (before anything looks at the disk)."""
    text = os.fspath(path)
    if not text:
        raise ValueError(f"{what}: the path is empty")
    if "\0" in text:
        raise ValueError(f"{what}: the path contains a NUL character")
    if len(os.fsencode(text)) > PATH_MAX:
        raise ValueError(f"{what}: the path is over {PATH_MAX} bytes long")
    p = Path(text)
    for part in p.parts:
        size = len(os.fsencode(part))
        if size > NAME_MAX:
            raise ValueError(
                f"{what}: the name {part[:20]!r}... is {size} bytes long; a file name is at "
                f"most {NAME_MAX} bytes"
            )
    return p


def not_found(path: str | Path, wanted: str = "a directory") -> str:
    """Why ``path`` is not ``wanted``, for a message: ``"not found"`` if it is missing, else
    ``"is a FIFO (named pipe), not a directory"`` and the like (:func:`morphq._validate.describe_path`)."""
    kind = describe_path(path)
    if kind.startswith("missing"):
        return "not found" + kind[len("missing") :]
    return f"is {kind}, not {wanted}"


def _refuse_non_regular(p: Path, what: str) -> None:
    kind = describe_path(p)
    if kind.startswith("missing"):
        return  # (under a file: the check of its directory says so)
    if kind == "a directory":
        raise ValueError(f"{what}: {str(p)!r} is a directory; give a file name")
    if kind not in ("missing", "a regular file"):
        raise ValueError(
            f"{what}: {str(p)!r} is {kind}; morphq writes only regular files (it never replaces "
            "a device, pipe, link or directory): give the path of a new or regular file"
        )


def check_not_input(out: str | Path, source: str | Path, what: str, source_name: str) -> None:
    """Refuse an output ``out`` that is the file the command reads, ``source`` (the same file
    by any path): writing it would replace the input (one line naming both).

    Examples
    --------
    >>> check_not_input("a.csv", "/nonexistent/b.csv", "--csv", "the schedule")
    """
    o, s = Path(out), Path(source)
    if o.is_file() and s.is_file() and o.samefile(s):
        raise ValueError(
            f"{what} {str(o)!r} is {source_name} itself: writing it would replace it "
            f"(choose another {what})"
        )


#: The files a morphq run, goal set or study directory is made of (``morphq.experiment.store``,
#: ``goalset_summary``, ``goalset_targets``, ``studies``; tests/cli/test_cli_outputs.py checks
#: that every such name matches): no output is written over one of them.
RUN_FILE = re.compile(
    r"^(summary\.json|history\.csv|config\.toml|checkpoint\.(npz|pkl)|goal_set\.json|study\.json"
    r"|coefficients\.npz|level_\d+\.npz|\.morphq\.lock)$"
)
#: The record files that make a directory a morphq study, goal set (which also holds a
#: summary.json), run or unfinished run: the one list every command consults before it writes
#: into a directory that may be another's (:func:`directory_records`).
DIRECTORY_RECORDS = (
    "study.json",
    "goal_set.json",
    "summary.json",
    "checkpoint.npz",
    "checkpoint.pkl",
)


def directory_records(directory: str | Path) -> list[str]:
    """The :data:`DIRECTORY_RECORDS` that ``directory`` holds (as regular files), in that order:
    empty for a directory that is not a morphq study, goal set or run.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (d / "summary.json").write_text("{}")
    >>> directory_records(d)
    ['summary.json']
    """
    d = Path(directory)
    return [name for name in DIRECTORY_RECORDS if (d / name).is_file()]


def _refuse_run_file(p: Path, what: str) -> None:
    """Refuse ``p`` if it is one of the files of a morphq run (goal set, study) directory:
    ``fly RUN --csv RUN/history.csv`` replaced the run's history, ``export G --out
    G/summary.json`` the goal set's summary."""
    if RUN_FILE.match(p.name) and directory_records(p.parent):
        raise ValueError(
            f"{what}: {str(p)!r} is one of the files of the morphq run in {str(p.parent)!r}: "
            "writing it would destroy the run (choose another name or directory)"
        )


def check_output(
    path: str | Path,
    what: str = "--out",
    *,
    formats: Mapping[str, str] | None = None,
    parent_made: bool = False,
) -> Path:
    """Check, before any work, that ``path`` can be written as a regular file.

    Parameters
    ----------
    path : str or Path
        The file to write.
    what : str
        How the messages name it (the option it came from).
    formats : mapping of str to str, optional
        The suffixes the command can write (lower case, without the dot) -> their description;
        another suffix (or none) is refused, naming them.
    parent_made : bool
        The caller creates a missing parent directory (having checked that it can, with
        :func:`check_out_path`): a missing parent is accepted.

    Returns
    -------
    Path
        The file, as a Path (nothing is written to it here).

    Raises
    ------
    ValueError
        One line: an empty path or one holding NUL, a name over 255 bytes, an existing path that
        is not a regular file (device, FIFO, socket, directory, symbolic link, link loop), one
        of the files of a morphq run directory (:data:`RUN_FILE`), a parent directory that is
        missing, a file, or in which no file can be created, or a suffix not in ``formats``.
    """
    p = check_path_text(path, what)
    _refuse_non_regular(p, what)
    _refuse_run_file(p, what)
    if formats is not None:
        suffix = p.suffix.lower().lstrip(".")
        if suffix not in formats:
            allowed = ", ".join(f".{k} ({v})" for k, v in formats.items())
            got = f"unknown format {p.suffix!r}" if p.suffix else "no format suffix"
            raise ValueError(f"{what}: {str(p)!r} has {got}; the formats written are {allowed}")
    parent = p.parent
    kind = describe_path(parent)
    if kind == "missing" and parent_made:
        return p
    if kind == "a symbolic link":
        kind = "a directory" if parent.is_dir() else kind
    if kind == "missing":
        raise ValueError(f"{what}: the directory {str(parent)!r} does not exist (create it first)")
    if kind != "a directory":
        raise ValueError(
            f"{what}: cannot write {str(p)!r}: its directory {str(parent)!r} is {kind}"
        )
    refused = _unwritable(parent)
    if refused:
        raise ValueError(f"{what}: cannot write {str(p)!r}: the directory {refused}")
    return p


def _unwritable(directory: Path) -> str | None:
    """Why no new file can be made in the existing ``directory`` (None: one can).

    :func:`os.access` first, then a probe: an empty file created and removed at once, since
    ``root`` passes :func:`os.access` everywhere and ``/proc``, ``/sys`` or a read-only mount
    refuse only the creation itself (after the work, were it not tried now).
    """
    if not os.access(directory, os.W_OK | os.X_OK):
        return "is not writable"
    try:
        fd, probe = tempfile.mkstemp(prefix=".morphq-probe-", dir=directory)
    except OSError as exc:
        return f"takes no new files ({exc.strerror})"
    os.close(fd)
    os.unlink(probe)
    return None


def check_out_path(path: str | Path, what: str = "--out") -> Path:
    """Check that ``path`` is, or can be created as, a directory this process can write into.

    Parameters
    ----------
    path : str or Path
        The output directory.
    what : str
        How the message names the path (the option it came from).

    Returns
    -------
    Path
        The directory, as a Path; it may not exist yet (nothing is created here;
        :func:`morphq.experiment.store.lock.claim` creates a run directory).

    Raises
    ------
    ValueError
        One line naming the problem: an empty path, a name longer than 255 bytes, a dangling
        symbolic link, a file (device, FIFO) where a directory is needed (the path or one of
        its parents), or a directory in which no file can be created.
    """
    p = check_path_text(path, what)
    text = str(p)
    if p.is_symlink() and not p.exists():
        raise ValueError(f"{what}: {text!r} is a dangling symbolic link")
    if p.exists():
        if not p.is_dir():
            raise ValueError(f"{what}: {text!r} exists and is not a directory")
        refused = _unwritable(p)
        if refused:
            raise ValueError(f"{what}: the directory {text!r} {refused}")
        return p
    ancestor = p.parent
    while True:
        if ancestor.is_symlink() and not ancestor.exists():
            raise ValueError(f"{what}: {str(ancestor)!r} is a dangling symbolic link")
        if ancestor.exists():
            break
        if ancestor == ancestor.parent:
            break
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ValueError(
            f"{what}: {str(ancestor)!r} is a file, so {text!r} cannot be created under it"
        )
    refused = _unwritable(ancestor)
    if refused:
        raise ValueError(
            f"{what}: cannot create {text!r}: the directory {str(ancestor)!r} {refused}"
        )
    return p


@contextlib.contextmanager
def _staged(path: str | Path, suffix: str, fsync: bool, what: str | None) -> Iterator[Path]:
    """A temporary file next to ``path``, moved over it if the block succeeds, else removed.

    A failed write is re-raised as one OSError (same errno) whose message names the target,
    prefixed with ``what`` (the option) if given; only once, however many are nested
    (:func:`write_files` stages its files inside one another).
    """
    target = Path(path)
    label = "output" if what is None else what
    _refuse_non_regular(target, label)
    tmp = ""
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix, dir=target.parent)
        os.close(fd)
        yield Path(tmp)
        if fsync:
            with open(tmp, "rb") as handle:
                os.fsync(handle.fileno())
        os.chmod(tmp, 0o644)
        _refuse_non_regular(target, label)  # again: nothing but a regular file is replaced
        os.replace(tmp, target)
    except BaseException as exc:
        if tmp:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        if isinstance(exc, OSError) and exc.errno is not None and not hasattr(exc, _NAMED):
            raise _write_error(exc, target, what) from None
        raise


#: Attribute marking an OSError whose message already names its target (not named twice).
_NAMED = "_morphq_target"


def _write_error(exc: OSError, target: Path, what: str | None, verb: str = "write") -> OSError:
    """``exc`` (a failed write) as one line naming ``target``, and the option ``what`` if given."""
    prefix = "" if what is None else f"{what}: "
    err = OSError(exc.errno, f"{prefix}cannot {verb} {str(target)!r}: {exc.strerror}")
    setattr(err, _NAMED, str(target))
    return err


def atomic_path(
    path: str | Path, *, fsync: bool = False, what: str | None = None
) -> contextlib.AbstractContextManager[Path]:
    """A temporary file name next to ``path`` (same suffix); moved over ``path`` on success.

    For writers that take a file name (Pillow, ffmpeg). The target is refused if it exists and
    is not a regular file (checked again just before the move); ``what`` as in :func:`atomic_write`.
    """
    return _staged(path, f".tmp{Path(path).suffix}", fsync, what)


@contextlib.contextmanager
def atomic_write(
    path: str | Path, *, fsync: bool = False, what: str | None = None
) -> Iterator[IO[bytes]]:
    """Open a temporary file next to ``path`` for binary writing; move it over ``path`` on success.

    Parameters
    ----------
    path : str or Path
        The target file. Its directory must exist; if it exists, it must be a regular file.
    fsync : bool
        Flush the file to the disk before the move (survives a power loss, not only a killed
        process; slower).
    what : str, optional
        The option the path came from: a failed write's message starts with it
        (``"--plot: cannot write 'x.png': No space left on device"``).

    Raises
    ------
    ValueError
        If the target exists and is not a regular file (a device, FIFO, directory or symbolic
        link), before anything is written and again just before the move.
    OSError
        If the write fails (a full disk): the target is left as it was; the message names the
        target (not the temporary file), after ``what``.

    Notes
    -----
    The temporary file is created in the target's directory, so :func:`os.replace` is an atomic
    rename on POSIX and Windows. If the block raises (including KeyboardInterrupt), the temporary
    file is removed and the target is left as it was.
    """
    with _staged(path, ".tmp", fsync, what) as tmp, open(tmp, "wb") as handle:
        yield handle
        handle.flush()


def write_text(path: str | Path, text: str, fsync: bool = False, what: str | None = None) -> None:
    """Write ``text`` as UTF-8 to ``path`` atomically (:func:`atomic_write`)."""
    with atomic_write(path, fsync=fsync, what=what) as handle:
        handle.write(text.encode("utf-8"))


class Additions:
    """What a write into ``directory`` adds, to take back if it fails: the directories (it and
    its missing parents) that do not exist yet, and the files it writes where there were none
    (a file it replaced stays replaced). Made before the write.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp()) / "new"
    >>> added = Additions(d)
    >>> d.mkdir(); _ = (d / "a.txt").write_text("a")
    >>> added.undo([d / "a.txt"]); d.exists()
    False
    """

    def __init__(self, directory: str | Path) -> None:
        d = Path(directory)
        self.made = [p for p in (d, *d.parents) if not p.exists()]  # deepest first
        self.there = {p.name for p in d.iterdir()} if d.is_dir() else set()

    def undo(self, files: Iterable[Path]) -> None:
        """Remove those of ``files`` that were not there, then the directories made."""
        for p in files:
            if p.name not in self.there:
                with contextlib.suppress(OSError):
                    p.unlink()
        for d in self.made:
            with contextlib.suppress(OSError):
                d.rmdir()


def write_files(
    directory: str | Path,
    texts: Mapping[str, str],
    what: str = "--out",
    *,
    before_move: Callable[[], object] | None = None,
) -> list[Path]:
    """Write a set of text files (name -> UTF-8 text) into ``directory``: all of them or none.

    The directory is checked first (:func:`check_out_path`) and made if missing; every file is
    staged next to its target (:func:`atomic_path`), then all are moved into place. If a write
    fails (a full disk), no file is replaced, no temporary file is left, the files this call
    had already moved in where there was none are removed, the directories it made are removed,
    and the one OSError names ``what`` and the file.

    Parameters
    ----------
    directory : str or Path
        Made if missing (with its missing parents).
    texts : mapping of str to str
        File name -> its text.
    what : str
        The option the directory came from (named in the messages).
    before_move : callable, optional
        Called once every file is staged, before any is moved into place (a command's other
        output: ``export --shapes`` writes the controller there); if it raises, nothing of
        ``texts`` is written.

    Returns
    -------
    list of Path
        The files, in the order of ``texts``.
    """
    out = check_out_path(directory, what)
    paths = [out / name for name in texts]
    for path in paths:
        _refuse_run_file(path, what)
    added = Additions(out)
    moving = False
    try:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise _write_error(exc, out, what, "create") from None
        with contextlib.ExitStack() as stack:  # all staged, then all moved into place
            for path, text in zip(paths, texts.values(), strict=True):
                staged = stack.enter_context(atomic_path(path, what=what))
                staged.write_text(text, encoding="utf-8")
            if before_move is not None:
                before_move()
            moving = True  # (the moves: as the stack unwinds)
    except BaseException:
        added.undo(paths if moving else ())  # the files moved in before a later move failed
        raise
    return paths


_FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def safe_cell(value: Any) -> Any:
    """``value`` made safe for a spreadsheet: a text cell that would start a formula gets a
    leading ``'``; numbers (also text like ``-0.5``) and other values are returned unchanged.

    Examples
    --------
    >>> [safe_cell(v) for v in ["=cmd|' /C calc'!A0", "+SUM(1)", "-0.5", "cruise", -1.0]]
    ["'=cmd|' /C calc'!A0", "'+SUM(1)", '-0.5', 'cruise', -1.0]
    """
    if not isinstance(value, str) or not value.startswith(_FORMULA_START):
        return value
    with contextlib.suppress(ValueError):
        float(value)
        return value
    return "'" + value


def csv_text(rows: Iterable[Sequence[Any]]) -> str:
    """CSV text of ``rows`` (newline ``\\n``), every text cell passed through :func:`safe_cell`."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    for row in rows:
        writer.writerow([safe_cell(v) for v in row])
    return buf.getvalue()
