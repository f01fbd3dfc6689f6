"""``morphq aero``: the coefficients of one airfoil at one or more angles of attack.

The airfoil is a NACA 4-digit section (``--thickness``, ``--camber``, ``--camber-pos``, in %
chord, or ``--naca 2412``), a NACA 5-digit section (``--naca 23012``; reflexed ``23112``,
:mod:`morphq.aero.naca5`), both with ``--panels`` and ``--closed-te``, or a Selig/Lednicer
coordinate file (``--coords``), resplined and repanelled to ``--panels`` nodes
(:func:`morphq.aero.repanel.repanel`) unless ``--no-repanel`` asks for the file's own points as
the panel nodes. The model is the doublet panel method (the paper's; the default for NACA
sections), the linear-strength vortex method (``--model vortex``; the default for ``--coords``,
since it is right on arbitrary shapes), XFOIL (``--model xfoil``; ``--reynolds RE`` for a
viscous analysis, which adds cd) or NeuralFoil (``--model neuralfoil --re RE [--mach M]``:
viscous, adds cd and NeuralFoil's confidence). The result is
:func:`morphq.aero.polar.section_polar`, which solves one airfoil by NumPy (neither numba nor
SciPy is loaded; :mod:`morphq.aero.solution`). A doublet answer on coordinates outside its
validated range prints one warning line on stderr (:mod:`morphq.aero.validity`).

The parser and the parsing of ``--alpha``/``--naca`` are :mod:`morphq.commands.aero_args`,
the output :mod:`morphq.commands.aero_output`.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from morphq.commands import FLAGS, flags_named
from morphq.commands.aero_args import add_parser, parse_alpha, parse_naca
from morphq.commands.aero_output import (
    COMPRESSIBILITY,
    SectionNotes,
    plot_target,
    polar_csv,
    polar_json,
    polar_table,
    save_figure,
)

__all__ = [
    "register",
    "run",
]


def register(subparsers: Any) -> None:
    """Add the ``aero`` subcommand."""
    add_parser(subparsers).set_defaults(func=run)


@dataclass
class _Outputs:
    """Where the results go, every path checked before any work."""

    plot: tuple[Path, str] | None
    polar_plot: tuple[Path, str] | None
    csv: Path | None  # None: on stdout (with --csv) or not at all


def _check_outputs(args: argparse.Namespace) -> _Outputs:
    if args.csv is not None and args.json:
        raise ValueError("--csv and --json both choose the output: give one")
    csv_path = None
    if args.csv not in (None, "-"):
        from morphq._output import check_output

        csv_path = check_output(args.csv, "--csv")
    outputs = _Outputs(
        plot=plot_target(args.plot) if args.plot is not None else None,
        polar_plot=(
            plot_target(args.plot_polar, "--plot-polar") if args.plot_polar is not None else None
        ),
        csv=csv_path,
    )
    if args.coords is not None and args.airfoil is None:  # the file read is never written
        from morphq._output import check_not_input

        for what, target in (
            ("--csv", outputs.csv),
            ("--plot", outputs.plot and outputs.plot[0]),
            ("--plot-polar", outputs.polar_plot and outputs.polar_plot[0]),
        ):
            if target is not None:
                check_not_input(target, args.coords, what, "the --coords file")
    return outputs


def _check_airfoil(args: argparse.Namespace) -> Any:
    """The NACA 5-digit section of ``--naca LPQTT`` (or None), the other flags checked."""
    five = None
    if args.airfoil is not None:
        if args.coords is not None:
            raise ValueError("--airfoil and --coords both give the airfoil: give one")
        from morphq.aero.exchange import uiuc_airfoil

        uiuc_airfoil(args.airfoil)  # an unknown name is refused before any other work
        args.coords = args.airfoil
    if args.naca is not None:
        if args.thickness is not None or args.coords is not None:
            raise ValueError("--naca cannot be used with --thickness or --coords")
        if args.camber != 0.0 or args.camber_pos != 40.0:
            raise ValueError("--naca gives the camber and its position: drop --camber/--camber-pos")
        section = parse_naca(args.naca)
        if isinstance(section, tuple):
            args.thickness, args.camber, args.camber_pos = section
        else:
            five = section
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
    elif args.thickness is None and five is None:
        raise ValueError("give --thickness or --naca DIGITS (a NACA section) or --coords FILE")
    elif args.no_repanel:
        raise ValueError("--no-repanel applies to --coords files only")
    return five


def _config(args: argparse.Namespace) -> Any:
    from morphq.aero.config import AeroConfig, AeroModelName

    model: AeroModelName = args.model or ("vortex" if args.coords is not None else "doublet")
    if model == "neuralfoil" and args.reynolds <= 0:
        raise ValueError(f"--model neuralfoil is viscous: give --re RE > 0 (got {args.reynolds:g})")
    if model == "neuralfoil" and args.plot:
        raise ValueError("--plot draws Cp, which NeuralFoil does not give (use another --model)")
    if args.naca_style == "xfoil" and args.coords is not None:
        raise ValueError("--naca-style applies to NACA sections, not to --coords files")
    default_panels = 159 if args.naca_style == "xfoil" else 160  # XFOIL's 160 nodes
    xtr = _parse_xtr(args.xtr)
    _check_transition(args, model, xtr)
    with flags_named(FLAGS.values()):  # every value is a flag's (or its default)
        return AeroConfig(
            model=model,
            panels=default_panels if args.panels is None else args.panels,
            closed_trailing_edge=args.closed_te,
            reynolds=args.reynolds,
            mach=args.mach,
            naca_style=args.naca_style,
            rotate_to_chord=args.rotate_to_chord,
            ncrit=9.0 if args.ncrit is None else args.ncrit,
            xtr_top=xtr[0],
            xtr_bottom=xtr[1],
        )


def _check_section(args: argparse.Namespace) -> None:
    """A NACA 4-digit section's thickness, camber and camber position, in range (named by
    their flags, or by ``--naca`` when its digits gave them), before any other work."""
    if args.thickness is None or args.coords is not None:
        return
    from morphq.aero.config import PARAMETER_LIMITS
    from morphq.aero.naca import check_section_pct

    section = (args.thickness, args.camber, args.camber_pos)
    if args.naca is None:
        with flags_named(FLAGS.values()):
            check_section_pct(*section, PARAMETER_LIMITS)
        return
    try:
        check_section_pct(*section, PARAMETER_LIMITS)
    except ValueError as exc:
        raise ValueError(f"--naca {args.naca!r}: {exc}") from None


def _check_transition(args: argparse.Namespace, model: str, xtr: tuple[float, float]) -> None:
    """``--ncrit``/``--xtr`` away from free transition need a viscous model (named by flag)."""
    from morphq._validate import check_range
    from morphq.aero.config import NCRIT_RANGE, VISCOUS_MODELS

    if args.ncrit is not None:
        check_range("--ncrit", args.ncrit, *NCRIT_RANGE)
    given = [
        flag
        for flag, away in (
            ("--ncrit", args.ncrit is not None and args.ncrit != 9.0),
            ("--xtr", xtr != (1.0, 1.0)),
        )
        if away
    ]
    if given and not (model in VISCOUS_MODELS and args.reynolds > 0):
        raise ValueError(
            f"{' and '.join(given)} set{'s' if len(given) == 1 else ''} the transition of a "
            f"viscous analysis: use --model xfoil or neuralfoil with --re RE > 0 (got --model "
            f"{model}" + (f" --re {args.reynolds:g})" if args.reynolds > 0 else ", inviscid)")
        )


def _parse_xtr(text: str | None) -> tuple[float, float]:
    """``--xtr TOP[,BOTTOM]``: forced transition x/c (one value for both surfaces)."""
    if text is None:
        return 1.0, 1.0
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (1, 2) or not all(0.0 <= v <= 1.0 for v in values):
        raise ValueError(f"--xtr takes TOP[,BOTTOM], x/c in [0, 1] (1: free), got {text!r}")
    return values[0], values[-1]


def _naca_geometry(config: Any) -> str:
    """What the NACA section solved is (said with ``--model xfoil`` and ``--naca-style xfoil``)."""
    if config.naca_style == "xfoil":
        return (
            f"XFOIL's own NACA geometry (thickness added vertically, its 245-point buffer, "
            f"PANE paneling: {config.panels + 1} nodes), rebuilt by morphq"
        )
    te = "closed" if config.closed_trailing_edge else "open"
    return (
        f"morphq's NACA nodes (NACA's definition: thickness normal to the mean line, {te} "
        f"trailing edge, {config.panels} cosine-spaced panels), not XFOIL's own NACA "
        "geometry (--naca-style xfoil)"
    )


def _solve(args: argparse.Namespace, config: Any, five: Any) -> tuple[Any, SectionNotes]:
    """The polar and the notes on its section (repanelled, frame, geometry).

    The model's accuracy warnings become one line each on stderr.
    """
    from morphq.aero.polar import section_polar
    from morphq.aero.validity import AeroAccuracyWarning

    alphas = [a for spec in (args.alpha or ["2"]) for a in parse_alpha(spec)]
    notes = SectionNotes(mach=config.mach)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", AeroAccuracyWarning)
        if args.coords is not None:
            if args.airfoil is not None:
                from morphq.aero.exchange import uiuc_airfoil

                airfoil = uiuc_airfoil(args.airfoil, rotate=config.rotate_to_chord)
            else:
                from morphq.aero.coords import read_coordinates

                airfoil = read_coordinates(args.coords, rotate=config.rotate_to_chord)
            points = airfoil.panels
            if not args.no_repanel:
                airfoil = airfoil.repanel(config.panels)
            how = (
                f"the file's {points + 1} points resplined to {config.panels} panels"
                if airfoil.repanelled
                else f"the file's {points + 1} points"
                + (" rotated onto the chord line" if airfoil.rotated else " as they are")
            )
            notes = SectionNotes(
                repanelled=airfoil.repanelled,
                chord_angle=airfoil.chord_angle,
                rotated=airfoil.rotated,
                geometry=how if config.model == "xfoil" else "",
                mach=config.mach,
            )
            polar = section_polar(alphas, config, nodes=airfoil.nodes, name=airfoil.name)
        elif five is not None:
            if config.naca_style == "xfoil":
                from morphq.aero.xfoil_naca import xfoil_naca_nodes

                nodes = xfoil_naca_nodes(five.designation, config.panels)
            else:
                from morphq.aero.naca5 import naca5_coordinates

                nodes = naca5_coordinates(
                    five.designation,
                    panels=config.panels,
                    closed_trailing_edge=config.closed_trailing_edge,
                )
            polar = section_polar(alphas, config, nodes=nodes, name=five.name)
        else:
            section = (args.thickness, args.camber, args.camber_pos)
            name = None  # --thickness/--camber: the label gives the parameters
            if args.naca is not None:  # --naca 2412: the label is the designation
                name = "NACA " + args.naca.strip().upper().removeprefix("NACA").strip()
            polar = section_polar(alphas, config, section=section, name=name)
        if args.coords is None and (config.model == "xfoil" or config.naca_style == "xfoil"):
            notes = SectionNotes(geometry=_naca_geometry(config), mach=config.mach)
    notes = replace(
        notes,
        compressibility=COMPRESSIBILITY.get(config.model, "") if config.mach > 0 else "",
        transition=((config.ncrit, config.xtr_top, config.xtr_bottom) if config.viscous else None),
    )
    for w in caught:
        if issubclass(w.category, AeroAccuracyWarning):
            print(f"morphq aero: warning: {w.message}", file=sys.stderr)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return polar, notes


def _write(args: argparse.Namespace, outputs: _Outputs, polar: Any, text: str | None) -> None:
    """The figures and the CSV file; the table, JSON or CSV text on stdout."""
    if outputs.plot is not None:
        from morphq.plotting.aero import plot_section

        save_figure(plot_section(polar), *outputs.plot)
    if outputs.polar_plot is not None:
        from morphq.plotting.aero import plot_polar

        save_figure(plot_polar(polar), *outputs.polar_plot, "--plot-polar")
    if args.csv is not None:
        csv_text = polar_csv(polar, args.csv_names)
        if outputs.csv is None:
            sys.stdout.write(csv_text)
        else:
            from morphq._output import write_text

            write_text(outputs.csv, csv_text, what="--csv")
    if text is not None:
        print(text)
    for written in (outputs.plot, outputs.polar_plot, (outputs.csv,)):
        if written is not None and written[0] is not None:
            print(f"wrote {written[0]}", file=sys.stderr)


def run(args: argparse.Namespace) -> int:
    """Run ``morphq aero``: check everything, solve, then write."""
    for spec in args.alpha or []:
        parse_alpha(spec)  # a bad angle is refused before any other work
    five = _check_airfoil(args)
    _check_section(args)
    outputs = _check_outputs(args)
    config = _config(args)
    polar, notes = _solve(args, config, five)
    text = None
    if args.json:
        text = polar_json(polar, notes)
    elif args.csv != "-":
        text = polar_table(polar, notes)
    _write(args, outputs, polar, text)
    return _unanswered(polar)


def _unanswered(polar: Any) -> int:
    """1, with one line on stderr naming the angles, if the model gave no cl at some of them
    (viscous XFOIL that did not converge: NaN in the table and CSV, null in JSON); else 0."""
    import math

    missing = [float(a) for a, c in zip(polar.alpha, polar.cl, strict=True) if not math.isfinite(c)]
    if not missing:
        return 0
    angles = ", ".join(f"{a:g}" for a in missing)
    print(
        f"morphq aero: {polar.model} gave no answer at {len(missing)} of {len(polar.alpha)} "
        f"angle(s) (alpha {angles}; nan in the table and CSV, null in JSON): exit status 1",
        file=sys.stderr,
    )
    return 1
