"""The arguments of ``morphq aero``: its parser, ``--alpha`` ranges and ``--naca`` designations."""

from __future__ import annotations

import argparse
import math
import re
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # pragma: no cover
    from morphq.aero.naca5 import Naca5

__all__ = ["add_parser", "parse_alpha", "parse_naca"]

_EPILOG = """\
examples:
  morphq aero --thickness 12 --camber 2 --camber-pos 40 --alpha 2
  morphq aero --thickness 12 --alpha -4:8:2 --json          a range, START:STOP:STEP
  morphq aero --thickness 15 --camber 3 --alpha 0 --alpha 5 --model xfoil --reynolds 1e6
  morphq aero --thickness 12 --camber 2 --alpha -4:8:2 --model neuralfoil --re 1e6
  morphq aero --thickness 12 --camber 4 --alpha 4 --model vortex
  morphq aero --coords naca2412.dat --alpha 4 --plot cp.png     vortex method, 160 panels
  morphq aero --coords naca2412.dat --no-repanel                 the file's own points
  morphq aero --naca 2412 --alpha -4:10 --csv polar.csv --plot-polar cl.png
  morphq aero --naca 0012 --alpha -8:8:2 --csv                  the polar as CSV on stdout
  morphq aero --naca 23012 --alpha 4 --model vortex              NACA 5-digit (reflexed: 23112)
  morphq aero --naca 2412 --naca-style xfoil --model vortex --alpha 4   as XFOIL's NACA + PANE
  morphq aero --coords e387.dat --alpha 4          alpha from the file's x axis, as XFOIL's LOAD
  morphq aero --airfoil e387 --alpha 4                  the UIUC file AeroSandbox ships

--alpha may be repeated; each value is a number or an inclusive range START:STOP[:STEP]
(STEP defaults to 1; it may be negative to count down), e.g. --alpha -4:8:2 gives -4, -2, ...,
8. Angles are in degrees, in [-30, 30]. Default: 2 deg (the paper's). Docs: docs/aero.md.
"""

#: argparse treats "-4:8:2" as an option unless told it is a (negative-number-like) value
_NEGATIVE_VALUE = re.compile(
    r"^-\d+$|^-\d*\.\d+$|^-(\d+\.?\d*|\.\d+)[eE][+-]?\d+$|^-[\d.eE+-]*:[-\d.:eE+]*$"
)


def parse_alpha(spec: str) -> list[float]:
    """Angles of attack from one ``--alpha`` value: a number or START:STOP[:STEP], inclusive.

    Raises
    ------
    ValueError
        For text that is neither, an angle outside [-30, 30] degrees, a zero step, a step of
        the wrong sign or over 1000 angles.
    """
    if not isinstance(spec, str) or not spec.strip() or spec.strip() == "--":
        raise ValueError(f"--alpha takes a number or START:STOP[:STEP], got {spec!r}")
    parts = spec.split(":")
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"--alpha takes a number or START:STOP[:STEP], got {spec!r}") from None
    if not all(math.isfinite(v) for v in values) or len(values) > 3:
        raise ValueError(f"--alpha takes a number or START:STOP[:STEP], got {spec!r}")
    from morphq._validate import check_range
    from morphq.aero.config import PARAMETER_LIMITS

    low, high, _ = PARAMETER_LIMITS["incidence"]
    for value in values[:2]:  # START and STOP: every angle between them is in range too
        check_range("--alpha", value, low, high)
    if len(values) == 1:
        return values
    start, stop = values[0], values[1]
    step = values[2] if len(values) == 3 else (1.0 if stop >= start else -1.0)
    if step == 0 or (stop - start) * step < 0:
        raise ValueError(
            f"--alpha range {spec!r}: STEP must be nonzero and go from START towards STOP"
        )
    count = math.floor((stop - start) / step + 1e-9) + 1
    if count > 1000:
        raise ValueError(f"--alpha range {spec!r} gives {count} angles, at most 1000 allowed")
    return [round(start + k * step, 10) for k in range(count)]


def parse_naca(digits: str) -> tuple[float, float, float] | Naca5:
    """A NACA designation: (thickness %, camber %, camber position %) of 4 digits such as "2412",
    or the :class:`~morphq.aero.naca5.Naca5` of 5 digits such as "23012".

    Raises
    ------
    ValueError
        For anything but 4 or 5 digits, a cambered 4-digit section whose camber position
        digit is 0, or 5 digits that are not a defined section
        (:func:`morphq.aero.naca5.parse_naca5`).
    """
    text = digits.strip() if isinstance(digits, str) else ""
    if text.upper().startswith("NACA"):
        text = text[4:].strip()
    if len(text) == 5 and text.isdigit():
        from morphq.aero.naca5 import parse_naca5

        try:
            return parse_naca5(text)
        except ValueError as exc:
            raise ValueError(f"--naca: {exc}") from None
    if len(text) != 4 or not text.isdigit():
        raise ValueError(
            "--naca takes the digits of a NACA 4-digit (e.g. 2412) or 5-digit (e.g. 23012, "
            f"reflexed 23112) section, got {digits!r}"
        )
    m, p, t = int(text[0]), int(text[1]), int(text[2:])
    if m > 0 and p == 0:
        raise ValueError(
            f"--naca {digits!r}: a cambered section needs its camber position digit (1-9)"
        )
    return float(t), float(m), float(10 * p) if m > 0 else 40.0


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``aero`` subcommand's parser (its function is set by :mod:`morphq.commands.aero`)."""
    p = subparsers.add_parser(
        "aero",
        help="coefficients of one airfoil (NACA 4- or 5-digit, or a coordinate file)",
        description=(
            "Lift (from the circulation and from the integrated Cp), moment about c/4 "
            "(and drag with viscous XFOIL) of one airfoil at one or more angles of attack."
        ),
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p._negative_number_matcher = _NEGATIVE_VALUE  # let "--alpha -4:8:2" through
    _add_airfoil(p)
    _add_flow(p)
    _add_outputs(p)
    return p


def _add_airfoil(p: argparse.ArgumentParser) -> None:
    """The airfoil options: a NACA section or a coordinate file, and how it is built."""
    g = p.add_argument_group("airfoil")
    g.add_argument("--thickness", type=float, help="maximum thickness, %% chord, in [0.01, 40]")
    g.add_argument(
        "--camber", type=float, default=0.0, help="maximum camber, %% chord, [0, 9.5] (0)"
    )
    g.add_argument(
        "--camber-pos",
        type=float,
        default=40.0,
        help="location of maximum camber, %% chord, [10, 90] (40)",
    )
    g.add_argument(
        "--panels",
        type=int,
        help="panels of the NACA section or of the repanelled --coords file, [20, 2000] (160)",
    )
    g.add_argument(
        "--closed-te",
        action="store_true",
        help="closed trailing edge (-0.1036) instead of the standard open one (-0.1015)",
    )
    g.add_argument(
        "--naca",
        metavar="DIGITS",
        help="a NACA section by its designation: 4 digits, e.g. 2412 (= --thickness 12 "
        "--camber 2 --camber-pos 40), or 5 digits LPQTT, e.g. 23012 (reflexed: 23112)",
    )
    g.add_argument(
        "--naca-style",
        choices=("standard", "xfoil"),
        default="standard",
        help="standard: NACA's definition (thickness normal to the mean line; the default); "
        "xfoil: XFOIL's NACA command (thickness added vertically, its paneling; 159 panels = "
        "XFOIL's 160 nodes unless --panels), to compare with XFOIL's NACA + PANE",
    )
    g.add_argument("--coords", metavar="FILE", help="Selig or Lednicer coordinate file")
    g.add_argument(
        "--airfoil",
        metavar="NAME",
        help="a UIUC section by name (e387, s1223, ...) from AeroSandbox's bundled database, "
        "read as --coords (needs aerosandbox; nothing is downloaded)",
    )
    g.add_argument(
        "--no-repanel",
        action="store_true",
        help="use the --coords file's points as the panel nodes instead of repanelling",
    )
    g.add_argument(
        "--rotate-to-chord",
        action="store_true",
        help="measure alpha from the --coords file's chord line (leading edge to trailing-edge "
        "midpoint) instead of its x axis, which XFOIL and NeuralFoil use (the default)",
    )


def _add_flow(p: argparse.ArgumentParser) -> None:
    """The angles, the model and the flow's settings."""
    p.add_argument(
        "--alpha",
        action="append",
        metavar="DEG|START:STOP[:STEP]",
        help="angle of attack, degrees; repeatable (default 2)",
    )
    p.add_argument(
        "--model",
        choices=("doublet", "vortex", "xfoil", "neuralfoil"),
        help="doublet (the paper's panel method; default for NACA sections), vortex "
        "(linear-strength vortex, XFOIL's inviscid method; default with --coords), xfoil "
        "or neuralfoil (viscous, needs --re)",
    )
    p.add_argument(
        "--reynolds",
        "--re",
        type=float,
        default=0.0,
        help="Reynolds number for viscous XFOIL (0: inviscid) or NeuralFoil (required)",
    )
    p.add_argument(
        "--mach",
        type=float,
        default=0.0,
        help="Mach number, [0, 0.5] (0): Karman-Tsien on Cp for vortex and xfoil (XFOIL's "
        "MACH); for neuralfoil, which takes no Mach number, morphq's Prandtl-Glauert on its cl "
        "and cm; not the doublet method",
    )
    p.add_argument(
        "--ncrit",
        type=float,
        help="viscous xfoil and neuralfoil: e^n transition amplification (XFOIL's VPAR N, "
        "NeuralFoil's n_crit), [0.01, 30] (9)",
    )
    p.add_argument(
        "--xtr",
        metavar="TOP[,BOTTOM]",
        help="viscous xfoil and neuralfoil: forced transition x/c on the upper[,lower] surface "
        "(XFOIL's VPAR XTR, NeuralFoil's xtr_upper, xtr_lower), [0, 1] (1: free)",
    )


def _add_outputs(p: argparse.ArgumentParser) -> None:
    """The output options: --json, --plot, --csv, --plot-polar."""
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--plot", metavar="FILE", help="save the geometry and Cp figure to FILE")
    p.add_argument(
        "--csv",
        nargs="?",
        const="-",
        metavar="FILE",
        help="write the polar as CSV (alpha, cl, cl_pressure, cm[, cd, cdp, top_xtr, bot_xtr]) "
        "to FILE, or on stdout in place of the table when no FILE is given",
    )
    p.add_argument(
        "--csv-names",
        choices=("morphq", "xfoil"),
        default="morphq",
        help="CSV column names: morphq's (alpha, cl, cl_pressure, cm, cd, cdp, top_xtr, "
        "bot_xtr) or XFOIL's polar names (alpha, CL, CD, CDp, CM, Top_Xtr, Bot_Xtr)",
    )
    p.add_argument("--plot-polar", metavar="FILE", help="save the cl-alpha figure to FILE")
