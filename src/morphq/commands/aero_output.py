"""What ``morphq aero`` writes: the table, JSON, CSV, and the figures' files (checked first)."""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = [
    "CHORD_ANGLE_SHOWN",
    "COMPRESSIBILITY",
    "PLOT_DPI",
    "SectionNotes",
    "plot_target",
    "polar_csv",
    "polar_json",
    "polar_table",
    "save_figure",
    "write_final_shape",
    "write_learned_shapes",
]

#: The chord line's angle to the x axis is stated when it exceeds this (degrees).
CHORD_ANGLE_SHOWN = 0.01
#: How each model applies ``--mach`` (the JSON's "compressibility").
COMPRESSIBILITY = {
    "vortex": "karman-tsien",
    "xfoil": "karman-tsien",
    "neuralfoil": "prandtl-glauert",
}
COMPRESSIBILITY_TEXT = {
    "karman-tsien": "Karman-Tsien, as XFOIL's MACH",
    "prandtl-glauert": "Prandtl-Glauert on NeuralFoil's cl and cm by morphq: NeuralFoil "
    "itself takes no Mach number",
}


@dataclass(frozen=True)
class SectionNotes:
    """What the output says about the section besides its coefficients.

    Attributes
    ----------
    repanelled : bool or None
        A ``--coords`` file repanelled (True) or its own points (False); None for NACA.
    chord_angle : float
        The file's chord line's angle to its x axis, degrees, nose up positive (0 for NACA).
    rotated : bool
        Whether the file was rotated to its chord line (``--rotate-to-chord``).
    geometry : str
        Which geometry was solved (what XFOIL was given, with ``--model xfoil``).
    mach : float
        Mach number (0: incompressible).
    compressibility : str
        The rule ``mach`` was applied by (:data:`COMPRESSIBILITY`, by model), or "".
    transition : tuple of float or None
        Viscous XFOIL's or NeuralFoil's (Ncrit, top, bottom forced transition x/c), else None.
    """

    repanelled: bool | None = None
    chord_angle: float = 0.0
    rotated: bool = False
    geometry: str = ""
    mach: float = 0.0
    compressibility: str = ""
    transition: tuple[float, float, float] | None = None

    def flow(self) -> str:
        """The Mach number and the transition settings for the title line ("" when default)."""
        out = ""
        if self.mach > 0:
            out += f", M = {self.mach:g}"
            if self.compressibility:
                out += f" ({COMPRESSIBILITY_TEXT[self.compressibility]})"
        if self.transition is not None:
            ncrit, top, bottom = self.transition
            if ncrit != 9.0:
                out += f", Ncrit = {ncrit:g}"
            if (top, bottom) != (1.0, 1.0):
                out += f", forced transition x/c {top:g} (top) {bottom:g} (bottom)"
        return out

    def frame(self) -> str | None:
        """One line on the frame of a file whose chord line is not its x axis, else None."""
        a = self.chord_angle
        if abs(a) <= CHORD_ANGLE_SHOWN:
            return None
        way = "nose up" if a > 0 else "nose down"
        if self.rotated:
            return (
                f"frame: rotated onto the chord line, which is at {a:+.3f} deg ({way}) to the "
                "file's x axis; alpha is from the chord line (--rotate-to-chord)"
            )
        return (
            f"frame: the file's, as in XFOIL: alpha is from its x axis; its chord line is at "
            f"{a:+.3f} deg ({way}), so the incidence to the chord line is alpha {a:+.3f} deg "
            "(--rotate-to-chord measures alpha from the chord line)"
        )


def _number(x: float) -> float | None:
    return None if math.isnan(x) else float(x)


def _fmt(x: float, width: int, decimals: int) -> str:
    """Fixed-point text without a '-0.0000' for values that round to zero."""
    return f"{round(float(x), decimals) + 0.0:{width}.{decimals}f}"


def polar_json(polar: Any, notes: SectionNotes) -> str:
    """The polar as JSON text: model, panels, geometry, frame (``--coords``), one row per angle."""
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
        for name, values in _xfoil_extras(polar):
            row[name] = _number(values[k])
        results.append(row)
    out: dict[str, Any] = {"model": polar.model, "panels": polar.panels}
    if notes.repanelled is not None:
        out["repanelled"] = notes.repanelled
        out["frame"] = "chord line" if notes.rotated else "file"
    if abs(notes.chord_angle) > CHORD_ANGLE_SHOWN:
        out["chord_angle"] = round(notes.chord_angle, 6)
    if notes.geometry:
        out["geometry"] = notes.geometry
    if notes.mach > 0:
        out["mach"] = notes.mach
        if notes.compressibility:
            out["compressibility"] = notes.compressibility
    if notes.transition is not None:
        out["ncrit"], out["xtr_top"], out["xtr_bottom"] = notes.transition
    out["results"] = results
    return json.dumps(out, indent=2)


def _xfoil_extras(polar: Any) -> list[tuple[str, Any]]:
    """Viscous XFOIL's CDp and transition points (NeuralFoil's transition points), by morphq's
    column names."""
    names = (("cdp", "cdp"), ("top_xtr", "xtr_top"), ("bot_xtr", "xtr_bottom"))
    return [(n, getattr(polar, a)) for n, a in names if getattr(polar, a, None) is not None]


#: ``--csv-names xfoil``: morphq's columns under the names of XFOIL's polar file (XFOIL's CL
#: integrates Cp, so it is cl_pressure; XFOIL's own model gives both the same).
XFOIL_NAMES = {
    "alpha": "alpha", "cl_pressure": "CL", "cd": "CD", "cdp": "CDp", "cm": "CM",
    "top_xtr": "Top_Xtr", "bot_xtr": "Bot_Xtr", "cl": "CL_circulation", "confidence": "confidence",
}  # fmt: skip


def polar_table(polar: Any, notes: SectionNotes) -> str:
    """The polar as the table ``morphq aero`` prints: title and note lines, a header, the rows."""
    viscous = f", Re = {polar.reynolds:.4g}" if polar.reynolds > 0 else ", inviscid"
    viscous += notes.flow()
    how = {None: "", True: " (repanelled)", False: " (the file's points)"}[notes.repanelled]
    lines = [f"{polar.name}: {polar.model}, {polar.panels} panels{how}{viscous}"]
    if notes.geometry:
        lines.append(
            ("xfoil was given: " if polar.model == "xfoil" else "geometry: ") + notes.geometry
        )
    frame = notes.frame()
    if frame is not None:
        lines.append(frame)
    head = f"{'alpha':>8} {'cl':>9} {'cl_pressure':>12} {'cm':>9}"
    head += f" {'cd':>9}" if polar.cd is not None else ""
    extras = _xfoil_extras(polar)
    head += "".join(f" {n:>9}" for n, _ in extras)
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
        for name, values in extras:
            line += " " + _fmt(values[k], 9, 5 if name == "cdp" else 4)
        if polar.confidence is not None:
            line += " " + _fmt(polar.confidence[k], 10, 3)
        lines.append(line)
    return "\n".join(lines)


def polar_csv(polar: Any, names: str = "morphq") -> str:
    """The polar as CSV text: a header row, then one row per angle in the order given.

    ``names="xfoil"`` writes XFOIL's polar columns first, under its names (alpha, CL, CD, CDp,
    CM, Top_Xtr, Bot_Xtr, those the model gives; :data:`XFOIL_NAMES`), then the others.
    """
    cols = ["alpha", "cl", "cl_pressure", "cm"]
    data = [polar.alpha, polar.cl, polar.cl_pressure, polar.cm]
    if polar.cd is not None:
        cols.append("cd")
        data.append(polar.cd)
    for name, values in _xfoil_extras(polar):
        cols.append(name)
        data.append(values)
    if polar.confidence is not None:
        cols.append("confidence")
        data.append(polar.confidence)
    if names == "xfoil":
        order = [c for c in XFOIL_NAMES if c in cols]
        data = [data[cols.index(c)] for c in order]
        cols = [XFOIL_NAMES[c] for c in order]
    rows = [",".join(cols)]
    for k in range(len(polar.alpha)):
        rows.append(",".join("" if math.isnan(float(c[k])) else repr(float(c[k])) for c in data))
    return "\n".join(rows) + "\n"


def plot_target(text: str, option: str = "--plot") -> tuple[Path, str]:
    """The file ``option`` (``--plot``, ``--plot-polar``) writes and its format, checked first.

    A name without a suffix gets ``.png`` (what matplotlib would write, now also what is
    reported); a suffix matplotlib cannot write, a path that is not a regular file (device,
    FIFO, directory, link), or a parent that is not a writable directory is refused with one
    line (:func:`morphq._output.check_output`).
    """
    from matplotlib.figure import Figure

    from morphq._output import check_output, check_path_text

    path = check_path_text(text, option)  # "" is refused, not read as "."
    formats = Figure().canvas.get_supported_filetypes()
    if not path.suffix and not os.path.lexists(path):
        path = path.with_name(path.name + ".png")
    path = check_output(path, option, formats=formats)
    return path, path.suffix.lower().lstrip(".")


#: The resolution of ``--plot`` and ``--plot-polar`` figures (dots per inch).
PLOT_DPI = 150


def save_figure(fig: Any, path: Path, fmt: str, what: str = "--plot") -> None:
    """Write ``fig`` to ``path`` as ``fmt`` at :data:`PLOT_DPI`, atomically, by morphq's figure
    writer (:func:`morphq.plotting.writing.write_figure`: a failed write, a full device, leaves
    nothing half written in place of a regular file, and its one line names the option ``what``
    and the path)."""
    from morphq.plotting.writing import write_figure

    write_figure(fig, path, fmt, PLOT_DPI, what=what)


def write_learned_shapes(
    ctl: Any, directory: str | Path, before_move: Callable[[], object] | None = None
) -> list[Path]:
    """``morphq export RUN --shapes DIR``: each goal's learned shapes as Selig files.

    A goal's learned shapes are the nodes of its last level that meet its goal range (the
    shapes its controller morphs to); ``index.csv`` lists each file with its goal, state, cl
    and cm. Written with the run's aerodynamic model (panels, trailing edge, NACA style), all
    or none; ``before_move`` is called once they are staged, before they are moved into place
    (the controller the command also writes: if it fails, no shape is written).
    """
    import numpy as np

    from morphq.aero.exchange import write_shapes
    from morphq.airfoil.problem import full_parameters

    rows: list[Any] = []
    stems: list[str] = []
    table: dict[str, list[float]] = {"goal": [], "cl": [], "cm": []}
    for k, goal in enumerate(ctl.goals):
        last = goal.levels[-1]
        for i in np.flatnonzero(last.goal):
            rows.append(full_parameters(last.nodes[i : i + 1], ctl.config.problem)[0])
            stems.append(f"goal_{k:03d}_node_{int(i):05d}")
            table["goal"].append(float(k))
            table["cl"].append(float(last.cl[i]))
            table["cm"].append(float(last.cm[i]))
    params = np.array(rows).reshape(-1, 4)
    return write_shapes(directory, params, ctl.config.aero, stems, table, before_move=before_move)


def write_final_shape(ctl: Any, state: Any, path: str) -> Path:
    """``morphq control ... --write-dat FILE``: the final shape of a morph as a Selig file
    (``FILE`` checked before the morph, :func:`morphq._output.check_output`)."""
    from morphq.aero.exchange import shape_name, shape_nodes, write_selig
    from morphq.airfoil.problem import full_parameters

    row = full_parameters([list(state)], ctl.config.problem)
    written = write_selig(path, shape_nodes(row, ctl.config.aero)[0], shape_name(row[0]))
    print(f"wrote {written}", file=sys.stderr)
    return written
