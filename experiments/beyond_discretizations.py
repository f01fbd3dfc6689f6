"""docs/beyond.md, section 1: the five node generators on the paper's problem.

    python experiments/beyond_discretizations.py [--seeds 10] [--jobs 2] [--out DIR]

Prints (1) the five generators at tuned's node counts [100, 200, 400] and at the paper's
[181, 359, 2003], all other settings tuned's; (2) the level-1 coverage diagnostics
(morphq.grid.coverage.coverage) of each generator's 100 nodes over the seeds, beside the outcome; (3)
the fewest nodes (n, 2n, 4n) per generator that keep every seed converged by both criteria at
every level with end-to-end success >= 98 % (a coarse search over n).
"""

from __future__ import annotations

import statistics
from typing import Any

from beyond_common import HEADER, parser, passes, row, run_cases, save, spread, versions
from morphq.experiment.config import load_config, with_overrides

METHODS = ("halton", "scrambled_halton", "sobol", "random", "lattice")
SEARCH = (30, 40, 50, 60, 80, 100, 120, 150, 200)


def failure_table(sres: dict[str, list[dict[str, Any]]]) -> None:
    """Print the coverage and pseudogoals of the search runs that failed beside those that passed."""
    print("\n## Search runs that failed vs passed (randomised generators, all n pooled)\n")
    print(
        "| generator | runs failed / passed | n of the failures | level-1 CD, failed vs passed "
        "| level-1 max NN spacing / ideal | level-1 pseudogoals | last-level pseudogoals |"
    )
    print("|---|---|---|---|---|---|---|")
    for m in ("scrambled_halton", "sobol", "random"):
        groups: dict[bool, list[tuple[int, dict[str, Any]]]] = {True: [], False: []}
        for n in SEARCH:
            for r in sres[f"{m} n={n}"]:
                if "error" not in r:
                    groups[passes([r])].append((n, r))
        fail, ok = groups[False], groups[True]

        def med(runs: list[tuple[int, dict[str, Any]]], f: object) -> str:
            return f"{statistics.median(f(r) for _, r in runs):.3g}" if runs else "-"  # type: ignore[operator]

        cells = [
            (lambda r: r["l1_coverage"]["discrepancy"]),
            (lambda r: r["l1_coverage"]["max_spacing"] / r["l1_coverage"]["ideal_spacing"]),
            (lambda r: r["levels"][0]["pseudogoals"]),
            (lambda r: r["levels"][-1]["pseudogoals"]),
        ]
        text = " | ".join(f"{med(fail, f)} vs {med(ok, f)}" for f in cells)
        ns = sorted({n for n, _ in fail})
        print(f"| {m} | {len(fail)} / {len(ok)} | {ns} | {text} |")


def main() -> None:
    args = parser(__doc__.splitlines()[0]).parse_args()
    seeds = list(range(args.seeds))
    tuned = load_config("tuned")
    print(f"# {versions()}; seeds 0-{seeds[-1]}; base: tuned\n")

    cases = {}
    for nodes in ("[100, 200, 400]", "[181, 359, 2003]"):
        for m in METHODS:
            cases[f"{m} {nodes}"] = with_overrides(
                tuned, [f"grid.method={m}", f"grid.nodes={nodes}"]
            )
    res = run_cases(cases, seeds, args.jobs)
    print("## Same node counts\n")
    print(HEADER.replace("| case |", "| generator, nodes (total) |"))
    for label, runs in res.items():
        ok = [r for r in runs if "error" not in r]
        total = spread([r["total_nodes"] for r in ok]) if ok else "-"
        print(row(f"{label} ({total})", runs))

    print("\n## Level-1 coverage (100 nodes) and outcome\n")
    print(
        "| generator | node sets | discrepancy (CD) | min spacing | mean NN spacing "
        "| max NN spacing | level-1 pseudogoals | total episodes | worst end-to-end |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for m in METHODS:
        ok = [r for r in res[f"{m} [100, 200, 400]"] if "error" not in r]
        cov = [r["l1_coverage"] for r in ok]
        distinct = len({(c["discrepancy"], c["min_spacing"]) for c in cov})
        print(
            f"| {m} | {distinct} | {spread([c['discrepancy'] for c in cov], 5)} "
            f"| {spread([c['min_spacing'] for c in cov], 4)} "
            f"| {spread([c['mean_spacing'] for c in cov], 4)} "
            f"| {spread([c['max_spacing'] for c in cov], 4)} "
            f"| {spread([r['levels'][0]['pseudogoals'] for r in ok])} "
            f"| {spread([r['total_episodes'] for r in ok])} "
            f"| {min(r['end_to_end_success'] for r in ok) * 100:.2f} % |"
        )

    search = {
        f"{m} n={n}": with_overrides(
            tuned, [f"grid.method={m}", f"grid.nodes=[{n}, {2 * n}, {4 * n}]"]
        )
        for m in METHODS
        for n in SEARCH
    }
    sres = run_cases(search, seeds, args.jobs)
    print("\n## Equal accuracy: nodes (n, 2n, 4n), every seed converged and >= 98 % end-to-end\n")
    print(
        "| generator | "
        + " | ".join(f"n={n}" for n in SEARCH)
        + " | fewest passing | passing at every n from |"
    )
    print("|---|" + "---|" * (len(SEARCH) + 2))
    best: dict[str, int | None] = {}
    for m in METHODS:
        cells, first, every = [], None, None
        for n in SEARCH:
            runs = sres[f"{m} n={n}"]
            ok = [r for r in runs if "error" not in r]
            good = passes(runs)
            worst = min((r["end_to_end_success"] for r in ok), default=float("nan")) * 100
            conv = sum(all(lv["stop_reason"] == "converged" for lv in r["levels"]) for r in ok)
            if not ok:
                cells.append("error (no level-1 node in the goal band)")
            else:
                verdict = "pass" if good else "fail"
                cells.append(f"{verdict} ({worst:.1f} %, {conv}/{len(runs)})")
            if good and first is None:
                first = n
            if good and every is None:
                every = n
            elif not good:
                every = None
        best[m] = first
        print(f"| {m} | " + " | ".join(cells) + f" | {first} | {every} |")
    print("\n(cell: pass/fail (worst-seed end-to-end, runs converged at every level))\n")
    print("## Each generator at its fewest passing nodes\n")
    print(HEADER.replace("| case |", "| generator, n (total nodes) |"))
    for m in METHODS:
        n = best[m]
        if n is None:
            print(f"| {m} | none of n in {SEARCH} passes | | | | | | |")
            continue
        runs = sres[f"{m} n={n}"]
        total = statistics.median(r["total_nodes"] for r in runs)
        print(row(f"{m}, n={n} ({total:g})", runs))
    failure_table(sres)
    path = save(args.out, "beyond_discretizations", {"same": res, "search": sres})
    print(f"\nraw results: {path}")


if __name__ == "__main__":
    main()
