"""XFOIL as a second aerodynamic backend, driven in batch mode with graphics off.

XFOIL (Drela 1989) is run as a subprocess on the *same coordinates* the doublet solver uses:
the nodes are written to a labelled coordinate file in XFOIL's order (counter-clockwise from
the upper trailing edge, the reverse of morphq's), loaded with ``LOAD`` (which sets XFOIL's
panel nodes directly from the file, without repanelling), and solved in ``OPER`` at several
angles of attack in one session, inviscid or viscous (``VISC`` with the Reynolds number,
which gives cd). With graphics off (``PLOP``, ``G F``) XFOIL prints no CL line, so the results
are read from its polar accumulation (``PACC``) file. Each session runs in its own temporary
directory; several sessions run side by side, one per core.

Failures and timeouts
---------------------
* **Absurd output is a failure.** A coefficient that is not finite or outside
  :data:`PLAUSIBLE` (|cl| <= 10, |cm| <= 5, viscous 0 < cd <= 1) is treated as a point XFOIL
  did not give: NaN for viscous points (with a warning), an :class:`XfoilError` naming the
  value for inviscid ones, which never fail on a sane airfoil.
* **One timeout per airfoil.** A watchdog follows the session's polar files: each airfoil
  gets ``TIMEOUT_BASE + TIMEOUT_PER_POINT * (ALFA commands it runs)`` seconds (2 s + 3 s per
  viscous point, 0.5 s per inviscid point; a healthy viscous point takes 0.05-0.5 s on one
  loaded core) from the moment XFOIL starts it. An airfoil that overruns is killed: its
  missing points are NaN (not converged, with a warning), the airfoils before it keep their
  results, and the ones after it run in a fresh session, so a hang costs one airfoil's
  timeout. ``timeout=`` overrides the allowance (seconds per airfoil).
* **A budget for the whole run.** Every timeout is charged to an :class:`XfoilBudget`
  (:data:`DEFAULT_BUDGET` = 120 s per :class:`morphq.aero.model.AeroModel`, i.e. per learning
  run): once the time lost to hung XFOIL processes exceeds it, the next timeout raises
  :class:`XfoilError` and the run stops with one line, instead of grinding through thousands
  of hung points.

Debian's XFOIL 6.99 is built with floating-point traps on and dies with SIGFPE at its first
``ALFA`` (a harmless division inside its own solver). A one-line shared library that makes
``_gfortran_set_fpe`` a no-op, preloaded with ``LD_PRELOAD``, lets the unmodified program run
normally. Its C source is :data:`NOFPE_SOURCE`; it is compiled once with the system's C
compiler (``gcc`` or ``cc``) into the user cache directory (``$XDG_CACHE_HOME/morphq`` or
``~/.cache/morphq``, or ``$MORPHQ_CACHE_DIR``) and reused; nothing is fetched from the network.

Coefficient conventions are XFOIL's, which match morphq's: angle of attack to the x axis of
the coordinates (a coordinate file's own frame, :mod:`morphq.aero.coords`), cm about
(0.25, 0), nose up positive.
XFOIL's CL integrates its surface pressure (its vorticity is the surface speed), so it stands
for both ``cl`` and ``cl_pressure``. Viscous points that do not converge are missing from
XFOIL's polar and come back as NaN.

References
----------
Drela, "XFOIL: An Analysis and Design System for Low Reynolds Number Airfoils", in *Low
Reynolds Number Aerodynamics*, Lecture Notes in Engineering 54, Springer, 1989.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_int, check_range
from morphq.aero.config import NCRIT_RANGE, AeroConfig
from morphq.aero.sections import naca4_groups
from morphq.aero.xfoil_budget import XfoilBudget, XfoilError
from morphq.aero.xfoil_output import XfoilPolar, merge_polars
from morphq.aero.xfoil_script import XfoilSettings
from morphq.aero.xfoil_session import run_session

__all__ = [
    "NOFPE_SOURCE",
    "SESSION_AIRFOILS",
    "XFOIL_MAX_NODES",
    "find_xfoil",
    "nofpe_library",
    "run_xfoil",
    "xfoil_coefficients",
]

#: C source of the preloaded library that disables gfortran's floating-point traps.
NOFPE_SOURCE = "void _gfortran_set_fpe(int flags) { (void)flags; }\n"

#: Airfoils per XFOIL session (one process loads them one after another).
SESSION_AIRFOILS = 40

#: Most panel nodes Debian's XFOIL 6.99 accepts (its array size IQX; it says so and skips).
XFOIL_MAX_NODES = 365


def find_xfoil(executable: str | None = None) -> str:
    """Path of the ``xfoil`` program.

    Raises
    ------
    FileNotFoundError
        If it is not installed (with the command that installs it).
    """
    name = executable or os.environ.get("MORPHQ_XFOIL", "xfoil")
    path = shutil.which(name)
    if path is None:
        raise FileNotFoundError(
            f"the xfoil program ({name!r}) is not installed or not on PATH; on Debian or Ubuntu: "
            "apt-get install xfoil"
        )
    return path


def _cache_dir() -> Path:
    env = os.environ.get("MORPHQ_CACHE_DIR")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "morphq"


def nofpe_library() -> Path:
    """Path of the compiled no-op ``_gfortran_set_fpe`` library, building it if needed.

    Returns
    -------
    Path
        ``<cache>/libmorphq_nofpe-<hash of the source>.so``.

    Raises
    ------
    FileNotFoundError
        If no prebuilt copy is cached and neither ``gcc`` nor ``cc`` is available.
    XfoilError
        If the compiler fails.
    """
    digest = hashlib.sha256(NOFPE_SOURCE.encode()).hexdigest()[:12]
    target = _cache_dir() / f"libmorphq_nofpe-{digest}.so"
    if target.is_file():
        return target
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        raise FileNotFoundError(
            f"running Debian's xfoil needs a small preloaded library ({target}) that is built "
            "with a C compiler, and neither gcc nor cc is installed (apt-get install gcc)"
        )
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent) as tmp:
        src = Path(tmp) / "nofpe.c"
        src.write_text(NOFPE_SOURCE, encoding="ascii")
        out = Path(tmp) / target.name
        proc = subprocess.run(
            [compiler, "-shared", "-fPIC", "-O2", "-o", str(out), str(src)],
            capture_output=True,
            text=True,
            check=False,
            timeout=60,
        )
        if proc.returncode != 0:
            raise XfoilError(
                f"building {target.name} with {compiler} failed: {proc.stderr.strip()[:300]}"
            )
        os.replace(out, target)  # atomic: concurrent builders race harmlessly
    return target


def _prepared_jobs(
    jobs: Sequence[tuple[ArrayLike, ArrayLike]],
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """The jobs as float arrays (alphas at least 1-d); ValueError for a node count XFOIL refuses."""
    prepared = [
        (np.asarray(n, dtype=np.float64), np.atleast_1d(np.asarray(a, dtype=np.float64)))
        for n, a in jobs
    ]
    for k, (nodes, _) in enumerate(prepared):
        if not 3 <= len(nodes) <= XFOIL_MAX_NODES:
            raise ValueError(
                f"xfoil takes at most {XFOIL_MAX_NODES} nodes ({XFOIL_MAX_NODES - 1} panels), "
                f"got {len(nodes)} (airfoil {k})"
            )
    return prepared


_Job = tuple[NDArray[np.float64], NDArray[np.float64]]


@dataclass(frozen=True)
class _Runner:
    """The XFOIL sessions of one :func:`run_xfoil` call: a batch of jobs per session."""

    xfoil: str
    library: Path
    settings: XfoilSettings
    timeout: float | None
    spend: XfoilBudget
    cp: bool

    def attempt(self, batch: list[_Job], retry: bool = False) -> tuple[list[XfoilPolar], set[int]]:
        """Polars of the batch, continuing after each hung airfoil; and the hung ones."""
        out: list[XfoilPolar | None] = [None] * len(batch)
        hung: set[int] = set()
        todo = list(range(len(batch)))
        while todo:
            res = run_session(
                self.xfoil,
                self.library,
                [batch[i] for i in todo],
                self.settings,
                self.timeout,
                self.spend,
                retry,
                self.cp,
            )
            for i, pol in zip(todo, res.polars, strict=True):
                out[i] = pol
            if res.hung is None:
                break
            hung.add(todo[res.hung])
            todo = todo[res.hung + 1 :]
        return [p for p in out if p is not None], hung

    def run(self, batch: list[_Job]) -> list[XfoilPolar]:
        """Polars of the batch; viscous points that did not converge retried once (not hung)."""
        polars, hung = self.attempt(batch)
        if self.settings.reynolds > 0:
            missing = [k for k, p in enumerate(polars) if np.isnan(p.cl).any() and k not in hung]
            if missing:
                again = [(batch[k][0], polars[k].alpha[np.isnan(polars[k].cl)]) for k in missing]
                extras, _ = self.attempt(again, retry=True)
                for k, extra in zip(missing, extras, strict=True):
                    polars[k] = merge_polars(polars[k], extra)
        return polars


def run_xfoil(
    jobs: Sequence[tuple[ArrayLike, ArrayLike]],
    *,
    reynolds: float = 0.0,
    iterations: int = 200,
    mach: float = 0.0,
    ncrit: float = 9.0,
    xtr: tuple[float, float] = (1.0, 1.0),
    timeout: float | None = None,
    workers: int | None = None,
    session_airfoils: int = SESSION_AIRFOILS,
    executable: str | None = None,
    cp: bool = False,
    budget: XfoilBudget | None = None,
) -> list[XfoilPolar]:
    """Run XFOIL on many airfoils, each at several angles of attack.

    Parameters
    ----------
    jobs : sequence of (nodes, alphas)
        ``nodes`` (n + 1, 2) in morphq's order (clockwise from the lower trailing edge, unit
        chord), ``alphas`` the angles of attack in degrees.
    reynolds : float
        Reynolds number for a viscous analysis; 0 for inviscid.
    iterations : int
        XFOIL's viscous iteration limit (``ITER``).
    mach : float
        Free-stream Mach number (``MACH``), in [0, 0.5]: Karman-Tsien on the inviscid Cp.
    ncrit : float
        e^n transition amplification of the viscous analysis (``VPAR N``), in (0, 30].
    xtr : (float, float)
        Forced transition x/c on the upper and lower surfaces (``VPAR XTR``; 1: free).
    timeout : float or None
        Seconds allowed per airfoil; None: :data:`TIMEOUT_BASE` + :data:`TIMEOUT_PER_POINT`
        per ALFA command (see the module docstring).
    workers : int or None
        XFOIL processes running at once (None: the number of CPUs).
    session_airfoils : int
        Airfoils loaded one after another in one XFOIL process.
    executable : str or None
        The program (default ``$MORPHQ_XFOIL`` or ``xfoil``).
    cp : bool
        Also return the Cp distributions (``XfoilPolar.cp``).
    budget : XfoilBudget or None
        Charged with every timeout; None: a fresh one of :data:`DEFAULT_BUDGET` seconds for
        this call. :class:`morphq.aero.model.AeroModel` passes its own, one per run.

    Returns
    -------
    list of XfoilPolar
        One per job, in order. NaN where a viscous point did not converge, timed out or gave
        implausible values (a warning says which happened).

    Raises
    ------
    FileNotFoundError
        If xfoil is not installed, or the preload library cannot be built.
    XfoilError
        On an inviscid timeout or implausible inviscid value, a session that produced
        nothing, or timeouts over the budget.
    """
    check_range("reynolds", reynolds, 0.0, 1e9)
    check_int("iterations", iterations, 1, 100_000)
    check_range("mach", mach, 0.0, 0.5)
    check_range("ncrit", ncrit, *NCRIT_RANGE)
    for name, value in zip(("xtr top", "xtr bottom"), xtr, strict=True):
        check_range(name, value, 0.0, 1.0)
    settings = XfoilSettings(reynolds, mach, ncrit, xtr[0], xtr[1], iterations)
    check_int("session_airfoils", session_airfoils, 1, 10_000)
    if timeout is not None:
        check_range("timeout", timeout, 0.0, 1e6, low_open=True)
    spend = XfoilBudget() if budget is None else budget
    xfoil = find_xfoil(executable)
    library = nofpe_library()
    prepared = _prepared_jobs(jobs)
    if not prepared:
        return []
    batches = [
        prepared[i : i + session_airfoils] for i in range(0, len(prepared), session_airfoils)
    ]
    run = _Runner(xfoil, library, settings, timeout, spend, cp).run

    n_workers = min(len(batches), workers or os.cpu_count() or 1)
    if n_workers == 1:
        results = [run(b) for b in batches]
    else:
        with ThreadPoolExecutor(n_workers) as pool:
            results = list(pool.map(run, batches))
    return [p for batch in results for p in batch]


def xfoil_coefficients(
    rows: ArrayLike, config: AeroConfig, budget: XfoilBudget | None = None
) -> NDArray[np.float64]:
    """XFOIL coefficients of validated NACA states, one session per group of geometries.

    Parameters
    ----------
    rows : array_like, shape (n, 4)
        Validated states (thickness %, camber %, camber position %, incidence deg).
    config : AeroConfig
        Panel count, trailing edge and Reynolds number (0: inviscid).
    budget : XfoilBudget or None
        Charged with XFOIL timeouts (see :func:`run_xfoil`).

    Returns
    -------
    ndarray, shape (n, 4)
        Columns cl, cl_pressure (= XFOIL's CL), cm, cd (NaN when inviscid).
    """
    r, which, nodes = naca4_groups(
        rows, config.panels, config.closed_trailing_edge, config.naca_style
    )
    out = np.full((r.shape[0], 4), np.nan)
    if r.shape[0] == 0:
        return out
    members = [np.flatnonzero(which == g) for g in range(nodes.shape[0])]
    polars = run_xfoil(
        [(nodes[g], r[idx, 3]) for g, idx in enumerate(members)],
        reynolds=config.reynolds,
        mach=config.mach,
        ncrit=config.ncrit,
        xtr=(config.xtr_top, config.xtr_bottom),
        budget=budget,
    )
    for idx, polar in zip(members, polars, strict=True):
        out[idx, 0] = polar.cl
        out[idx, 1] = polar.cl
        out[idx, 2] = polar.cm
        if config.reynolds > 0:
            out[idx, 3] = polar.cd
    return out
