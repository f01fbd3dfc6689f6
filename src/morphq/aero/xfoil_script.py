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
        counts.append(len(seq))
        cmd += _with_cp(k, alpha, seq) if cp else seq
        # XFOIL holds at most a dozen polars in memory: delete them all before the next airfoil
        cmd += ["PACC", "PDEL 0", ""]
    cmd += ["QUIT", ""]
    return "\n".join(cmd), counts
