"""``morphq export RUN --format json|csv``: write the learned controller for use outside morphq.

JSON: one self-contained document (schema ``morphq-controller`` 1, docs/control.md) that
``docs/reference_controller.py`` runs in plain Python. CSV: ``goals.csv`` and one lookup table
per goal and level (:func:`morphq.experiment.export.write_csv`).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from morphq.commands import add_shared_flags

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add the ``export`` subcommand."""
    p = subparsers.add_parser(
        "export",
        help="write a learned controller as JSON (with a plain-Python reference) or CSV tables",
        description=(
            "Export the controller a run learned: nodes, neighbour tables, greedy actions per "
            "level and goal, domain and ranges (docs/control.md)."
        ),
    )
    p.add_argument("run_dir", metavar="RUN", help="a run directory (morphq learn [--goals])")
    p.add_argument("--format", dest="fmt", choices=("json", "csv"), default="json")
    add_shared_flags(
        p,
        out=(
            "PATH",
            "JSON file, or directory of the CSV tables (default: RUN/export/controller.json "
            "or RUN/export/)",
        ),
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``morphq export`` with parsed arguments; return the exit status."""
    from morphq.experiment.control import MorphController
    from morphq.experiment.export import write_csv, write_json

    ctl = MorphController.from_run(args.run_dir)
    if args.fmt == "json":
        out = Path(args.out) if args.out else Path(args.run_dir) / "export" / "controller.json"
        if out.is_dir():
            raise ValueError(f"--out {str(out)!r} is a directory; give the JSON file's name")
        out.parent.mkdir(parents=True, exist_ok=True)
        write_json(ctl, out)
        print(f"wrote {out} ({len(ctl.goals)} goal(s))")
    else:
        out = Path(args.out) if args.out else Path(args.run_dir) / "export"
        if out.exists() and not out.is_dir():
            raise ValueError(f"--out {str(out)!r} exists and is not a directory")
        paths = write_csv(ctl, out)
        print(f"wrote {len(paths)} tables in {out} (index: {out / 'goals.csv'})")
    return 0
