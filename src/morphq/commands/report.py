"""``morphq report RUN_OR_STUDY_DIR``: one self-contained report.html of a run or a study.

The page (:mod:`morphq.plotting.report`) embeds every figure as a PNG and loads nothing else:
it can be mailed or archived as one file. It is written atomically to ``DIR/report.html`` or
``--out``; ``--open`` then shows it in the default web browser, where there is one.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from morphq.commands import add_shared_flags

__all__ = ["register", "run"]

_EPILOG = """\
examples:
  morphq report runs/paper-seed0                 writes runs/paper-seed0/report.html
  morphq report runs/study-tuned --open          a study: across-seed tables and figures
  morphq report runs/paper-seed0 --out /tmp/r.html
"""


def register(subparsers: Any) -> None:
    """Add the ``report`` subcommand."""
    p = subparsers.add_parser(
        "report",
        help="write one self-contained HTML report of a run or a study",
        description=(
            "Write report.html: configuration, levels table, the paper's Table 3 and reported "
            "figures beside the run's, end-to-end success, every figure; for a study directory "
            "the across-seed tables and figures. Figures are embedded; the page loads nothing."
        ),
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("run_dir", metavar="DIR", help="a run directory (morphq learn) or a study "
                   "directory (morphq study)")  # fmt: skip
    add_shared_flags(p, out=("FILE.html", "where to write the report (default: DIR/report.html)"),
                     quiet="no progress bar")  # fmt: skip
    p.add_argument("--open", action="store_true", help="open the report in the web browser")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``morphq report`` with parsed arguments; return the exit status."""
    from morphq._validate import describe_path
    from morphq.experiment.store.output import check_output, write_text
    from morphq.plotting.report import build_report

    source = Path(args.run_dir)
    if not source.is_dir():
        raise FileNotFoundError(
            f"{str(source)!r} is {describe_path(source)}, not a run or study directory"
        )
    out = Path(args.out) if args.out is not None else source / "report.html"
    check_output(out, "--out", formats={"html": "HTML", "htm": "HTML"})
    t0 = time.perf_counter()
    from morphq.plotting.goalset import build_goal_set_report, is_goal_set

    if is_goal_set(source):  # the set's page, and each goal's own report it links to
        text = build_goal_set_report(source, lambda goal: _goal_report(goal, args.quiet))
    else:
        text = build_report(source, progress=not args.quiet and sys.stderr.isatty())
    write_text(out, text)
    size = out.stat().st_size / 1e6
    print(f"wrote {out} ({size:.1f} MB in {time.perf_counter() - t0:.1f} s)")
    if args.open:
        _open(out)
    return 0


def _goal_report(goal: Path, quiet: bool) -> Path:
    """Write one goal's report (``goal/report.html``) for the goal set's page to link."""
    from morphq.experiment.store.output import atomic_write
    from morphq.plotting.report import build_report

    path = goal / "report.html"
    with atomic_write(path) as handle:
        handle.write(build_report(goal).encode("utf-8"))
    if not quiet:
        print(f"wrote {path}", file=sys.stderr, flush=True)
    return path


def _open(path: Path) -> None:
    import webbrowser

    try:
        webbrowser.get()
    except webbrowser.Error:
        print(f"no web browser found here; open {path} on a machine with one", file=sys.stderr)
        return
    webbrowser.open(path.resolve().as_uri())
