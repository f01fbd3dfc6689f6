"""NeuralFoil as morphq's fast viscous model (morphq.aero.neuralfoil).

Checked against the package itself (``neuralfoil.get_aero_from_coordinates`` on the same
coordinates, and values it gave when this was written), against physics (lift slope, camber,
thickness and Reynolds-number trends, the Prandtl-Glauert factor), and end to end: the CLI, a
config, and a short learning run. Skipped when the optional neuralfoil package is missing.
"""

from __future__ import annotations

import json
import re
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

nf = pytest.importorskip("neuralfoil")

from morphq.aero.config import AeroConfig  # noqa: E402
from morphq.aero.coords import read_coordinates  # noqa: E402
from morphq.aero.model import make_model  # noqa: E402
from morphq.aero.naca import naca4_coordinates  # noqa: E402
from morphq.aero.neuralfoil import KulfanCache, NeuralFoilMissing, fit_kulfan  # noqa: E402
from morphq.aero.polar import section_polar  # noqa: E402
from morphq.cli import main  # noqa: E402

DATA = Path(__file__).parent.parent / "data"
NF = AeroConfig(model="neuralfoil", reynolds=1e6)


@pytest.fixture(autouse=True)
def _quiet() -> None:
    warnings.filterwarnings("ignore", category=DeprecationWarning)


def test_same_as_the_package_on_the_same_coordinates() -> None:
    alphas = np.array([-4.0, 0.0, 2.0, 8.0])
    for section in [(12, 2, 40), (18, 5, 40), (10, 0, 40)]:
        ours = make_model(NF).coefficients([[*section, a] for a in alphas])
        ref = nf.get_aero_from_coordinates(
            naca4_coordinates(*section)[::-1], alpha=alphas, Re=1e6, model_size="xlarge"
        )
        np.testing.assert_allclose(ours.cl, ref["CL"], rtol=1e-10)
        np.testing.assert_allclose(ours.cm, ref["CM"], rtol=1e-10, atol=1e-12)
        assert ours.cd is not None and ours.confidence is not None
        np.testing.assert_allclose(ours.cd, ref["CD"], rtol=1e-10)
        np.testing.assert_allclose(ours.confidence, ref["analysis_confidence"], rtol=1e-10)


#: --ncrit 5 --xtr 0.1,0.2: the XFOIL user's transition settings (tests/cli/test_cli_aero_xfoil_user)
FORCED = {"ncrit": 5.0, "xtr_top": 0.1, "xtr_bottom": 0.2}  # (an AeroConfig per test)


@pytest.mark.parametrize(
    ("ncrit", "top", "bottom"), [(5.0, 0.1, 0.2), (12.0, 1.0, 0.35), (9.0, 0.05, 1.0)]
)
def test_transition_settings_are_neuralfoils_own(ncrit: float, top: float, bottom: float) -> None:
    alphas = np.array([-2.0, 0.0, 3.0, 6.0])
    cfg = AeroConfig(model="neuralfoil", reynolds=1e6, ncrit=ncrit, xtr_top=top, xtr_bottom=bottom)
    for section in [(12, 2, 40), (16, 4, 30)]:
        ref = nf.get_aero_from_coordinates(
            naca4_coordinates(*section)[::-1],
            alpha=alphas,
            Re=1e6,
            n_crit=ncrit,
            xtr_upper=top,
            xtr_lower=bottom,
            model_size="xlarge",
        )
        ours = make_model(cfg).coefficients([[*section, a] for a in alphas])
        assert ours.cd is not None
        np.testing.assert_allclose(ours.cl, ref["CL"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(ours.cd, ref["CD"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(ours.cm, ref["CM"], rtol=0, atol=1e-9)
        polar = section_polar(alphas, cfg, section=section)
        assert polar.xtr_top is not None and polar.xtr_bottom is not None
        np.testing.assert_allclose(polar.cl, ref["CL"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(polar.xtr_top, ref["Top_Xtr"], rtol=0, atol=1e-9)
        np.testing.assert_allclose(polar.xtr_bottom, ref["Bot_Xtr"], rtol=0, atol=1e-9)
        free = make_model(NF).coefficients([[*section, a] for a in alphas])
        assert np.max(np.abs(free.cl - ours.cl)) > 1e-3  # the settings reached the network


def test_forced_transition_moves_the_transition_points() -> None:
    free = section_polar([0.0, 2.0], NF, section=(12, 2, 40))
    forced = section_polar(
        [0.0, 2.0], AeroConfig(model="neuralfoil", reynolds=1e6, **FORCED), section=(12, 2, 40)
    )
    assert free.xtr_top is not None and forced.xtr_top is not None
    assert free.xtr_bottom is not None and forced.xtr_bottom is not None
    assert np.all(free.xtr_top > 0.5) and np.all(free.xtr_bottom > 0.6)  # laminar, NACA 2412
    np.testing.assert_allclose(forced.xtr_top, 0.1, atol=0.015)  # NeuralFoil's estimate of 0.1
    np.testing.assert_allclose(forced.xtr_bottom, 0.2, atol=0.015)
    assert forced.cd is not None and free.cd is not None and np.all(forced.cd > 1.5 * free.cd)


def test_other_transition_settings_are_another_evaluation() -> None:
    row = [12, 2, 40, 2.0]
    free = make_model(NF)
    forced = make_model(AeroConfig(model="neuralfoil", reynolds=1e6, **FORCED))
    a, b = free.coefficients(row), forced.coefficients(row)
    assert free.evaluations == forced.evaluations == 1 and a.cl[0] != b.cl[0]
    lower = make_model(AeroConfig(model="neuralfoil", reynolds=1e6, ncrit=5.0))
    assert lower.coefficients(row).cl[0] not in (a.cl[0], b.cl[0])
    forced.coefficients(row)  # the same settings again: cached
    assert forced.evaluations == 1


def test_stored_reference_values() -> None:
    # neuralfoil 0.3.3, xlarge, NACA 2412 (morphq's 160 nodes), Re 1e6, alpha 2 deg
    c = make_model(NF).coefficients([12, 2, 40, 2.0])
    assert c.cl[0] == pytest.approx(0.46193134, rel=1e-3)
    assert c.cm[0] == pytest.approx(-0.04971476, rel=1e-3)
    assert c.cd is not None and c.cd[0] == pytest.approx(0.00580154, rel=1e-3)


def test_physically_plausible_trends() -> None:
    model = make_model(NF)
    a = np.arange(-4.0, 9.0, 2.0)
    cl = model.coefficients([[12, 2, 40, x] for x in a]).cl
    # lift slope near thin-airfoil theory's 2 pi: on average within -15/+5 %, locally within
    # 25 % (transition moves with incidence at Re = 1e6: XFOIL's slope wiggles the same way)
    mean_slope = (cl[-1] - cl[0]) / np.deg2rad(a[-1] - a[0])
    assert 0.85 * 2 * np.pi < mean_slope < 1.05 * 2 * np.pi
    slope = np.diff(cl) / np.deg2rad(2.0)
    assert np.all(slope > 0.75 * 2 * np.pi) and np.all(slope < 1.25 * 2 * np.pi)
    assert cl[a == 0][0] > 0.15  # camber lifts at zero incidence (thin airfoil: 0.23)
    by_camber = model.coefficients([[12, m, 40, 2.0] for m in (0, 1, 2, 3, 4, 5)]).cl
    assert np.all(np.diff(by_camber) > 0)
    sym = model.coefficients([[12, 0, 40, 3.0], [12, 0, 40, -3.0], [12, 0, 40, 0.0]])
    assert sym.cl[0] == pytest.approx(-sym.cl[1], abs=1e-9) and abs(sym.cl[2]) < 1e-9
    cd = model.coefficients([[t, 0, 40, 0.0] for t in (10, 12, 14, 16, 18)]).cd
    assert cd is not None and np.all(np.diff(cd) > 0)  # thicker: more form drag
    by_re = [
        make_model(AeroConfig(model="neuralfoil", reynolds=re)).coefficients([12, 2, 40, 2]).cd
        for re in (1e5, 1e6, 1e7)
    ]
    assert by_re[0] > by_re[1] > by_re[2]  # thinner boundary layers at higher Re
    conf = model.coefficients([[t, m, 40, 2.0] for t in (10, 14, 18) for m in (0, 2.5, 5)])
    assert conf.confidence is not None and np.all(conf.confidence > 0.9)


def test_mach_applies_prandtl_glauert() -> None:
    low = make_model(NF).coefficients([12, 2, 40, 2.0])
    high = make_model(AeroConfig(model="neuralfoil", reynolds=1e6, mach=0.4)).coefficients(
        [12, 2, 40, 2.0]
    )
    assert high.cl[0] == pytest.approx(low.cl[0] / np.sqrt(1 - 0.16), rel=1e-12)
    assert high.cd is not None and low.cd is not None and high.cd[0] == low.cd[0]


def test_one_fit_per_shape_and_cached_states() -> None:
    model = make_model(NF)
    rows = [[12, 2, 40, a] for a in (0, 1, 2)] + [[14, 0, 40, a] for a in (0, 5)]
    model.coefficients(rows)
    assert model.evaluations == 5 and len(model._kulfan) == 2
    model.coefficients([*rows, [14, 0, 70, 1.0]])  # no camber: p is irrelevant, same shape
    assert model.evaluations == 6 and len(model._kulfan) == 2


def test_fit_is_close_to_the_nodes() -> None:
    for section in [(12, 2, 40), (18, 5, 40), (40, 9.5, 40), (1, 0, 40)]:
        assert fit_kulfan(naca4_coordinates(*section)).fit_error < 3e-3
    cache = KulfanCache()
    nodes = naca4_coordinates(12, 2, 40)
    assert cache.get(nodes) is cache.get(nodes.copy())


def test_coordinate_file_through_the_cli(capsys: pytest.CaptureFixture[str]) -> None:
    path = DATA / "naca2412_60_selig.dat"
    args = ["aero", "--coords", str(path), "--model", "neuralfoil", "--re", "1e6", "--json"]
    assert main([*args, "--alpha", "2"]) == 0
    data = json.loads(capsys.readouterr().out)
    row = data["results"][0]
    assert set(row) == {"alpha", "cl", "cl_pressure", "cm", "cd", "confidence"} | {
        "top_xtr",
        "bot_xtr",
    }
    nodes = read_coordinates(path).repanel(160).nodes
    ref = nf.get_aero_from_coordinates(nodes[::-1], alpha=2.0, Re=1e6, model_size="xlarge")
    assert row["cl"] == pytest.approx(float(ref["CL"][0]), rel=1e-10)
    assert row["top_xtr"] == pytest.approx(float(ref["Top_Xtr"][0]), abs=1e-9)
    assert "ncrit" in data and (data["ncrit"], data["xtr_top"], data["xtr_bottom"]) == (9, 1, 1)
    forced = [*args, "--alpha", "-2:4:2", "--ncrit", "5", "--xtr", "0.1,0.2"]
    assert main(forced) == 0
    data = json.loads(capsys.readouterr().out)
    assert (data["ncrit"], data["xtr_top"], data["xtr_bottom"]) == (5.0, 0.1, 0.2)
    ref = nf.get_aero_from_coordinates(
        nodes[::-1],
        alpha=np.array([-2.0, 0.0, 2.0, 4.0]),
        Re=1e6,
        n_crit=5.0,
        xtr_upper=0.1,
        xtr_lower=0.2,
        model_size="xlarge",
    )
    names = {"cl": "CL", "cd": "CD", "cm": "CM", "top_xtr": "Top_Xtr", "bot_xtr": "Bot_Xtr"}
    for key, name in names.items():
        got = [r[key] for r in data["results"]]
        np.testing.assert_allclose(got, ref[name], rtol=0, atol=1e-9, err_msg=key)
    polar = section_polar([2.0], NF, nodes=nodes)
    assert polar.confidence is not None and polar.cp.shape == (1, 0)


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        ([], r"--model neuralfoil is viscous: give --re RE > 0 \(got 0\)"),
        (["--re", "0"], r"give --re RE > 0 \(got 0\)"),
        (["--re", "-1e6"], r"give --re RE > 0 \(got -1e\+06\)"),
        (["--re", "1e6", "--mach", "0.8"], r"--mach must be in \[0, 0.5\], got 0.8"),
        (["--re", "1e6", "--plot", "x.png"], "--plot draws Cp, which NeuralFoil does not give"),
    ],
)
def test_cli_bad_flow_conditions(
    extra: list[str], match: str, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert main(["aero", "--thickness", "12", "--model", "neuralfoil", *extra]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and re.search(match, err[0]), err
    assert not (tmp_path / "x.png").exists()


def test_config_needs_a_reynolds_number() -> None:
    with pytest.raises(ValueError, match=r"neuralfoil' is viscous: it needs aero.reynolds > 0"):
        AeroConfig(model="neuralfoil")
    with pytest.raises(ValueError, match=r"the doublet method is incompressible"):
        AeroConfig(model="doublet", mach=0.2)


def test_missing_package_is_one_line(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "neuralfoil", None)  # import neuralfoil -> ImportError
    with pytest.raises(NeuralFoilMissing, match=r"pip install 'morphq\[neuralfoil\]'"):
        make_model(NF).coefficients([12, 2, 40, 2.0])
    assert main(["aero", "--thickness", "12", "--model", "neuralfoil", "--re", "1e6"]) == 2
    assert "needs the neuralfoil package" in capsys.readouterr().err


TINY = """\
name = "tiny-neuralfoil"
[grid]
nodes = [40, 40]
[multiresolution]
levels = 2
[learning]
episodes = 300
[stopping]
pause_every = 50
rollouts = 100
[aero]
panels = 40
"""


def test_learning_against_neuralfoil_from_a_config(tmp_path: Path) -> None:
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(TINY)
    out = tmp_path / "run"
    args = ["learn", "--config", str(cfg), "--seed", "1", "--out", str(out), "-q"]
    assert main([*args, "--set", "aero.model=neuralfoil", "--set", "aero.reynolds=1e6"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["config"]["aero"]["model"] == "neuralfoil"
    assert summary["config"]["aero"]["reynolds"] == 1e6
    assert summary["aero_evaluations"] > 0 and 0 <= summary["end_to_end_success"] <= 1
