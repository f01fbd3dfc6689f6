"""Held-out robustness studies of the controller (issue 10; docs/reproduction.md, docs/dimensions.md).

Convention: settings are chosen on seeds 0-99 ("tuning"); robustness claims come from seeds
10000 and up ("held out"), never used to choose anything.

Two kinds of study, both with :func:`morphq.experiment.studies.study.run_study` (run directories under
``--out``, reused when complete, so an interrupted study resumes):

- ``seeds``: one configuration over many seeds (e.g. ``tuned`` with scrambled Halton nodes,
  200 seeds); every run draws its own node set.
- ``goals``: one configuration over a grid of goals (``goal.target`` from 0.1 to 0.9) times
  seeds; a single goal can be met by luck at a coarse node, a grid of them cannot.

Both print a Markdown table: cases, exact end-to-end success (median, worst case and where),
how many cases reach the threshold, the sampled figure, the share reached through the last
level's policy, aerodynamic evaluations (median and maximum), how many runs the refinement
touched and the failure classes left. A run directory written before the exact verification
existed is verified from its level files (:func:`morphq.learn.verify.verify_controller`).

Usage (the commands behind the tables in docs/)::

    python experiments/robustness.py seeds --config tuned --set grid.method=scrambled_halton \
        --seeds 10000-10199 --jobs 2 --out runs/heldout/tuned
    python experiments/robustness.py seeds --config paper --seeds 10000-10199 --jobs 2 \
        --out runs/heldout/paper
    python experiments/robustness.py goals --config three_params --seeds 10000-10009 \
        --goals 20 --jobs 2 --out runs/heldout/three_params
    python experiments/robustness.py goals --config four_params --seeds 10000-10009 \
        --goals 20 --jobs 2 --out runs/heldout/four_params

Add ``--threshold 0.98`` (goals) or ``0.99`` (seeds, the default) for the pass count.

The runs go to the one worker pool (:func:`morphq.experiment.pool.process_pool`: its workers
die with this script, also on SIGKILL).

``fuzz-table`` tabulates two reports of the fuzz suite's survey mode (docs/robustness.md)::

    MORPHQ_FUZZ_SURVEY=1 MORPHQ_FUZZ_REPORT=before.jsonl PYTHONPATH=<old>/src:tests \
        python -m pytest tests/fuzz -n 0
    python experiments/robustness.py fuzz-table --before before.jsonl --after after.jsonl
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import load_config, with_overrides
from morphq.experiment.pool import process_pool
from morphq.experiment.studies.study import parse_seeds, run_study


def _exact_of(summary: dict[str, Any], run_dir: Path) -> tuple[float, float]:
    """(exact end to end, exact share through the last level) of a run."""
    if summary.get("end_to_end_exact") is not None:
        return float(summary["end_to_end_exact"]), float(summary["end_to_end_exact_last_level"])
    from morphq.experiment.results import load_result
    from morphq.learn.verify import verify_controller

    run = load_result(run_dir)
    cfg = run.config
    steps = [cfg.level_learning(j).max_steps for j in range(1, len(run.levels) + 1)]
    lo, hi = run.domain
    ver = verify_controller(
        run.levels, lo, hi, cfg.goal.target, cfg.goal_ranges()[-1], steps,
        goal_ranges=[lev.goal_range for lev in run.levels],
    )  # fmt: skip
    summary["verification"] = ver.to_dict(run.levels)
    return ver.end_to_end, ver.last_level


def _cases(out: Path, label: str, summaries: list[dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for s in summaries:
        if "failed" in s:
            rows.append({"label": label, "seed": s.get("seed"), "failed": s["failed"]})
            continue
        exact, last = _exact_of(s, out / f"seed{s['seed']}")
        ref = s.get("refinement") or {}
        kinds = (s.get("verification") or {}).get("failure_share") or {}
        rows.append(
            {
                "label": label,
                "seed": s["seed"],
                "exact": exact,
                "last": last,
                "sampled": s["end_to_end_success"],
                "evals": s["aero_evaluations"],
                "episodes": s["total_episodes"],
                "added": int(ref.get("nodes_added", 0)),
                "kinds": {k: v for k, v in kinds.items() if v},
            }
        )
    return rows


def _pct(x: float, digits: int = 2) -> str:
    return f"{100 * x:.{digits}f} %"


def table(name: str, rows: list[dict[str, Any]], threshold: float) -> str:
    """One Markdown row per study, and a line per case below the threshold."""
    ok = [r for r in rows if "failed" not in r]
    exact = np.array([r["exact"] for r in ok])
    worst = min(ok, key=lambda r: r["exact"])
    evals = np.array([r["evals"] for r in ok])
    kinds: dict[str, int] = {}
    for r in ok:
        for k in r["kinds"]:
            kinds[k] = kinds.get(k, 0) + 1
    head = (
        "| study | cases | exact end to end, median [worst] | worst case | "
        f">= {100 * threshold:g} % | sampled, median [worst] | through the last level, "
        "median [min] | aero evaluations, median / max | refined runs | failures left |\n"
        "|---|---|---|---|---|---|---|---|---|---|"
    )
    where = f"{worst['label']} seed {worst['seed']}".strip()
    line = (
        f"| {name} | {len(ok)}{f' ({len(rows) - len(ok)} failed)' if len(ok) < len(rows) else ''}"
        f" | {_pct(float(np.median(exact)))} [{_pct(float(exact.min()))}] | {where} "
        f"| {int(np.sum(exact >= threshold))} of {len(ok)} "
        f"| {_pct(float(np.median([r['sampled'] for r in ok])))} "
        f"[{_pct(min(r['sampled'] for r in ok))}] "
        f"| {_pct(float(np.median([r['last'] for r in ok])), 1)} "
        f"[{_pct(min(r['last'] for r in ok), 1)}] "
        f"| {int(np.median(evals))} / {int(evals.max())} "
        f"| {sum(1 for r in ok if r['added'])} (up to {max(r['added'] for r in ok)} nodes) "
        f"| {', '.join(f'{k} in {v}' for k, v in sorted(kinds.items())) or 'none'} |"
    )
    low = [
        f"- below {100 * threshold:g} %: {r['label']} seed {r['seed']}: exact {_pct(r['exact'])}"
        f" ({', '.join(f'{k} {_pct(v)}' for k, v in r['kinds'].items())})"
        for r in sorted(ok, key=lambda r: r["exact"])
        if r["exact"] < threshold
    ]
    return "\n".join([head, line, *low])


def _outcome(row: dict[str, Any]) -> str:
    if row.get("kind") == "n/a":
        return "n/a"
    if row.get("problem"):
        return "broken"
    return "ok" if row.get("kind") == "ok" else "exit 2"


def fuzz_table(before: Path, after: Path) -> str:
    """Per command: cases, and ok / one-line exit 2 / broken (/ not applicable) before and after.

    A case is broken when the outcome breaks the promise (a traceback, a hang, files changed on
    exit 2) or is not the expected one (exit 0 where a refusal is due: a device written, a
    symbolic link replaced, an edited summary followed).
    """
    rows = {}
    for name, path in (("before", before), ("after", after)):
        for line in path.read_text().splitlines():
            r = json.loads(line)
            rows.setdefault((r["command"], r["case"]), {})[name] = _outcome(r)
    per: dict[str, dict[str, collections.Counter[str]]] = {}
    for (command, _), got in rows.items():
        c = per.setdefault(
            command, {"before": collections.Counter(), "after": collections.Counter()}
        )
        for side in ("before", "after"):
            c[side][got.get(side, "n/a")] += 1
    out = ["| command | cases | before: ok / one-line exit 2 / broken / n/a | after: ok / one-line "
           "exit 2 / broken |", "|---|---|---|---|"]  # fmt: skip
    for command in sorted(per, key=lambda c: (c != "-", c)):
        b, a = per[command]["before"], per[command]["after"]
        n = sum(a.values())
        name = "(no command, unknown command or option)" if command == "-" else f"`{command}`"
        out.append(
            f"| {name} | {n} | {b['ok']} / {b['exit 2']} / {b['broken']} / {b['n/a']} | "
            f"{a['ok']} / {a['exit 2']} / {a['broken']} |"
        )
    return "\n".join(out)


def main(argv: list[str] | None = None) -> int:
    """Run (or re-read) a study and print its table."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("kind", choices=("seeds", "goals", "fuzz-table"))
    p.add_argument("--before", help="fuzz-table: the survey report of the old morphq")
    p.add_argument("--after", help="fuzz-table: the survey report of this morphq")
    p.add_argument("--config", default="tuned")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--seeds", default="10000-10009")
    p.add_argument("--goals", type=int, default=20, help="goals from --low to --high")
    p.add_argument("--low", type=float, default=0.1)
    p.add_argument("--high", type=float, default=0.9)
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--threshold", type=float, default=None)
    p.add_argument("--out", default=None)
    args = p.parse_args(argv)
    if args.kind == "fuzz-table":
        print(fuzz_table(Path(args.before), Path(args.after)))
        return 0
    if args.out is None:
        p.error("--out is required for seeds and goals")
    try:
        seeds = parse_seeds(args.seeds)
        config: ExperimentConfig = load_config(args.config, args.set)
    except (ValueError, TypeError, FileNotFoundError) as exc:
        print(f"robustness.py: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    threshold = args.threshold or (0.99 if args.kind == "seeds" else 0.98)
    rows: list[dict[str, Any]] = []
    with process_pool(args.jobs) as pool:
        if args.kind == "seeds":
            res = run_study(config, seeds, out=out, executor=pool)
            rows = _cases(out, "", list(res.summaries))
        else:
            for goal in np.linspace(args.low, args.high, args.goals):
                cfg = with_overrides(config, [f"goal.target={goal:.6g}"])
                sub = out / f"goal{goal:.4f}"
                res = run_study(cfg, seeds, out=sub, executor=pool)
                rows += _cases(sub, f"cl {goal:.4f}", list(res.summaries))
                done = rows[-len(seeds) :]
                print(
                    f"goal {goal:.4f}: exact worst {_pct(min(r.get('exact', 0.0) for r in done))}",
                    file=sys.stderr,
                    flush=True,
                )
    name = f"`{config.name}`" + (f" {' '.join(args.set)}" if args.set else "")
    print(table(name, rows, threshold))
    return 0


if __name__ == "__main__":
    sys.exit(main())
