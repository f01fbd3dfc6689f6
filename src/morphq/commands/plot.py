"""``morphq plot RUN_DIR``: draw a learning run's figures from its run directory alone.

Reads the run directory (:func:`morphq.experiment.rundir.load_run`), draws the figures of
:mod:`morphq.plotting.learning` (the paper's Figs. 5 and 6, each level's value function and
policy, the coefficient over the domain, the stopping tests) and writes them, atomically, to
``RUN_DIR/figures`` or ``--out``. Nothing is learned or computed aerodynamically.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add the ``plot`` subcommand."""
    p = subparsers.add_parser(
        "plot",
        help="draw the figures of a finished learning run",
        description=(
            "Draw a learning run's figures (the paper's Figs. 5 and 6, per-level value function "
            "and policy, the coefficient over the domain, the stopping tests) from its run "
            "directory alone."
        ),
    )
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run directory written by morphq learn")
    p.add_argument(
        "--out", metavar="DIR", help="where to write the figures (default: RUN_DIR/figures)"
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
    from morphq._validate import check_int
    from morphq.experiment.rundir import atomic_write
    from morphq.experiment.runload import load_run

    check_int("--dpi", args.dpi, 20, 1200)
    data = load_run(args.run_dir)
    out = Path(args.out) if args.out is not None else Path(args.run_dir) / "figures"
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {str(out)!r} exists and is not a directory")

    from morphq.plotting.learning import learning_figures

    figures = learning_figures(data)
    out.mkdir(parents=True, exist_ok=True)
    for stem, fig in figures.items():
        path = out / f"{stem}.{args.fmt}"
        with atomic_write(path) as handle:
            fig.savefig(handle, format=args.fmt, dpi=args.dpi)
        print(f"wrote {path}")
    return 0
