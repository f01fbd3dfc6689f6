"""``morphq nodes``: generate one node set, print its coverage diagnostics, optionally save it.

The node set is :func:`morphq.grid.points.sample_nodes` of ``--method`` with ``--n`` nodes in the box
``--lower``/``--upper`` (default: the configuration's problem box, method and level-1 count).
The diagnostics are :func:`morphq.grid.coverage.coverage` and the number of boundary nodes in each of
the 2N directions of :func:`morphq.grid.neighbors.directional_neighbors`. ``--out FILE.npz`` saves
the nodes, the neighbour table and the provenance; ``--json`` prints the report as JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from morphq.commands import add_config_arguments, add_shared_flags

if TYPE_CHECKING:  # pragma: no cover
    from morphq.grid.points import Method

__all__ = ["register", "run"]

_EPILOG = """\
examples:
  morphq nodes                                   level 1 of the paper: 181 Halton nodes in D
  morphq nodes --method sobol --n 2048 --seed 3  another generator, same box
  morphq nodes --n 500 --lower 0 0 0 --upper 1 2 3 --method random --json
  morphq nodes --n 359 --skip 181 --out level1_more.npz   continue the Halton sequence
  morphq nodes --plot fig1.png                   Fig. 1: lattice, random and Halton, 2-D and 3-D
  morphq nodes --plot fig2.png --neighbors 17    Fig. 2: node 17's directional neighbours

Distances are in coordinates normalised by the box's extents. The .npz file holds points (n, N),
lower, upper, neighbors (n, 2N; column 2k left, 2k+1 right along axis k, -1 none) and
provenance (a JSON string: method, n, seed, skip, version). Docs: docs/grids.md.
"""


def register(subparsers: Any) -> None:
    """Add the ``nodes`` subcommand."""
    p = subparsers.add_parser(
        "nodes",
        help="generate a node set and print its coverage diagnostics",
        description=(
            "Generate a node set (Halton, scrambled Halton, Sobol, random or lattice) in a box, "
            "print its discrepancy, spacing and boundary counts, and optionally save it."
        ),
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--method",
        choices=("halton", "scrambled_halton", "sobol", "random", "lattice"),
        default=None,
        help="point generator (default: the configuration's grid.method)",
    )
    p.add_argument(
        "--n", type=int, default=None, help="number of nodes, >= 2 (default: grid.nodes[0])"
    )
    p.add_argument(
        "--lower", type=float, nargs="+", default=None, metavar="X", help="lower corner of the box"
    )
    p.add_argument(
        "--upper", type=float, nargs="+", default=None, metavar="X", help="upper corner of the box"
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the randomised generators (0)")
    p.add_argument("--skip", type=int, default=0, help="leading sequence points to drop (0)")
    add_config_arguments(
        p,
        config_help="configuration giving the defaults (default: paper)",
        set_help="override a configuration key, e.g. grid.method=sobol (repeatable)",
    )
    add_shared_flags(p, out=("FILE.npz", "save the node set here"))
    p.add_argument("--json", action="store_true", help="print the report as JSON on stdout")
    p.add_argument(
        "--plot",
        metavar="FILE",
        default=None,
        help="draw Fig. 1 (lattice, random, Halton and --method, with --n nodes in the box, 2-D "
        "and 3-D, titled with their discrepancy) to FILE (.png, .pdf or .svg)",
    )
    p.add_argument(
        "--neighbors",
        metavar="I",
        type=int,
        default=None,
        help="with --plot: draw Fig. 2 instead, node I's directional neighbours and their cones; "
        "the neighbours are also printed",
    )
    p.set_defaults(func=run)


#: The resolution of the ``--plot`` figure (dots per inch).
PLOT_DPI = 120
#: Most leading sequence points ``--skip`` drops (they are generated, then dropped).
MAX_SKIP = 10_000_000


def _fmt(x: float | None) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.4g}"


def run(args: argparse.Namespace) -> int:
    """Generate, describe and optionally save the node set of ``args``."""
    from morphq import __version__
    from morphq.grid.coverage import coverage
    from morphq.grid.neighbors import boundary_counts, directional_neighbors
    from morphq.grid.points import sample_nodes

    method, n, lo, hi, axes = _node_set(args)
    out = _check_out(args.out)
    plot = _check_plot(args)

    points = sample_nodes(method, n, lo, hi, seed=args.seed, skip=args.skip)
    cov = coverage(points, lo, hi)
    from morphq.experiment.compiling import CompileClock, groups_for, prepare_kernels

    prepare_kernels(groups_for(None, learning=False, nodes=points.shape[0]))  # none: NumPy's
    t0 = time.perf_counter()
    with CompileClock() as compiling:  # a kernel not prepared (the parallel one) compiles here
        table = directional_neighbors(points, lo, hi, allow_duplicates=cov.duplicates > 0)
    build_s = time.perf_counter() - t0 - compiling.seconds
    directions = [f"{s}{a}" for a in axes for s in ("-", "+")]
    randomised = method in ("scrambled_halton", "sobol", "random")
    report: dict[str, Any] = {
        "method": method,
        "n_requested": int(n),
        "n": int(points.shape[0]),
        "ndim": int(points.shape[1]),
        "axes": axes,
        "lower": lo.tolist(),
        "upper": hi.tolist(),
        "seed": int(args.seed) if randomised else None,
        "skip": int(args.skip),
        "coverage": {  # nan (a skipped discrepancy) as null
            k: None if isinstance(v, float) and not math.isfinite(v) else v
            for k, v in cov.as_dict().items()
        },
        "boundary_nodes": dict(
            zip(directions, (int(c) for c in boundary_counts(table)), strict=True)
        ),
        "neighbor_build_s": build_s,
        "version": __version__,
        "out": str(out) if out is not None else None,
    }
    if out is not None:
        _save(out, points, lo, hi, table, report)
    if args.neighbors is not None:
        report["neighbors_of"] = _neighbors_of(args.neighbors, table, directions)
    if plot is not None:
        _plot(plot, args, method, points, lo, hi, axes)
        report["plot"] = str(plot)
    if args.json:
        json.dump(report, sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print(_text(report))
    for path in (out, plot):
        if path is not None:
            print(f"wrote {path}", file=sys.stderr if args.json else sys.stdout)
    return 0


def _node_set(args: argparse.Namespace) -> tuple[Method, int, Any, Any, list[str]]:
    """The generator, node count, box (checked) and axis names that ``args`` ask for."""
    from morphq._validate import check_int
    from morphq.experiment.config import load_config
    from morphq.grid.box import check_box
    from morphq.learn.config import MAX_NODES

    config = load_config(args.config, args.overrides)
    method = args.method if args.method is not None else config.grid.method
    n = args.n if args.n is not None else config.grid.nodes[0]
    check_int("--n", n, 2, MAX_NODES)
    check_int("--skip", args.skip, 0, MAX_SKIP)
    check_int("--seed", args.seed, 0, None)
    if (args.lower is None) != (args.upper is None):
        raise ValueError("--lower and --upper must be given together")
    if args.lower is None:
        lower, upper = config.problem.lower, config.problem.upper
        axes = list(config.problem.state)
    else:
        lower, upper = args.lower, args.upper
        axes = [f"x{k}" for k in range(len(lower))]
    lo, hi = check_box(lower, upper, names=("--lower", "--upper"))
    return method, n, lo, hi, axes


def _check_out(name: str | None) -> Path | None:
    """The ``--out`` file, checked before the work (a .npz file name that can be written)."""
    from morphq._output import check_out_path, check_output

    if name is None:
        return None
    out = check_output(name, "--out", formats={"npz": "NumPy archive"}, parent_made=True)
    check_out_path(out.parent, "--out")  # a missing directory: one that can be made
    return out


def _save(out: Path, points: Any, lo: Any, hi: Any, table: Any, report: dict[str, Any]) -> None:
    """Write the nodes, box, neighbour table and provenance to ``out`` (.npz), atomically."""
    import numpy as np

    from morphq._output import atomic_write

    out.parent.mkdir(parents=True, exist_ok=True)
    provenance = {k: report[k] for k in ("method", "n_requested", "seed", "skip", "version")}
    with atomic_write(out, what="--out") as handle:
        np.savez(
            handle,
            points=points,
            lower=lo,
            upper=hi,
            neighbors=table,
            provenance=np.array(json.dumps(provenance)),
        )


def _neighbors_of(node: int, table: Any, directions: list[str]) -> dict[str, Any]:
    """Node ``node``'s neighbour in each direction (None: a boundary)."""
    if not 0 <= node < table.shape[0]:
        raise ValueError(f"--neighbors must be a node index in 0..{table.shape[0] - 1}, got {node}")
    row = table[node]
    return {"node": int(node),
            **{d: (int(j) if j >= 0 else None) for d, j in zip(directions, row, strict=True)}}  # fmt: skip


def _check_plot(args: argparse.Namespace) -> Path | None:
    if args.plot is None:
        if args.neighbors is not None:
            raise ValueError("--neighbors I needs --plot FILE (the figure to draw it in)")
        return None
    from morphq._output import check_output

    return check_output(args.plot, "--plot", formats={"png": "PNG", "pdf": "PDF", "svg": "SVG"})


def _plot(plot: Path, args: argparse.Namespace, method: str, points: Any, lo: Any, hi: Any,
          axes: list[str]) -> None:  # fmt: skip
    from morphq.plotting.writing import write_figure

    if args.neighbors is not None:
        from morphq.plotting.nodes import figure_neighbors

        if points.shape[1] < 2:
            raise ValueError("--neighbors needs a box of two axes or more")
        fig = figure_neighbors(points, lo, hi, args.neighbors, axes=axes)
    else:
        from morphq.plotting.nodes import figure_generators

        if lo.size < 2:
            raise ValueError("--plot (Fig. 1) needs a box of two axes or more")
        methods = ["lattice", "random", "halton"]
        if method not in methods:
            methods.append(method)
        fig = figure_generators(points.shape[0], lo, hi, methods=methods, seed=args.seed,
                                axes=axes)  # fmt: skip
    write_figure(fig, plot, dpi=PLOT_DPI, what="--plot")


def _text(r: dict[str, Any]) -> str:
    cov = r["coverage"]
    box = " x ".join(f"[{a:g}, {b:g}]" for a, b in zip(r["lower"], r["upper"], strict=True))
    made = "" if r["n"] == r["n_requested"] else f" (the lattice closest to {r['n_requested']})"
    seed = f", seed {r['seed']}" if r["seed"] is not None else ""
    skip = f", skip {r['skip']}" if r["skip"] else ""
    lines = [
        f"{r['method']}: {r['n']} nodes{made} in {box} ({', '.join(r['axes'])}){seed}{skip}",
        f"  discrepancy (centred L2, unit cube)   {_fmt(cov['discrepancy'])}",
        "  nearest-node distance (normalised)    "
        f"min {_fmt(cov['min_spacing'])}, mean {_fmt(cov['mean_spacing'])}, "
        f"max {_fmt(cov['max_spacing'])}; even spread n^(-1/N) = {_fmt(cov['ideal_spacing'])}",
        f"  duplicate nodes                       {cov['duplicates']}",
        "  boundary nodes per direction          "
        + ", ".join(f"{d} {c}" for d, c in r["boundary_nodes"].items()),
        f"  neighbour table built in              {r['neighbor_build_s'] * 1e3:.1f} ms",
    ]
    if "neighbors_of" in r:
        nb = dict(r["neighbors_of"])
        node = nb.pop("node")
        lines.append(f"  neighbours of node {node}                 "
                     + ", ".join(f"{d} {'-' if j is None else j}" for d, j in nb.items()))  # fmt: skip
    return "\n".join(lines)
