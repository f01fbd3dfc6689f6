"""Flight schedules read from a file, and a flight's path as CSV rows.

:func:`read_schedule` reads the schedule of ``morphq fly`` from a CSV or TOML file and
:func:`flight_rows` gives the path CSV of ``morphq fly --csv``; flying it is
:func:`morphq.learn.control.flight.fly`.
"""

from __future__ import annotations

import csv
import math
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from morphq._validate import parse_number
from morphq.airfoil.requirements import COEFFICIENTS
from morphq.learn.control.morph import PREFERENCES

#: The optional schedule column (CSV) or key (TOML) naming a segment's preference.
PREFER = "prefer"
#: The optional flight-condition columns (keys): a segment's incidence (deg), Reynolds number.
CONDITIONS: tuple[str, ...] = ("alpha", "re")

if TYPE_CHECKING:
    from morphq.learn.control.flight import Flight

__all__ = [
    "MAX_SCHEDULE_BYTES",
    "MAX_SEGMENTS",
    "PATH_COLUMNS_HEAD",
    "PATH_COLUMNS_TAIL",
    "flight_rows",
    "read_schedule",
]

#: Most segments a schedule may hold, and the largest schedule file read (checked first).
MAX_SEGMENTS = 10_000
MAX_SCHEDULE_BYTES = 2 * 1024 * 1024


def read_schedule(path: str | Path, names: Sequence[str] | None = None) -> list[dict[str, Any]]:
    """Read a flight schedule: a CSV with header ``segment,cl[,cm]`` or a TOML file.

    CSV: one row per segment, in flight order; ``segment`` is a label (any text, unique); an
    optional ``prefer`` column names a preference (``min-cd``, ``min-abs-cm``, ``min-travel``;
    empty: none), ``alpha`` the segment's incidence in degrees (a run of goal sets at several
    incidences, ``morphq learn --alpha``) and ``re`` its Reynolds number (the drag of
    ``min-cd``). TOML: an array of tables ``[[segment]]`` with ``cl`` and/or ``cm`` (and
    optional ``name``, ``prefer``, ``alpha``, ``re``).

    Parameters
    ----------
    path : str or Path
    names : sequence of str, optional
        The coefficients the run learned; every segment must give exactly these.

    Returns
    -------
    list of dict
        ``{"segment": label, "requirement": {"cl": ...}, "prefer": str or None, "alpha":
        float or None, "re": float or None}`` per segment.

    Raises
    ------
    FileNotFoundError
        If the file does not exist.
    ValueError
        For another suffix than .csv or .toml, a bad header, an unknown or missing coefficient,
        a value that is not a finite number, a repeated label or no segment at all (naming the
        line or table).
    """
    from morphq._validate import read_input_text

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix not in (".csv", ".toml"):
        raise ValueError(
            f"schedule {str(p)!r} must be a .csv (header segment,cl[,cm]) or a .toml file"
        )
    # kind and size checked before anything is read or parsed
    text = read_input_text(p, "schedule file", MAX_SCHEDULE_BYTES)
    # a custom objective's run (morphq learn --objective) requires its own coefficient(s)
    coefficients = (
        tuple(names) if names is not None and set(names) - set(COEFFICIENTS) else COEFFICIENTS
    )
    rows = (_csv_rows if suffix == ".csv" else _toml_rows)(p, text, coefficients)
    if not rows:
        raise ValueError(f"schedule {str(p)!r} holds no segment")
    if len(rows) > MAX_SEGMENTS:
        raise ValueError(
            f"schedule {str(p)!r} has {len(rows)} segments; at most {MAX_SEGMENTS} are flown"
        )
    out: list[dict[str, Any]] = []
    seen: set[str] = set()
    for label, values, where in rows:
        if not label:
            raise ValueError(f"schedule {str(p)!r} {where}: the segment label is empty")
        if label in seen:
            raise ValueError(f"schedule {str(p)!r} {where}: segment {label!r} repeats")
        seen.add(label)
        req: dict[str, float] = {}
        prefer = values.pop(PREFER, None)
        if isinstance(prefer, str):
            prefer = prefer.strip() or None
        if prefer is not None and prefer not in PREFERENCES:
            raise ValueError(
                f"schedule {str(p)!r} {where}: prefer must be empty or one of "
                f"{', '.join(PREFERENCES)}, got {prefer!r}"
            )
        condition: dict[str, float | None] = {}
        for name in CONDITIONS:
            raw = values.pop(name, None)
            if isinstance(raw, str):
                raw = raw.strip() or None
            if raw is None:
                condition[name] = None
                continue
            try:
                if isinstance(raw, bool):
                    raise ValueError
                value = float(raw)
            except (TypeError, ValueError):
                raise ValueError(
                    f"schedule {str(p)!r} {where}: {name} must be a number, got {raw!r}"
                ) from None
            if not math.isfinite(value) or (name == "re" and value <= 0):
                raise ValueError(
                    f"schedule {str(p)!r} {where}: {name} must be a finite number"
                    + (" > 0" if name == "re" else "")
                    + f", got {raw!r}"
                )
            condition[name] = value
        for name, raw in values.items():
            try:
                if isinstance(raw, bool) or not isinstance(raw, str | int | float):
                    raise ValueError
                value = parse_number(raw) if isinstance(raw, str) else float(raw)
            except (TypeError, ValueError):
                raise ValueError(
                    f"schedule {str(p)!r} {where}: {name} must be a number (digits, sign, "
                    f"point, exponent), got {raw!r}"
                ) from None
            if not math.isfinite(value):
                raise ValueError(f"schedule {str(p)!r} {where}: {name} must be finite, got {raw!r}")
            req[name] = value
        if names is not None and set(req) != set(names):
            raise ValueError(
                f"schedule {str(p)!r} {where}: the run learned requirements on "
                f"{', '.join(names)}, the segment gives {', '.join(req) or 'none'}"
            )
        out.append({"segment": label, "requirement": req, "prefer": prefer, **condition})
    return out


def _csv_rows(
    p: Path, text: str, coefficients: Sequence[str] = COEFFICIENTS
) -> list[tuple[str, dict[str, Any], str]]:
    """(label, values, where) of every segment of a CSV schedule, header checked."""
    rows: list[tuple[str, dict[str, Any], str]] = []
    reader = csv.reader(text.splitlines())
    header = [h.strip().lower() for h in next(reader, [])]
    if not header or header[0] != "segment" or len(header) < 2:
        raise ValueError(
            f"schedule {str(p)!r} must start with the header segment,cl (or segment,cl,cm, "
            f"segment,cm), got {','.join(header) or 'an empty file'}"
        )
    bad = [h for h in header[1:] if h not in (*coefficients, PREFER, *CONDITIONS)]
    if bad or len(set(header)) != len(header):
        raise ValueError(
            f"schedule {str(p)!r}: header columns after segment must be distinct names of "
            f"{', '.join(coefficients)} (and {PREFER}, {', '.join(CONDITIONS)}), got "
            f"{','.join(header[1:])}"
        )
    for line, cells in enumerate(reader, start=2):
        if len(rows) > MAX_SEGMENTS:
            break  # refused by the caller, before any more is parsed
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


def _toml_rows(
    p: Path, text: str, coefficients: Sequence[str] = COEFFICIENTS
) -> list[tuple[str, dict[str, Any], str]]:
    """(label, values, where) of every ``[[segment]]`` of a TOML schedule."""
    rows: list[tuple[str, dict[str, Any], str]] = []
    try:
        data = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, RecursionError) as exc:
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
        extra = sorted(set(seg) - {"name", PREFER, *CONDITIONS, *coefficients})
        if extra:
            raise ValueError(
                f"schedule {str(p)!r} segment {k}: unknown key(s) {', '.join(extra)}; "
                f"allowed: name, {', '.join(coefficients)}, {PREFER}, {', '.join(CONDITIONS)}"
            )
        label = str(seg.get("name", k))
        keys = (*coefficients, PREFER, *CONDITIONS)
        rows.append((label, {c: seg[c] for c in keys if c in seg}, f"segment {k}"))
    return rows


#: Columns of the path CSV written by ``morphq fly --csv`` (state axes after ``kind``).
PATH_COLUMNS_HEAD: tuple[str, ...] = ("segment", "move", "level", "kind")
PATH_COLUMNS_TAIL: tuple[str, ...] = ("cl", "cm", "target_cl", "target_cm", "reached")


def flight_rows(
    flight: Flight,
    labels: Sequence[str] | None = None,
    alphas: Sequence[float] | None = None,
) -> list[list[Any]]:
    """Rows of the path CSV (header first): one per shape of the whole flight.

    ``alphas``: each segment's incidence (flight conditions), written as a last column
    ``alpha``.
    """
    slots = flight.segments[0].coefficient_slots
    if [name for name, _ in slots] == ["cl", "cm"]:
        tail = list(PATH_COLUMNS_TAIL)
    else:  # a custom objective's run: its own coefficient(s), by name
        tail = [*(n for n, _ in slots), *(f"target_{n}" for n, _ in slots), "reached"]
    header = [*PATH_COLUMNS_HEAD, *flight.state_names, *tail]
    if alphas is not None:
        header.append("alpha")
    rows: list[list[Any]] = [header]
    values = {"cl": flight.cl, "cm": flight.cm}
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
                *(f"{values[slot][i]:.10g}" for _, slot in slots),
                *(_target(flight.segments[k].requirement.get(name)) for name, _ in slots),
                int(flight.segments[k].reached),
                *([f"{alphas[k]:g}"] if alphas is not None else []),
            ]
        )
    return rows


def _target(value: float | None) -> str:
    """A required value's cell: empty where the segment does not require the coefficient."""
    return "" if value is None or math.isnan(value) else f"{value:.10g}"
