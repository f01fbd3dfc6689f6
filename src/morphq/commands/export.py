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
    p.add_argument(
        "--shapes",
        metavar="DIR",
        help="also write each goal's learned shapes (its last level's goal nodes) as Selig .dat "
        "files that XFOIL and AeroSandbox load, with an index.csv",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``morphq export`` with parsed arguments; return the exit status."""
    from morphq._output import Additions, check_out_path, check_output
    from morphq.experiment.control import MorphController
    from morphq.experiment.export import write_csv, write_json

    if args.fmt == "json":  # the outputs checked before the run is read ("" refused)
        default = Path(args.run_dir) / "export" / "controller.json"
        raw = default if args.out is None else args.out
        out = check_output(raw, "--out", formats={"json": "JSON"}, parent_made=True)
        check_out_path(out.parent, "--out")
    else:
        out = check_out_path(Path(args.run_dir) / "export" if args.out is None else args.out)
    if args.shapes is not None:
        check_out_path(args.shapes, "--shapes")
    ctl = MorphController.from_run(args.run_dir)
    written: list[Path] = []

    def write_controller() -> None:  # its files made, or removed if the write fails
        written.extend([write_json(ctl, out)] if args.fmt == "json" else write_csv(ctl, out))

    if args.shapes is None:
        write_controller()
    else:  # all or none: the shapes staged, the controller written, then the shapes moved in
        from morphq.commands.aero_output import write_learned_shapes

        added = Additions(out.parent if args.fmt == "json" else out)
        try:
            shapes = write_learned_shapes(ctl, args.shapes, before_move=write_controller)
        except BaseException:
            added.undo(written)  # a shape could not be moved in after the controller was written
            raise
        print(f"wrote {len(shapes)} shape(s) in {args.shapes} (index: index.csv)")
    if args.fmt == "json":
        print(f"wrote {out} ({len(ctl.goals)} goal(s))")
    else:
        print(f"wrote {len(written)} tables in {out} (index: {out / 'goals.csv'})")
    return 0
