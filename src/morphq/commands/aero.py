"""``morphq aero``: the coefficients of one airfoil at one or more angles of attack.

The airfoil is a NACA 4-digit section (``--thickness``, ``--camber``, ``--camber-pos``, in %
chord; ``--panels``, ``--closed-te``) or a Selig/Lednicer coordinate file (``--coords``),
resplined and repanelled to ``--panels`` nodes (:func:`morphq.aero.repanel.repanel`) unless
``--no-repanel`` asks for the file's own points as the panel nodes. The model is the doublet
panel method (the paper's; the default for NACA sections), the linear-strength vortex method
(``--model vortex``; the default for ``--coords``, since it is right on arbitrary shapes), XFOIL
(``--model xfoil``; ``--reynolds RE`` for a viscous analysis, which adds cd) or NeuralFoil
(``--model neuralfoil --re RE [--mach M]``: viscous, adds cd and NeuralFoil's confidence). The
result is :func:`morphq.aero.model.section_polar`. A doublet answer on coordinates outside its
validated range prints one warning line on stderr (:mod:`morphq.aero.validity`).
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import warnings
from pathlib import Path
from typing import Any

__all__ = ["parse_alpha", "parse_naca", "register", "run"]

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
        For text that is neither, a zero step, a step of the wrong sign or over 1000 angles.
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


def parse_naca(digits: str) -> tuple[float, float, float]:
    """(thickness %, camber %, camber position %) of a NACA 4-digit designation such as "2412".

    Raises
    ------
    ValueError
        For anything but four digits (a 5-digit designation is named as not supported), or a
        cambered section whose camber position digit is 0.
    """
    text = digits.strip() if isinstance(digits, str) else ""
    if text.upper().startswith("NACA"):
        text = text[4:].strip()
    if len(text) == 5 and text.isdigit():
        raise ValueError(
            f"--naca {digits!r}: 5-digit sections are not supported yet; give 4 digits "
            "(e.g. 2412) or a --coords file"
        )
    if len(text) != 4 or not text.isdigit():
        raise ValueError(
            f"--naca takes the 4 digits of a NACA 4-digit section, e.g. 2412, got {digits!r}"
        )
    m, p, t = int(text[0]), int(text[1]), int(text[2:])
    if m > 0 and p == 0:
        raise ValueError(
            f"--naca {digits!r}: a cambered section needs its camber position digit (1-9)"
        )
    return float(t), float(m), float(10 * p) if m > 0 else 40.0


def register(subparsers: Any) -> None:
    """Add the ``aero`` subcommand."""
    p = subparsers.add_parser(
        "aero",
        help="coefficients of one airfoil (NACA 4-digit or coordinate file)",
        description=(
            "Lift (from the circulation and from the integrated Cp), moment about c/4 "
            "(and drag with viscous XFOIL) of one airfoil at one or more angles of attack."
        ),
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p._negative_number_matcher = _NEGATIVE_VALUE  # let "--alpha -4:8:2" through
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
        help="a NACA 4-digit section by its designation, e.g. 2412 (= --thickness 12 "
        "--camber 2 --camber-pos 40)",
    )
    g.add_argument("--coords", metavar="FILE", help="Selig or Lednicer coordinate file")
    g.add_argument(
        "--no-repanel",
        action="store_true",
        help="use the --coords file's points as the panel nodes instead of repanelling",
    )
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
        "--mach", type=float, default=0.0, help="Mach number, NeuralFoil only, [0, 0.5] (0)"
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--plot", metavar="FILE", help="save the geometry and Cp figure to FILE")
    p.add_argument(
        "--csv",
        nargs="?",
        const="-",
        metavar="FILE",
        help="write the polar as CSV (alpha, cl, cl_pressure, cm[, cd]) to FILE, or on stdout "
        "in place of the table when no FILE is given",
    )
    p.add_argument("--plot-polar", metavar="FILE", help="save the cl-alpha figure to FILE")
    p.set_defaults(func=run)


def _number(x: float) -> float | None:
    return None if math.isnan(x) else float(x)


def _fmt(x: float, width: int, decimals: int) -> str:
    """Fixed-point text without a '-0.0000' for values that round to zero."""
    return f"{round(float(x), decimals) + 0.0:{width}.{decimals}f}"


def run(args: argparse.Namespace) -> int:
    """Run ``morphq aero``."""
    from morphq.aero.config import AeroConfig, AeroModelName
    from morphq.aero.coords import read_coordinates
    from morphq.aero.model import section_polar
    from morphq.aero.validity import AeroAccuracyWarning

    alphas = [a for spec in (args.alpha or ["2"]) for a in parse_alpha(spec)]
    if args.naca is not None:
        if args.thickness is not None or args.coords is not None:
            raise ValueError("--naca cannot be used with --thickness or --coords")
        if args.camber != 0.0 or args.camber_pos != 40.0:
            raise ValueError("--naca gives the camber and its position: drop --camber/--camber-pos")
        args.thickness, args.camber, args.camber_pos = parse_naca(args.naca)
    if args.csv is not None and args.json:
        raise ValueError("--csv and --json both choose the output: give one")
    plot_path, plot_format = (None, "png") if not args.plot else plot_target(args.plot)
    polar_path, polar_format = (
        (None, "png") if not args.plot_polar else plot_target(args.plot_polar)
    )
    csv_path = None
    if args.csv not in (None, "-"):
        csv_path = Path(args.csv)
        if csv_path.is_dir():
            raise ValueError(f"--csv: {str(csv_path)!r} is a directory; give a file name")
        if not csv_path.parent.is_dir():
            raise ValueError(f"--csv: the directory {str(csv_path.parent)!r} does not exist")
    if args.coords is not None:
        for flag, given in (
            ("--thickness", args.thickness is not None),
            ("--closed-te", args.closed_te),
        ):
            if given:
                raise ValueError(f"{flag} cannot be used with --coords")
        if args.no_repanel and args.panels is not None:
            raise ValueError(
                "--panels cannot be used with --no-repanel (the file's points are the panels)"
            )
    elif args.thickness is None:
        raise ValueError("give --thickness (a NACA 4-digit section) or --coords FILE")
    elif args.no_repanel:
        raise ValueError("--no-repanel applies to --coords files only")
    model: AeroModelName = args.model or ("vortex" if args.coords is not None else "doublet")
    if model == "neuralfoil" and args.reynolds <= 0:
        raise ValueError(f"--model neuralfoil is viscous: give --re RE > 0 (got {args.reynolds:g})")
    if model == "neuralfoil" and args.plot:
        raise ValueError("--plot draws Cp, which NeuralFoil does not give (use another --model)")
    config = AeroConfig(
        model=model,
        panels=160 if args.panels is None else args.panels,
        closed_trailing_edge=args.closed_te,
        reynolds=args.reynolds,
        mach=args.mach,
    )
    repanelled: bool | None = None
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", AeroAccuracyWarning)
        if args.coords is not None:
            airfoil = read_coordinates(args.coords)
            if not args.no_repanel:
                airfoil = airfoil.repanel(config.panels)
            repanelled = airfoil.repanelled
            polar = section_polar(alphas, config, nodes=airfoil.nodes, name=airfoil.name)
        else:
            section = (args.thickness, args.camber, args.camber_pos)
            polar = section_polar(alphas, config, section=section)
    for w in caught:
        if issubclass(w.category, AeroAccuracyWarning):
            print(f"morphq aero: warning: {w.message}", file=sys.stderr)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    if plot_path is not None:
        from morphq.plotting.aero import plot_section

        save_figure(plot_section(polar), plot_path, plot_format)
    if polar_path is not None:
        from morphq.plotting.aero import plot_polar

        save_figure(plot_polar(polar), polar_path, polar_format)
    if args.csv is not None:
        text = polar_csv(polar)
        if csv_path is None:
            sys.stdout.write(text)
        else:
            from morphq.experiment.rundir import atomic_write

            with atomic_write(csv_path) as fh:
                fh.write(text.encode("utf-8"))
    if args.csv == "-":
        pass
    elif args.json:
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
        print(json.dumps(out, indent=2))
    else:
        viscous = f", Re = {polar.reynolds:.4g}" if polar.reynolds > 0 else ", inviscid"
        viscous += f", M = {config.mach:g}" if config.mach > 0 else ""
        how = {None: "", True: " (repanelled)", False: " (the file's points)"}[repanelled]
        print(f"{polar.name}: {polar.model}, {polar.panels} panels{how}{viscous}")
        head = f"{'alpha':>8} {'cl':>9} {'cl_pressure':>12} {'cm':>9}"
        head += f" {'cd':>9}" if polar.cd is not None else ""
        print(head + (f" {'confidence':>10}" if polar.confidence is not None else ""))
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
            print(line)
    for written in (plot_path, polar_path, csv_path):
        if written is not None:
            print(f"wrote {written}", file=sys.stderr)
    return 0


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


def plot_target(text: str) -> tuple[Path, str]:
    """The file ``--plot`` writes and its image format, checked before any work.

    A name without a suffix gets ``.png`` (what matplotlib would write, now also what is
    reported); a suffix matplotlib cannot write, a directory, or a parent that is not a
    writable directory is refused with one line.
    """
    from matplotlib.figure import Figure

    from morphq.experiment.runlock import check_out_path

    path = Path(text)
    if path.is_dir():
        raise ValueError(f"--plot: {str(path)!r} is a directory; give a file name")
    formats = Figure().canvas.get_supported_filetypes()
    suffix = path.suffix.lower().lstrip(".")
    if path.exists() and not path.is_file():  # a device or a pipe: written as it is, in png
        return path, suffix if suffix in formats else "png"
    if not suffix:
        path, suffix = path.with_name(path.name + ".png"), "png"
        if path.is_dir():
            raise ValueError(f"--plot: {str(path)!r} is a directory; give a file name")
    elif suffix not in formats:
        raise ValueError(
            f"--plot: unknown image format {path.suffix!r} (known: {', '.join(sorted(formats))})"
        )
    if path.is_symlink() and not path.exists():
        raise ValueError(f"--plot: {str(path)!r} is a dangling symbolic link")
    if not path.parent.is_dir():
        raise ValueError(f"--plot: the directory {str(path.parent)!r} does not exist")
    check_out_path(path.parent, "--plot")
    return path, suffix


def save_figure(fig: Any, path: Path, fmt: str) -> None:
    """Write ``fig`` to ``path``: atomically for a regular file, directly to a device or pipe.

    Raises
    ------
    ValueError
        One line if the write fails (a full device, no permission, ...); nothing is left half
        written in place of a regular file.
    """
    from morphq.experiment.rundir import atomic_write

    try:
        if path.exists() and not path.is_file():  # /dev/stdout, a FIFO, /dev/full: not replaced
            with path.open("wb") as handle:
                fig.savefig(handle, format=fmt, dpi=150)
        else:
            with atomic_write(path) as handle:
                fig.savefig(handle, format=fmt, dpi=150)
    except OSError as exc:
        raise ValueError(f"--plot: cannot write {str(path)!r}: {exc.strerror or exc}") from None
