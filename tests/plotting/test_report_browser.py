"""The report in a real browser: headless Chromium loads it from file://, over the DevTools
protocol (tests/plotting/chromium_cdp.py). Checks: the page loaded, the screenshot is not
blank, every image decoded (naturalWidth > 0) at its embedded size, and no request left the
file. A control page with a remote image and a broken one shows the checks can fail.

Skipped, with the reason, when Debian's ``chromium`` is not installed, except under CI
(``CI=true``), where ``.ci/run`` installs it and its absence fails the test.
"""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import pytest
from chromium_cdp import chromium, open_page

# under CI (CI=true) a missing chromium is a failure: .ci/run installs it
pytestmark = pytest.mark.skipif(
    chromium() is None and os.environ.get("CI", "").lower() != "true",
    reason="chromium not installed (apt-get install chromium)",
)

IMAGES = (
    "JSON.stringify({w: document.documentElement.scrollWidth, h: document.body.scrollHeight, "
    "images: Array.from(document.images).map(i => [i.complete, i.naturalWidth, i.naturalHeight,"
    " i.getAttribute('width') | 0])})"
)


def _pixels(png: bytes) -> np.ndarray:
    from matplotlib.image import imread

    return np.asarray(imread(io.BytesIO(png), format="png"))


def _offsite(requests: list[str], page: str) -> list[str]:
    return [u for u in requests if u != page and not u.startswith("data:")]


def test_report_in_headless_chromium(run_report: str, tmp_path: Path) -> None:
    import json

    page = tmp_path / "report.html"
    page.write_text(run_report, encoding="utf-8")
    url = page.as_uri()
    seen = open_page(url, IMAGES)
    assert seen.loaded
    info = json.loads(seen.value)
    assert info["images"], "no images on the page"
    for complete, w, h, attr in info["images"]:
        assert complete and w > 0 and h > 0 and w == attr  # decoded at the embedded size
    assert info["w"] <= 1280  # no horizontal scrolling at a 1280 px window
    assert _offsite(seen.requests, url) == []
    assert url in seen.requests
    pixels = _pixels(seen.screenshot)
    assert pixels.shape[0] >= min(info["h"], 16384) * 0.9  # the whole page
    assert pixels[..., :3].std() > 0.05  # not blank: text and figures
    (tmp_path / "screenshot.png").write_bytes(seen.screenshot)


def test_the_checks_can_fail(tmp_path: Path) -> None:
    import json

    page = tmp_path / "control.html"
    page.write_text(
        "<!DOCTYPE html><html><body>"
        '<img src="http://127.0.0.1:9/remote.png"><img src="data:image/png;base64,AAAA">'
        "</body></html>"
    )
    seen = open_page(page.as_uri(), IMAGES)
    info = json.loads(seen.value)
    assert [w for _, w, _, _ in info["images"]] == [0, 0]  # both broken
    assert _offsite(seen.requests, page.as_uri()) == ["http://127.0.0.1:9/remote.png"]
    assert _pixels(seen.screenshot)[..., :3].std() < 0.05  # a blank page
