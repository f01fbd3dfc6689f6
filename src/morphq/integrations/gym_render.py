"""Pictures of :class:`morphq.integrations.gym.MorphingAirfoilEnv`: the airfoil and the node graph.

:func:`ansi_text` is the ``"ansi"`` mode's one line of text; :class:`Renderer` draws the frames.

One frame has two panels: on the left the current node's airfoil (the NACA 4-digit section of its
thickness, camber and camber position, drawn at its incidence; a plain box, a LearnerConfig's,
has no airfoil and gets a text panel instead), on the right the level's node graph in the first
two state axes (edges of the directional-neighbour table in grey, pseudogoals green, the path of
the episode so far in blue, the current node a red dot).

``"rgb_array"`` frames come from a matplotlib ``Figure`` on its own Agg canvas (no pyplot, no
window, no global state); ``"human"`` draws the same figure in a pyplot window when the backend is
interactive and only redraws it otherwise (a headless run stays silent). The figure and its
static artists (the edges, the goals) are built once per environment; a frame updates the
airfoil line, the path and the marker. This module is the only matplotlib user outside
:mod:`morphq.plotting` (which the integrations layer may not import).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from morphq.aero.naca import naca4_nodes
from morphq.airfoil.config import ExperimentConfig, ProblemConfig
from morphq.airfoil.problem import full_parameters
from morphq.learn.mdp import GridMDP

__all__ = ["RenderedEnv", "Renderer", "ansi_text"]


class RenderedEnv(Protocol):
    """What a rendering reads of an environment: its level, its graph and the episode so far.

    :class:`~morphq.integrations.gym_env.MorphingAirfoilEnv` is one; the renderer names this
    protocol, not the class, so that the env can import the renderer.
    """

    metadata: dict[str, Any]  # "render_fps": frames a second of the "human" mode

    @property
    def config(self) -> ExperimentConfig: ...
    @property
    def level(self) -> int: ...
    @property
    def mdp(self) -> GridMDP: ...
    @property
    def nodes(self) -> NDArray[np.float64]: ...
    @property
    def region(self) -> NDArray[np.float64]: ...
    @property
    def target(self) -> float: ...
    @property
    def goal_range(self) -> float: ...
    @property
    def node(self) -> int | None: ...
    @property
    def path(self) -> list[int]: ...
    @property
    def steps(self) -> int: ...


#: Figure size in inches and resolution: frames are 720 x 320 pixels.
FIGSIZE = (7.2, 3.2)
DPI = 100


def ansi_text(env: RenderedEnv) -> str:
    """The ``"ansi"`` rendering: one line naming the level, step, node, its state and value."""
    if env.node is None:
        return f"level {env.level}: not reset"
    s = env.node
    axes = ", ".join(
        f"{name}={v:.6g}" for name, v in zip(env.config.problem.state, env.nodes[s], strict=True)
    )
    what = env.config.goal.coefficient
    tag = " (pseudogoal)" if env.mdp.goal[s] else ""
    return (
        f"level {env.level} step {env.steps}: node {s} ({axes}) {what} = "
        f"{env.mdp.values[s]:.6g}, goal {env.target:g} +- {env.goal_range:g}{tag}\n"
    )


def _interactive_backend() -> bool:
    import matplotlib

    backend = matplotlib.get_backend().lower()
    return not (backend in {"agg", "pdf", "ps", "svg", "cairo", "template"} or "inline" in backend)


class Renderer:
    """The figure of one environment, updated frame by frame.

    Parameters
    ----------
    env : RenderedEnv
        The environment to draw (its nodes, neighbour table, goals and configuration).
    human : bool
        Draw into a pyplot window (``render_mode="human"``) instead of an off-screen canvas.
    """

    def __init__(self, env: RenderedEnv, human: bool = False) -> None:
        self.env = env
        self.human = human
        if human:
            import matplotlib.pyplot as plt

            self.fig = plt.figure(figsize=FIGSIZE, dpi=DPI)
        else:
            from matplotlib.backends.backend_agg import FigureCanvasAgg
            from matplotlib.figure import Figure

            self.fig = Figure(figsize=FIGSIZE, dpi=DPI)
            FigureCanvasAgg(self.fig)
        self._airfoil = isinstance(env.config.problem, ProblemConfig)  # axes an airfoil's
        self.ax_foil, self.ax_graph = self.fig.subplots(1, 2, width_ratios=[1.0, 1.0])
        self._build_graph()
        self._build_foil()
        self.fig.subplots_adjust(left=0.07, right=0.98, bottom=0.16, top=0.88, wspace=0.28)

    # ------------------------------------------------------------------ static parts

    def _xy(self, rows: NDArray[np.float64]) -> NDArray[np.float64]:
        x = np.asarray(rows, dtype=np.float64)
        if x.shape[1] == 1:
            return np.column_stack([x[:, 0], np.zeros(x.shape[0])])
        return x[:, :2]

    def _build_graph(self) -> None:
        from matplotlib.collections import LineCollection

        env, ax = self.env, self.ax_graph
        xy = self._xy(env.nodes)
        nb = env.mdp.neighbors
        src, act = np.nonzero(nb >= 0)
        segments = np.stack([xy[src], xy[nb[src, act]]], axis=1)
        ax.add_collection(LineCollection(list(segments), colors="0.82", linewidths=0.5, zorder=1))
        goal = env.mdp.goal
        ax.scatter(*xy[~goal].T, s=4, c="0.45", zorder=2, linewidths=0)
        ax.scatter(*xy[goal].T, s=9, c="tab:green", zorder=3, linewidths=0, label="pseudogoal")
        (self._path,) = ax.plot([], [], "-", color="tab:blue", lw=1.2, zorder=4)
        (self._here,) = ax.plot([], [], "o", color="tab:red", ms=6, zorder=5)
        state = env.config.problem.state
        ax.set_xlabel(state[0] if len(state) > 0 else "x0")
        ax.set_ylabel(state[1] if len(state) > 1 else "")
        lo, hi = env.region
        pad = 0.02 * (hi - lo)
        ax.set_xlim(lo[0] - pad[0], hi[0] + pad[0])
        if lo.size > 1:
            ax.set_ylim(lo[1] - pad[1], hi[1] + pad[1])
        # above the panel, beside the title: the nodes fill the panel
        ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), fontsize=7, frameon=False,
                  borderaxespad=0.1)  # fmt: skip
        ax.tick_params(labelsize=7)
        self._title = ax.set_title("", fontsize=8, loc="left")

    def _build_foil(self) -> None:
        ax = self.ax_foil
        if self._airfoil:
            (self._foil,) = ax.plot([], [], "-", color="k", lw=1.2)
            ax.axhline(0.0, color="0.85", lw=0.6, zorder=0)
            ax.set_xlim(-0.05, 1.05)
            ax.set_ylim(-0.3, 0.3)
            ax.set_aspect("equal")
            ax.set_xlabel("x / c")
            ax.tick_params(labelsize=7)
        else:
            ax.set_axis_off()
        self._text = ax.set_title("", fontsize=8)

    # ------------------------------------------------------------------ one frame

    def _update(self) -> None:
        env = self.env
        node = env.node
        xy = self._xy(env.nodes)
        if node is None:
            self._here.set_data([], [])
            self._path.set_data([], [])
            self._title.set_text(f"level {env.level}: not reset")
            if self._airfoil:
                self._foil.set_data([], [])
            return
        path = xy[np.asarray(env.path, dtype=np.int64)]
        self._path.set_data(path[:, 0], path[:, 1])
        self._here.set_data([xy[node, 0]], [xy[node, 1]])
        tag = " (pseudogoal)" if env.mdp.goal[node] else ""
        self._title.set_text(f"level {env.level}, step {env.steps}: node {node}{tag}")
        value = float(env.mdp.values[node])
        what = env.config.goal.coefficient
        head = f"{what} = {value:.4f}, goal {env.target:g} +- {env.goal_range:g}"
        if self._airfoil:
            t, m, p, alpha = full_parameters(env.nodes[node : node + 1], env.config.problem)[0]
            xz = naca4_nodes(np.array([[t, m, p]]) / 100.0, 80, False)[0]
            a = np.deg2rad(alpha)
            # drawn at its incidence: the chord turned nose up by alpha about the quarter chord
            x0 = xz[:, 0] - 0.25
            xr = 0.25 + x0 * np.cos(a) + xz[:, 1] * np.sin(a)
            zr = -x0 * np.sin(a) + xz[:, 1] * np.cos(a)
            self._foil.set_data(xr, zr)
            self._text.set_text(
                f"NACA t={t:.2f}% m={m:.2f}% p={p:.0f}% alpha={alpha:.2f} deg\n{head}"
            )
        else:
            self._text.set_text(
                "\n".join(
                    [
                        *(
                            f"{name} = {v:.5g}"
                            for name, v in zip(
                                env.config.problem.state, env.nodes[node], strict=True
                            )
                        ),
                        head,
                    ]
                )
            )

    def rgb_array(self) -> NDArray[np.uint8]:
        """The current frame, shape (320, 720, 3), dtype uint8."""
        self._update()
        self.fig.canvas.draw()
        buf = np.asarray(self.fig.canvas.buffer_rgba())  # type: ignore[attr-defined]
        return np.array(buf[..., :3], dtype=np.uint8)

    def show(self) -> None:
        """Draw the current frame in the window (``render_mode="human"``)."""
        self._update()
        if _interactive_backend():
            import matplotlib.pyplot as plt

            plt.figure(self.fig.number)
            plt.pause(1.0 / float(self.env.metadata["render_fps"]))
        else:
            self.fig.canvas.draw()

    def close(self) -> None:
        """Release the figure (and close its window)."""
        if self.human:
            import matplotlib.pyplot as plt

            plt.close(self.fig)

    @staticmethod
    def frame_shape() -> tuple[int, int, int]:
        """(height, width, 3) of an ``rgb_array`` frame."""
        return (round(FIGSIZE[1] * DPI), round(FIGSIZE[0] * DPI), 3)
