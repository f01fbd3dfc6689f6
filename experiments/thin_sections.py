"""docs/aero.md, "Geometry checks": how thin a NACA section the doublet solver resolves.

    python experiments/thin_sections.py

For thickness t from 1e-12 % to 1e-2 % chord, the largest relative change of the doublet cl
from its value at t = 1e-4 % (where thickness changes cl by ~1e-6 relative) over five cases
(camber 0, 5 and 9.5 %, camber position 10-90 %, incidence -30 to 30 deg) and three panel
counts (20, 160, 2000). Rounding takes over below ~1e-7 %; the accepted range starts at 0.01 %.
"""

from __future__ import annotations

import numpy as np

from morphq.aero.model import doublet_coefficients

CASES = [(0, 40, 2), (5, 40, 2), (9.5, 10, -30), (9.5, 90, 30), (0, 40, 30)]


def main() -> None:
    ts = 10.0 ** np.arange(-12, -1.5, 1.0)
    print("| thickness (% chord) | " + " | ".join(f"{p} panels" for p in (20, 160, 2000)) + " |")
    print("|---:|---:|---:|---:|")
    for t in ts:
        errs = []
        for panels in (20, 160, 2000):
            worst = 0.0
            for m, p, a in CASES:
                ref = doublet_coefficients(np.array([[1e-4, m, p, a]]), panels)[0, 0]
                cl = doublet_coefficients(np.array([[t, m, p, a]]), panels)[0, 0]
                worst = max(worst, abs(cl / ref - 1))
            errs.append(worst)
        print(f"| {t:.0e} | " + " | ".join(f"{e:.1e}" for e in errs) + " |")


if __name__ == "__main__":
    main()
