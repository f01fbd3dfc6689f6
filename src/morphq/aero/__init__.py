"""Aerodynamic models: NACA 4- and 5-digit geometry, two inviscid panel methods (constant-strength
doublet, linear-strength vortex), XFOIL.

The learner's interface is :func:`make_model`, :class:`AeroModel` and :class:`Coefficients`
(:mod:`morphq.aero.model`). Geometry is :mod:`morphq.aero.naca`, :mod:`morphq.aero.naca5` and
:mod:`morphq.aero.coords` (Selig/Lednicer files, checked) with :mod:`morphq.aero.repanel` (resplining), the doublet
method :mod:`morphq.aero.panels`, the vortex method :mod:`morphq.aero.vortex`, the XFOIL driver
:mod:`morphq.aero.xfoil`. Names are imported lazily so that ``import morphq.aero`` is cheap.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

#: public name -> module that defines it
_EXPORTS: dict[str, str] = {
    "AeroModel": "morphq.aero.model",
    "AeroAccuracyWarning": "morphq.aero.validity",
    "Coefficients": "morphq.aero.model",
    "make_model": "morphq.aero.model",
    "section_polar": "morphq.aero.polar",
    "SectionPolar": "morphq.aero.polar",
    "read_coordinates": "morphq.aero.coords",
    "repanel": "morphq.aero.repanel",
    "Airfoil": "morphq.aero.coords",
    "validate_params": "morphq.aero.model",
    "naca4_coordinates": "morphq.aero.naca",
    "naca5_coordinates": "morphq.aero.naca5",
    "SectionSolution": "morphq.aero.solution",
    "solve_doublet": "morphq.aero.panels",
    "PanelSolution": "morphq.aero.panels",
    "solve_vortex": "morphq.aero.vortex",
    "VortexSolution": "morphq.aero.vortex",
}

__all__ = [
    "AeroAccuracyWarning",
    "AeroModel",
    "Airfoil",
    "Coefficients",
    "PanelSolution",
    "SectionPolar",
    "SectionSolution",
    "VortexSolution",
    "make_model",
    "naca4_coordinates",
    "naca5_coordinates",
    "read_coordinates",
    "repanel",
    "section_polar",
    "solve_doublet",
    "solve_vortex",
    "validate_params",
]

if TYPE_CHECKING:  # pragma: no cover
    from morphq.aero.coords import Airfoil, read_coordinates
    from morphq.aero.model import AeroModel, Coefficients, make_model, validate_params
    from morphq.aero.naca import naca4_coordinates
    from morphq.aero.naca5 import naca5_coordinates
    from morphq.aero.panels import PanelSolution, solve_doublet
    from morphq.aero.polar import SectionPolar, section_polar
    from morphq.aero.repanel import repanel
    from morphq.aero.solution import SectionSolution
    from morphq.aero.validity import AeroAccuracyWarning
    from morphq.aero.vortex import VortexSolution, solve_vortex


def __getattr__(name: str) -> Any:
    try:
        module = _EXPORTS[name]
    except KeyError:
        raise AttributeError(f"module 'morphq.aero' has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
