"""``morphq study``: one configuration over many seeds, in parallel, with median and spread."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from morphq.commands import add_config_arguments


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add the ``study`` subcommand."""
    p = sub.add_parser(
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
    p.add_argument("--jobs", type=int, default=1, help="worker processes (default: 1)")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run on a Dask cluster at ADDRESS (e.g. tcp://host:8786; needs morphq[dask]); "
        "--out must then be on storage the workers share",
    )
    p.add_argument("--out", default=None, help="study directory (default: runs/study-<name>)")
    p.add_argument("--json", action="store_true", help="print the aggregate as JSON on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the study described by ``args``."""
    from morphq.experiment.config import load_config
    from morphq.experiment.study import format_table, parse_seeds, run_study

    config = load_config(args.config, args.overrides)
    seeds = parse_seeds(args.seeds)
    from morphq._validate import check_int

    jobs = check_int("--jobs", args.jobs, 1, 256)
    out = Path(args.out) if args.out else Path("runs") / f"study-{config.name}"
    done = 0
    reused: set[int] = set()

    def on_done(seed: int, summary: dict[str, object]) -> None:
        nonlocal done
        done += 1
        if not args.quiet:
            e2e = summary.get("end_to_end_success")
            e2e_s = f"{100 * float(e2e):.1f} %" if isinstance(e2e, int | float) else "-"
            tag = f" (reused {out / f'seed{seed}'})" if seed in reused else ""
            print(
                f"[{done}/{len(seeds)}] seed {seed}: episodes {summary.get('total_episodes')}, "
                f"end-to-end success {e2e_s}{tag}",
                file=sys.stderr,
                flush=True,
            )

    if args.scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise ValueError(
                "--scheduler needs Dask's distributed package: pip install 'morphq[dask]'"
            ) from None
        with Client(args.scheduler) as client:
            study = run_study(
                config,
                seeds,
                out=out.resolve(),
                on_done=on_done,
                executor=client.get_executor(),
                on_reused=reused.add,
            )
    else:
        study = run_study(config, seeds, jobs=jobs, out=out, on_done=on_done, on_reused=reused.add)
    if args.json:
        print(json.dumps(study.aggregate, indent=2))
    else:
        print(format_table(study.aggregate))
        print(f"\nwrote {out / 'study.json'}, {out / 'study.csv'} and {len(seeds)} run directories")
    return 0
