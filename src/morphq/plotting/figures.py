"""Every figure of one run, by file stem: what ``morphq plot RUN`` writes and the report shows."""

from __future__ import annotations

from collections.abc import Callable, Iterator

from matplotlib.figure import Figure

from morphq.plotting.source import Run, RunLike, as_run, greedy

__all__ = [
    "FIGURES",
    "figure_cost",
    "figure_makers",
    "iter_run_figures",
    "run_figures",
    "warm_up",
]

#: Figure file stems written for a run, with what each shows (Fig. 3 has one per transition).
FIGURES: dict[str, str] = {
    "fig1_generators": "Fig. 1: lattice, pseudo-random and Halton nodes in the run's box (2-D) "
    "and a cube (3-D), level 1's count, with their discrepancy",
    "fig2_neighbors": "Fig. 2: the directional neighbours of level 1's node nearest the "
    "domain's centre, and the cones of eqs. (2)-(3) that define them",
    "fig3_refinement_<j>to<j+1>": "Fig. 3: one refinement, level j to j + 1 (pseudogoals, region)",
    "fig5_learning": "Fig. 5: (a)-(c) success per level, then the final distribution of nodes",
    "fig6_policy_value": "Fig. 6: V and the greedy policy over all levels, final level zoomed",
    "fig6_paper_view": "Fig. 6 (a) as the paper reads it: -V and -|g - c|, the goal a ridge",
    "levels_policy_value": "V and the greedy policy of each level, in its own region",
    "coefficient": "the goal's coefficient over the domain from the nodes' values",
    "convergence": "both stopping tests (success and delta_pi) at each pause, per level",
}


#: CPU seconds each figure of a paper run takes to draw and write in a worker (dpi 150,
#: measured with ``benchmarks/bench_plot.py``): only the order in which ``morphq plot`` shares
#: them out (:func:`figure_cost`), so rough is enough.
_SECONDS = {
    "levels_policy_value": 1.0,
    "fig6_policy_value": 0.75,
    "fig1_generators": 0.7,
    "convergence": 0.65,
    "fig5_learning": 0.5,
    "fig6_paper_view": 0.45,
    "fig3_refinement": 0.33,
    "coefficient": 0.3,
    "fig2_neighbors": 0.2,
}


def figure_cost(stem: str) -> float:
    """The expected seconds of the run figure ``stem`` (the dearest are drawn first)."""
    key = stem.rsplit("_", 1)[0] if stem.startswith("fig3_") else stem
    return _SECONDS.get(key, 0.5)


def warm_up(run: RunLike) -> None:
    """Compute once what most of a run's figures need before they are shared out over forked
    workers (:func:`morphq.plotting.writing.write_figures`), rather than once per worker: each
    level's greedy policy (:func:`morphq.plotting.source.greedy`)."""
    for level in as_run(run).levels:
        greedy(level)


def run_figures(run: RunLike, on_figure: Callable[[str], None] | None = None) -> dict[str, Figure]:
    """Every figure of a run, keyed by file stem (see :data:`FIGURES`), in that order.

    ``on_figure(stem)`` is called after each figure is drawn (progress display).
    """
    out: dict[str, Figure] = {}
    for stem, fig in iter_run_figures(run):
        out[stem] = fig
        if on_figure is not None:
            on_figure(stem)
    return out


def iter_run_figures(run: RunLike) -> Iterator[tuple[str, Figure]]:
    """The figures of :func:`run_figures` one at a time, each drawn when asked for."""
    for stem, make in figure_makers(run):
        yield stem, make()


def figure_makers(run: RunLike) -> list[tuple[str, Callable[[], Figure]]]:
    """Each figure of a run as (file stem, a function that draws it), in :data:`FIGURES` order:
    what :func:`iter_run_figures` draws, for a caller that draws them elsewhere (in parallel,
    :func:`morphq.plotting.writing.write_figures`)."""
    import functools

    from morphq.plotting.coefficient import figure_coefficient
    from morphq.plotting.learning import figure_convergence, figure_learning
    from morphq.plotting.refinement import figure_refinement
    from morphq.plotting.values import figure_levels, figure_paper_view, figure_values

    run = as_run(run)
    out: list[tuple[str, Callable[[], Figure]]] = [
        ("fig1_generators", functools.partial(figure_run_generators, run)),
        ("fig2_neighbors", functools.partial(figure_run_neighbors, run)),
    ]
    for j in range(1, len(run.levels)):
        out.append((f"fig3_refinement_{j}to{j + 1}", functools.partial(figure_refinement, run, j)))
    makers: list[tuple[str, Callable[[Run], Figure]]] = [
        ("fig5_learning", figure_learning),
        ("fig6_policy_value", figure_values),
        ("fig6_paper_view", figure_paper_view),
        ("levels_policy_value", figure_levels),
        ("coefficient", figure_coefficient),
        ("convergence", figure_convergence),
    ]
    out.extend((stem, functools.partial(make, run)) for stem, make in makers)
    return out


def figure_run_generators(run: RunLike) -> Figure:
    """Fig. 1 in the run's box with level 1's node count (the run's generator included)."""
    run = as_run(run)
    from morphq.plotting.nodes import figure_generators

    methods = ["lattice", "random", "halton"]
    if run.config.grid.method not in methods:
        methods.append(run.config.grid.method)
    n = int(run.levels[0].nodes.shape[0])
    lo, hi = run.domain
    if lo.size < 2:  # a one-axis state: Fig. 1 in the unit square and cube
        lo, hi = lo.repeat(2) * 0.0, hi.repeat(2) * 0.0 + 1.0
        return figure_generators(n, lo, hi, methods=methods, seed=run.seed)
    return figure_generators(n, lo, hi, methods=methods, seed=run.seed, axes=run.state)


def figure_run_neighbors(run: RunLike) -> Figure:
    """Fig. 2 on the run's level-1 nodes, for the node nearest the domain's centre, with the
    neighbour table level 1 learned on (saved with the run: the table of its nodes in the
    domain, not computed again)."""
    run = as_run(run)
    import numpy as np

    from morphq.plotting.nodes import figure_neighbors

    lo, hi = run.domain
    nodes = run.levels[0].nodes
    if lo.size < 2:
        fig = Figure(figsize=(6, 2), layout="constrained")
        fig.text(0.5, 0.5, "Fig. 2 needs a state of two axes or more", ha="center")
        return fig
    z = (nodes - lo) / (hi - lo)
    node = int(np.argmin(((z - 0.5) ** 2).sum(axis=1)))
    return figure_neighbors(nodes, lo, hi, node, axes=run.state, table=run.levels[0].neighbors)
