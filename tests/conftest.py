"""Shared test configuration.

Tests marked ``xfoil`` need the ``xfoil`` program. Locally they are skipped when it is missing;
under CI (``CI=true``) a missing ``xfoil`` is a failure, since ``.ci/run`` installs it.
"""

from __future__ import annotations

import os
import shutil

import pytest


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if shutil.which("xfoil") is not None:
        return
    if os.environ.get("CI", "").lower() == "true":
        return  # let them run and fail loudly: CI must have xfoil
    skip = pytest.mark.skip(reason="xfoil not installed (apt-get install xfoil)")
    for item in items:
        if "xfoil" in item.keywords:
            item.add_marker(skip)
