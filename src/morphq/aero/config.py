"""The aerodynamic model's configuration and the airfoil's parameters (the ``[aero]`` table).

The airfoil state is ``(thickness %c, max camber %c, location of max camber %c, angle of
attack deg)``; :data:`PARAMETER_LIMITS` gives the range the NACA geometry and the panel method
accept for each.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from morphq._validate import check_choice, check_int, check_range

__all__ = [
    "NACA_STYLES",
    "NCRIT_RANGE",
    "PARAMETERS",
    "PARAMETER_LIMITS",
    "VISCOUS_MODELS",
    "AeroConfig",
    "AeroModelName",
]

#: The models that run a viscous analysis (``reynolds > 0``), and so take Ncrit and forced
#: transition.
VISCOUS_MODELS = ("xfoil", "neuralfoil")

#: The e^n amplification ratio's allowed range (XFOIL's ``VPAR N``, NeuralFoil's ``n_crit``).
NCRIT_RANGE = (0.01, 30.0)

#: The airfoil's four shape/flight parameters, in the canonical order of a full state
#: ``(thickness %c, max camber %c, location of max camber %c, angle of attack deg)``.
PARAMETERS: tuple[str, ...] = ("thickness", "camber", "camber_pos", "incidence")

#: Allowed range of each parameter (low, high, low_open): thickness in [0.01, 40] % chord,
#: camber in [0, 9.5] % chord, camber position in [10, 90] % chord, incidence in [-30, 30] deg.
#: Thinner sections are refused: the panel solvers lose their digits to rounding below about
#: 1e-7 % (cl = 1.16 instead of 0.22 at 1e-12 %), and 0.01 % keeps a 10^5 margin (docs/aero.md).
PARAMETER_LIMITS: dict[str, tuple[float, float, bool]] = {
    "thickness": (0.01, 40.0, False),
    "camber": (0.0, 9.5, False),
    "camber_pos": (10.0, 90.0, False),
    "incidence": (-30.0, 30.0, False),
}

AeroModelName = Literal["doublet", "vortex", "xfoil", "neuralfoil"]

#: How a NACA section is built: "standard" (NACA's definition, thickness normal to the mean
#: line, cosine-spaced nodes; :mod:`morphq.aero.naca`) or "xfoil" (XFOIL's ``NACA`` command:
#: thickness added vertically, its buffer points and its ``PANE`` paneling;
#: :mod:`morphq.aero.xfoil_naca`).
NACA_STYLES: tuple[str, ...] = ("standard", "xfoil")


@dataclass(frozen=True, kw_only=True)
class AeroConfig:
    """The aerodynamic model that computes the coefficients (the environment)."""

    model: AeroModelName = "doublet"  # "doublet" (the paper's), "vortex", "xfoil", "neuralfoil"
    panels: int = 160  # number of surface panels, >= 20
    closed_trailing_edge: bool = False  # NACA thickness with -0.1036 (closed) or -0.1015 (open)
    reynolds: float = 0.0  # Reynolds number for viscous XFOIL or NeuralFoil; 0 means inviscid
    mach: float = 0.0  # Mach number in [0, 0.5]: Karman-Tsien (vortex, XFOIL), Prandtl-Glauert
    # (NeuralFoil); not for the doublet method
    naca_style: str = "standard"  # "standard" (NACA's definition) or "xfoil" (XFOIL's NACA)
    rotate_to_chord: bool = False  # coordinate files: incidence from the chord line, not x axis
    ncrit: float = 9.0  # viscous XFOIL, NeuralFoil: e^n transition amplification (VPAR N)
    xtr_top: float = 1.0  # viscous XFOIL, NeuralFoil: forced transition x/c, upper (VPAR XTR)
    xtr_bottom: float = 1.0  # viscous XFOIL, NeuralFoil: forced transition x/c, lower surface

    @property
    def viscous(self) -> bool:
        """Whether this is a viscous analysis: ``reynolds > 0``, which only the
        :data:`VISCOUS_MODELS` accept."""
        return self.reynolds > 0

    def __post_init__(self) -> None:
        check_choice("aero.model", self.model, ("doublet", "vortex", "xfoil", "neuralfoil"))
        check_int("aero.panels", self.panels, 20, 2000)
        if not isinstance(self.closed_trailing_edge, bool):
            raise TypeError(
                f"aero.closed_trailing_edge must be true or false, got {self.closed_trailing_edge!r}"
            )
        check_range("aero.reynolds", self.reynolds, 0.0, 1e9)
        if self.reynolds > 0 and self.model not in VISCOUS_MODELS:
            raise ValueError(
                "aero.reynolds > 0 (viscous) needs aero.model = 'xfoil' or 'neuralfoil', "
                f"got {self.model!r}"
            )
        if self.model == "neuralfoil" and self.reynolds <= 0:
            raise ValueError(
                "aero.model = 'neuralfoil' is viscous: it needs aero.reynolds > 0 (--re RE), "
                f"got {self.reynolds:g}"
            )
        check_range("aero.mach", self.mach, 0.0, 0.5)
        if self.mach > 0 and self.model == "doublet":
            raise ValueError(
                "aero.mach > 0 needs aero.model = 'vortex', 'xfoil' (Karman-Tsien) or "
                "'neuralfoil' (Prandtl-Glauert); the doublet method is incompressible"
            )
        check_choice("aero.naca_style", self.naca_style, NACA_STYLES)
        if self.naca_style == "xfoil" and self.closed_trailing_edge:
            raise ValueError(
                "aero.naca_style = 'xfoil' builds XFOIL's open trailing edge (-0.1015): "
                "drop aero.closed_trailing_edge"
            )
        for key in ("rotate_to_chord",):
            if not isinstance(getattr(self, key), bool):
                raise TypeError(f"aero.{key} must be true or false, got {getattr(self, key)!r}")
        check_range("aero.ncrit", self.ncrit, *NCRIT_RANGE)
        check_range("aero.xtr_top", self.xtr_top, 0.0, 1.0)
        check_range("aero.xtr_bottom", self.xtr_bottom, 0.0, 1.0)
        free = (self.ncrit, self.xtr_top, self.xtr_bottom) == (9.0, 1.0, 1.0)
        if not free and not self.viscous:
            raise ValueError(
                "aero.ncrit and aero.xtr_top/xtr_bottom (--ncrit, --xtr) set the transition of "
                "a viscous analysis: they need aero.model = 'xfoil' or 'neuralfoil' with "
                f"aero.reynolds > 0, got {self.model!r} at Re = {self.reynolds:g}"
            )
