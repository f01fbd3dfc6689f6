"""NumPy archives read with every ``.npy`` header checked before any array is loaded.

Every ``.npz`` morphq reads back (a run's ``level_<j>.npz``, a goal's ``coefficients.npz``, a
``checkpoint.npz``) comes from a directory people share, so a file may declare a (10^6, 10^6)
array in a few hundred compressed bytes. :func:`member_headers` reads the dtype and shape of
every member from its header only; :func:`check_members` compares them with what the reader
expects from the run's own configuration; only then does :func:`read_member` load an array
(never with pickle). Every refusal is an :class:`ArchiveError` (a ValueError) whose message is
one line naming the member and the problem; the caller adds the file's name.

Examples
--------
>>> import io, zipfile, numpy as np
>>> buf = io.BytesIO(); np.savez(buf, a=np.zeros(3))
>>> with zipfile.ZipFile(buf) as zf:
...     member_headers(zf)
{'a': ('f8', (3,))}
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "MAX_ARCHIVE_BYTES",
    "ArchiveError",
    "Header",
    "check_members",
    "dtype_code",
    "member_headers",
    "read_archive",
    "read_member",
]

#: A member's dtype code (``"f8"``, ``"i8"``, ``"b1"``, ``"u1"``) and shape.
Header = tuple[str, tuple[int, ...]]
#: Largest archive read back (a run of the paper's size is a few MB; a checkpoint too).
MAX_ARCHIVE_BYTES = 4 * 1024**3
#: General-purpose flag bit 0 of a zip entry: the member is encrypted.
_ENCRYPTED = 0x1


class ArchiveError(ValueError):
    """A NumPy archive that is refused; the message is one line (without the file's name)."""


def dtype_code(kind: str | np.dtype[Any]) -> str:
    """The short code of a dtype as :func:`member_headers` reports it (``"<f8"`` -> ``"f8"``)."""
    return np.dtype(kind).str.lstrip("<|=")


def member_headers(zf: zipfile.ZipFile, *, stored_only: bool = False) -> dict[str, Header]:
    """dtype and shape of every ``.npy`` member of ``zf``, read from the headers only.

    Parameters
    ----------
    zf : zipfile.ZipFile
        The open archive.
    stored_only : bool
        Refuse compressed members (morphq writes checkpoints uncompressed).

    Raises
    ------
    ArchiveError
        A member that is not ``.npy``, appears twice, is marked encrypted, has no valid header,
        is not a plain little-endian numeric array (no objects: nothing is unpickled), or is
        compressed when ``stored_only``.
    """
    out: dict[str, Header] = {}
    for info in zf.infolist():
        name = info.filename
        if not name.endswith(".npy") or info.is_dir():
            raise ArchiveError(f"unexpected member {name!r} in the archive")
        key = name[: -len(".npy")]
        if key in out:
            raise ArchiveError(f"member {name!r} appears twice")
        if stored_only and info.compress_type != zipfile.ZIP_STORED:
            raise ArchiveError(f"member {name!r} is compressed (morphq writes it uncompressed)")
        if info.flag_bits & _ENCRYPTED:  # zipfile would raise RuntimeError asking for a password
            raise ArchiveError(f"member {name!r} is marked encrypted (morphq writes plain members)")
        try:
            with zf.open(info) as f:
                version = np.lib.format.read_magic(f)
                if version == (1, 0):
                    shape, _, dtype = np.lib.format.read_array_header_1_0(f)
                elif version == (2, 0):
                    shape, _, dtype = np.lib.format.read_array_header_2_0(f)
                else:
                    raise ValueError(f"npy format version {version}")
        except (
            ValueError,
            OSError,
            EOFError,
            zipfile.BadZipFile,
            SyntaxError,
            NotImplementedError,
        ) as exc:
            reason = " ".join(str(exc).split())
            raise ArchiveError(f"member {name!r} has no valid array header ({reason})") from None
        # (Fortran order is read as it is, then made C-contiguous by read_member)
        if dtype.hasobject or dtype.kind not in "biuf":
            raise ArchiveError(f"member {name!r} is not a plain numeric array (dtype {dtype.str})")
        if dtype.byteorder == ">":
            raise ArchiveError(f"member {name!r} is big-endian")
        out[key] = (dtype_code(dtype), tuple(int(s) for s in shape))
    return out


def check_members(
    expected: Mapping[str, Header],
    headers: Mapping[str, Header],
    *,
    optional: Mapping[str, Header] | None = None,
    extra_ok: bool = False,
) -> None:
    """Refuse missing members, members of another dtype or shape, and (unless ``extra_ok``)
    members not expected.

    A dtype code of ``"*"`` in ``expected`` or ``optional`` accepts any numeric dtype, ``"int"``
    any integer one, and a shape entry of -1 any length along that axis.
    """
    optional = dict(optional or {})
    missing = sorted(set(expected) - set(headers))
    extra = sorted(set(headers) - set(expected) - set(optional))
    if missing or (extra and not extra_ok):
        what = []
        if missing:
            what.append("lacks " + ", ".join(missing[:4]) + (" ..." if len(missing) > 4 else ""))
        if extra and not extra_ok:
            what.append("has unexpected " + ", ".join(extra[:4]))
        raise ArchiveError("it " + " and ".join(what))
    for key, want in (*expected.items(), *optional.items()):
        if key in headers and not _matches(headers[key], want):
            got = headers[key]
            raise ArchiveError(
                f"array {key} has dtype {got[0]} and shape {got[1]}, expected "
                f"{_show(want[0])} and {_show_shape(want[1])} for this configuration"
            )


def _matches(got: Header, want: Header) -> bool:
    dtype, shape = want
    dtype_ok = got[0][:1] in "iu" if dtype == "int" else dtype in ("*", got[0])
    return (
        dtype_ok
        and len(got[1]) == len(shape)
        and all(w in (-1, g) for g, w in zip(got[1], shape, strict=True))
    )


def _show(dtype: str) -> str:
    return {"*": "a number type", "int": "integers"}.get(dtype, dtype)


def _show_shape(shape: tuple[int, ...]) -> str:
    return (
        "("
        + ", ".join("n" if s == -1 else str(s) for s in shape)
        + ("," if len(shape) == 1 else "")
        + ")"
    )


def read_member(zf: zipfile.ZipFile, key: str) -> NDArray[Any]:
    """Load the member ``key`` (its header checked already), without pickle."""
    try:
        with zf.open(key + ".npy") as f:
            data = f.read()
        arr = np.load(io.BytesIO(data), allow_pickle=False)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile, NotImplementedError) as exc:
        raise ArchiveError(
            f"member {key!r} cannot be read ({' '.join(str(exc).split())})"
        ) from None
    return arr if arr.ndim == 0 else np.ascontiguousarray(arr)


def read_archive(
    path: str | Path,
    expected: Mapping[str, Header] | None = None,
    *,
    optional: Mapping[str, Header] | None = None,
    extra_ok: bool = False,
    max_bytes: int = MAX_ARCHIVE_BYTES,
) -> dict[str, NDArray[Any]]:
    """Every array of the archive at ``path``, each header checked before anything is loaded.

    Parameters
    ----------
    path : str or Path
        The ``.npz`` file.
    expected : mapping of str to Header, optional
        Members it must hold, with their dtype and shape (:func:`check_members`); None checks
        nothing beyond :func:`member_headers`.
    optional : mapping of str to Header, optional
        Members it may hold, checked when present.
    extra_ok : bool
        Accept further members (their headers checked, their data never loaded).
    max_bytes : int
        Largest file and largest total of the declared arrays' sizes accepted.

    Raises
    ------
    ArchiveError
        The file is over ``max_bytes``, is not a zip archive, or a member fails its check.
    """
    p = Path(path)
    size = p.stat().st_size
    if size > max_bytes:
        raise ArchiveError(f"it is {size} bytes, over the {max_bytes}-byte limit")
    try:
        zf = zipfile.ZipFile(p)
    except (zipfile.BadZipFile, ValueError, EOFError, NotImplementedError) as exc:
        raise ArchiveError(f"it is not a NumPy archive ({' '.join(str(exc).split())})") from None
    with zf:
        headers = member_headers(zf)
        if expected is not None:
            check_members(expected, headers, optional=optional, extra_ok=extra_ok)
        keys = (
            list(headers)
            if expected is None
            else [k for k in headers if k in expected or k in (optional or {})]
        )
        declared = sum(
            int(np.prod(headers[k][1], dtype=np.float64)) * np.dtype(headers[k][0]).itemsize
            for k in keys
        )
        if declared > max_bytes:
            raise ArchiveError(
                f"its arrays declare {declared:.3g} bytes, over the {max_bytes}-byte limit"
            )
        return {key: read_member(zf, key) for key in keys}
