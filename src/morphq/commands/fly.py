"""``morphq fly RUN --schedule FILE``: fly a sequence of requirements with a learned controller.

Reads the schedule (CSV with header ``segment,cl[,cm]`` or TOML ``[[segment]]`` tables), morphs
from each segment's end shape to the next requirement (:func:`morphq.learn.control.flight.fly`), prints a
table per segment, writes the whole path as CSV (docs/control.md) and, with ``--animate``, an
animation of the airfoil morphing (:mod:`morphq.plotting.morph`). Exit status: 0 every
requirement reached, 1 some not (the CSV is still written), 2 bad input.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from morphq.commands import add_shared_flags

__all__ = ["register", "run"]

_EPILOG = """\
examples:
  morphq fly runs/goals --schedule flight.csv
  morphq fly runs/goals --schedule flight.csv --start t=12,m=1 --csv path.csv --animate out.gif

flight.csv:
  segment,cl
  takeoff,0.85
  climb,0.6
  cruise,0.35

an optional column prefer (min-cd, min-abs-cm, min-travel; empty: none) names a segment's
preference among the shapes that meet it (--prefer: the default of every segment);
--prefer-refine lets every segment with a preference choose also along a goal learned with
more nodes on its band.
"""


def register(subparsers: Any) -> None:
    """Add the ``fly`` subcommand."""
    from morphq.commands.control_args import add_tolerance_option

    p = subparsers.add_parser(
        "fly",
        help="fly a schedule of requirements, morphing from each segment's end to the next",
        description=(
            "Fly a schedule of aerodynamic requirements with the controller a run learned; "
            "print a table per segment, write the path as CSV, optionally an animation."
        ),
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("run_dir", metavar="RUN", help="a run directory (morphq learn [--goals])")
    p.add_argument(
        "--schedule", required=True, metavar="FILE", help="CSV (segment,cl[,cm]) or TOML"
    )
    p.add_argument(
        "--start", default=None, help="start shape, e.g. t=12,m=1.0 (default: the centre of D)"
    )
    p.add_argument(
        "--csv",
        dest="csv_out",
        default=None,
        metavar="OUT",
        help="where to write the path (default: FILE with suffix .path.csv)",
    )
    p.add_argument(
        "--animate", default=None, metavar="FILE.gif|.mp4", help="write an animation (gif or mp4)"
    )
    p.add_argument("--fps", type=int, default=8, help="animation frames per second (default 8)")
    p.add_argument(
        "--frames-per-move", type=int, default=3, help="animation frames per move (default 3)"
    )
    p.add_argument(
        "--frame",
        default=None,
        metavar="PNG",
        help="also save the animation's last frame as a PNG (to look at it)",
    )
    add_tolerance_option(p)
    p.add_argument("--no-search", action="store_true", help="learned policies only")
    add_shared_flags(p, quiet="no per-segment tables")
    p.set_defaults(func=run)


def _animation_path(args: argparse.Namespace) -> Path | None:
    """``--animate`` (and ``--fps``, ``--frames-per-move``, ``--frame``) checked before flying."""
    from morphq._output import check_not_input, check_output
    from morphq._validate import check_int

    check_int("--fps", args.fps, 1, 60)
    check_int("--frames-per-move", args.frames_per_move, 1, 30)
    # every output checked before the flight (path kind, directory, format; "" refused)
    check_not_input(check_output(_csv_path(args), "--csv"), args.schedule, "--csv", "the schedule")
    anim_path = None
    if args.animate is not None:
        anim_path = check_output(
            args.animate, "--animate", formats={"gif": "GIF", "mp4": "MP4 video, needs ffmpeg"}
        )
        if anim_path.suffix.lower() == ".mp4":
            import shutil

            if shutil.which("ffmpeg") is None:
                raise ValueError(
                    f"--animate {args.animate!r}: writing .mp4 needs ffmpeg on the PATH, which "
                    "is not installed; write a .gif instead (needs nothing extra)"
                )
    if args.frame is not None:
        check_output(args.frame, "--frame", formats={"png": "PNG image"})
        if anim_path is None:
            raise ValueError("--frame needs --animate (it saves the animation's last frame)")
    return anim_path


def _csv_path(args: argparse.Namespace) -> str | Path:
    """``--csv OUT`` (as given: "" is refused), by default the schedule's name with the
    suffix ``.path.csv``."""
    if args.csv_out is not None:
        return str(args.csv_out)
    return Path(args.schedule).with_suffix(".path.csv")


def run(args: argparse.Namespace) -> int:
    """Run ``morphq fly`` with parsed arguments; return the exit status."""
    from morphq._output import atomic_path, csv_text, write_text
    from morphq.commands.control import format_learned, format_path, format_refined
    from morphq.commands.control_args import (
        check_alpha,
        check_reynolds,
        check_tolerance_spread,
        parse_tolerance,
    )
    from morphq.experiment.conditions import FlightConditions
    from morphq.experiment.control import parse_start
    from morphq.experiment.flights import flight_rows, read_schedule
    from morphq.learn.control.flight import fly

    anim_path = _animation_path(args)
    tol = parse_tolerance(args.tol)
    check_reynolds(args.reynolds)  # the default of the segments that prefer min-cd
    check_alpha(args.alpha)
    conditions = FlightConditions.from_run(args.run_dir)
    schedule = read_schedule(args.schedule, conditions.names)
    ctls = [
        conditions.at(seg["alpha"] if seg["alpha"] is not None else args.alpha) for seg in schedule
    ]
    ctl = ctls[0]
    check_tolerance_spread(tol, ctl, sorted({k for seg in schedule for k in seg["requirement"]}))
    start = None if args.start is None else parse_start(args.start, ctl.state_names)
    from morphq.experiment.compiling import prepare_for

    prepare_for(ctl.config, quiet=args.quiet)  # kernels compiled once, the notice on stderr
    flight = fly(
        ctls,
        [s["requirement"] for s in schedule],
        start,
        search=not args.no_search,
        tolerance=tol,
        learn=not args.no_learn,
        prefer=[seg["prefer"] or args.prefer for seg in schedule],
        reynolds=[seg["re"] if seg["re"] is not None else args.reynolds for seg in schedule],
        prefer_refine=args.prefer_refine,
        prefer_route=args.prefer_route,
    )
    labels = [s["segment"] for s in schedule]
    for k, seg in enumerate(flight.segments):
        for line in (format_learned(seg, args.run_dir), format_refined(seg, args.run_dir)):
            if line:
                print(line)
        if not args.quiet:
            req = ", ".join(f"{c} = {v:g}" for c, v in seg.requirement.items())
            print(format_path(seg, f"segment {labels[k]}: {req}"))
            print()
    reached = int(flight.reached.sum())
    tols = ", ".join(f"{k} +-{v:g}" for k, v in flight.segments[0].tolerances.items())
    worst = ", ".join(
        f"{k} {max(abs(s.errors[k]) for s in flight.segments):.2e}" for k in ctl.names
    )
    print(
        f"{reached} of {len(flight.segments)} requirements met within {tols} (largest error: "
        f"{worst}); {int(flight.moves.sum())} moves in all"
    )
    out = _csv_path(args)
    several = len(conditions.incidences) > 1  # an objective's run has no incidence
    incidences = [c.config.problem.incidence for c in ctls] if several else None
    rows = flight_rows(flight, labels, incidences)
    write_text(out, csv_text(rows), what="--csv")
    print(f"wrote {out}")
    if anim_path is not None:
        import warnings

        from morphq.plotting._common import missing_glyphs
        from morphq.plotting.morph import flight_animation, save_animation

        missing = missing_glyphs(labels)
        if missing:  # one line, instead of matplotlib's warning per character
            print(
                f"morphq fly: note: no installed font has the characters {missing!r} of the "
                "segment names: the animation draws them as boxes (install a font that has "
                "them, e.g. Noto Sans CJK for Chinese, Japanese or Korean)",
                file=sys.stderr,
            )
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message=r"Glyph \d+ .* missing from font")
            anim = flight_animation(
                flight, ctl, labels=labels, frames_per_move=args.frames_per_move
            )
            with atomic_path(anim_path, what="--animate") as staged:
                save_animation(anim, staged, fps=args.fps)
            print(f"wrote {anim_path} ({len(anim)} frames)")
            if args.frame is not None:
                with atomic_path(args.frame, what="--frame") as staged:
                    anim.save_png(staged)
                print(f"wrote {args.frame}")
    return 0 if reached == len(flight.segments) else 1
