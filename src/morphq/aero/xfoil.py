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
the coordinates (the chord line for normalised sections), cm about (0.25, 0), nose up positive.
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
import threading
import time
import warnings
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from morphq._validate import check_int, check_range
from morphq.aero.config import AeroConfig
from morphq.aero.naca import naca4_nodes

__all__ = [
    "DEFAULT_BUDGET",
    "NOFPE_SOURCE",
    "PLAUSIBLE",
    "XfoilBudget",
    "XfoilError",
    "XfoilPolar",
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


#: Seconds every airfoil of a session is allowed on top of its points.
TIMEOUT_BASE = 2.0
#: Seconds allowed per ALFA command: (viscous, inviscid).
TIMEOUT_PER_POINT = (3.0, 0.5)
#: Seconds of XFOIL timeouts one model (one learning run) may lose before giving up.
DEFAULT_BUDGET = 120.0
#: Largest plausible |cl|, |cm| and viscous cd; anything beyond, or not finite, is a failure.
PLAUSIBLE = {"cl": 10.0, "cm": 5.0, "cd": 1.0}

_POLL = 0.02  # seconds between two looks at a running session


class XfoilError(ValueError):
    """XFOIL could not be run or gave no usable output.

    A ``ValueError`` so that the command line reports it in one line (exit status 2).
    """


class XfoilBudget:
    """Seconds of XFOIL timeouts a run may lose in total, shared by all its sessions.

    Parameters
    ----------
    seconds : float
        The budget, >= 0 (:data:`DEFAULT_BUDGET` by default).

    Attributes
    ----------
    spent : float
        Seconds lost to timeouts so far.
    timeouts : int
        Number of timeouts so far.

    Examples
    --------
    >>> b = XfoilBudget(10.0)
    >>> b.charge(4.0)
    >>> b.remaining
    6.0
    """

    def __init__(self, seconds: float = DEFAULT_BUDGET) -> None:
        self.seconds = check_range("xfoil budget", seconds, 0.0, 1e7)
        self.spent = 0.0
        self.timeouts = 0
        self._lock = threading.Lock()

    def __getstate__(self) -> dict[str, float]:
        return {"seconds": self.seconds, "spent": self.spent, "timeouts": self.timeouts}

    def __setstate__(self, state: dict[str, float]) -> None:
        self.seconds, self.spent = state["seconds"], state["spent"]
        self.timeouts = int(state["timeouts"])
        self._lock = threading.Lock()

    def __repr__(self) -> str:
        return f"XfoilBudget(seconds={self.seconds:g}, spent={self.spent:.3g}, timeouts={self.timeouts})"

    @property
    def remaining(self) -> float:
        """Seconds left."""
        return self.seconds - self.spent

    def charge(self, seconds: float) -> None:
        """Record a timeout of ``seconds``; XfoilError once the budget is overspent."""
        with self._lock:
            self.spent += seconds
            self.timeouts += 1
            if self.spent > self.seconds:
                raise XfoilError(
                    f"xfoil hung {self.timeouts} time(s), {self.spent:.0f} s lost to timeouts, "
                    f"over this run's budget of {self.seconds:g} s: giving up (see "
                    "morphq.aero.xfoil: a sick xfoil installation, or shapes it cannot solve)"
                )


@dataclass(frozen=True)
class XfoilPolar:
    """XFOIL's results for one airfoil at several angles of attack.

    Attributes
    ----------
    alpha : ndarray, shape (k,)
        Angles of attack requested, degrees.
    cl, cd, cm : ndarray, shape (k,)
        XFOIL's coefficients (cd is 0 when inviscid); NaN where XFOIL gave no point.
    cp : ndarray, shape (k, n + 1) or None
        Cp at the nodes, in morphq's order (clockwise from the lower trailing edge), when
        asked for (XFOIL's ``CPWR``); NaN rows where XFOIL gave no point.
    """

    alpha: NDArray[np.float64]
    cl: NDArray[np.float64]
    cd: NDArray[np.float64]
    cm: NDArray[np.float64]
    cp: NDArray[np.float64] | None = None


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


def _coordinate_file(nodes: NDArray[np.float64]) -> str:
    # XFOIL's order: counter-clockwise from the upper trailing edge (reverse of morphq's)
    lines = ["morphq"] + [f"{x:.12f} {z:.12f}" for x, z in nodes[::-1]]
    return "\n".join(lines) + "\n"


def _viscous_sequence(
    alphas: NDArray[np.float64], max_step: float = 1.0, round_trip: bool = False
) -> list[str]:
    """ALFA commands that march from 0 deg through every requested angle in small steps.

    XFOIL's viscous Newton iteration converges far more reliably from a nearby solution
    than from a cold start, so the march goes from 0 deg up to the largest requested angle,
    then back down to the smallest, in steps of at most ``max_step``; the points in between
    are computed but ignored. With ``round_trip`` the march always comes back down to 0 deg
    (the second chance for a cold start at 0 deg that failed). (``INIT`` before the first
    solution makes XFOIL 6.99 loop on NaNs, so the march never re-initialises.)
    """
    path = [0.0]
    top, bottom = float(max(alphas.max(), 0.0)), float(min(alphas.min(), 0.0))
    if round_trip:
        top = max(top, 1.0)
    for target in [top] + ([bottom] if bottom < 0 or round_trip else []):
        start = path[-1]
        if target == start:
            continue
        steps = max(1, int(np.ceil(abs(target - start) / max_step - 1e-9)))
        path += list(np.linspace(start, target, steps + 1)[1:])
    return [f"ALFA {a:.6f}" for a in path]


def _with_cp(k: int, alpha: NDArray[np.float64], commands: list[str]) -> list[str]:
    """Add ``CPWR`` after the first ALFA that reaches each requested angle."""
    out: list[str] = []
    done: set[int] = set()
    for c in commands:
        out.append(c)
        a = float(c.split()[1])
        j = int(np.argmin(np.abs(alpha - a)))
        if abs(alpha[j] - a) < 1e-6 and j not in done:
            done.add(j)
            out.append(f"CPWR c{k}_{j}.txt")
    return out


def _script(
    alphas: Sequence[NDArray[np.float64]],
    reynolds: float,
    iterations: int,
    retry: bool,
    cp: bool = False,
) -> tuple[str, list[int]]:
    """XFOIL's input for one session, and the number of ALFA commands of each airfoil."""
    cmd = ["PLOP", "G F", ""]
    counts: list[int] = []
    for k, alpha in enumerate(alphas):
        cmd += [f"LOAD a{k}.dat", "OPER"]
        if reynolds > 0:
            # VISC toggles viscous mode on the first airfoil; later ones keep it and set Re
            cmd += [f"VISC {reynolds:.6g}" if k == 0 else f"RE {reynolds:.6g}"]
            cmd += [f"ITER {iterations}"]
        cmd += ["PACC", f"p{k}.txt", ""]
        if reynolds > 0 and not retry:
            seq = _viscous_sequence(alpha)
        elif reynolds > 0:  # second chance: a finer march
            seq = _viscous_sequence(alpha, max_step=0.25, round_trip=True)
        else:
            seq = [f"ALFA {a:.6f}" for a in alpha]
        counts.append(len(seq))
        cmd += _with_cp(k, alpha, seq) if cp else seq
        # XFOIL holds at most a dozen polars in memory: delete them all before the next airfoil
        cmd += ["PACC", "PDEL 0", ""]
    cmd += ["QUIT", ""]
    return "\n".join(cmd), counts


def _read_cp(work: Path, k: int, polar: XfoilPolar, n_nodes: int) -> XfoilPolar:
    cp = np.full((polar.alpha.size, n_nodes), np.nan)
    for j in range(polar.alpha.size):
        path = work / f"c{k}_{j}.txt"
        if np.isnan(polar.cl[j]) or not path.is_file():
            continue
        try:
            data = np.loadtxt(path, comments="#", ndmin=2)
        except ValueError:  # unreadable numbers (Fortran's ******): no Cp for this point
            continue
        if data.shape[0] == n_nodes and np.all(np.isfinite(data[:, -1])):
            cp[j] = data[::-1, -1]  # XFOIL's order is the reverse of morphq's
    return XfoilPolar(alpha=polar.alpha, cl=polar.cl, cd=polar.cd, cm=polar.cm, cp=cp)


def _read_polar(path: Path, alphas: NDArray[np.float64]) -> XfoilPolar:
    cl = np.full(alphas.shape, np.nan)
    cd = np.full(alphas.shape, np.nan)
    cm = np.full(alphas.shape, np.nan)
    if path.is_file():
        rows = []
        body = False
        for line in path.read_text(errors="replace").splitlines():
            if line.strip().startswith("------"):
                body = True
                continue
            if body and line.strip():
                try:
                    rows.append([float(v) + 0.0 for v in line.split()[:5]])
                except ValueError:
                    continue
        for a, c_l, c_d, _cdp, c_m in rows:
            # XFOIL prints alpha to 3 decimals: match the nearest requested angle
            k = int(np.argmin(np.abs(alphas - a)))
            if abs(alphas[k] - a) <= 6e-4:
                cl[k], cd[k], cm[k] = c_l, c_d, c_m
    return XfoilPolar(alpha=alphas.copy(), cl=cl, cd=cd, cm=cm)


def _merge(first: XfoilPolar, extra: XfoilPolar) -> XfoilPolar:
    """``first`` with its NaN points filled from ``extra`` (same airfoil, fewer angles)."""
    cl, cd, cm = first.cl.copy(), first.cd.copy(), first.cm.copy()
    cp = None if first.cp is None else first.cp.copy()
    for j, a in enumerate(extra.alpha):
        k = int(np.argmin(np.abs(first.alpha - a)))
        if np.isnan(cl[k]):
            cl[k], cd[k], cm[k] = extra.cl[j], extra.cd[j], extra.cm[j]
            if cp is not None and extra.cp is not None:
                cp[k] = extra.cp[j]
    return XfoilPolar(alpha=first.alpha, cl=cl, cd=cd, cm=cm, cp=cp)


def _implausible(polar: XfoilPolar, viscous: bool) -> tuple[XfoilPolar, list[str]]:
    """``polar`` with non-finite or implausible points set to NaN, and a description of each."""
    cl, cd, cm = polar.cl.copy(), polar.cd.copy(), polar.cm.copy()
    given = ~np.isnan(cl)
    with np.errstate(invalid="ignore"):
        bad_cl = given & ~(np.abs(cl) <= PLAUSIBLE["cl"])
        bad_cm = given & ~(np.abs(cm) <= PLAUSIBLE["cm"])
        bad_cd = given & (~((cd > 0) & (cd <= PLAUSIBLE["cd"])) if viscous else ~np.isfinite(cd))
    bad = bad_cl | bad_cm | bad_cd
    notes = []
    for j in np.flatnonzero(bad):
        what = "cl" if bad_cl[j] else "cm" if bad_cm[j] else "cd"
        value = {"cl": cl, "cm": cm, "cd": cd}[what][j]
        notes.append(f"{what} = {value:.4g} at alpha = {polar.alpha[j]:g} deg")
    if not notes:
        return polar, notes
    cl[bad], cd[bad], cm[bad] = np.nan, np.nan, np.nan
    cp = None if polar.cp is None else polar.cp.copy()
    if cp is not None:
        cp[bad] = np.nan
    return XfoilPolar(alpha=polar.alpha, cl=cl, cd=cd, cm=cm, cp=cp), notes


@dataclass
class _Outcome:
    """One session: a polar per airfoil it finished or stopped (None: not reached)."""

    polars: list[XfoilPolar | None]
    hung: int | None = None  # the airfoil killed by the watchdog


def _allowance(count: int, reynolds: float, timeout: float | None) -> float:
    if timeout is not None:
        return timeout
    return TIMEOUT_BASE + TIMEOUT_PER_POINT[0 if reynolds > 0 else 1] * count


def _session(
    xfoil: str,
    library: Path,
    jobs: Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]],
    reynolds: float,
    iterations: int,
    timeout: float | None,
    budget: XfoilBudget,
    retry: bool = False,
    cp: bool = False,
) -> _Outcome:
    """Run one XFOIL process over ``jobs``, watching each airfoil's time (module docstring)."""
    env = dict(os.environ)
    env["LD_PRELOAD"] = " ".join(filter(None, [str(library), env.get("LD_PRELOAD", "")]))
    with tempfile.TemporaryDirectory(prefix="morphq-xfoil-") as tmp:
        work = Path(tmp)
        for k, (nodes, _) in enumerate(jobs):
            (work / f"a{k}.dat").write_text(_coordinate_file(nodes), encoding="ascii")
        script, counts = _script([a for _, a in jobs], reynolds, iterations, retry, cp)
        (work / "input.txt").write_text(script, encoding="ascii")
        hung: int | None = None
        allowed = 0.0
        with (
            open(work / "input.txt", encoding="ascii") as stdin,
            open(work / "output.txt", "w", encoding="ascii", errors="replace") as stdout,
        ):
            proc = subprocess.Popen(
                [xfoil], stdin=stdin, stdout=stdout, stderr=subprocess.STDOUT, cwd=work, env=env
            )
            try:
                current, since = 0, time.monotonic()
                while proc.poll() is None:
                    # XFOIL creates p{k}.txt when it starts airfoil k
                    while current + 1 < len(jobs) and (work / f"p{current + 1}.txt").exists():
                        current, since = current + 1, time.monotonic()
                    allowed = _allowance(counts[current], reynolds, timeout)
                    if time.monotonic() - since > allowed:
                        hung = current
                        break
                    time.sleep(_POLL)
            finally:
                if proc.poll() is None:
                    proc.kill()
                proc.wait()
        reached = len(jobs) if hung is None else hung + 1
        polars: list[XfoilPolar | None] = [
            _read_polar(work / f"p{k}.txt", a) if k < reached else None
            for k, (_, a) in enumerate(jobs)
        ]
        if cp:
            polars = [
                None if p is None else _read_cp(work, k, p, len(n))
                for k, (p, (n, _)) in enumerate(zip(polars, jobs, strict=True))
            ]
        if hung is not None:
            if reynolds == 0:
                raise XfoilError(
                    f"xfoil did not finish airfoil {hung} of the session (inviscid) within the "
                    f"timeout of {allowed:g} s"
                )
            budget.charge(allowed)
            warnings.warn(
                f"xfoil did not finish an airfoil within the timeout of {allowed:g} s (viscous, "
                f"Re = {reynolds:.4g}); its missing points are reported as NaN "
                f"({budget.spent:.0f} s of this run's {budget.seconds:g} s budget used)",
                stacklevel=5,
            )
        rc = proc.returncode
        if hung is None and rc != 0 and all(p is None or np.all(np.isnan(p.cl)) for p in polars):
            text = (work / "output.txt").read_text(errors="replace").strip().splitlines()
            raise XfoilError(
                f"xfoil exited with status {rc}: {(text[-1:] or ['no output'])[0][:200]}"
            )
        notes: list[str] = []
        for k, pol in enumerate(polars):
            if pol is not None:
                polars[k], found = _implausible(pol, reynolds > 0)
                notes += [f"airfoil {k}: {n}" for n in found]
        if notes and reynolds == 0:
            raise XfoilError(
                f"xfoil returned an implausible inviscid result, {notes[0]} (expected finite "
                f"values with |cl| <= {PLAUSIBLE['cl']:g}, |cm| <= {PLAUSIBLE['cm']:g})"
            )
        if notes:
            warnings.warn(
                f"xfoil returned {len(notes)} implausible viscous point(s) ({notes[0]}; "
                f"expected 0 < cd <= {PLAUSIBLE['cd']:g}, |cl| <= {PLAUSIBLE['cl']:g}, "
                f"|cm| <= {PLAUSIBLE['cm']:g}): reported as NaN, like points that did not converge",
                stacklevel=5,
            )
        if reynolds == 0:  # the inviscid solve does not fail on a sane airfoil: say so
            for k, pol in enumerate(polars):
                if pol is not None and np.isnan(pol.cl).any():
                    bad = ", ".join(f"{a:g}" for a in pol.alpha[np.isnan(pol.cl)])
                    raise XfoilError(
                        f"xfoil gave no inviscid result for airfoil {k} of the session at "
                        f"alpha = {bad} deg"
                    )
        return _Outcome(polars=polars, hung=hung)


def run_xfoil(
    jobs: Sequence[tuple[ArrayLike, ArrayLike]],
    *,
    reynolds: float = 0.0,
    iterations: int = 200,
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
    check_int("session_airfoils", session_airfoils, 1, 10_000)
    if timeout is not None:
        check_range("timeout", timeout, 0.0, 1e6, low_open=True)
    spend = XfoilBudget() if budget is None else budget
    xfoil = find_xfoil(executable)
    library = nofpe_library()
    prepared = [
        (np.asarray(n, dtype=np.float64), np.atleast_1d(np.asarray(a, dtype=np.float64)))
        for n, a in jobs
    ]
    if not prepared:
        return []
    for k, (nodes, _) in enumerate(prepared):
        if not 3 <= len(nodes) <= XFOIL_MAX_NODES:
            raise ValueError(
                f"xfoil takes at most {XFOIL_MAX_NODES} nodes ({XFOIL_MAX_NODES - 1} panels), "
                f"got {len(nodes)} (airfoil {k})"
            )
    batches = [
        prepared[i : i + session_airfoils] for i in range(0, len(prepared), session_airfoils)
    ]

    def attempt(
        batch: list[tuple[NDArray[np.float64], NDArray[np.float64]]], retry: bool = False
    ) -> tuple[list[XfoilPolar], set[int]]:
        """Polars of the batch, continuing after each hung airfoil; and the hung ones."""
        out: list[XfoilPolar | None] = [None] * len(batch)
        hung: set[int] = set()
        todo = list(range(len(batch)))
        while todo:
            res = _session(
                xfoil,
                library,
                [batch[i] for i in todo],
                reynolds,
                iterations,
                timeout,
                spend,
                retry,
                cp,
            )
            for i, pol in zip(todo, res.polars, strict=True):
                out[i] = pol
            if res.hung is None:
                break
            hung.add(todo[res.hung])
            todo = todo[res.hung + 1 :]
        return [p for p in out if p is not None], hung

    def run(batch: list[tuple[NDArray[np.float64], NDArray[np.float64]]]) -> list[XfoilPolar]:
        polars, hung = attempt(batch)
        if reynolds > 0:  # retry the viscous points that did not converge, once (not hung ones)
            missing = [k for k, p in enumerate(polars) if np.isnan(p.cl).any() and k not in hung]
            if missing:
                again = [(batch[k][0], polars[k].alpha[np.isnan(polars[k].cl)]) for k in missing]
                extras, _ = attempt(again, retry=True)
                for k, extra in zip(missing, extras, strict=True):
                    polars[k] = _merge(polars[k], extra)
        return polars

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
    r = np.asarray(rows, dtype=np.float64).reshape(-1, 4)
    out = np.full((r.shape[0], 4), np.nan)
    if r.shape[0] == 0:
        return out
    geoms, which = np.unique(r[:, :3], axis=0, return_inverse=True)
    which = which.reshape(-1)
    nodes = naca4_nodes(geoms / 100.0, config.panels, config.closed_trailing_edge)
    members = [np.flatnonzero(which == g) for g in range(geoms.shape[0])]
    polars = run_xfoil(
        [(nodes[g], r[idx, 3]) for g, idx in enumerate(members)],
        reynolds=config.reynolds,
        budget=budget,
    )
    for idx, polar in zip(members, polars, strict=True):
        out[idx, 0] = polar.cl
        out[idx, 1] = polar.cl
        out[idx, 2] = polar.cm
        if config.reynolds > 0:
            out[idx, 3] = polar.cd
    return out
