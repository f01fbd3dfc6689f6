"""Flights: a schedule of requirements flown one after another, read from a file, as CSV rows.

:func:`fly` morphs to each requirement of a schedule in turn, each segment starting where the
previous one ended (:func:`morphq.experiment.control.control` per segment); :func:`read_schedule`
reads the schedule from a CSV or TOML file and :func:`flight_rows` gives the path CSV of
``morphq fly --csv``.
"""

from __future__ import annotations

import csv
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq.airfoil.requirements import COEFFICIENTS
from morphq.experiment.control_search import MorphPath, reach

if TYPE_CHECKING:
    from morphq.experiment.control import MorphController

__all__ = [
    "PATH_COLUMNS_HEAD",
    "PATH_COLUMNS_TAIL",
    "Flight",
    "flight_rows",
    "fly",
    "read_schedule",
]


@dataclass(frozen=True, eq=False)
class Flight:
    """A flight through a schedule of requirements: the segments and the whole path as arrays.

    Attributes
    ----------
    segments : tuple of MorphPath
        One per requirement; each starts at the previous one's final shape.
    segment, level : ndarray of int, shape (m,)
        Segment (0-based) and level of every shape of the whole path (the start is segment 0).
    states : ndarray, shape (m, N)
    cl, cm : ndarray, shape (m,)
    kinds : tuple of str, length m
    target_cl, target_cm : ndarray, shape (m,)
        The requirement in force at each shape (NaN where a coefficient is not required).
    """

    state_names: tuple[str, ...]
    segments: tuple[MorphPath, ...]
    segment: NDArray[np.int64]
    states: NDArray[np.float64]
    level: NDArray[np.int64]
    kinds: tuple[str, ...]
    cl: NDArray[np.float64]
    cm: NDArray[np.float64]
    target_cl: NDArray[np.float64]
    target_cm: NDArray[np.float64]

    @property
    def reached(self) -> NDArray[np.bool_]:
        """Whether each segment met its requirement."""
        return np.array([s.reached for s in self.segments], dtype=bool)

    @property
    def moves(self) -> NDArray[np.int64]:
        """Moves of each segment."""
        return np.array([s.moves for s in self.segments], dtype=np.int64)


def fly(
    controller: MorphController,
    schedule: Sequence[Mapping[str, float] | float],
    start: ArrayLike | Mapping[str, float] | None = None,
    *,
    search: bool = True,
    tolerance: float | Mapping[str, float] | None = None,
    learn: bool | None = None,
) -> Flight:
    """Fly a schedule of requirements: morph to each in turn from the previous end shape.

    Parameters
    ----------
    controller : MorphController
    schedule : sequence of requirements
        ``[{"cl": 0.4}, {"cl": 0.7}, ...]`` (floats: values of the goal coefficient).
    start : shape, optional
        The first segment's start (default: the centre of D).
    search : bool
        As for :func:`control`.
    tolerance : float or mapping, optional
        As for :func:`control` (every segment).
    learn : bool, optional
        As for :func:`control`: a requirement no learned goal reaches is learned into the run
        (True), refused (False) or flown to the nearest shape (None).

    Returns
    -------
    Flight

    Raises
    ------
    ValueError
        For an empty schedule, or any bad requirement or start (checked before flying).
    """
    if len(schedule) == 0:
        raise ValueError("schedule must hold at least one requirement, got none")
    reqs = [
        controller.check_requirement(r if isinstance(r, Mapping) else {controller.first: float(r)})
        for r in schedule
    ]
    tol = controller.tolerances(tolerance)
    if start is None:
        x = 0.5 * (controller.lower + controller.upper)
    else:
        x = controller.check_start(start)
    cl0, cm0 = (float(v[0]) for v in controller.coefficients(x[None, :]))
    segments = []
    for req in reqs:
        seg = reach(controller, x, cl0, cm0, req, tol, search=search, learn=learn)
        segments.append(seg)
        x, cl0, cm0 = seg.states[-1], float(seg.cl[-1]), float(seg.cm[-1])
    rows: list[tuple[int, int, int, str]] = []  # (segment, index in segment, level, kind)
    for k, seg in enumerate(segments):
        for i in range(0 if k == 0 else 1, seg.states.shape[0]):
            rows.append((k, i, int(seg.levels[i]), seg.kinds[i]))
    states = np.array([segments[k].states[i] for k, i, _, _ in rows])
    cl = np.array([segments[k].cl[i] for k, i, _, _ in rows])
    cm = np.array([segments[k].cm[i] for k, i, _, _ in rows])
    tcl = np.array([segments[k].requirement.get("cl", math.nan) for k, _, _, _ in rows])
    tcm = np.array([segments[k].requirement.get("cm", math.nan) for k, _, _, _ in rows])
    return Flight(
        state_names=controller.state_names,
        segments=tuple(segments),
        segment=np.array([r[0] for r in rows], dtype=np.int64),
        states=states,
        level=np.array([r[2] for r in rows], dtype=np.int64),
        kinds=tuple(r[3] for r in rows),
        cl=cl,
        cm=cm,
        target_cl=tcl,
        target_cm=tcm,
    )


def read_schedule(path: str | Path, names: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Read a flight schedule: a CSV with header ``segment,cl[,cm]`` or a TOML file.

    CSV: one row per segment, in flight order; ``segment`` is a label (any text, unique). TOML:
    an array of tables ``[[segment]]`` with ``cl`` and/or ``cm`` (and an optional ``name``).

    Parameters
    ----------
    path : str or Path
    names : sequence of str, optional
        The coefficients the run learned; every segment must give exactly these.

    Returns
    -------
    list of dict
        ``{"segment": label, "requirement": {"cl": ...}}`` per segment.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        For another suffix than .csv or .toml, a bad header, an unknown or missing coefficient,
        a value that is not a finite number, a repeated label or no segment at all (naming the
        line or table).
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"schedule file {str(p)!r} not found")
    suffix = p.suffix.lower()
    if suffix == ".csv":
        rows = _csv_rows(p)
    elif suffix == ".toml":
        rows = _toml_rows(p)
    else:
        raise ValueError(
            f"schedule {str(p)!r} must be a .csv (header segment,cl[,cm]) or a .toml file"
        )
    if not rows:
        raise ValueError(f"schedule {str(p)!r} holds no segment")
    out: list[dict[str, Any]] = []
    seen: set[str] = set()
    for label, values, where in rows:
        if not label:
            raise ValueError(f"schedule {str(p)!r} {where}: the segment label is empty")
        if label in seen:
            raise ValueError(f"schedule {str(p)!r} {where}: segment {label!r} repeats")
        seen.add(label)
        req: dict[str, float] = {}
        for name, raw in values.items():
            try:
                if isinstance(raw, bool):
                    raise ValueError
                value = float(raw.strip() if isinstance(raw, str) else raw)
            except (TypeError, ValueError):
                raise ValueError(
                    f"schedule {str(p)!r} {where}: {name} must be a number, got {raw!r}"
                ) from None
            if not math.isfinite(value):
                raise ValueError(f"schedule {str(p)!r} {where}: {name} must be finite, got {raw!r}")
            req[name] = value
        if names is not None and set(req) != set(names):
            raise ValueError(
                f"schedule {str(p)!r} {where}: the run learned requirements on "
                f"{', '.join(names)}, the segment gives {', '.join(req) or 'none'}"
            )
        out.append({"segment": label, "requirement": req})
    return out


def _csv_rows(p: Path) -> list[tuple[str, dict[str, Any], str]]:
    """(label, values, where) of every segment of a CSV schedule, header checked."""
    rows: list[tuple[str, dict[str, Any], str]] = []
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"schedule {str(p)!r} is not UTF-8 text") from None
    reader = csv.reader(text.splitlines())
    header = [h.strip().lower() for h in next(reader, [])]
    if not header or header[0] != "segment" or len(header) < 2:
        raise ValueError(
            f"schedule {str(p)!r} must start with the header segment,cl (or segment,cl,cm, "
            f"segment,cm), got {','.join(header) or 'an empty file'}"
        )
    bad = [h for h in header[1:] if h not in COEFFICIENTS]
    if bad or len(set(header)) != len(header):
        raise ValueError(
            f"schedule {str(p)!r}: header columns after segment must be distinct names of "
            f"{', '.join(COEFFICIENTS)}, got {','.join(header[1:])}"
        )
    for line, cells in enumerate(reader, start=2):
        if not cells or all(not c.strip() for c in cells):
            continue
        if len(cells) != len(header):
            raise ValueError(
                f"schedule {str(p)!r} line {line}: {len(cells)} values for the "
                f"{len(header)} columns {','.join(header)}"
            )
        rows.append(
            (cells[0].strip(), dict(zip(header[1:], cells[1:], strict=True)), f"line {line}")
        )
    return rows


def _toml_rows(p: Path) -> list[tuple[str, dict[str, Any], str]]:
    """(label, values, where) of every ``[[segment]]`` of a TOML schedule."""
    rows: list[tuple[str, dict[str, Any], str]] = []
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"schedule {str(p)!r} is not valid TOML: {exc}") from None
    unknown = sorted(set(data) - {"segment"})
    segs = data.get("segment")
    if unknown or not isinstance(segs, list):
        raise ValueError(
            f"schedule {str(p)!r} must hold an array of tables [[segment]] with cl and/or "
            f"cm, got {', '.join(unknown) or 'no [[segment]]'}"
        )
    for k, seg in enumerate(segs, start=1):
        if not isinstance(seg, dict):
            raise ValueError(f"schedule {str(p)!r}: segment {k} is not a table")
        extra = sorted(set(seg) - {"name", *COEFFICIENTS})
        if extra:
            raise ValueError(
                f"schedule {str(p)!r} segment {k}: unknown key(s) {', '.join(extra)}; "
                f"allowed: name, {', '.join(COEFFICIENTS)}"
            )
        label = str(seg.get("name", k))
        rows.append((label, {c: seg[c] for c in COEFFICIENTS if c in seg}, f"segment {k}"))
    return rows


#: Columns of the path CSV written by ``morphq fly --csv`` (state axes after ``kind``).
PATH_COLUMNS_HEAD: tuple[str, ...] = ("segment", "move", "level", "kind")
PATH_COLUMNS_TAIL: tuple[str, ...] = ("cl", "cm", "target_cl", "target_cm", "reached")


def flight_rows(flight: Flight, labels: Sequence[str] | None = None) -> list[list[Any]]:
    """Rows of the path CSV (header first): one per shape of the whole flight."""
    header = [*PATH_COLUMNS_HEAD, *flight.state_names, *PATH_COLUMNS_TAIL]
    rows: list[list[Any]] = [header]
    counts: dict[int, int] = {}
    for i in range(flight.states.shape[0]):
        k = int(flight.segment[i])
        move = counts.get(k, 0 if k == 0 else 1)
        counts[k] = move + 1
        label = labels[k] if labels is not None else str(k + 1)
        rows.append(
            [
                label,
                move,
                int(flight.level[i]),
                flight.kinds[i],
                *(f"{v:.10g}" for v in flight.states[i]),
                f"{flight.cl[i]:.10g}",
                f"{flight.cm[i]:.10g}",
                "" if math.isnan(flight.target_cl[i]) else f"{flight.target_cl[i]:.10g}",
                "" if math.isnan(flight.target_cm[i]) else f"{flight.target_cm[i]:.10g}",
                int(flight.segments[k].reached),
            ]
        )
    return rows
