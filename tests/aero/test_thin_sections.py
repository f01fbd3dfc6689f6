"""Sections thinner than the solvers resolve are refused; the thinnest accepted ones are right.

Measured (docs/aero.md, "Geometry checks"): the doublet cl loses digits to rounding below
about 1e-7 % thickness (relative error 1e-3), and is O(1) wrong at 1e-12 % (cl = 1.16 where
thin-airfoil theory gives 2 pi alpha = 0.219 at 2 deg). 0.01 % is accepted.
"""

from __future__ import annotations

import numpy as np
import pytest

from morphq.aero.model import make_model
from morphq.aero.naca import naca4_coordinates
from morphq.cli import main


@pytest.mark.parametrize("t", [1e-12, 1e-3, 0.0099])
def test_too_thin_is_refused(t: float, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(ValueError, match=r"thickness must be in \[0.01, 40\], got"):
        make_model().coefficients([t, 0, 40, 2])
    with pytest.raises(ValueError, match=r"thickness must be in \[0.01, 40\]"):
        naca4_coordinates(t)
    assert main(["aero", "--thickness", str(t)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"morphq aero: error: --thickness must be in [0.01, 40], got {t:g}"]


@pytest.mark.parametrize("panels", [20, 160, 2000])
def test_thinnest_accepted_section_matches_thin_airfoil_theory(panels: int) -> None:
    # symmetric: cl -> 2 pi alpha as t -> 0 (exact flat-plate value, 1 + 0.77 t correction)
    from morphq.aero.model import AeroConfig

    model = make_model(AeroConfig(panels=panels))
    cl = model.coefficients([[0.01, 0, 40, 2.0], [0.01, 0, 40, 30.0]]).cl
    alpha = np.deg2rad([2.0, 30.0])
    np.testing.assert_allclose(cl, 2 * np.pi * np.sin(alpha), rtol=2e-4)
