"""A minimal Chrome DevTools Protocol client over ``--remote-debugging-pipe`` (test helper).

Opens a page in headless Chromium, records every network request the page makes
(``Network.requestWillBeSent``), waits for the load event, evaluates an expression and takes a
full-page screenshot. No third-party package: the pipe protocol is JSON messages separated by
NUL bytes, written to the browser's fd 3 and read from its fd 4.
"""

from __future__ import annotations

import base64
import contextlib
import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from typing import Any

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-extensions",
    "--remote-debugging-pipe",
)


def chromium() -> str | None:
    """The chromium executable, or None."""
    return shutil.which("chromium") or shutil.which("chromium-browser")


@dataclass
class PageResult:
    """What the browser saw of one page."""

    requests: list[str] = field(default_factory=list)  # every URL the page requested
    value: Any = None  # the evaluated expression's value
    screenshot: bytes = b""  # PNG
    loaded: bool = False


class _Pipe:
    def __init__(self, exe: str, timeout: float) -> None:
        self.timeout = timeout
        self.profile = tempfile.mkdtemp(prefix="morphq-chromium-")
        to_r, self.to_w = os.pipe()  # we write commands; chromium reads fd 3
        self.from_r, from_w = os.pipe()  # chromium writes fd 4; we read

        def child() -> None:  # fds 3 and 4 of the browser, whatever numbers the pipes got
            r, w = os.dup(to_r), os.dup(from_w)  # above 4 once 3 and 4 are taken
            r, w = (os.dup(r), os.dup(w)) if min(r, w) <= 4 else (r, w)
            os.dup2(r, 3, inheritable=True)
            os.dup2(w, 4, inheritable=True)

        self.proc = subprocess.Popen(
            [exe, *FLAGS, f"--user-data-dir={self.profile}", "about:blank"],
            preexec_fn=child,
            close_fds=False,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        os.close(to_r)
        os.close(from_w)
        self.buf = b""
        self.next_id = 0
        self.events: list[dict[str, Any]] = []

    def send(self, method: str, params: dict[str, Any] | None = None,
             session: str | None = None) -> dict[str, Any]:  # fmt: skip
        self.next_id += 1
        msg: dict[str, Any] = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self.to_w, json.dumps(msg).encode() + b"\0")
        want = self.next_id
        while True:
            reply = self._read()
            if reply.get("id") == want:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return dict(reply.get("result", {}))
            self.events.append(reply)

    def wait_event(self, name: str) -> bool:
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            if any(e.get("method") == name for e in self.events):
                return True
            self.events.append(self._read(deadline))
        return False

    def _read(self, deadline: float | None = None) -> dict[str, Any]:
        deadline = deadline or time.monotonic() + self.timeout
        while b"\0" not in self.buf:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self.from_r], [], [], left)[0]:
                raise TimeoutError("chromium did not answer in time")
            chunk = os.read(self.from_r, 1 << 20)
            if not chunk:
                raise RuntimeError("chromium closed the pipe")
            self.buf += chunk
        raw, self.buf = self.buf.split(b"\0", 1)
        return dict(json.loads(raw))

    def close(self) -> None:
        with contextlib.suppress(RuntimeError, TimeoutError, OSError):
            self.send("Browser.close")
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self.to_w)
        os.close(self.from_r)
        shutil.rmtree(self.profile, ignore_errors=True)


def open_page(url: str, expression: str, width: int = 1280, timeout: float = 60.0) -> PageResult:
    """Load ``url`` headless, evaluate ``expression`` (by value), screenshot the whole page."""
    exe = chromium()
    if exe is None:
        raise FileNotFoundError("chromium not installed")
    pipe = _Pipe(exe, timeout)
    out = PageResult()
    try:
        target = pipe.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = pipe.send("Target.attachToTarget", {"targetId": target, "flatten": True})[
            "sessionId"
        ]
        pipe.send("Network.enable", {}, session)
        pipe.send("Page.enable", {}, session)
        pipe.send("Emulation.setDeviceMetricsOverride",
                  {"width": width, "height": 900, "deviceScaleFactor": 1, "mobile": False},
                  session)  # fmt: skip
        pipe.events.clear()
        pipe.send("Page.navigate", {"url": url}, session)
        out.loaded = pipe.wait_event("Page.loadEventFired")
        result = pipe.send("Runtime.evaluate", {"expression": expression,
                                                "returnByValue": True}, session)  # fmt: skip
        out.value = result.get("result", {}).get("value")
        shot = pipe.send("Page.captureScreenshot", {"format": "png",
                                                    "captureBeyondViewport": True}, session)  # fmt: skip
        out.screenshot = base64.b64decode(shot["data"])
        out.requests = [
            e["params"]["request"]["url"]
            for e in pipe.events
            if e.get("method") == "Network.requestWillBeSent"
        ]
    finally:
        pipe.close()
    return out
