"""XFOIL's output is checked and its hangs are bounded, with a fake xfoil that misbehaves.

The fake (a Python script) reads the session's commands like XFOIL: ``PACC`` + file name opens
a polar file, each ``ALFA`` appends a row. ``FAKE_XFOIL_MODE`` decides what it writes:
``ok`` (thin-airfoil values), ``huge`` (cl = 1e300), ``negcd`` (cd = -5), ``nan`` (NaN) or
``hang`` (sleeps at the first ALFA of the airfoil numbered ``FAKE_XFOIL_HANG``, counted over
the sessions of the test through a counter file). No real xfoil is needed.
"""

from __future__ import annotations

import re
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import morphq.aero.xfoil as xfoil_module
from morphq.aero.config import AeroConfig
from morphq.aero.model import AeroModel
from morphq.aero.naca import naca4_coordinates
from morphq.aero.xfoil import run_xfoil
from morphq.aero.xfoil_budget import XfoilBudget, XfoilError

FAKE = r"""#!{python}
import math, os, sys, time
mode = os.environ.get("FAKE_XFOIL_MODE", "ok")
hang_at = int(os.environ.get("FAKE_XFOIL_HANG", "-1"))
counter = os.environ.get("FAKE_XFOIL_COUNTER")
lines = sys.stdin.read().splitlines()
out = None
i = 0
while i < len(lines):
    cmd = lines[i].strip()
    if cmd == "PACC" and i + 1 < len(lines) and lines[i + 1].strip().endswith(".txt"):
        name = lines[i + 1].strip()
        n = 0
        if counter:
            n = int(open(counter).read() or 0) if os.path.exists(counter) else 0
            open(counter, "w").write(str(n + 1))
        out = open(name, "w")
        out.write("header\n  ------ -------- --------- --------- --------\n")
        out.flush()
        started, airfoil = False, n
        i += 2
        continue
    if cmd.startswith("ALFA") and out is not None:
        a = float(cmd.split()[1])
        if mode == "hang" and airfoil == hang_at:
            time.sleep(600)
        cl, cd, cm = 2 * math.pi * math.sin(math.radians(a)), 0.01, -0.05
        if mode == "huge":
            cl = 1e300
        elif mode == "negcd":
            cd = -5.0
        elif mode == "nan":
            cl = float("nan")
        out.write(f"  {a:7.3f} {cl:.4f} {cd:.5f} 0.00100 {cm:.4f}\n")
        out.flush()
    i += 1
sys.exit(0)
"""


@pytest.fixture
def fake_xfoil(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    path = tmp_path / "xfoil"
    path.write_text(FAKE.replace("{python}", sys.executable))
    path.chmod(0o755)
    monkeypatch.setenv("MORPHQ_XFOIL", str(path))
    monkeypatch.setenv("FAKE_XFOIL_COUNTER", str(tmp_path / "counter"))
    # the fake needs no floating-point-trap library: no compiler, no user cache involved (the
    # dynamic loader ignores a missing LD_PRELOAD object with a note on the fake's stderr)
    monkeypatch.setattr(xfoil_module, "nofpe_library", lambda: tmp_path / "no-preload.so")
    return path


NODES = naca4_coordinates(12, 2, 40)


def test_fake_xfoil_ok(fake_xfoil: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FAKE_XFOIL_MODE", "ok")
    polar = run_xfoil([(NODES, [2.0, 4.0])])[0]
    np.testing.assert_allclose(polar.cl, 2 * np.pi * np.sin(np.deg2rad([2, 4])), atol=1e-4)


@pytest.mark.parametrize(("mode", "what"), [("huge", "cl = 1e+300"), ("nan", "cl = nan")])
def test_implausible_inviscid_output_is_an_error(
    fake_xfoil: Path, monkeypatch: pytest.MonkeyPatch, mode: str, what: str
) -> None:
    monkeypatch.setenv("FAKE_XFOIL_MODE", mode)
    if mode == "nan":  # a NaN row reads as a missing point: "no inviscid result"
        with pytest.raises(XfoilError, match="gave no inviscid result"):
            run_xfoil([(NODES, [2.0])])
        return
    with pytest.raises(
        XfoilError, match=re.escape(f"implausible inviscid result, airfoil 0: {what}")
    ):
        run_xfoil([(NODES, [2.0])])


@pytest.mark.parametrize(("mode", "what"), [("huge", "cl = 1e+300"), ("negcd", "cd = -5")])
def test_implausible_viscous_output_is_a_failed_point(
    fake_xfoil: Path, monkeypatch: pytest.MonkeyPatch, mode: str, what: str
) -> None:
    monkeypatch.setenv("FAKE_XFOIL_MODE", mode)
    with pytest.warns(UserWarning, match="implausible viscous point.*" + re.escape(what)):
        polar = run_xfoil([(NODES, [2.0])], reynolds=1e6)[0]
    assert np.isnan(polar.cl).all() and np.isnan(polar.cd).all() and np.isnan(polar.cm).all()


def test_model_never_passes_implausible_values(
    fake_xfoil: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("FAKE_XFOIL_MODE", "negcd")
    model = AeroModel(AeroConfig(model="xfoil", reynolds=1e6))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c = model.coefficients([[12, 2, 40, 2.0], [14, 1, 40, 3.0]])
    assert c.cd is not None and np.isnan(c.cd).all() and np.isnan(c.cl).all()


def test_a_hung_airfoil_costs_one_timeout(
    fake_xfoil: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # five airfoils in one session, the third hangs: the others keep their results, the third
    # is NaN, and the whole call takes about one timeout (not five, not a retry)
    monkeypatch.setenv("FAKE_XFOIL_MODE", "hang")
    monkeypatch.setenv("FAKE_XFOIL_HANG", "2")
    jobs = [(naca4_coordinates(10 + k, 2, 40), [2.0]) for k in range(5)]
    budget = XfoilBudget(60)
    start = time.monotonic()
    with pytest.warns(UserWarning, match=r"did not finish an airfoil within the timeout of 1 s"):
        polars = run_xfoil(jobs, reynolds=1e6, timeout=1.0, workers=1, budget=budget)
    took = time.monotonic() - start
    assert [bool(np.isnan(p.cl).all()) for p in polars] == [False, False, True, False, False]
    assert budget.timeouts == 1 and budget.spent == pytest.approx(1.0)
    assert took < 8.0, took


def test_inviscid_hang_is_an_error(fake_xfoil: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("FAKE_XFOIL_MODE", "hang")
    monkeypatch.setenv("FAKE_XFOIL_HANG", "0")
    with pytest.raises(XfoilError, match=r"did not finish airfoil 0 .*within the timeout of 0.5 s"):
        run_xfoil([(NODES, [2.0])], timeout=0.5)


def test_budget_bounds_a_whole_run(fake_xfoil: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # every airfoil hangs (the counter never reaches the airfoil, so hang on all: mode per call)
    monkeypatch.setenv("FAKE_XFOIL_MODE", "hang")
    monkeypatch.delenv("FAKE_XFOIL_COUNTER")
    monkeypatch.setenv("FAKE_XFOIL_HANG", "0")  # without a counter every airfoil is number 0
    budget = XfoilBudget(2.5)
    jobs = [(naca4_coordinates(10 + k, 2, 40), [2.0]) for k in range(20)]
    start = time.monotonic()
    with (
        warnings.catch_warnings(),
        pytest.raises(XfoilError, match=r"xfoil hung 3 time\(s\), 3 s lost .* budget of 2.5 s"),
    ):
        warnings.simplefilter("ignore")
        run_xfoil(jobs, reynolds=1e6, timeout=1.0, workers=1, budget=budget)
    assert time.monotonic() - start < 10.0


def test_budget_pickles_without_its_lock() -> None:
    import pickle

    b = XfoilBudget(5.0)
    b.charge(1.0)
    c = pickle.loads(pickle.dumps(b))
    assert (c.seconds, c.spent, c.timeouts) == (5.0, 1.0, 1)
    c.charge(1.0)
    assert c.remaining == 3.0
