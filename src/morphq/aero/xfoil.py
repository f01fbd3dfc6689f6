"""XFOIL backend (work in progress: see issue 2)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from morphq.config import AeroConfig

__all__ = ["xfoil_coefficients"]


def xfoil_coefficients(rows: NDArray[np.float64], config: AeroConfig) -> NDArray[np.float64]:
    """Coefficients (cl, cl, cm, cd) of validated states from XFOIL (not yet available)."""
    raise FileNotFoundError("the xfoil backend is not available yet in this version of morphq")
