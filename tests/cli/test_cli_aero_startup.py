"""What one airfoil through ``morphq aero`` loads: the NumPy path, no numba (issue 13).

The doublet case (neither numba nor SciPy) is in tests/cli/test_cli_startup.py; these are the
vortex method (neither), a ``--coords`` file (SciPy's spline, filter, k-d tree and minimiser
are imported for the repanelling and the checks, but not numba) and the doublet method on
coordinates (its check against the vortex method: not numba either)."""

from __future__ import annotations

from pathlib import Path

from test_cli_startup import modules_after

DATA = Path(__file__).resolve().parents[1] / "data"


def _aero_modules(*args: str) -> set[str]:
    return modules_after(
        "import contextlib, io\nfrom morphq.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    assert main(['aero', *{list(args)!r}]) == 0"
    )


def test_vortex_one_airfoil_loads_neither_numba_nor_scipy() -> None:
    mods = _aero_modules("--thickness", "12", "--camber", "2", "--alpha", "2", "--model", "vortex")
    assert "morphq.aero.vortex" in mods
    assert "numba" not in mods and "scipy" not in mods
    assert "morphq.aero.vortex_kernels" not in mods and "morphq.aero.batch" not in mods


def test_coords_one_airfoil_loads_no_numba() -> None:
    mods = _aero_modules("--coords", str(DATA / "airfoils" / "clarky.dat"), "--alpha", "2")
    assert "morphq.aero.vortex" in mods and "morphq.aero.repanel" in mods
    assert "scipy.interpolate" in mods  # the repanelling's spline, imported lazily
    assert "numba" not in mods and "morphq.aero.batch" not in mods


def test_coords_with_the_doublet_method_loads_no_numba() -> None:
    # the doublet answer on coordinates is checked against the vortex method's: also NumPy
    mods = _aero_modules(
        "--coords", str(DATA / "airfoils" / "naca4412.dat"), "--model", "doublet", "--alpha", "2"
    )
    assert "morphq.aero.validity" in mods
    assert "numba" not in mods
