"""XFOIL's input: the settings, the coordinate file and the command script of one session."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["XfoilSettings", "coordinate_file", "session_script", "viscous_sequence"]


@dataclass(frozen=True)
class XfoilSettings:
    """What XFOIL is told besides the airfoil and the angles.

    Attributes
    ----------
    reynolds : float
        Reynolds number (``VISC``); 0 for inviscid.
    mach : float
        Free-stream Mach number (``MACH``: Karman-Tsien on the inviscid Cp), in [0, 0.5].
    ncrit : float
        e^n amplification for free transition (``VPAR N``; 9 is XFOIL's default).
    xtr_top, xtr_bottom : float
        Forced transition x/c on the upper and lower surfaces (``VPAR XTR``; 1: free).
    iterations : int
        The viscous iteration limit (``ITER``).
    """

    reynolds: float = 0.0
    mach: float = 0.0
    ncrit: float = 9.0
    xtr_top: float = 1.0
    xtr_bottom: float = 1.0
    iterations: int = 200

    def oper(self, first: bool) -> list[str]:
        """The OPER commands that set these (``first``: the session's first airfoil)."""
        cmd = [f"MACH {self.mach:.6g}"] if self.mach > 0 and first else []
        if self.reynolds > 0:
            # VISC toggles viscous mode on the first airfoil; later ones keep it and set Re
            cmd += [f"VISC {self.reynolds:.6g}" if first else f"RE {self.reynolds:.6g}"]
            if first and (self.ncrit, self.xtr_top, self.xtr_bottom) != (9.0, 1.0, 1.0):
                cmd += ["VPAR", f"N {self.ncrit:.6g}"]
                cmd += [f"XTR {self.xtr_top:.6g} {self.xtr_bottom:.6g}", ""]
            cmd += [f"ITER {self.iterations}"]
        return cmd


def coordinate_file(nodes: NDArray[np.float64]) -> str:
    """The text of XFOIL's coordinate file of ``nodes`` (morphq's order), labelled."""
    # XFOIL's order: counter-clockwise from the upper trailing edge (reverse of morphq's)
    lines = ["morphq"] + [f"{x:.12f} {z:.12f}" for x, z in nodes[::-1]]
    return "\n".join(lines) + "\n"


def viscous_sequence(
    alphas: NDArray[np.float64], max_step: float = 1.0, round_trip: bool = False
) -> list[str]:
    """XFOIL commands that march from 0 deg through every requested angle in small steps.

    XFOIL's viscous Newton iteration converges far more reliably from a nearby solution
    than from a cold start, so each march starts at 0 deg and steps by at most ``max_step``:
    down to the smallest requested angle, then, started again cold at 0 deg (``INIT``, then
    ``ALFA 0``), up to the largest, as an XFOIL user runs ``ASEQ 0 -4 -1``, ``INIT``, ``ASEQ 0
    10 1``; the points in between are computed but ignored. The negative angles come first
    because near stall the up march can spend the session's time on points that do not
    converge (NACA 0006 at Re 1e6 above 6 deg: 200 slow iterations each), and a march down
    from there starts from boundary layers that did not converge (every negative point lost).
    ``INIT`` is a toggle in XFOIL 6.99, so it is given only after a solution, when it means
    "initialise on the next point"; before the first it makes XFOIL loop on NaNs. With
    ``round_trip`` (the second chance for the points that failed) the march goes up to at
    least 1 deg and comes back down through 0 deg to the smallest angle without ``INIT``: a
    cold start at 0 deg that failed gets a warm one.
    """
    top, bottom = float(max(alphas.max(), 0.0)), float(min(alphas.min(), 0.0))

    def leg(start: float, target: float) -> list[float]:
        if target == start:
            return []
        steps = max(1, int(np.ceil(abs(target - start) / max_step - 1e-9)))
        return list(np.linspace(start, target, steps + 1)[1:])

    if round_trip:
        up = [0.0, *leg(0.0, max(top, 1.0))]
        path = [up + leg(up[-1], bottom)]
    else:
        down, up = [0.0, *leg(0.0, bottom)], [0.0, *leg(0.0, top)]
        path = [down, up] if bottom < 0 and top > 0 else [down if bottom < 0 else up]
    out: list[str] = []
    for k, march in enumerate(path):
        out += (["INIT"] if k else []) + [f"ALFA {a:.6f}" for a in march]
    return out


def _with_cp(k: int, alpha: NDArray[np.float64], commands: list[str]) -> list[str]:
    """Add ``CPWR`` after the first ALFA that reaches each requested angle."""
    out: list[str] = []
    done: set[int] = set()
    for c in commands:
        out.append(c)
        if not c.startswith("ALFA "):
            continue
        a = float(c.split()[1])
        j = int(np.argmin(np.abs(alpha - a)))
        if abs(alpha[j] - a) < 1e-6 and j not in done:
            done.add(j)
            out.append(f"CPWR c{k}_{j}.txt")
    return out


def session_script(
    alphas: Sequence[NDArray[np.float64]],
    settings: XfoilSettings,
    retry: bool,
    cp: bool = False,
) -> tuple[str, list[int]]:
    """XFOIL's input for one session, and the number of ALFA commands of each airfoil."""
    cmd = ["PLOP", "G F", ""]
    counts: list[int] = []
    reynolds = settings.reynolds
    for k, alpha in enumerate(alphas):
        cmd += [f"LOAD a{k}.dat", "OPER", *settings.oper(k == 0)]
        cmd += ["PACC", f"p{k}.txt", ""]
        if reynolds > 0 and not retry:
            seq = viscous_sequence(alpha)
        elif reynolds > 0:  # second chance: a finer march
            seq = viscous_sequence(alpha, max_step=0.25, round_trip=True)
        else:
            seq = [f"ALFA {a:.6f}" for a in alpha]
        counts.append(sum(c.startswith("ALFA ") for c in seq))
        cmd += _with_cp(k, alpha, seq) if cp else seq
        # XFOIL holds at most a dozen polars in memory: delete them all before the next airfoil
        cmd += ["PACC", "PDEL 0", ""]
    cmd += ["QUIT", ""]
    return "\n".join(cmd), counts
