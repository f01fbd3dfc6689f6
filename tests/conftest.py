"""Shared test configuration.

Tests marked ``xfoil`` need the ``xfoil`` program. Locally they are skipped when it is missing;
under CI (``CI=true``) a missing ``xfoil`` is a failure, since ``.ci/run`` installs it.

The suite never writes into the user's cache directory (``~/.cache/morphq``): every session
(every xdist worker) gets its own ``MORPHQ_CACHE_DIR``, which the subprocesses of the tests
inherit.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator

import pytest


@pytest.fixture(scope="session", autouse=True)
def _private_cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """``MORPHQ_CACHE_DIR`` a temporary directory for the whole session (cell shares, XFOIL's
    helper library), whatever it was; restored at the end."""
    saved = os.environ.get("MORPHQ_CACHE_DIR")
    os.environ["MORPHQ_CACHE_DIR"] = str(tmp_path_factory.mktemp("morphq-cache"))
    yield
    if saved is None:
        os.environ.pop("MORPHQ_CACHE_DIR", None)
    else:
        os.environ["MORPHQ_CACHE_DIR"] = saved


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if shutil.which("xfoil") is not None:
        return
    if os.environ.get("CI", "").lower() == "true":
        return  # let them run and fail loudly: CI must have xfoil
    skip = pytest.mark.skip(reason="xfoil not installed (apt-get install xfoil)")
    for item in items:
        if "xfoil" in item.keywords:
            item.add_marker(skip)
