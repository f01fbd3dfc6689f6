"""``morphq plot RUN_OR_STUDY_DIR``: draw a run's or a study's figures from its directory alone.

A run directory (``morphq learn``) gets every figure of :mod:`morphq.plotting.figures`: the
paper's Fig. 3 per level transition, Fig. 5, Fig. 6 (and its paper's view), each level's value
function and policy, the coefficient over the domain and the stopping tests. A study directory
(``morphq study``, holding study.json) gets the across-seed figures of
:mod:`morphq.plotting.study`. Figures are written atomically to ``DIR/figures`` or ``--out``.
Nothing is learned or computed aerodynamically.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from morphq.commands import add_run_or_study_dir, add_shared_flags

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add the ``plot`` subcommand."""
    p = subparsers.add_parser(
        "plot",
        help="draw the figures of a finished learning run or study",
        description=(
            "Draw a learning run's figures (the paper's Figs. 3, 5 and 6, per-level value "
            "function and policy, the coefficient over the domain, the stopping tests), or a "
            "study's across-seed figures, from its directory alone."
        ),
    )
    add_run_or_study_dir(p)
    add_shared_flags(
        p,
        out=("DIR", "where to write the figures (default: DIR/figures)"),
        quiet="no progress line per figure",
        jobs="worker processes drawing the figures (default: the cores, at most 4)",
        jobs_default=None,
    )
    p.add_argument(
        "--format",
        dest="fmt",
        choices=("png", "pdf", "svg"),
        default="png",
        help="image format (default: png)",
    )
    p.add_argument(
        "--dpi", type=int, default=150, metavar="N", help="resolution of png images (default 150)"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``morphq plot`` with parsed arguments; return the exit status."""
    from morphq._output import check_out_path, check_output, check_path_text
    from morphq._validate import check_int
    from morphq.plotting.source import as_run, is_study, read_study

    check_int("--dpi", args.dpi, 20, 1200)
    from morphq.plotting.writing import default_jobs, write_figures

    jobs = default_jobs() if args.jobs is None else check_int("--jobs", args.jobs, 1, 64)
    source = Path(args.run_dir)
    if source.exists() and not source.is_dir():  # named as DIR, not as DIR/figures (--out)
        from morphq._output import not_found

        raise ValueError(f"run directory {str(source)!r} {not_found(source)}")
    out = check_path_text(args.out, "--out") if args.out is not None else source / "figures"
    check_out_path(out, "--out")  # a directory, or one that can be made
    from morphq.plotting.goalset import goal_set_makers, is_goal_set

    cost = None
    if is_goal_set(source):
        makers = goal_set_makers(source)
    elif is_study(source):
        from morphq.plotting.study import study_makers

        makers = study_makers(read_study(source, progress=sys.stderr.isatty()))
    else:
        from morphq.plotting.figures import figure_cost, figure_makers, warm_up

        run = as_run(source)
        makers, cost = figure_makers(run), figure_cost
        if jobs > 1:
            warm_up(run)
    out.mkdir(parents=True, exist_ok=True)
    for stem, _ in makers:  # every file checked before any figure is drawn
        check_output(out / f"{stem}.{args.fmt}", "--out")
    say = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
    paths = write_figures(
        makers, out, fmt=args.fmt, dpi=args.dpi, jobs=jobs, progress=say, cost=cost
    )
    for path in paths:
        print(f"wrote {path}")
    return 0
