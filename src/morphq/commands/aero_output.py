"""What ``morphq aero`` writes: the table, JSON, CSV, and the figures' files (checked first)."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

__all__ = ["plot_target", "polar_csv", "polar_json", "polar_table", "save_figure"]


def _number(x: float) -> float | None:
    return None if math.isnan(x) else float(x)


def _fmt(x: float, width: int, decimals: int) -> str:
    """Fixed-point text without a '-0.0000' for values that round to zero."""
    return f"{round(float(x), decimals) + 0.0:{width}.{decimals}f}"


def polar_json(polar: Any, repanelled: bool | None) -> str:
    """The polar as JSON text: model, panels, whether repanelled (``--coords``), one row per angle."""
    import json

    results = []
    for k, a in enumerate(polar.alpha):
        row: dict[str, float | None] = {
            "alpha": float(a),
            "cl": _number(polar.cl[k]),
            "cl_pressure": _number(polar.cl_pressure[k]),
            "cm": _number(polar.cm[k]),
        }
        if polar.cd is not None:
            row["cd"] = _number(polar.cd[k])
        if polar.confidence is not None:
            row["confidence"] = _number(polar.confidence[k])
        results.append(row)
    out: dict[str, Any] = {"model": polar.model, "panels": polar.panels}
    if repanelled is not None:
        out["repanelled"] = repanelled
    out["results"] = results
    return json.dumps(out, indent=2)


def polar_table(polar: Any, repanelled: bool | None, mach: float) -> str:
    """The polar as the table ``morphq aero`` prints: a title line, a header, one row per angle."""
    viscous = f", Re = {polar.reynolds:.4g}" if polar.reynolds > 0 else ", inviscid"
    viscous += f", M = {mach:g}" if mach > 0 else ""
    how = {None: "", True: " (repanelled)", False: " (the file's points)"}[repanelled]
    lines = [f"{polar.name}: {polar.model}, {polar.panels} panels{how}{viscous}"]
    head = f"{'alpha':>8} {'cl':>9} {'cl_pressure':>12} {'cm':>9}"
    head += f" {'cd':>9}" if polar.cd is not None else ""
    lines.append(head + (f" {'confidence':>10}" if polar.confidence is not None else ""))
    for k, a in enumerate(polar.alpha):
        line = " ".join(
            [
                _fmt(a, 8, 3),
                _fmt(polar.cl[k], 9, 4),
                _fmt(polar.cl_pressure[k], 12, 4),
                _fmt(polar.cm[k], 9, 4),
            ]
        )
        if polar.cd is not None:
            line += " " + _fmt(polar.cd[k], 9, 5)
        if polar.confidence is not None:
            line += " " + _fmt(polar.confidence[k], 10, 3)
        lines.append(line)
    return "\n".join(lines)


def polar_csv(polar: Any) -> str:
    """The polar as CSV text: a header row, then one row per angle in the order given."""
    cols = ["alpha", "cl", "cl_pressure", "cm"]
    data = [polar.alpha, polar.cl, polar.cl_pressure, polar.cm]
    if polar.cd is not None:
        cols.append("cd")
        data.append(polar.cd)
    if polar.confidence is not None:
        cols.append("confidence")
        data.append(polar.confidence)
    rows = [",".join(cols)]
    for k in range(len(polar.alpha)):
        rows.append(",".join("" if math.isnan(float(c[k])) else repr(float(c[k])) for c in data))
    return "\n".join(rows) + "\n"


def plot_target(text: str, option: str = "--plot") -> tuple[Path, str]:
    """The file ``option`` (``--plot``, ``--plot-polar``) writes and its format, checked first.

    A name without a suffix gets ``.png`` (what matplotlib would write, now also what is
    reported); a suffix matplotlib cannot write, a path that is not a regular file (device,
    FIFO, directory, link), or a parent that is not a writable directory is refused with one
    line (:func:`morphq.experiment.store.output.check_output`).
    """
    from matplotlib.figure import Figure

    from morphq.experiment.store.output import check_output

    path = Path(text)
    formats = Figure().canvas.get_supported_filetypes()
    if not path.suffix and not os.path.lexists(path):
        path = path.with_name(path.name + ".png")
    path = check_output(path, option, formats=formats)
    return path, path.suffix.lower().lstrip(".")


def save_figure(fig: Any, path: Path, fmt: str, option: str = "--plot") -> None:
    """Write ``fig`` to ``path`` atomically (:func:`morphq.experiment.store.output.atomic_write`).

    Raises
    ------
    ValueError
        One line if the write fails (a full device, no permission, ...); nothing is left half
        written in place of a regular file.
    """
    from morphq.experiment.store.output import atomic_write

    try:
        with atomic_write(path) as handle:
            fig.savefig(handle, format=fmt, dpi=150)
    except OSError as exc:
        raise ValueError(f"{option}: cannot write {str(path)!r}: {exc.strerror or exc}") from None
