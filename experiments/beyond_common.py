"""Command-line plumbing of the experiments/beyond_*.py scripts (docs/beyond.md).

The analysis itself (running the cases over seeds, the table rows, the pass test) is the
tested library module :mod:`morphq.experiment.studies.analysis`, re-exported here under the names the
scripts use (``HEADER``, ``row``, ``passes``, ``run_cases``, ``spread``). Each case is one
configuration run once per seed in a pool of spawned processes; a run that raises is recorded
with its error message, so a failing case shows in the table rather than stopping the script.
The tables print median [min, max] over the seeds.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from morphq.airfoil.config import ExperimentConfig
from morphq.experiment.config import config_to_dict
from morphq.experiment.studies.analysis import CASE_HEADER as HEADER
from morphq.experiment.studies.analysis import case_row as row
from morphq.experiment.studies.analysis import passes, run_case, run_cases, spread

__all__ = [
    "HEADER",
    "parser",
    "passes",
    "row",
    "run_case",
    "run_cases",
    "save",
    "spread",
    "versions",
]


def parser(description: str) -> argparse.ArgumentParser:
    """The common command line: --seeds N, --jobs N, --out DIR."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--seeds", type=int, default=10, help="seeds 0..N-1 (default 10)")
    ap.add_argument("--jobs", type=int, default=2, help="worker processes (default 2)")
    ap.add_argument("--out", type=Path, default=None, help="where to write results.json")
    return ap


def save(out: Path | None, name: str, payload: dict[str, Any]) -> Path:
    """Write the raw per-seed results to ``<out or a temp dir>/<name>.json``; return the path."""
    base = out if out is not None else Path(tempfile.mkdtemp(prefix="morphq-beyond-"))
    base.mkdir(parents=True, exist_ok=True)
    path = base / f"{name}.json"

    def safe(o: Any) -> Any:
        if isinstance(o, ExperimentConfig):
            return config_to_dict(o)
        if isinstance(o, np.generic):
            return o.item()
        return str(o)

    path.write_text(json.dumps(payload, default=safe, indent=1), encoding="utf-8")
    return path


def versions() -> str:
    """A one-line record of the versions and the time."""
    import morphq

    return f"morphq {morphq.__version__}, numpy {np.__version__}, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}"
