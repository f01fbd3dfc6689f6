"""What a newcomer sees with ``dir()`` and ``from morphq.plotting import ...`` (issue 21)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"


def test_dir_of_morphq_is_its_public_api() -> None:
    import morphq

    public = [n for n in dir(morphq) if not n.startswith("__")]
    assert public == sorted(n for n in morphq.__all__ if not n.startswith("__"))
    assert not {"Any", "TYPE_CHECKING", "importlib"} & set(dir(morphq))


def test_plotting_exports_its_figure_functions_without_loading_matplotlib() -> None:
    code = (
        "import sys, morphq.plotting as p\n"
        "assert 'matplotlib' not in sys.modules\n"
        "print(' '.join(p.__all__))\n"
    )
    env = {"PYTHONPATH": str(SRC), "PATH": ""}
    names = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    assert {"figure_learning", "figure_values", "figure_study_success", "build_report"} <= set(
        names
    )
    import morphq.plotting as plotting

    for name in names:
        assert callable(getattr(plotting, name)), name
    assert set(dir(plotting)) >= set(names)
