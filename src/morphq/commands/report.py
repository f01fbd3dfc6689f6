"""``morphq report RUN_OR_STUDY_DIR``: one self-contained report.html of a run or a study.

The page (:mod:`morphq.plotting.report`) embeds every figure as a PNG and loads nothing else:
it can be mailed or archived as one file. It is written atomically to ``DIR/report.html`` or
``--out``; ``--open`` then shows it in the default web browser, where there is one.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from morphq.commands import add_run_or_study_dir, add_shared_flags

__all__ = ["register", "run", "write_goal_reports"]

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
    add_run_or_study_dir(p)
    add_shared_flags(
        p,
        out=("FILE.html", "where to write the report (default: DIR/report.html)"),
        quiet="no progress bar or lines",
        force="a goal set: write every goal's own report again, even those up to date",
        jobs="worker processes drawing the figures, or for a goal set writing the goals' own "
        "reports (default: the cores, at most 4)",
        jobs_default=None,
    )
    p.add_argument("--open", action="store_true", help="open the report in the web browser")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``morphq report`` with parsed arguments; return the exit status."""
    from morphq._output import check_output, check_path_text, write_text
    from morphq._validate import describe_path
    from morphq.plotting.report import build_report

    source = Path(args.run_dir)
    if not source.is_dir():
        raise FileNotFoundError(
            f"{str(source)!r} is {describe_path(source)}, not a run or study directory"
        )
    out = check_path_text(args.out, "--out") if args.out is not None else source / "report.html"
    check_output(out, "--out", formats={"html": "HTML", "htm": "HTML"})
    from morphq._validate import check_int
    from morphq.plotting.writing import default_jobs

    jobs = default_jobs() if args.jobs is None else check_int("--jobs", args.jobs, 1, 64)
    t0 = time.perf_counter()
    from morphq.plotting.goalset import build_goal_set_report, is_goal_set

    if is_goal_set(source):  # each goal's own report, then the set's page that links them
        say = None if args.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
        write_goal_reports(source, jobs=jobs, force=args.force, progress=say)
        text = build_goal_set_report(source)
    else:
        text = build_report(source, progress=not args.quiet and sys.stderr.isatty(), jobs=jobs)
    write_text(out, text, what="--out")
    size = out.stat().st_size / 1e6
    print(f"wrote {out} ({size:.1f} MB in {time.perf_counter() - t0:.1f} s)")
    if args.open:
        _open(out)
    return 0


def write_goal_reports(
    root: Path,
    *,
    jobs: int = 1,
    force: bool = False,
    progress: Callable[[str], None] | None = None,
) -> list[Path]:
    """Write the own report (``goal/report.html``) of every goal of the goal set ``root``
    that has none or an older one than its run (summary.json), or all with ``force``; return
    the reports written.

    A goal's report draws its run's figures (some seconds each), so the goals are shared out
    over ``jobs`` forked processes, a line per report written (``[k/n] PATH (s)``); a report
    up to date is kept and said so.
    """
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    from morphq.plotting.goalset import read_goal_set

    goals = [root / g["dir"] for g in read_goal_set(root)["goals"]]
    todo = [g for g in goals if force or _stale(g)]
    if progress is not None:
        kept = len(goals) - len(todo)
        workers = max(1, min(jobs, len(todo)))
        progress(
            f"writing {len(todo)} of {len(goals)} goals' own reports"
            + (f" with {workers} processes" if workers > 1 else "")
            + (f" ({kept} up to date, kept)" if kept else "")
        )
    written: list[Path] = []

    def done(path: str, seconds: float) -> None:
        written.append(Path(path))
        if progress is not None:
            progress(f"[{len(written)}/{len(todo)}] wrote {path} ({seconds:.1f} s)")

    if jobs <= 1 or len(todo) <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        for goal in todo:
            done(*_goal_report(str(goal)))
    else:  # what each worker needs, imported once here rather than once per worker
        import morphq.plotting.coefficient
        import morphq.plotting.learning
        import morphq.plotting.nodes
        import morphq.plotting.refinement
        import morphq.plotting.report
        import morphq.plotting.values  # noqa: F401

        context = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(min(jobs, len(todo)), mp_context=context) as pool:
            for future in as_completed([pool.submit(_goal_report, str(g)) for g in todo]):
                done(*future.result())
    return written


def _stale(goal: Path) -> bool:
    """Whether a goal's report is missing or older than its run's summary.json."""
    from morphq.experiment.store.layout import SUMMARY_NAME

    path = goal / "report.html"
    try:
        return path.stat().st_mtime < (goal / SUMMARY_NAME).stat().st_mtime
    except FileNotFoundError:
        return True


def _goal_report(goal: str) -> tuple[str, float]:
    """Write one goal's report (``goal/report.html``); its path and the seconds it took."""
    from morphq._output import atomic_write
    from morphq.plotting.report import build_report

    t0 = time.perf_counter()
    path = Path(goal) / "report.html"
    with atomic_write(path) as handle:
        handle.write(build_report(goal).encode("utf-8"))
    return str(path), time.perf_counter() - t0


def _open(path: Path) -> None:
    import webbrowser

    try:
        webbrowser.get()
    except webbrowser.Error:
        print(f"no web browser found here; open {path} on a machine with one", file=sys.stderr)
        return
    webbrowser.open(path.resolve().as_uri())
