"""The animation of a flight: the airfoil morphing, its coefficients against the requirement,
and the path on the node graph (``morphq fly --animate``).

Three panels, one frame per shape of the flight (``frames_per_move`` in-between frames blend
the geometry of two successive shapes):

- **the section** at the current shape, drawn from the real NACA 4-digit geometry
  (:func:`morphq.aero.naca.naca4_coordinates`) and rotated by its angle of attack, the free
  stream arriving from the left; the previous shape of the segment is drawn faint;
- **the node graph** of the learned goal in force: its levels' nodes (level 1 grey, finer
  levels darker and smaller), level 1's neighbour edges, the path so far (policy moves solid,
  hand-overs dashed, search moves dotted) and the current shape; for more than two state axes
  the first two are shown;
- **the coefficient trace**: cl (and cm, on a second axis, when it is required) at every
  shape so far, with the requirement in force as a step line and its tolerance band.

Frames are drawn by updating artists, not by redrawing axes, so a 5-segment flight of some
60 moves renders in a few seconds.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

__all__ = ["FlightAnimation", "flight_animation", "save_animation", "section_outline"]

_LEVEL_COLOURS = ("#b0b0b0", "#5b8cc9", "#1f3f7a", "#0b1f3f")
#: The section's parameters an airfoil's problem holds (a user's objective's problem has none).
_SECTION_PARAMETERS = ("thickness", "camber", "camber_pos", "incidence")


def section_outline(
    state: dict[str, float], fixed: dict[str, float], panels: int = 100
) -> NDArray[np.float64]:
    """The section outline (x, z) in chord units, rotated by the angle of attack about c/4.

    ``state`` and ``fixed`` give thickness, camber, camber_pos and incidence (% chord, deg).
    """
    from morphq.aero.naca import naca4_coordinates

    p = {**fixed, **state}
    xy = naca4_coordinates(p["thickness"], p["camber"], p["camber_pos"], panels=panels)
    a = -math.radians(p["incidence"])  # nose up: rotate clockwise in the (x, z) plane
    x, z = xy[:, 0] - 0.25, xy[:, 1]
    out: NDArray[np.float64] = np.stack(
        [0.25 + x * math.cos(a) - z * math.sin(a), x * math.sin(a) + z * math.cos(a)], axis=1
    )
    return out


def flight_animation(
    flight: Any,
    controller: Any,
    *,
    labels: Sequence[str] | None = None,
    frames_per_move: int = 3,
    figsize: tuple[float, float] = (10.0, 6.0),
    dpi: int = 80,
) -> FlightAnimation:
    """Build the animation of a :class:`morphq.learn.control.flight.Flight`.

    Parameters
    ----------
    flight : Flight
    controller : MorphController
        The controller that flew it (for the node graphs and the fixed parameters).
    labels : sequence of str, optional
        Segment labels (default 1, 2, ...).
    frames_per_move : int
        Frames per move (>= 1); the in-between frames blend the outline.
    figsize, dpi
        Figure size (inches) and resolution.

    Returns
    -------
    FlightAnimation
        Its frames; ``.save(path, fps)`` writes a .gif or .mp4, ``.render(k)`` draws frame k.
    """
    names = list(flight.state_names)
    problem = controller.config.problem
    airfoil = all(hasattr(problem, k) for k in _SECTION_PARAMETERS)
    m = flight.states.shape[0]
    labels = (
        list(labels) if labels is not None else [str(k + 1) for k in range(len(flight.segments))]
    )
    seg_goal = [controller.nearest_goal(s.requirement) for s in flight.segments]
    if airfoil:
        fixed = {k: float(getattr(problem, k)) for k in _SECTION_PARAMETERS}
        outlines = [
            section_outline(dict(zip(names, row, strict=True)), fixed) for row in flight.states
        ]
    else:  # a user's objective on its own axes: no section to draw, its state instead
        outlines = [np.zeros((1, 2))] * m

    fig = Figure(figsize=figsize, dpi=dpi, layout="constrained")
    grid = fig.add_gridspec(2, 2, height_ratios=[1.0, 1.0], width_ratios=[1.3, 1.0])
    ax_sec = fig.add_subplot(grid[0, 0])
    ax_graph = fig.add_subplot(grid[:, 1])
    ax_tr = fig.add_subplot(grid[1, 0])
    if airfoil:
        prev_line, sec_line, sec_fill, title = _section_panel(ax_sec)
        state_lines: list[Any] = []
    else:
        title, state_lines = _state_panel(ax_sec, names, controller)
        ax_sec.set_xlim(0, max(1, m - 1))
    i0, i1 = _graph_axes(ax_graph, names, controller)
    draw_graph = _graph_drawer(ax_graph, controller, i0, i1, two_axes=len(names) > 1)
    xs = flight.states[:, i0]
    ys = flight.states[:, i1] if len(names) > 1 else np.zeros(m)
    (path_line,) = ax_graph.plot([], [], color="#d9480f", lw=1.4, zorder=10)
    (cur_pt,) = ax_graph.plot([], [], "o", color="#d9480f", ms=7, mec="k", zorder=11)
    idx = np.arange(m)
    val, tr_line, tr2_line = _trace_panel(ax_tr, flight, controller, idx)

    fpm = max(1, int(frames_per_move))
    frames = [(0, 1.0)] + [(i, f / fpm) for i in range(1, m) for f in range(1, fpm + 1)]
    scaled = (flight.states - controller.lower) / np.maximum(
        controller.upper - controller.lower, 1e-300
    )
    if airfoil:
        dynamic = [prev_line, sec_line, sec_fill, path_line, cur_pt, tr_line, title]
    else:
        dynamic = [*state_lines, path_line, cur_pt, tr_line, title]
    if tr2_line is not None:
        dynamic.append(tr2_line)
    for a in dynamic:
        a.set_animated(True)

    def update(frame: int) -> int:
        """Set the dynamic artists for ``frame``; return the learned goal shown on the graph."""
        i, frac = frames[frame]
        k = int(flight.segment[i])
        if airfoil:
            prev = outlines[i - 1] if i > 0 else outlines[i]
            shape = prev + frac * (outlines[i] - prev)
            prev_line.set_data(prev[:, 0], prev[:, 1])
            sec_line.set_data(shape[:, 0], shape[:, 1])
            sec_fill.set_xy(shape)
        for a, line in enumerate(state_lines):
            line.set_data(idx[: i + 1], scaled[: i + 1, a])
        done = i if frac >= 1.0 else i - 1
        px = np.append(xs[: done + 1], xs[done] + frac * (xs[i] - xs[done]) if frac < 1 else [])
        py = np.append(ys[: done + 1], ys[done] + frac * (ys[i] - ys[done]) if frac < 1 else [])
        path_line.set_data(px, py)
        cur_pt.set_data([px[-1]], [py[-1]])
        tr_line.set_data(idx[: i + 1], val[: i + 1])
        if tr2_line is not None:
            tr2_line.set_data(idx[: i + 1], flight.cm[: i + 1])
        title.set_text(_frame_title(flight, names, labels, i, k))
        return seg_goal[k]

    return FlightAnimation(fig, frames, update, draw_graph, dynamic)


def _frame_title(flight: Any, names: Sequence[str], labels: Sequence[str], i: int, k: int) -> str:
    """The section panel's title at shape ``i`` of segment ``k``: requirement, level, state."""
    m = flight.states.shape[0]
    st = ", ".join(f"{n} {v:.2f}" for n, v in zip(names, flight.states[i], strict=True))
    req = ", ".join(f"{c} = {v:g}" for c, v in flight.segments[k].requirement.items())
    mark = ""
    if i == m - 1 or (i + 1 < m and flight.segment[i + 1] != k):
        mark = "  reached" if flight.segments[k].reached else "  NOT reached"
    values = ", ".join(
        f"{name} {getattr(flight, slot)[i]:.4f}" for name, slot in _coefficients(flight)
    )
    return (
        f"segment {labels[k]}: {req}   level {flight.level[i]} ({flight.kinds[i]}){mark}\n"
        f"{st}   {values}"
    )


def _coefficients(flight: Any) -> tuple[tuple[str, str], ...]:
    """(name shown, slot) of the flight's coefficients: ``cl`` and ``cm`` for an airfoil's run,
    a user's objective's own name(s) for its run (riding in the ``cl`` slot)."""
    return tuple(flight.segments[0].coefficient_slots)


def _state_panel(ax: Any, names: Sequence[str], controller: Any) -> tuple[Any, list[Any]]:
    """The top-left panel of a run with no airfoil section (a user's objective): each state
    axis against the move, scaled to the domain; its title and one line per axis."""
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("move (whole flight)")
    ax.set_ylabel("state, scaled to the domain")
    lines = []
    for a, name in enumerate(names):
        lo, hi = float(controller.lower[a]), float(controller.upper[a])
        (line,) = ax.plot(
            [], [], "-o", color=f"C{a}", ms=2.5, lw=1.2, label=f"{name} ({lo:g} to {hi:g})"
        )
        lines.append(line)
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=7, borderaxespad=0.2)
    title = ax.set_title("", fontsize=9, loc="left")
    return title, lines


def _section_panel(ax: Any) -> tuple[Any, Any, Any, Any]:
    """Set up the section panel; its previous and current outline, the fill and the title."""
    ax.set_xlim(-0.08, 1.08)
    ax.set_ylim(-0.22, 0.22)
    ax.set_aspect("equal")
    ax.set_xlabel("x / c")
    ax.set_ylabel("z / c")
    ax.annotate(
        "", xy=(-0.02, 0.15), xytext=(-0.07, 0.15), arrowprops={"arrowstyle": "->", "color": "0.4"}
    )
    ax.text(-0.07, 0.175, "V", color="0.4", fontsize=8)
    (prev_line,) = ax.plot([], [], color="0.75", lw=1.0)
    (sec_line,) = ax.plot([], [], color="#1f3f7a", lw=1.8)
    sec_fill = ax.fill([0, 0], [0, 0], color="#5b8cc9", alpha=0.25)[0]
    title = ax.set_title("", fontsize=9, loc="left")
    return prev_line, sec_line, sec_fill, title


def _graph_axes(ax: Any, names: Sequence[str], controller: Any) -> tuple[int, int]:
    """Limits and labels of the node-graph panel; the two state axes it shows."""
    i0, i1 = 0, 1 if len(names) > 1 else 0
    lo, hi = controller.lower, controller.upper
    ax.set_xlim(lo[i0], hi[i0])
    if len(names) > 1:
        ax.set_ylim(lo[i1], hi[i1])
    from morphq.plotting._common import axis_label

    ax.set_xlabel(axis_label(names[i0]))  # units for an airfoil's axes, a user's own names
    if len(names) > 1:
        ax.set_ylabel(axis_label(names[i1]))
    return i0, i1


def _graph_drawer(ax: Any, controller: Any, i0: int, i1: int, *, two_axes: bool) -> Any:
    """``draw(gi)``: replace the graph panel's nodes and edges by those of learned goal ``gi``."""
    from matplotlib.collections import LineCollection

    artists: list[Any] = []

    def draw_graph(gi: int) -> None:
        for a in artists:
            a.remove()
        artists.clear()
        goal = controller.goals[gi]
        lev1 = goal.levels[0]
        segs = []
        for s in range(lev1.nodes.shape[0]):
            for t in lev1.neighbors[s]:
                if t > s:
                    segs.append([lev1.nodes[s, [i0, i1]], lev1.nodes[t, [i0, i1]]])
        lc = LineCollection(segs, colors="0.88", linewidths=0.5, zorder=0)
        ax.add_collection(lc)
        artists.append(lc)
        for j, lev in enumerate(goal.levels):
            size = (10.0, 5.0, 2.5, 1.5)[min(j, 3)]
            sc = ax.scatter(
                lev.nodes[:, i0],
                lev.nodes[:, i1] if two_axes else np.zeros(lev.nodes.shape[0]),
                s=size,
                color=_LEVEL_COLOURS[min(j, 3)],
                zorder=1 + j,
                label=f"level {j + 1} ({lev.nodes.shape[0]} nodes)",
            )
            artists.append(sc)
        req = ", ".join(f"{k} = {v:g}" for k, v in goal.requirement.items())
        artists.append(
            # above the panel: the nodes fill it, so any corner inside covers some
            ax.legend(
                loc="lower left",
                bbox_to_anchor=(0.0, 1.0),
                ncols=2,
                fontsize=7,
                title=f"learned {req}",
                title_fontsize=7,
                borderaxespad=0.2,
            )
        )

    return draw_graph


def _trace_panel(
    ax: Any, flight: Any, controller: Any, idx: NDArray[np.int64]
) -> tuple[NDArray[np.float64], Any, Any]:
    """The coefficient trace: the first coefficient's values, its line, and cm's line (or None).

    cl is traced (with cm on a second axis when cm is required too), or cm alone.
    """
    shown = {slot: name for name, slot in _coefficients(flight)}  # cl, cm or an objective's
    target = {  # the requirement in force at each shape, by slot (NaN: not required)
        slot: np.array([flight.segments[k].requirement.get(name, np.nan) for k in flight.segment])
        for slot, name in shown.items()
    }
    required_cm = bool(np.any(np.isfinite(target.get("cm", np.nan))))
    required_cl = bool(np.any(np.isfinite(target.get("cl", np.nan))))
    ax.set_xlim(0, max(1, idx.size - 1))
    ax.set_xlabel("move (whole flight)")
    slot = "cl" if required_cl or not required_cm else "cm"
    first = shown.get(slot, slot)
    val = flight.cl if slot == "cl" else flight.cm
    tgt = target[slot]
    tol = flight.segments[0].tolerances.get(first, controller.tolerance)
    span = [np.nanmin([val.min(), np.nanmin(tgt)]), np.nanmax([val.max(), np.nanmax(tgt)])]
    pad = 0.08 * (span[1] - span[0] + 1e-3)
    ax.set_ylim(span[0] - pad, span[1] + pad)
    ax.set_ylabel(first if first in ("cl", "cm") else f"objective value {first}")
    ax.step(idx, tgt, where="post", color="k", lw=1.0, ls="--", label=f"required {first}")
    ax.fill_between(idx, tgt - tol, tgt + tol, step="post", color="k", alpha=0.12, lw=0)
    (tr_line,) = ax.plot([], [], "-o", color="#1f3f7a", ms=2.5, lw=1.2, label=first)
    tr2_line = None
    if required_cm and slot == "cl":
        second = shown.get("cm", "cm")
        ax_cm = ax.twinx()
        w = controller.weight
        ax_cm.set_ylabel(second)
        cm_span = [
            min(flight.cm.min(), np.nanmin(target["cm"])),
            max(flight.cm.max(), np.nanmax(target["cm"])),
        ]
        cpad = 0.08 * (cm_span[1] - cm_span[0] + 1e-3)
        ax_cm.set_ylim(cm_span[0] - cpad, cm_span[1] + cpad)
        ax_cm.step(idx, target["cm"], where="post", color="#d9480f", lw=1.0, ls="--")
        ax_cm.fill_between(
            idx,
            target["cm"] - tol / w,
            target["cm"] + tol / w,
            step="post",
            color="#d9480f",
            alpha=0.10,
            lw=0,
        )
        (tr2_line,) = ax_cm.plot([], [], "-s", color="#d9480f", ms=2.5, lw=1.0, label=second)
    ax.legend(loc="lower right", fontsize=7)
    return val, tr_line, tr2_line


class FlightAnimation:
    """Frames of a flight animation, drawn by blitting (static panels drawn once per goal).

    ``render(frame)`` draws one frame onto the figure's Agg canvas; :meth:`save` writes them
    all through matplotlib's PillowWriter (.gif) or FFMpegWriter (.mp4).
    """

    def __init__(
        self,
        fig: Figure,
        frames: list[tuple[int, float]],
        update: Any,
        draw_graph: Any,
        dynamic: list[Any],
    ) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        self.fig = fig
        self.frames = frames
        self._update = update
        self._draw_graph = draw_graph
        self._dynamic = dynamic
        self.canvas = FigureCanvasAgg(fig)
        self._goal = -1
        self._background: Any = None

    def __len__(self) -> int:
        return len(self.frames)

    def render(self, frame: int) -> None:
        """Draw frame ``frame`` (static parts are redrawn only when the learned goal changes)."""
        goal = self._update(frame)
        if goal != self._goal or self._background is None:
            self._draw_graph(goal)
            self.canvas.draw()  # lays the figure out (constrained) and draws the static parts
            if self._background is None:
                self.fig.set_layout_engine("none")  # keep that layout for every frame
            self._background = self.canvas.copy_from_bbox(self.fig.bbox)
            self._goal = goal
        self.canvas.restore_region(self._background)
        for artist in self._dynamic:
            self.fig.draw_artist(artist)

    def rgba(self) -> bytes:
        """The current frame's pixels (RGBA, row-major)."""
        return bytes(self.canvas.buffer_rgba())

    def save_png(self, path: str | Path) -> None:
        """Save the current frame as a PNG (to look at it)."""
        from PIL import Image

        w, h = self.canvas.get_width_height()
        Image.frombuffer("RGBA", (w, h), self.rgba(), "raw", "RGBA", 0, 1).save(str(path))

    def save(self, path: str | Path, fps: int = 8) -> Path:
        """Write every frame to ``path`` (.gif or .mp4); see :func:`save_animation`."""
        return save_animation(self, path, fps=fps)


def save_animation(anim: FlightAnimation, path: str | Path, fps: int = 8) -> Path:
    """Write an animation to ``.gif`` (matplotlib's PillowWriter) or ``.mp4`` (FFMpegWriter).

    The file is written to a temporary name and moved into place when complete.

    Raises
    ------
    ValueError
        For another suffix, or ``.mp4`` without ffmpeg on the PATH.
    """
    import shutil

    from matplotlib.animation import FFMpegWriter, PillowWriter
    from PIL import Image

    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise ValueError(
            f"--animate {str(p)!r}: writing .mp4 needs ffmpeg on the PATH, which is not "
            "installed; write a .gif instead (needs nothing extra)"
        )
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"--animate takes a .gif or .mp4 file name, got {str(p)!r}")
    fig = anim.fig
    anim.render(0)  # lays the figure out before the writer reads its size
    w, h = anim.canvas.get_width_height()
    tmp = p.with_name(f".{p.stem}.part{p.suffix}")
    try:
        if suffix == ".gif":
            writer: Any = PillowWriter(fps=fps)
            writer.setup(fig, str(tmp), dpi=fig.dpi)

            def frame_image() -> Any:
                return Image.frombuffer("RGBA", (w, h), anim.rgba(), "raw", "RGBA", 0, 1)

            # one palette for every frame, from the last one (which shows every colour used):
            # remapping to it is ~30 times faster than quantising each frame on its own
            anim.render(len(anim) - 1)
            palette = frame_image().convert("RGB").quantize(128, Image.Quantize.FASTOCTREE)
            for k in range(len(anim)):
                anim.render(k)
                rgb = frame_image().convert("RGB")
                # PillowWriter.grab_frame appends each frame to _frames; finish() writes them
                writer._frames.append(rgb.quantize(palette=palette, dither=Image.Dither.NONE))
            writer.finish()
        else:
            writer = FFMpegWriter(fps=fps)
            writer.frame_format = "rgba"
            with writer.saving(fig, str(tmp), dpi=fig.dpi):
                for k in range(len(anim)):
                    anim.render(k)
                    writer._proc.stdin.write(anim.rgba())
        tmp.replace(p)
    finally:
        tmp.unlink(missing_ok=True)
    return p
