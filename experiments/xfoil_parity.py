"""morphq against XFOIL where its users compare (docs/aero.md "XFOIL parity", issue 20).

Run::

    python experiments/xfoil_parity.py                      # every table (needs xfoil, ~2 min)
    python experiments/xfoil_parity.py --files              # coordinate files only (both)
    python experiments/xfoil_parity.py --naca               # NACA sections only
    python experiments/xfoil_parity.py --inviscid           # no viscous tables (no NeuralFoil)
    python experiments/xfoil_parity.py --write-reference tests/data/xfoil699_naca_pane_inviscid.csv
    python experiments/xfoil_parity.py --figure docs/figures/naca_styles.png

1. **Coordinate files in their own frame**: the five files of tests/data/airfoils plus the UIUC
   sections that AeroSandbox bundles (:data:`UIUC`, read from AeroSandbox's own copy; nothing
   fetched), each given to XFOIL with ``LOAD`` as the file itself (XFOIL's frame, its own
   points) and to ``morphq aero --coords FILE --no-repanel`` (vortex and, repanelled to 160,
   again). Inviscid, -4 to 10 deg: largest cl and cm differences, worst case named. Then
   viscous at Re = 1e6 (XFOIL ``VISC`` on the file ``LOAD``ed itself, Ncrit 9) against
   morphq's viscous model NeuralFoil on the same coordinates (cl, cm, cd; XFOIL's
   non-converged points counted).
2. **XFOIL's NACA sections**: XFOIL's ``NACA dddd`` + ``PANE`` for :data:`NACA` (12
   sections), inviscid, -4 to 10 deg, against ``--naca dddd --naca-style xfoil`` (the vortex
   method on morphq's rebuild of that geometry) and against the standard NACA geometry; and
   viscous at Re = 1e6 (XFOIL ``VISC``, Ncrit 9) against NeuralFoil on the same nodes (cd).

XFOIL is Debian's 6.99, run with morphq's no-FPE preload (:mod:`morphq.aero.xfoil`).
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from morphq.aero.coords import read_coordinates
from morphq.aero.exchange import selig_text
from morphq.aero.naca import naca4_coordinates
from morphq.aero.naca5 import naca5_coordinates
from morphq.aero.vortex import solve_vortex
from morphq.aero.xfoil import find_xfoil, nofpe_library
from morphq.aero.xfoil_naca import xfoil_naca_nodes

ROOT = Path(__file__).resolve().parents[1]
FILES = ("clarky", "rae2822", "s1223", "naca4412", "naca23012")
#: UIUC sections from AeroSandbox's bundled database: thin and thick, cambered and not,
#: open and closed trailing edges.
UIUC = (
    "e387", "e193", "s1210", "sd7003", "sd7037", "mh32", "ag35", "fx63137", "naca0012",
    "goe398", "clarkysm", "dae11", "e423", "n0012", "rg15",
)  # fmt: skip
NACA = (
    "0006", "0012", "0018", "1408", "2412", "2418", "4412", "4415", "6412", "23012", "23015",
    "25012",
)  # fmt: skip
ALPHAS = np.arange(-4.0, 10.0 + 1e-9, 2.0)


def _asb_file(name: str) -> Path:
    import aerosandbox

    return (
        Path(aerosandbox.__file__).parent
        / "geometry"
        / "airfoil"
        / "airfoil_database"
        / f"{name}.dat"
    )


def _xfoil(
    commands: list[str], files: dict[str, str], timeout: float = 600.0
) -> dict[str, np.ndarray]:
    """Run one XFOIL session; the rows (alpha, CL, CD, CDp, CM, Top_Xtr, Bot_Xtr) of each PACC file.

    A session still running after ``timeout`` seconds is killed; the points its polar files
    hold by then are kept (XFOIL appends each converged point as it goes).
    """
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for name, text in files.items():
            (work / name).write_text(text)
        env = {"LD_PRELOAD": str(nofpe_library()), "PATH": "/usr/bin:/bin"}
        try:
            subprocess.run(
                [find_xfoil()], input="\n".join(["PLOP", "G F", "", *commands, "", "QUIT", ""]),
                text=True, cwd=work, env=env, capture_output=True, timeout=timeout, check=False,
            )  # fmt: skip
        except subprocess.TimeoutExpired:
            print(
                f"(an XFOIL session ran over {timeout:g} s and was stopped; its points so far kept)"
            )
        out = {}
        for path in sorted(work.glob("p*.txt")):
            rows = []
            body = False
            for line in path.read_text().splitlines():
                if line.strip().startswith("------"):
                    body = True
                elif body and line.strip():
                    rows.append([float(v) for v in line.split()[:7]])
            out[path.stem] = np.array(rows).reshape(-1, 7)
    return out


def _marches(alphas: np.ndarray, viscous: bool) -> list[list[str]]:
    """The ALFA commands: inviscid, the angles; viscous, two marches from 0 deg, up and down.

    Each viscous march is its own XFOIL session, starting cold at 0 deg and stepping 1 deg,
    as a user's ``ASEQ 0 10 1`` then ``ASEQ 0 -4 -1`` after reloading; never ``INIT``: XFOIL
    6.99's INIT is a toggle, and before a first solution it marks the boundary layers
    initialised when they are not (every point NaN, or a session that never ends).
    """
    if not viscous:
        return [[f"ALFA {a:g}" for a in alphas]]
    up = np.arange(0.0, alphas.max() + 1e-9, 1.0)
    down = np.arange(0.0, alphas.min() - 1e-9, -1.0)
    return [[f"ALFA {a:g}" for a in march] for march in (up, down)]


def _pick(rows: np.ndarray, alphas: np.ndarray) -> np.ndarray:
    out = np.full((alphas.size, rows.shape[1]), np.nan)
    for k, a in enumerate(alphas):
        hit = np.flatnonzero(np.abs(rows[:, 0] - a) < 1e-3)
        if hit.size:
            out[k] = rows[hit[0]]  # 0 deg: the upward march's
    return out


def _polars(airfoils: list[tuple[list[str], dict[str, str]]], reynolds: float) -> list[np.ndarray]:
    """XFOIL polars (rows per angle of :data:`ALPHAS`) of airfoils given by their load commands.

    Inviscid: one session for all. Viscous (``VISC reynolds``, Ncrit 9, free transition, 200
    iterations): one session per march and airfoil, stopped after 60 s, so that an XFOIL that
    hangs (it does, on some sections near stall) loses one march only; a NaN row is a point
    XFOIL did not converge (it writes only converged points to its polar file).
    """
    viscous = reynolds > 0
    sessions: list[tuple[list[str], dict[str, str]]] = []
    for k, (load, files) in enumerate(airfoils):
        for j, march in enumerate(_marches(ALPHAS, viscous)):
            cmd = [*load, "OPER", *([f"VISC {reynolds:g}", "ITER 200"] if viscous else [])]
            cmd += ["PACC", f"p{k:02d}_{j}.txt", "", *march, "PACC", "PDEL 0", ""]
            if viscous or not sessions:
                sessions.append(([], {}))
            sessions[-1][0].extend(cmd)
            sessions[-1][1].update(files)
    raw: dict[str, np.ndarray] = {}
    for cmd, files in sessions:
        raw.update(_xfoil(cmd, files, timeout=60.0 if viscous else 600.0))
    empty = np.zeros((0, 7))
    return [
        _pick(np.vstack([raw.get(f"p{k:02d}_{j}", empty) for j in (0, 1)]), ALPHAS)
        for k in range(len(airfoils))
    ]


def xfoil_naca(sections: tuple[str, ...], reynolds: float = 0.0) -> dict[str, np.ndarray]:
    """XFOIL's NACA + PANE polars (rows per angle of :data:`ALPHAS`; :func:`_polars`)."""
    polars = _polars([([f"NACA {d}", "PANE"], {}) for d in sections], reynolds)
    return dict(zip(sections, polars, strict=True))


def xfoil_files(
    paths: list[Path], reynolds: float = 0.0, pane: bool = False
) -> dict[str, np.ndarray]:
    """XFOIL LOAD of each file itself (then ``PANE`` with ``pane``), polars (:func:`_polars`)."""
    airfoils = []
    for k, p in enumerate(paths):
        air = read_coordinates(p)
        # XFOIL reads Selig files: a Lednicer file is given as the same points in Selig order
        text = p.read_text() if air.format == "selig" else selig_text(air.nodes, air.name)
        airfoils.append(([f"LOAD f{k}.dat", *(["PANE"] if pane else [])], {f"f{k}.dat": text}))
    return dict(zip(map(str, paths), _polars(airfoils, reynolds), strict=True))


def _file_paths() -> list[Path]:
    paths = [ROOT / "tests" / "data" / "airfoils" / f"{n}.dat" for n in FILES]
    return paths + [_asb_file(n) for n in UIUC if _asb_file(n).is_file()]


def files_table() -> None:
    paths = _file_paths()
    ref = xfoil_files(paths)
    print("## Coordinate files in their own frame against XFOIL LOAD, inviscid, -4 to 10 deg\n")
    print(
        "| file | source | points | TE gap | t/c | chord angle (deg) | max abs dcl, own points | "
        "max abs dcm | max abs dcl, repanelled 160 | max abs dcm |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    worst_rep = (0.0, "")
    worst = (0.0, "")
    for p in paths:
        air = read_coordinates(p)
        x = ref[str(p)]
        own = solve_vortex(air.nodes, ALPHAS)
        rep = solve_vortex(air.repanel(160).nodes, ALPHAS)
        gap = float(np.hypot(*(air.nodes[0] - air.nodes[-1])))
        z = air.nodes[:, 1]
        src = "tests/data" if "tests" in p.parts else "AeroSandbox 4.2.10 (UIUC)"
        d = [np.nanmax(np.abs(s - r)) for s, r in ((own.cl_pressure, x[:, 1]), (own.cm, x[:, 4]),
                                                    (rep.cl_pressure, x[:, 1]), (rep.cm, x[:, 4]))]  # fmt: skip
        if d[0] > worst[0]:
            worst = (float(d[0]), air.name)
        if d[2] > worst_rep[0]:
            worst_rep = (float(d[2]), f"{air.name} ({air.panels + 1} points)")
        print(
            f"| {air.name} | {src}: `{p.name}` | {air.panels + 1} | {gap:.4f} | "
            f"{z.max() - z.min():.3f} | {air.chord_angle:+.3f} | {d[0]:.4f} | {d[1]:.4f} | "
            f"{d[2]:.4f} | {d[3]:.4f} |"
        )
    print(f"\nWorst (own points, cl): {worst[1]}, {worst[0]:.4f}; repanelled: {worst_rep[1]}, "
          f"{worst_rep[0]:.4f}.\n")  # fmt: skip


def _standard(d: str) -> np.ndarray:
    if len(d) == 5:
        return naca5_coordinates(d, panels=160)
    m, p, t = int(d[0]), int(d[1]) * 10, int(d[2:])
    return naca4_coordinates(t, m, p if m else 40, panels=160)


def naca_table(viscous: bool = True) -> None:
    ref = xfoil_naca(NACA)
    print("## XFOIL's NACA + PANE against `--naca-style xfoil` (vortex), inviscid, -4 to 10 deg\n")
    print(
        "| section | XFOIL cl at 4 deg | xfoil style: max rel dcl | max abs dcm | standard "
        "geometry: cl at 4 deg | max rel dcl | max abs dcm |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    worst = (0.0, "")
    k4 = int(np.flatnonzero(ALPHAS == 4.0)[0])
    for d in NACA:
        x = ref[d]
        v = solve_vortex(xfoil_naca_nodes(d), ALPHAS)
        s = solve_vortex(_standard(d), ALPHAS)
        big = np.abs(x[:, 1]) > 0.05
        rel = np.nanmax(np.abs(v.cl - x[:, 1])[big] / np.abs(x[big, 1]))
        rel_s = np.nanmax(np.abs(s.cl - x[:, 1])[big] / np.abs(x[big, 1]))
        if rel > worst[0]:
            worst = (float(rel), d)
        print(
            f"| NACA {d} | {x[k4, 1]:.4f} | {100 * rel:.3f} % | {np.nanmax(np.abs(v.cm - x[:, 4])):.4f} | "
            f"{s.cl[k4]:.4f} | {100 * rel_s:.2f} % | {np.nanmax(np.abs(s.cm - x[:, 4])):.4f} |"
        )
    print(f"\nWorst (xfoil style, cl): NACA {worst[1]}, {100 * worst[0]:.3f} %.\n")
    if not viscous:
        return
    visc = xfoil_naca(NACA, reynolds=1e6)
    print(
        "## Viscous, Re = 1e6, Ncrit 9: XFOIL's NACA + PANE against NeuralFoil on the same nodes\n"
    )
    print("| section | XFOIL cd at 4 deg | NeuralFoil cd | max rel dcd (at deg) | max abs dcl | max abs dcm | XFOIL points |")  # fmt: skip
    print("|---|---:|---:|---:|---:|---:|---:|")
    worst = (0.0, "")
    for d in NACA:
        x = visc[d]
        v = _viscous(xfoil_naca_nodes(d), x)
        if v.rel_cd > worst[0]:
            worst = (v.rel_cd, d)
        print(
            f"| NACA {d} | {x[k4, 2]:.5f} | {v.nf[k4, 3]:.5f} | {100 * v.rel_cd:.1f} % "
            f"({v.worst_alpha:g}) | "
            f"{v.dcl:.3f} | {v.dcm:.4f} | {v.converged}/{ALPHAS.size} |"
        )
    print(f"\nWorst (NeuralFoil cd): NACA {worst[1]}, {100 * worst[0]:.1f} %.\n")


@dataclass(frozen=True)
class _Viscous:
    """NeuralFoil on some nodes against XFOIL's viscous rows at :data:`ALPHAS`."""

    nf: np.ndarray  # (angles, 5): cl, cl, cm, cd, confidence
    rel_cd: float  # largest relative cd difference over XFOIL's converged points
    worst_alpha: float  # where it is
    dcl: float
    dcm: float
    converged: int  # XFOIL's converged points of ALPHAS.size
    fit_error: float  # the Kulfan fit's largest deviation from the nodes, chords


def _viscous(nodes: np.ndarray, x: np.ndarray, reynolds: float = 1e6) -> _Viscous:
    from morphq.aero.neuralfoil import KulfanCache, neuralfoil_nodes

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fit = KulfanCache().get(nodes)
        nf = neuralfoil_nodes([fit], np.zeros(ALPHAS.size, dtype=np.intp), ALPHAS, reynolds)
    ok = np.isfinite(x[:, 2])
    if not ok.any():
        return _Viscous(nf, np.nan, np.nan, np.nan, np.nan, 0, fit.fit_error)
    rel = np.where(ok, np.abs(nf[:, 3] - x[:, 2]) / np.where(ok, x[:, 2], 1.0), -1.0)
    k = int(np.argmax(rel))
    return _Viscous(
        nf,
        float(rel[k]),
        float(ALPHAS[k]),
        float(np.max(np.abs(nf[ok, 0] - x[ok, 1]))),
        float(np.max(np.abs(nf[ok, 2] - x[ok, 4]))),
        int(ok.sum()),
        fit.fit_error,
    )


def viscous_files_table(reynolds: float = 1e6) -> None:
    """The coordinate files viscous: XFOIL LOAD + VISC against NeuralFoil on the same points.

    XFOIL again after ``PANE`` (its own 160 nodes on the file's spline), the way an XFOIL user
    runs a viscous polar, to tell NeuralFoil's error from XFOIL's on a file's few points.
    """
    paths = _file_paths()
    ref = xfoil_files(paths, reynolds)
    pane = xfoil_files(paths, reynolds, pane=True)
    k4 = int(np.flatnonzero(ALPHAS == 4.0)[0])
    print(
        f"## Coordinate files viscous, Re = {reynolds:g}, Ncrit 9: XFOIL LOAD + VISC against "
        "NeuralFoil (morphq's viscous model) on the same points, -4 to 10 deg\n"
    )
    print(
        "| file | points | XFOIL points | XFOIL cd at 4 deg | NeuralFoil cd | max rel dcd (at deg) "
        "| max abs dcl | max abs dcm | XFOIL + PANE points | cd at 4 deg | max rel dcd (at deg) "
        "| max abs dcl | Kulfan fit error |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    worst = {"cd": (0.0, ""), "cl": (0.0, ""), "cm": (0.0, ""), "pane": (0.0, "")}
    missing = [0, 0]
    for p in paths:
        air = read_coordinates(p)
        x, xp = ref[str(p)], pane[str(p)]
        v = _viscous(air.nodes, x, reynolds)
        vp = _viscous(air.nodes, xp, reynolds)
        missing[0] += ALPHAS.size - v.converged
        missing[1] += ALPHAS.size - vp.converged
        for key, val, at in (
            ("cd", v.rel_cd, f" at {v.worst_alpha:g} deg"),
            ("cl", v.dcl, ""),
            ("cm", v.dcm, ""),
            ("pane", vp.rel_cd, f" at {vp.worst_alpha:g} deg"),
        ):
            if val > worst[key][0]:
                worst[key] = (val, f"{air.name} ({air.panels + 1} points){at}")
        print(
            f"| {air.name} (`{p.name}`) | {air.panels + 1} | {v.converged}/{ALPHAS.size} | "
            f"{x[k4, 2]:.5f} | {v.nf[k4, 3]:.5f} | {100 * v.rel_cd:.1f} % "
            f"({v.worst_alpha:g}) | {v.dcl:.3f} | {v.dcm:.4f} | {vp.converged}/{ALPHAS.size} | "
            f"{xp[k4, 2]:.5f} | {100 * vp.rel_cd:.1f} % ({vp.worst_alpha:g}) | {vp.dcl:.3f} | "
            f"{v.fit_error:.1e} |"
        )
    total = len(paths) * ALPHAS.size
    print(
        f"\nWorst, against XFOIL on the file's points: cd {worst['cd'][1]}, "
        f"{100 * worst['cd'][0]:.1f} %; cl {worst['cl'][1]}, {worst['cl'][0]:.3f}; cm "
        f"{worst['cm'][1]}, {worst['cm'][0]:.4f}. Against XFOIL after PANE: cd "
        f"{worst['pane'][1]}, {100 * worst['pane'][0]:.1f} %. XFOIL did not converge at "
        f"{missing[0]} of {total} points on the files' points and {missing[1]} of {total} "
        "after PANE (left out of the differences).\n"
    )


def figure(path: Path, section: str = "4415") -> None:
    """The two geometries of one NACA section, and their difference (docs/aero.md)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    xf, st = xfoil_naca_nodes(section), _standard(section)
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(7.5, 5.2), height_ratios=(1.2, 1))
    ax.plot(st[:, 0], st[:, 1], lw=1.2, label="standard: thickness normal to the mean line")
    ax.plot(xf[:, 0], xf[:, 1], "--", lw=1.2, label="xfoil: thickness added vertically")
    ax.set_aspect("equal")
    ax.set_title(f"NACA {section}: morphq's two geometries (--naca-style)")
    ax.legend(loc="lower center", fontsize=8, frameon=False, bbox_to_anchor=(0.5, -0.55), ncol=2)
    for nodes, style, lab in ((st, "-", "standard"), (xf, "--", "xfoil")):
        le = int(np.argmin(nodes[:, 0]))
        for part, name in ((nodes[le:], "upper"), (nodes[: le + 1][::-1], "lower")):
            ref = (
                st[int(np.argmin(st[:, 0])) :]
                if name == "upper"
                else st[: int(np.argmin(st[:, 0])) + 1][::-1]
            )
            dz = part[:, 1] - np.interp(part[:, 0], ref[:, 0], ref[:, 1])
            if lab == "xfoil":
                bx.plot(part[:, 0], 100 * dz, style, label=f"{name} surface")
    bx.axhline(0, color="0.7", lw=0.8)
    bx.set_xlabel("x / c")
    bx.set_ylabel("z(xfoil) - z(standard), % c")
    bx.legend(fontsize=8, frameon=False)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    print(f"wrote {path}")


def write_reference(path: Path) -> None:
    ref = xfoil_naca(NACA)
    lines = ["section,alpha,cl,cm"]
    for d in NACA:
        for row in ref[d]:
            lines.append(f"{d},{row[0]:g},{row[1]:.4f},{row[4]:.4f}")
    path.write_text("\n".join(lines) + "\n")
    print(f"wrote {path}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--files", action="store_true", help="the coordinate-file tables only")
    ap.add_argument(
        "--inviscid", action="store_true", help="leave out the viscous tables (no NeuralFoil)"
    )
    ap.add_argument("--naca", action="store_true", help="the NACA tables only")
    ap.add_argument("--write-reference", type=Path, metavar="CSV")
    ap.add_argument("--figure", type=Path, metavar="PNG", help="draw the two NACA geometries")
    args = ap.parse_args()
    if args.figure is not None:
        figure(args.figure)
        return
    if args.write_reference is not None:
        write_reference(args.write_reference)
        return
    if not args.naca:
        files_table()
        if not args.inviscid:
            viscous_files_table()
    if not args.files:
        naca_table(viscous=not args.inviscid)


if __name__ == "__main__":
    main()
