"""One XFOIL session: a process over a list of airfoils, watched airfoil by airfoil.

Its input from :mod:`morphq.aero.xfoil_script`, its output read and checked by
:mod:`morphq.aero.xfoil_output`, its timeouts charged to a
:class:`~morphq.aero.xfoil_budget.XfoilBudget`; :func:`morphq.aero.xfoil.run_xfoil` runs
the sessions.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from morphq.aero.xfoil_budget import XfoilBudget, XfoilError, allowance
from morphq.aero.xfoil_output import (
    PLAUSIBLE,
    XfoilPolar,
    implausible_points,
    read_cp,
    read_polar,
)
from morphq.aero.xfoil_script import XfoilSettings, coordinate_file, session_script

__all__ = ["SessionOutcome", "run_session"]

_POLL = 0.02  # seconds between two looks at a running session


@dataclass
class SessionOutcome:
    """One session: a polar per airfoil it finished or stopped (None: not reached)."""

    polars: list[XfoilPolar | None]
    hung: int | None = None  # the airfoil killed by the watchdog


def run_session(
    xfoil: str,
    library: Path,
    jobs: Sequence[tuple[NDArray[np.float64], NDArray[np.float64]]],
    settings: XfoilSettings,
    timeout: float | None,
    budget: XfoilBudget,
    retry: bool = False,
    cp: bool = False,
) -> SessionOutcome:
    """Run one XFOIL process over ``jobs``, watching each airfoil's time (module docstring)."""
    reynolds = settings.reynolds
    env = dict(os.environ)
    env["LD_PRELOAD"] = " ".join(filter(None, [str(library), env.get("LD_PRELOAD", "")]))
    with tempfile.TemporaryDirectory(prefix="morphq-xfoil-") as tmp:
        work = Path(tmp)
        for k, (nodes, _) in enumerate(jobs):
            (work / f"a{k}.dat").write_text(coordinate_file(nodes), encoding="ascii")
        script, counts = session_script([a for _, a in jobs], settings, retry, cp)
        (work / "input.txt").write_text(script, encoding="ascii")
        with (
            open(work / "input.txt", encoding="ascii") as stdin,
            open(work / "output.txt", "w", encoding="ascii", errors="replace") as stdout,
        ):
            proc = subprocess.Popen(
                [xfoil], stdin=stdin, stdout=stdout, stderr=subprocess.STDOUT, cwd=work, env=env
            )
            try:
                hung, allowed = _watch(proc, work, counts, reynolds, timeout)
            finally:
                if proc.poll() is None:
                    proc.kill()
                proc.wait()
        reached = len(jobs) if hung is None else hung + 1
        polars: list[XfoilPolar | None] = [
            read_polar(work / f"p{k}.txt", a) if k < reached else None
            for k, (_, a) in enumerate(jobs)
        ]
        if cp:
            polars = [
                None if p is None else read_cp(work, k, p, len(n))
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
                polars[k], found = implausible_points(pol, reynolds > 0)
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
            _check_inviscid_complete(polars)
        return SessionOutcome(polars=polars, hung=hung)


def _watch(
    proc: subprocess.Popen[bytes],
    work: Path,
    counts: list[int],
    reynolds: float,
    timeout: float | None,
) -> tuple[int | None, float]:
    """Wait for the session ``proc``; the airfoil that overran its time (None) and its allowance."""
    hung: int | None = None
    allowed = 0.0
    current, since = 0, time.monotonic()
    while proc.poll() is None:
        # XFOIL creates p{k}.txt when it starts airfoil k
        while current + 1 < len(counts) and (work / f"p{current + 1}.txt").exists():
            current, since = current + 1, time.monotonic()
        allowed = allowance(counts[current], reynolds, timeout)
        if time.monotonic() - since > allowed:
            hung = current
            break
        time.sleep(_POLL)
    return hung, allowed


def _check_inviscid_complete(polars: list[XfoilPolar | None]) -> None:
    """XfoilError naming the first airfoil of an inviscid session with a missing point."""
    for k, pol in enumerate(polars):
        if pol is not None and np.isnan(pol.cl).any():
            bad = ", ".join(f"{a:g}" for a in pol.alpha[np.isnan(pol.cl)])
            raise XfoilError(
                f"xfoil gave no inviscid result for airfoil {k} of the session at alpha = {bad} deg"
            )
