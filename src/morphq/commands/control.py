"""``morphq control RUN --start t=12,m=1.0 --goal cl=0.45``: morph a shape to a requirement.

Reads the run directory (one goal, or a goal set from ``morphq learn --goals``), runs
:func:`morphq.learn.control.flight.control` and prints the morph path: every move (state, coefficients,
level, how it was chosen), the final coefficients and the error on each required coefficient against its tolerance.
``--json`` prints ``{"goal", "reached", "tolerance", "error", "learned", "moves", "path"}``
(docs/control.md). Exit status: 0 reached, 1 not reached (the path is still printed), 2 bad
input.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

__all__ = [
    "format_learned",
    "format_path",
    "format_preference",
    "format_refined",
    "format_verdict",
    "register",
    "run",
]

_EPILOG = """\
examples:
  morphq control runs/goals --start t=12,m=1.0 --goal cl=0.45
  morphq control runs/goals --start thickness=15,camber=3 --goal cl=0.62 --json
  morphq control runs/trim --start t=12,m=1,p=40,alpha=2 --goal cl=0.5,cm=-0.05
  morphq control runs/goals --start t=12,m=1 --goal cl=0.45 --prefer min-cd --re 1e6
  morphq control runs/goals --start t=12,m=1 --goal cl=0.45 --prefer min-cd --re 1e6 --prefer-refine

The start must lie in the run's domain D and give every state axis (t, m, p, alpha or the full
names); the goal must name the coefficient(s) the run learned, within the learned range.
--tol gives the tolerance on each required coefficient (default: the run's final goal range).
A value between learned goals that none of their controllers reaches is learned into the
run directory (level 1 and the nodes already evaluated are shared), unless --no-learn.
Exit status: 0 reached, 1 not reached (the path and JSON are still printed), 2 bad input.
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
    from morphq.commands.control_args import add_tolerance_option

    add_tolerance_option(p)
    p.add_argument(
        "--no-search",
        action="store_true",
        help="follow the learned policies only (no final search)",
    )
    p.add_argument("--json", action="store_true", help="print the path as JSON")
    p.add_argument("--write-dat", metavar="FILE", help="write the final shape as a Selig .dat file")
    p.set_defaults(func=run)


def format_verdict(path: Any) -> str:
    """One line: reached or not, the error on each coefficient against its tolerance."""
    errs = ", ".join(
        f"{k} = {path.requirement[k]:g}: error {path.errors[k]:+.2e} (tolerance +-{path.tolerances[k]:g})"
        for k in path.requirement
    )
    learned = ", ".join(f"{k} = {v:g}" for k, v in path.learned.items())
    verdict = "reached" if path.reached else "NOT reached"
    handovers = sum(1 for k in path.kinds if k == "handover")
    preferred = sum(1 for k in path.kinds if k == "prefer")
    others = "".join(  # every move counted, so that the parts add up to the moves
        f", {n} {what}"
        for n, what in (
            (handovers, "hand-over" if handovers == 1 else "hand-overs"),
            (preferred, "toward the preference"),
        )
        if n
    )
    return (
        f"{verdict}: {errs}; {path.moves} moves ({path.policy_moves} by the policy, "
        f"{path.search_moves} by the final search{others}), following the controller learned "
        f"for {learned}"
    )


def format_learned(path: Any, run: Any) -> str | None:
    """The line saying that a goal was learned into the run for this requirement, or None."""
    entry = path.learned_on_demand
    if entry is None:
        return None
    req = ", ".join(f"{k} = {v:g}" for k, v in path.requirement.items())
    refined = entry.get("refined") or {}
    how = "; at a goal region within each tolerance: " if refined else ""
    how += ", ".join(f"{k} {v:g}" for k, v in refined.items())
    return (
        f"learned {req} into {run}/{entry['dir']} (no learned goal's controller reached it"
        f"{how}): {entry['aero_evaluations']} aerodynamic evaluations, "
        f"{entry['wall_time_s']:.1f} s"
    )


def format_preference(path: Any) -> str | None:
    """The line comparing the preferred shape with where the plain controller stops, or None."""
    pref = path.preference
    if pref is None:
        return None
    what = {"min-cd": "cd", "min-abs-cm": "|cm|", "min-travel": "travel"}[pref["prefer"]]
    shapes = "shape" if pref["candidates"] == 1 else "shapes"
    line = (
        f"preferred {pref['prefer']} ({pref['model']}): {what} {pref['cost']:.5g} against "
        f"{pref['plain_cost']:.5g} where the plain controller stops ({pref['plain_moves']} "
        f"moves, travel {pref['plain_travel']:.3f}); {path.moves} moves, travel "
        f"{pref['travel']:.3f}, among {pref['candidates']} {shapes} within tolerance"
    )
    band = pref.get("refined")
    if band:
        req = ", ".join(f"{k} = {v:g}" for k, v in band["learned"].items())
        line += (
            f" ({band['candidates']} of them on the band of the goal learned for {req} with "
            f"more nodes; the preferred shape {'is' if band['chosen'] else 'is not'} one of them)"
        )
    if pref["off_band"]:
        off = pref["off_band"]
        line += (
            f"; the way leaves the band: {off} {'shape' if off == 1 else 'shapes'} after the "
            "requirement was first met "
            f"{'does' if off == 1 else 'do'} not meet it (--prefer-route band keeps it)"
        )
    else:
        line += "; the way stays within tolerance"
    return line


def format_refined(path: Any, run: Any) -> str | None:
    """The line saying that a goal with more nodes along the band was learned into the run
    for this preference (``--prefer-refine``), or None."""
    band = (path.preference or {}).get("refined") or {}
    entry = band.get("learned_on_demand")
    if entry is None:
        return None
    req = ", ".join(f"{k} = {v:g}" for k, v in band["learned"].items())
    how = ", ".join(f"{k} {v:g}" for k, v in (entry.get("refined") or {}).items())
    return (
        f"learned {req} into {run}/{entry['dir']} along the band for --prefer-refine ({how}): "
        f"{entry['aero_evaluations']} aerodynamic evaluations, {entry['wall_time_s']:.1f} s"
    )


def format_path(path: Any, title: str | None = None) -> str:
    """A morph path as a table: one row per shape, then the outcome."""
    names = list(path.state_names)
    coeffs = [(name, {"cl": path.cl, "cm": path.cm}[slot]) for name, slot in path.coefficient_slots]
    head = f"{'move':>4} {'level':>5} {'kind':<8} " + " ".join(f"{n:>10}" for n in names)
    head += "".join(f" {name:>8}" for name, _ in coeffs)
    lines = [title] if title else []
    lines.append(head)
    for i in range(path.states.shape[0]):
        lines.append(
            f"{i:>4} {int(path.levels[i]):>5} {path.kinds[i]:<8} "
            + " ".join(f"{v:>10.4f}" for v in path.states[i])
            + "".join(f" {values[i]:>8.4f}" for _, values in coeffs)
        )
    lines.append(format_verdict(path))
    preferred = format_preference(path)
    if preferred:
        lines.append(preferred)
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Run ``morphq control`` with parsed arguments; return the exit status."""
    from morphq.airfoil.requirements import parse_requirement
    from morphq.commands.control_args import (
        check_alpha,
        check_reynolds,
        check_tolerance_spread,
        parse_tolerance,
    )
    from morphq.experiment.conditions import FlightConditions
    from morphq.experiment.control import parse_start
    from morphq.learn.control.flight import check_refine, control

    check_refine(args.prefer_refine, [args.prefer], not args.no_learn)
    check_reynolds(args.reynolds, [args.prefer])
    check_alpha(args.alpha)
    ctl = FlightConditions.from_run(args.run_dir).at(args.alpha)
    goal = parse_requirement(args.goal, names=ctl.names)  # the run's own coefficient names
    tol = parse_tolerance(args.tol, ctl.names)
    check_tolerance_spread(tol, ctl, list(goal))
    start = parse_start(args.start, ctl.state_names)
    if args.write_dat is not None:  # the output checked before the work (issue 17)
        from morphq._output import check_output

        check_output(args.write_dat, "--write-dat", formats={"dat": "Selig coordinate file"})
    from morphq.experiment.compiling import prepare_for

    prepare_for(ctl.config)  # kernels compiled once, with the notice on stderr (issue 21)
    path = control(
        ctl,
        start,
        goal,
        search=not args.no_search,
        tolerance=tol,
        learn=not args.no_learn,
        prefer=args.prefer,
        reynolds=args.reynolds,
        prefer_refine=args.prefer_refine,
        prefer_route=args.prefer_route,
    )
    if args.write_dat is not None:
        from morphq.commands.aero_output import write_final_shape

        write_final_shape(ctl, path.states[-1], args.write_dat)
    if args.json:
        sys.stdout.write(json.dumps(path.to_dict(), indent=2) + "\n")
    else:
        for line in (format_learned(path, args.run_dir), format_refined(path, args.run_dir)):
            if line:
                print(line)
        print(format_path(path))
    return 0 if path.reached else 1
