"""Figures of morphq, one module per figure of the paper (all return Matplotlib Figures).

- :mod:`~morphq.plotting.nodes`: Fig. 1 (point generators) and Fig. 2 (directional neighbours);
- :mod:`~morphq.plotting.refinement`: Fig. 3 (one multiresolution refinement);
- :mod:`~morphq.plotting.learning`: Fig. 5 (success per level, nodes by level);
- :mod:`~morphq.plotting.values`: Fig. 6 (value function and greedy policy);
- :mod:`~morphq.plotting.coefficient`: the goal's coefficient over the domain;
- :mod:`~morphq.plotting.study`: figures across the seeds of a study;
- :mod:`~morphq.plotting.aero`: an analysed airfoil section;
- :mod:`~morphq.plotting.figures`: every figure of a run, by file stem;
- :mod:`~morphq.plotting.report`: the self-contained HTML report.

Run data are read only through :func:`morphq.plotting.source.as_run`. The figure functions
below are importable from here (``from morphq.plotting import figure_learning``), loaded on
first use so that ``import morphq.plotting`` does not load Matplotlib.
"""

from __future__ import annotations

from importlib import import_module as _import_module

#: public name -> the module of this package that defines it
_EXPORTS: dict[str, str] = {
    **dict.fromkeys(("figure_generators", "figure_neighbors", "plot_neighbors"), "nodes"),
    **dict.fromkeys(("figure_refinement", "refinement_figures"), "refinement"),
    **dict.fromkeys(
        (
            "figure_learning",
            "figure_convergence",
            "plot_level_success",
            "plot_level_policy_change",
            "plot_nodes",
        ),
        "learning",
    ),
    **dict.fromkeys(
        (
            "figure_values",
            "figure_levels",
            "figure_paper_view",
            "plot_value_function",
            "plot_policy",
        ),
        "values",
    ),
    **dict.fromkeys(("figure_coefficient", "plot_coefficient", "plot_potential"), "coefficient"),
    **dict.fromkeys(
        ("figure_study_success", "figure_study_distributions", "study_figures"), "study"
    ),
    **dict.fromkeys(("plot_section", "plot_polar"), "aero"),
    **dict.fromkeys(("flight_animation", "save_animation"), "morph"),
    **dict.fromkeys(("run_figures", "iter_run_figures"), "figures"),
    **dict.fromkeys(("as_run", "read_study"), "source"),
    "build_report": "report",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(_import_module(f"{__name__}.{_EXPORTS[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(__all__) | {n for n in globals() if n.startswith("__")})
