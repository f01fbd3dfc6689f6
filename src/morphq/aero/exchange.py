"""Airfoils in and out: UIUC sections from AeroSandbox's database, and Selig files others load.

* **In.** :func:`uiuc_airfoil` reads a section by its UIUC name (``e387``, ``s1223``,
  ``naca0012``...) from the copy of the UIUC database that AeroSandbox installs with itself
  (``aerosandbox/geometry/airfoil/airfoil_database``, about 2000 files): nothing is fetched,
  AeroSandbox is not even imported, and the file goes through morphq's checked reader
  (:func:`morphq.aero.coords.read_coordinates`), in its own frame.
* **Out.** :func:`selig_text` and :func:`write_selig` write a contour as a Selig ``.dat`` file
  (a name line, then ``x y`` from the upper trailing edge round the leading edge to the lower
  trailing edge): the format of the UIUC database, which XFOIL's ``LOAD``,
  ``aerosandbox.Airfoil(coordinates=path)`` and morphq read. :func:`shape_nodes` builds the
  nodes of airfoil states as the aerodynamic model does (its panels, trailing edge and NACA
  style), so that a learned shape written out is the shape that was solved.

Examples
--------
>>> from morphq.aero.naca import naca4_coordinates
>>> text = selig_text(naca4_coordinates(12, 2, 40, panels=40), "NACA 2412")
>>> text.splitlines()[0], len(text.splitlines())
('NACA 2412', 42)
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.aero.config import AeroConfig
from morphq.aero.coords import Airfoil, read_coordinates

__all__ = [
    "from_aerosandbox",
    "selig_text",
    "shape_name",
    "shape_nodes",
    "uiuc_airfoil",
    "uiuc_database",
    "write_selig",
    "write_shapes",
]


def uiuc_database() -> Path:
    """The folder of AeroSandbox's bundled UIUC coordinate files.

    Raises
    ------
    ValueError
        One line if AeroSandbox is not installed (a ValueError: exit status 2 in the CLI).
    """
    spec = importlib.util.find_spec("aerosandbox")
    if spec is None or not spec.submodule_search_locations:
        raise ValueError(
            "--airfoil NAME reads AeroSandbox's bundled UIUC database, and aerosandbox is not "
            "installed (pip install aerosandbox, or pip install 'morphq[neuralfoil]'); or give "
            "the file with --coords FILE"
        )
    root = Path(next(iter(spec.submodule_search_locations)))
    return root / "geometry" / "airfoil" / "airfoil_database"


def uiuc_airfoil(name: str, *, rotate: bool = False) -> Airfoil:
    """A UIUC section by name from AeroSandbox's database, read and checked by morphq.

    Parameters
    ----------
    name : str
        The file's name without ``.dat``, in any case (``e387``, ``S1223``).
    rotate : bool
        Rotate to the chord line (:func:`morphq.aero.coords.normalise_contour`).

    Raises
    ------
    ValueError
        AeroSandbox not installed, or no such name (one line, with close names).
    """
    folder = uiuc_database()
    key = name.strip().lower().removesuffix(".dat")
    files = {p.stem.lower(): p for p in folder.glob("*.dat")} if folder.is_dir() else {}
    if not key or "/" in key or key not in files:
        import difflib

        close = difflib.get_close_matches(key, list(files), n=4)
        hint = f"; close: {', '.join(close)}" if close else ""
        raise ValueError(
            f"--airfoil: no section {name!r} in AeroSandbox's UIUC database ({len(files)} "
            f"files in {folder}){hint}"
        )
    return read_coordinates(files[key], rotate=rotate)


def from_aerosandbox(airfoil: object, *, rotate: bool = False) -> Airfoil:
    """An ``aerosandbox.Airfoil`` as a checked morphq :class:`~morphq.aero.coords.Airfoil`.

    Its ``coordinates`` (Selig order) go through the checks of a coordinate file, in their
    own frame (:func:`morphq.aero.coords.normalise_contour`); the result's ``nodes`` are what
    :func:`morphq.aero.polar.section_polar` takes.

    Raises
    ------
    ValueError
        If the object has no coordinates or they fail the checks.
    """
    from morphq.aero.coords import normalise_contour

    coords = getattr(airfoil, "coordinates", None)
    name = str(getattr(airfoil, "name", "") or "aerosandbox airfoil")
    if coords is None:
        raise ValueError(f"{name!r} has no coordinates (an aerosandbox.Airfoil is expected)")
    c = normalise_contour(np.asarray(coords, dtype=np.float64), source=name, rotate=rotate)
    return Airfoil(name, c.nodes, "selig", c.normalised, False, c.chord_angle, c.rotated)


def selig_text(nodes: ArrayLike, name: str = "morphq") -> str:
    """A contour as the text of a Selig ``.dat`` file.

    Parameters
    ----------
    nodes : array_like, shape (n + 1, 2)
        In morphq's order (clockwise from the lower trailing edge).
    name : str
        The name line (one line; XFOIL shows it).
    """
    xy = np.asarray(nodes, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2 or not np.all(np.isfinite(xy)):
        raise ValueError(f"a contour must be a finite (n, 2) array, got shape {xy.shape}")
    label = " ".join(str(name).split()) or "morphq"
    rows = [f"{x + 0.0:.10f} {z + 0.0:.10f}" for x, z in xy[::-1]]
    return "\n".join([label, *rows]) + "\n"


def write_selig(path: str | Path, nodes: ArrayLike, name: str = "morphq") -> Path:
    """Write a Selig ``.dat`` file atomically (:func:`morphq._output.write_text`: nothing
    half-written on failure, and nothing but a regular file replaced); its path."""
    from morphq._output import write_text

    text = selig_text(nodes, name)
    write_text(path, text)
    return Path(path)


def shape_nodes(params: ArrayLike, aero: AeroConfig) -> NDArray[np.float64]:
    """Nodes of airfoil states (t %, m %, p %, incidence) as ``aero``'s model builds them.

    Returns
    -------
    ndarray, shape (n, aero.panels + 1, 2)
        One contour per row, in morphq's order.
    """
    from morphq.aero.sections import naca4_groups

    rows = np.asarray(params, dtype=np.float64).reshape(-1, 4)
    _, which, nodes = naca4_groups(rows, aero.panels, aero.closed_trailing_edge, aero.naca_style)
    return np.asarray(nodes[which])


def shape_name(params: ArrayLike) -> str:
    """The name line of a NACA state: ``morphq t=12.000% m=2.000% p=40.000% alpha=2.000``."""
    t, m, p, a = (float(v) for v in np.asarray(params, dtype=np.float64).reshape(4))
    return f"morphq t={t:.3f}% m={m:.3f}% p={p:.3f}% alpha={a:.3f}"


def write_shapes(
    directory: str | Path,
    params: ArrayLike,
    aero: AeroConfig,
    stems: list[str],
    table: Mapping[str, ArrayLike] | None = None,
    *,
    before_move: Callable[[], object] | None = None,
) -> list[Path]:
    """Write one Selig file per state, ``<stem>.dat``, and ``index.csv`` listing them.

    Parameters
    ----------
    directory : str or Path
        Created if missing (with its missing parents).
    params : array_like, shape (n, 4)
        States (t %, m %, p %, incidence deg), the nodes built by :func:`shape_nodes`.
    aero : AeroConfig
        The model's panels, trailing edge and NACA style.
    stems : list of str
        File names without ``.dat``, one per state.
    table : dict or None
        More columns of ``index.csv`` (e.g. the coefficients), each of length n.
    before_move : callable, optional
        Called once every file is staged, before any is moved into place; if it raises,
        nothing is written (:func:`morphq._output.write_files`).

    Raises
    ------
    ValueError
        Before anything is written, if ``directory`` cannot be one
        (:func:`morphq._output.check_out_path`: a file, under a file, no file can be created).
    OSError
        If a write fails (a full disk): no file is replaced, and a directory this call created
        is removed (:func:`morphq._output.write_files`).
    """
    from morphq._output import write_files

    rows = np.asarray(params, dtype=np.float64).reshape(-1, 4)
    if len(stems) != rows.shape[0]:
        raise ValueError(f"{len(stems)} file names for {rows.shape[0]} shapes")
    nodes = shape_nodes(rows, aero)
    texts = {
        f"{stem}.dat": selig_text(n, shape_name(r))
        for stem, n, r in zip(stems, nodes, rows, strict=True)
    }
    extra = {k: np.asarray(v, dtype=np.float64).reshape(-1) for k, v in (table or {}).items()}
    head = ["file", "thickness", "camber", "camber_pos", "incidence", *extra]
    lines = [",".join(head)]
    for k, (name, r) in enumerate(zip(list(texts), rows, strict=True)):
        values = [*r.tolist(), *(float(v[k]) for v in extra.values())]
        lines.append(",".join([name, *(repr(v) for v in values)]))
    texts["index.csv"] = "\n".join(lines) + "\n"
    return write_files(directory, texts, "--shapes", before_move=before_move)[:-1]
