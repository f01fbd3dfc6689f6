"""``morphq control RUN --start t=12,m=1.0 --goal cl=0.45``: morph a shape to a requirement.

Reads the run directory (one goal, or a goal set from ``morphq learn --goals``), runs
:func:`morphq.experiment.control.control` and prints the morph path: every move (state, coefficients,
level, how it was chosen), the final coefficients, reached or not. ``--json`` prints
``{"goal", "reached", "moves", "path"}`` (docs/control.md).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

__all__ = ["format_path", "register", "run"]

_EPILOG = """\
examples:
  morphq control runs/goals --start t=12,m=1.0 --goal cl=0.45
  morphq control runs/goals --start thickness=15,camber=3 --goal cl=0.62 --json
  morphq control runs/trim --start t=12,m=1,p=40,alpha=2 --goal cl=0.5,cm=-0.05

The start must lie in the run's domain D and give every state axis (t, m, p, alpha or the full
names); the goal must name the coefficient(s) the run learned, within the learned range.
"""


def register(subparsers: Any) -> None:
    """Add the ``control`` subcommand."""
    p = subparsers.add_parser(
        "control",
        help="morph a start shape to a requirement with a learned controller",
        description=(
            "Morph from a start shape to a requirement with the controller a run learned: the "
            "nearest learned goal's greedy policies level by level, then a final search on the "
            "finest level (docs/control.md)."
        ),
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("run_dir", metavar="RUN", help="a run directory (morphq learn [--goals])")
    p.add_argument("--start", required=True, help="start shape, e.g. t=12,m=1.0")
    p.add_argument("--goal", required=True, help="requirement, e.g. cl=0.45 or cl=0.5,cm=-0.05")
    p.add_argument(
        "--no-search",
        action="store_true",
        help="follow the learned policies only (no final search)",
    )
    p.add_argument("--json", action="store_true", help="print the path as JSON")
    p.add_argument("--write-dat", metavar="FILE", help="write the final shape as a Selig .dat file")
    p.set_defaults(func=run)


def format_path(path: Any, title: str | None = None) -> str:
    """A morph path as a table: one row per shape, then the outcome."""
    names = list(path.state_names)
    head = f"{'move':>4} {'level':>5} {'kind':<8} " + " ".join(f"{n:>10}" for n in names)
    head += f" {'cl':>8} {'cm':>8}"
    lines = [title] if title else []
    lines.append(head)
    for i in range(path.states.shape[0]):
        lines.append(
            f"{i:>4} {int(path.levels[i]):>5} {path.kinds[i]:<8} "
            + " ".join(f"{v:>10.4f}" for v in path.states[i])
            + f" {path.cl[i]:>8.4f} {path.cm[i]:>8.4f}"
        )
    req = ", ".join(f"{k} = {v:g}" for k, v in path.requirement.items())
    learned = ", ".join(f"{k} = {v:g}" for k, v in path.learned.items())
    verdict = "reached" if path.reached else "NOT reached"
    lines.append(
        f"{verdict}: {req} within +-{path.tolerance:g} (distance {path.distance:.2e}) in "
        f"{path.moves} moves ({path.policy_moves} by the policy, {path.search_moves} by the "
        f"final search), following the controller learned for {learned}"
    )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run ``morphq control`` with parsed arguments; return the exit status."""
    from morphq.airfoil.requirements import parse_requirement
    from morphq.experiment.control import MorphController, control, parse_start

    goal = parse_requirement(args.goal)
    ctl = MorphController.from_run(args.run_dir)
    start = parse_start(args.start, ctl.state_names)
    path = control(ctl, start, goal, search=not args.no_search)
    if args.write_dat is not None:
        from morphq.commands.aero_output import write_final_shape

        write_final_shape(ctl, path.states[-1], args.write_dat)
    if args.json:
        sys.stdout.write(json.dumps(path.to_dict(), indent=2) + "\n")
    else:
        print(format_path(path))
    return 0
