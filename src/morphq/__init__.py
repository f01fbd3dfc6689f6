"""morphq: multiresolution Q-learning on quasi-random grids for a morphing airfoil.

An implementation of Lampton, Valasek & Kumar (2011), "Multiresolution state-space
discretization for Q-Learning with pseudorandomized discretization", J. Control Theory Appl.
9(3):431-439, with a constant-strength doublet panel method (Katz & Plotkin 2001) as the
environment. The project's definition of the algorithm is ``shared/METHOD.md``, restated in
``docs/theory.md``.

The public names below are imported lazily, so that ``import morphq`` (and the command line)
stays fast and does not load numba, scipy or matplotlib until they are used.
"""

from __future__ import annotations

from importlib import import_module as _import_module
from typing import TYPE_CHECKING as _TYPE_CHECKING
from typing import Any as _Any

from morphq._version import __version__

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    # aerodynamic model (morphq.aero)
    "AeroModel": "morphq.aero.model",
    "Coefficients": "morphq.aero.model",
    "make_model": "morphq.aero.model",
    # grids and neighbours (morphq.grid)
    "sample_nodes": "morphq.grid.points",
    "directional_neighbors": "morphq.grid.neighbors",
    "nearest_nodes": "morphq.grid.nearest",
    # the generic learner (morphq.learn)
    "learn": "morphq.learn.driver",
    "LearnerConfig": "morphq.learn.config",
    "ExperimentResult": "morphq.learn.records",
    "LevelResult": "morphq.learn.records",
    "HierarchicalController": "morphq.learn.controller",
    "value_iteration": "morphq.learn.value_iteration",
    # the paper's problem (morphq.airfoil)
    "ExperimentConfig": "morphq.airfoil.config",
    "run_experiment": "morphq.airfoil.problem",
    # configurations, run directories, tuning (morphq.experiment)
    "load_config": "morphq.experiment.config",
    "load_result": "morphq.experiment.results",
    "write_run": "morphq.experiment.store.write",
    "tune_nodes": "morphq.experiment.studies.tuning",
    # Gymnasium environment (morphq.integrations.gym needs gymnasium)
    "MorphingAirfoilEnv": "morphq.integrations.gym",
}

__all__ = [
    "AeroModel",
    "Coefficients",
    "ExperimentConfig",
    "ExperimentResult",
    "HierarchicalController",
    "LearnerConfig",
    "LevelResult",
    "MorphingAirfoilEnv",
    "__version__",
    "directional_neighbors",
    "learn",
    "load_config",
    "load_result",
    "make_model",
    "nearest_nodes",
    "run_experiment",
    "sample_nodes",
    "tune_nodes",
    "value_iteration",
    "write_run",
]

if _TYPE_CHECKING:  # pragma: no cover - for type checkers and IDEs only
    from morphq.aero.model import AeroModel, Coefficients, make_model
    from morphq.airfoil.config import ExperimentConfig
    from morphq.airfoil.problem import run_experiment
    from morphq.experiment.config import load_config
    from morphq.experiment.results import load_result
    from morphq.experiment.store.write import write_run
    from morphq.experiment.studies.tuning import tune_nodes
    from morphq.grid.nearest import nearest_nodes
    from morphq.grid.neighbors import directional_neighbors
    from morphq.grid.points import sample_nodes
    from morphq.integrations.gym import MorphingAirfoilEnv
    from morphq.learn.config import LearnerConfig
    from morphq.learn.controller import HierarchicalController
    from morphq.learn.driver import learn
    from morphq.learn.records import ExperimentResult, LevelResult
    from morphq.learn.value_iteration import value_iteration


assert set(__all__) == {"__version__", *_EXPORTS}, "keep __all__ and _EXPORTS in step"


def __getattr__(name: str) -> _Any:
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'morphq' has no attribute {name!r}") from None
    value = getattr(_import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The public names and the module's dunders (no helper imports, no loaded submodule)."""
    dunders = {n for n in globals() if n.startswith("__") and n.endswith("__")}
    return sorted(dunders | set(__all__))
