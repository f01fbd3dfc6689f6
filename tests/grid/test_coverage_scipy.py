"""grid.coverage.discrepancy is SciPy's ``qmc.discrepancy``: the compiled function it calls,
loaded without the scipy.stats package, gives the same floats; where it cannot be loaded,
``qmc.discrepancy`` itself is called."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from morphq.grid import coverage


@pytest.mark.parametrize("method", ["CD", "WD", "MD", "L2-star"])
@pytest.mark.parametrize(("n", "dim"), [(2, 1), (37, 2), (181, 2), (216, 3)])
def test_the_discrepancy_is_scipys(method: str, n: int, dim: int) -> None:
    from scipy.stats import qmc

    rng = np.random.default_rng(n + dim)
    lo, hi = -rng.random(dim), 1.0 + rng.random(dim)
    p = lo + rng.random((n, dim)) * (hi - lo)
    want = qmc.discrepancy(np.clip((p - lo) / (hi - lo), 0.0, 1.0), method=method)
    assert coverage.discrepancy(p, lo, hi, method=method) == want  # type: ignore[arg-type]


def test_without_the_compiled_module_qmc_discrepancy_is_called(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from scipy.stats import qmc

    p = np.random.default_rng(0).random((50, 2))
    monkeypatch.setattr(coverage, "_qmc_kernels", lambda: None)
    assert coverage.discrepancy(p, np.zeros(2), np.ones(2)) == qmc.discrepancy(p)


def test_the_discrepancy_does_not_import_scipy_stats_and_a_later_import_works() -> None:
    code = (
        "import sys, numpy as np\n"
        "from morphq.grid.coverage import discrepancy\n"
        "p = np.random.default_rng(1).random((90, 3))\n"
        "d = discrepancy(p, np.zeros(3), np.ones(3))\n"
        "print('scipy.stats' in sys.modules)\n"
        "from scipy.stats import qmc\n"
        "print(d == qmc.discrepancy(p))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True"]
