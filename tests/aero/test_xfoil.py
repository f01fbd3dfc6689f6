"""The XFOIL backend: the driver's pieces, and agreement with real XFOIL on the same coordinates.

Tests marked ``xfoil`` run the installed program (tests/conftest.py skips them locally when it
is missing; under CI they must run). The stored XFOIL data (tests/data/README.md) lets the
doublet comparison run everywhere.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

from morphq.aero import make_model
from morphq.aero.config import AeroConfig
from morphq.aero.naca import naca4_coordinates
from morphq.aero.xfoil import find_xfoil, nofpe_library, run_xfoil
from morphq.aero.xfoil_output import read_polar
from morphq.aero.xfoil_script import coordinate_file, viscous_sequence

DATA = Path(__file__).resolve().parents[1] / "data" / "xfoil699_naca4_inviscid_160.csv"


def _reference() -> np.ndarray:
    return np.loadtxt(DATA, delimiter=",", skiprows=1)


def _agree(cl: np.ndarray, ref: np.ndarray) -> np.ndarray:
    # issue 2: within 1 %, or 0.005 absolute near cl = 0
    return np.abs(cl - ref) <= np.maximum(0.01 * np.abs(ref), 0.005)


def test_doublet_agrees_with_stored_xfoil_inviscid_grid() -> None:
    ref = _reference()
    assert ref.shape == (910, 6)
    c = make_model().coefficients(ref[:, :4])
    assert _agree(c.cl, ref[:, 4]).all()
    assert _agree(c.cl_pressure, ref[:, 4]).all()
    # observed max |dcl| 0.004 and |dcm| 0.001 at 160 panels: keep a margin, not a slack
    assert np.abs(c.cl - ref[:, 4]).max() < 0.005
    assert np.abs(c.cm - ref[:, 5]).max() < 0.002


def test_coordinate_file_is_in_xfoil_order() -> None:
    nodes = naca4_coordinates(12, 2, 40, panels=40)
    lines = coordinate_file(nodes).splitlines()
    assert lines[0] == "morphq" and len(lines) == 42
    first = np.array(lines[1].split(), dtype=float)
    last = np.array(lines[-1].split(), dtype=float)
    # counter-clockwise from the upper trailing edge: morphq's last node first
    np.testing.assert_allclose(first, nodes[-1], atol=1e-12)
    np.testing.assert_allclose(last, nodes[0], atol=1e-12)


def test_read_polar_matches_requested_angles(tmp_path: Path) -> None:
    # the layout of an XFOIL 6.99 polar save file (header abridged)
    text = """
       XFOIL         Version 6.99

   alpha    CL        CD       CDp       CM     Top_Xtr  Bot_Xtr  Top_Itr  Bot_Itr
  ------ -------- --------- --------- -------- -------- -------- -------- --------
   2.000   0.5025   0.00000  -0.00134  -0.0588   0.0000   0.0000   0.0000   0.0000
  -1.250   0.1234   0.00500   0.00134  -0.0500   0.0000   0.0000   0.0000   0.0000
   3.000   0.6000   0.00000  -0.00134  -0.0600   0.0000   0.0000   0.0000   0.0000
"""
    path = tmp_path / "p.txt"
    path.write_text(text)
    polar = read_polar(path, np.array([-1.25, 2.0, 4.0]))
    np.testing.assert_array_equal(polar.cl[:2], [0.1234, 0.5025])
    np.testing.assert_array_equal(polar.cd[:2], [0.005, 0.0])
    np.testing.assert_array_equal(polar.cm[:2], [-0.05, -0.0588])
    assert np.isnan(polar.cl[2])  # not converged / not in the file: NaN
    assert np.isnan(read_polar(tmp_path / "missing.txt", np.array([1.0])).cl).all()


@pytest.mark.parametrize("alphas", [[0.0, 2.0, 4.0], [-4.0, 8.0], [2.5], [-3.0], [-2.0, 0.0]])
@pytest.mark.parametrize("round_trip", [False, True])
def test_viscous_march_visits_every_angle_in_small_steps(
    alphas: list[float], round_trip: bool
) -> None:
    cmd = viscous_sequence(np.array(alphas), round_trip=round_trip)
    legs = " ".join(cmd).split("INIT")  # INIT: the next point starts cold
    assert len(legs) <= 2 and cmd[0] != "INIT" and cmd[-1] != "INIT"
    seen = []
    for leg in legs:
        path = np.array([float(v) for v in leg.split() if v != "ALFA"])
        assert path[0] == 0.0  # each leg starts at 0 deg
        assert path.size == 1 or np.abs(np.diff(path)).max() <= 1.0 + 1e-12
        seen += list(path)
    for a in alphas:
        assert np.min(np.abs(np.array(seen) - a)) < 1e-9


def test_viscous_march_goes_down_then_restarts_at_zero() -> None:
    # 0 down to -4, then INIT (after a solution: "initialise on the next point"), 0 up to 8
    cmd = viscous_sequence(np.array([-4.0, 8.0]))
    k = cmd.index("INIT")
    assert [float(c.split()[1]) for c in cmd[:k]] == [0.0, -1.0, -2.0, -3.0, -4.0]
    assert [float(c.split()[1]) for c in cmd[k + 1 :]] == [float(a) for a in range(9)]
    # nothing above 0: no restart, straight down; the second chance goes back through 0 warm
    assert "INIT" not in viscous_sequence(np.array([-2.0]))
    assert "INIT" not in viscous_sequence(np.array([-4.0, 8.0]), max_step=0.25, round_trip=True)


@pytest.mark.xfoil
def test_negative_angles_survive_an_unconverged_top() -> None:
    # NACA 0006 (XFOIL's geometry) at Re 1e6 converges up to 7 deg, then spends 200 slow
    # iterations on each point above; XFOIL by hand (NACA 0006, PANE, OPER, VISC 1e6, ITER
    # 200, ALFA 0 .. -4) gives at -4 and -2 deg CL -0.4443, -0.2406 and CD 0.00845, 0.00532.
    # Main marched up to 10 deg first and down from there: both NaN when the session ran out.
    from morphq.aero.xfoil_naca import xfoil_naca_nodes

    with pytest.warns(UserWarning, match="did not finish an airfoil within the timeout"):
        (polar,) = run_xfoil(
            [(xfoil_naca_nodes("0006"), np.array([-4.0, -2.0, 10.0]))], reynolds=1e6, timeout=8.0
        )
    np.testing.assert_allclose(polar.cl[:2], [-0.4443, -0.2406], atol=1e-9)
    np.testing.assert_allclose(polar.cd[:2], [0.00845, 0.00532], atol=1e-9)


def test_missing_xfoil_is_a_clear_error() -> None:
    with pytest.raises(
        FileNotFoundError,
        match=r"\('no-such-xfoil-program'\) is not installed.*apt-get install xfoil",
    ):
        find_xfoil("no-such-xfoil-program")


def test_missing_xfoil_through_the_model(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MORPHQ_XFOIL", "no-such-xfoil-program")
    model = make_model(AeroConfig(model="xfoil"))
    with pytest.raises(FileNotFoundError, match="apt-get install xfoil"):
        model.coefficients([12, 2, 40, 2])
    assert model.evaluations == 0


def test_preload_library_needs_a_compiler(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("MORPHQ_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr("morphq.aero.xfoil.shutil.which", lambda name: None)
    with pytest.raises(FileNotFoundError, match="neither gcc nor cc is installed"):
        nofpe_library()


def test_preload_library_is_built_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import shutil

    if shutil.which("gcc") is None and shutil.which("cc") is None:
        pytest.skip("no C compiler")
    monkeypatch.setenv("MORPHQ_CACHE_DIR", str(tmp_path))
    lib = nofpe_library()
    assert lib.parent == tmp_path and lib.read_bytes()[:4] == b"\x7fELF"
    stamp = lib.stat().st_mtime_ns
    assert nofpe_library() == lib and lib.stat().st_mtime_ns == stamp  # cached, not rebuilt


@pytest.mark.xfoil
def test_live_xfoil_reproduces_stored_reference() -> None:
    ref = _reference()[::7]  # 130 points over the whole grid
    c = make_model(AeroConfig(model="xfoil")).coefficients(ref[:, :4])
    # XFOIL prints 4 decimals; the stored file is the same program on the same coordinates
    np.testing.assert_allclose(c.cl, ref[:, 4], atol=1.5e-4)
    np.testing.assert_allclose(c.cm, ref[:, 5], atol=1.5e-4)


@pytest.mark.xfoil
def test_live_xfoil_agrees_with_doublet_over_issue_grid() -> None:
    grid = np.array(
        [
            (t, m, p, a)
            for t in (10, 14, 18)
            for m in (0, 2.5, 5)
            for p in ((20, 40, 60) if m > 0 else (40,))
            for a in (-4, 0, 4, 8)
        ],
        dtype=float,
    )
    xf = make_model(AeroConfig(model="xfoil")).coefficients(grid)
    db = make_model().coefficients(grid)
    assert not np.isnan(xf.cl).any()
    assert _agree(db.cl, xf.cl).all()


@pytest.mark.xfoil
def test_xfoil_model_caches_and_shares_sessions() -> None:
    model = make_model(AeroConfig(model="xfoil", panels=120))
    c = model.coefficients([[12, 2, 40, 0], [12, 2, 40, 4], [12, 2, 40, 0]])
    assert model.evaluations == 2
    assert c.cl[0] == c.cl[2] and c.cl[1] > c.cl[0]
    np.testing.assert_array_equal(c.cl, c.cl_pressure)
    assert c.cd is None
    clone = pickle.loads(pickle.dumps(model))
    clone.coefficients([[12, 2, 40, 4]])
    assert clone.evaluations == 2


@pytest.mark.xfoil
def test_viscous_xfoil_gives_drag_and_less_lift() -> None:
    rows = [[12, 2, 40, 0], [12, 2, 40, 4]]
    visc = make_model(AeroConfig(model="xfoil", reynolds=1e6)).coefficients(rows)
    inv = make_model(AeroConfig(model="xfoil")).coefficients(rows)
    assert visc.cd is not None
    # NACA 2412 at Re = 1e6, free transition: cd about 0.006 (XFOIL), lift below inviscid
    assert np.all((visc.cd > 0.004) & (visc.cd < 0.01))
    assert np.all(visc.cl < inv.cl) and np.all(visc.cl > 0.85 * inv.cl)


@pytest.mark.xfoil
def test_run_xfoil_several_airfoils_one_session() -> None:
    a = naca4_coordinates(12, 2, 40)
    b = naca4_coordinates(15, 0, 40)
    together = run_xfoil([(a, [2.0, -2.0]), (b, [0.0, 3.0])], workers=1)
    apart = run_xfoil([(b, [0.0, 3.0])])
    np.testing.assert_array_equal(together[1].cl, apart[0].cl)
    assert together[1].cl[0] == 0.0
    assert together[0].alpha.tolist() == [2.0, -2.0] and together[0].cl[0] > together[0].cl[1]


@pytest.mark.xfoil
# A timeout is tested deterministically with a fake xfoil that hangs
# (tests/aero/test_xfoil_guards.py::test_inviscid_hang_is_an_error): a 1 ms timeout on the real
# program raced its speed and passed or failed with the machine's load.


def test_too_many_nodes_for_xfoil() -> None:
    with pytest.raises(ValueError, match=r"xfoil takes at most 365 nodes \(364 panels\), got 401"):
        run_xfoil([(naca4_coordinates(12, 2, 40, panels=400), [2.0])])
