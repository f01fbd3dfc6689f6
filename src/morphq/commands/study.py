"""``morphq study``: one configuration over many seeds, in parallel, with median and spread."""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import contextlib
import functools
import json
import sys
from pathlib import Path
from typing import Any

from morphq.commands import add_config_arguments, add_shared_flags


def register(subparsers: Any) -> None:
    """Add the ``study`` subcommand."""
    p = subparsers.add_parser(
        "study",
        help="run a configuration over many seeds and aggregate the results",
        description=(
            "Run one configuration once per seed (in parallel with --jobs), write each run "
            "directory under --out/seed<N>, and print the median [min, max] over seeds of "
            "every figure of the reproduction. Runs already complete in --out are reused, so "
            "an interrupted study resumes."
        ),
    )
    add_config_arguments(p)
    p.add_argument("--seeds", default="0-9", help="seeds, e.g. 0-9 or 1,3,5 (default: 0-9)")
    add_shared_flags(p, jobs="worker processes (default: 1)")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on a Dask cluster at ADDRESS (e.g. tcp://host:8786; needs morphq[dask]); "
        "--out must then be on storage the workers share",
    )
    add_shared_flags(
        p,
        out=("DIR", "study directory (default: runs/study-<name>)"),
        force="use --out although it holds a study of another configuration (its runs are "
        "replaced as the new ones finish)",
    )
    p.add_argument("--json", action="store_true", help="print the aggregate as JSON on stdout")
    add_shared_flags(p, quiet="no progress lines on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the study described by ``args``; a directory of another study or run is refused
    with the remedy worded for the command line."""
    from morphq.experiment.studies.study import RunDirectoryError

    try:
        return _study(args)
    except RunDirectoryError as exc:
        raise ValueError(f"{exc}; choose another --out, or pass --force to replace it") from None


def _study(args: argparse.Namespace) -> int:
    from morphq._output import check_out_path
    from morphq.experiment.config import load_config
    from morphq.experiment.store.lock import claim
    from morphq.experiment.studies.study import check_study_dir, parse_seeds, record_study_config

    config = load_config(args.config, args.overrides)
    from morphq.commands import refuse_goal_targets

    refuse_goal_targets(config, "study")
    seeds = parse_seeds(args.seeds, "--seeds")
    from morphq._validate import check_int

    jobs = check_int("--jobs", args.jobs, 1, 256)
    out = check_out_path(Path("runs") / f"study-{config.name}" if args.out is None else args.out)
    check_study_dir(out, config, force=args.force)
    client = None
    if args.scheduler:
        from morphq.commands.scheduler import connect_scheduler

        client = connect_scheduler(args.scheduler)  # within 10 s, before any directory
    try:
        with claim(out) as lock:  # a second study into --out exits 2 here
            check_study_dir(out, config, force=args.force)  # again, now that it is ours
            record_study_config(out, config)
            try:
                return _run(args, config, seeds, jobs, out, client)
            except BaseException as exc:
                from morphq.experiment.pool import Terminated

                done = sum(1 for s in seeds if (out / f"seed{s}" / "summary.json").is_file())
                if lock.created and done == 0:
                    lock.release()
                    _remove_empty_study(out)  # a failed start leaves nothing behind
                if not isinstance(exc, KeyboardInterrupt):
                    raise
                what = "terminated" if isinstance(exc, Terminated) else "interrupted"
                hint = "run the same command again to resume" if done else "nothing saved"
                print(
                    f"morphq study: {what}; {done} of {len(seeds)} runs are complete in {out}; "
                    f"{hint}",
                    file=sys.stderr,
                )
                return 143 if isinstance(exc, Terminated) else 130
    finally:
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=2)


def _remove_empty_study(out: Path) -> None:
    """Remove a study directory this command created and that holds no finished run."""
    for name in ("config.toml",):
        with contextlib.suppress(OSError):
            (out / name).unlink()
    from morphq.experiment.store.lock import LOCK_NAME

    for child in out.glob("seed*"):
        if child.is_dir() and {c.name for c in child.iterdir()} <= {LOCK_NAME}:
            with contextlib.suppress(OSError):
                (child / LOCK_NAME).unlink()  # left by a worker killed with the study
            with contextlib.suppress(OSError):
                child.rmdir()
    with contextlib.suppress(OSError):
        out.rmdir()


def _run(
    args: argparse.Namespace,
    config: Any,
    seeds: tuple[int, ...],
    jobs: int,
    out: Path,
    client: Any,
) -> int:
    from morphq.experiment.pool import sigterm_raises
    from morphq.experiment.progress import SetProgress
    from morphq.experiment.studies.study import run_study
    from morphq.experiment.studies.study_report import format_table

    reused: set[int] = set()

    def seed_line(seed: int, summary: dict[str, object]) -> str:
        e2e = summary.get("end_to_end_success")
        e2e_s = f"{100 * float(e2e):.1f} %" if isinstance(e2e, int | float) else "-"
        tag = f" (reused {out / f'seed{seed}'})" if seed in reused else ""
        return (
            f"seed {seed}: episodes {summary.get('total_episodes')}, end-to-end success "
            f"{e2e_s}{tag}"
        )

    on_done = SetProgress(len(seeds), seed_line, quiet=args.quiet)

    from morphq.experiment.compiling import prepare_for

    prepare_for(config, quiet=args.quiet)  # once, here, not in every worker at once
    study_of = functools.partial(
        run_study, config, seeds, on_done=on_done, force=args.force, on_reused=reused.add
    )
    with sigterm_raises():
        if client is not None:
            try:
                study = study_of(out=out.resolve(), executor=client.get_executor())
            except (OSError, cf.CancelledError, TimeoutError) as exc:
                reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
                raise ValueError(
                    f"--scheduler: lost the Dask scheduler at {args.scheduler!r} during the study "
                    f"({type(exc).__name__}: {reason}); completed runs in {out} are kept: run "
                    "the same command again to resume"
                ) from None
        else:
            study = study_of(jobs=jobs, out=out)
    if args.json:
        print(json.dumps(study.aggregate, indent=2))
    else:
        print(format_table(study.aggregate))
        print(f"\nwrote {out / 'study.json'}, {out / 'study.csv'} and {len(seeds)} run directories")
    return 0
