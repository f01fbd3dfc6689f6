"""The project's own hygiene as tests: ruff (lint and format) and mypy on the package.

They run the installed tools on the source tree, so the README's single test command checks
style and types too. Each fails with the tool's own report. Ruff runs on the whole repository,
as a developer's ``ruff check .`` and ``ruff format --check .`` do: the code folders, the
scripts in ``docs/`` and (ruff >= 0.16, the version ``[test]`` requires) the Python blocks of
the Markdown pages.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(*cmd: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=False)


@pytest.mark.skipif(shutil.which("ruff") is None, reason="ruff not installed")
def test_ruff_lint() -> None:
    proc = _run("ruff", "check", ".")
    assert proc.returncode == 0, proc.stdout + proc.stderr


@pytest.mark.skipif(shutil.which("ruff") is None, reason="ruff not installed")
def test_ruff_format() -> None:
    proc = _run("ruff", "format", "--check", ".")
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_mypy_package() -> None:
    proc = _run(sys.executable, "-m", "mypy")
    assert proc.returncode == 0, proc.stdout + proc.stderr
