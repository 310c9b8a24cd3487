"""Open a page in headless Chromium through the DevTools protocol and report what a reader would
meet: JavaScript errors, console errors, every request the page made, its text, a screenshot.

`chromium_path()` is Debian's `chromium` (or Chrome) where installed, None elsewhere; `open_page`
starts its own browser with a fresh profile, no network services (background networking,
component updates and sync off), and ends it. Used by the report tests and to take the README's
screenshot (`python tests/browser.py PAGE.html OUT.png`).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
#: Resolves once the page has painted two more frames: what was drawn or scrolled is on screen
#: (instead of waiting a fixed time).
FRAMES_PAINTED = {
    "expression": "new Promise(done => requestAnimationFrame(() => requestAnimationFrame(() => done(1))))",
    "awaitPromise": True,
    "returnByValue": True,
}


def chromium_path() -> str | None:
    for name in CANDIDATES:
        found = shutil.which(name)
        if found:
            return found
    return None


@dataclass
class PageCheck:
    url: str
    requests: list[str] = field(default_factory=list)
    failed_requests: list[str] = field(default_factory=list)
    exceptions: list[str] = field(default_factory=list)
    console_errors: list[str] = field(default_factory=list)
    text: str = ""
    ready: bool = False
    plots: int = 0
    figures: int = 0
    screenshot: Path | None = None


class _Session:
    def __init__(self, ws) -> None:
        self.ws = ws
        self.next_id = 0
        self.events: list[dict] = []

    def send(self, method: str, params: dict | None = None, session: str | None = None, timeout: float = 60.0) -> dict:
        self.next_id += 1
        message = {"id": self.next_id, "method": method, "params": params or {}}
        if session:
            message["sessionId"] = session
        self.ws.send(json.dumps(message))
        deadline = time.monotonic() + timeout
        while True:
            reply = json.loads(self.ws.recv(timeout=max(0.1, deadline - time.monotonic())))
            if reply.get("id") == self.next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply.get("result", {})
            self.events.append(reply)

    def pump(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                self.events.append(json.loads(self.ws.recv(timeout=max(0.05, end - time.monotonic()))))
            except TimeoutError:
                return


def open_page(
    url: str, screenshot: str | Path | None = None, width: int = 1280, height: int = 2000, timeout: float = 60.0
) -> PageCheck:
    """Load `url` in a fresh headless Chromium, draw every figure, and return what happened."""
    from websockets.sync.client import connect  # the DevTools protocol speaks over a websocket

    browser = chromium_path()
    if browser is None:
        raise RuntimeError("no Chromium installed")
    check = PageCheck(url)
    # Chromium's helpers (crashpad, the zygote) may still write the profile as the browser ends:
    # its group is ended whole, and what they leave does not fail the test.
    with tempfile.TemporaryDirectory(ignore_cleanup_errors=True) as profile:
        proc = subprocess.Popen(
            [
                browser,
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--disable-background-networking",
                "--no-first-run",
                "--disable-component-update",
                "--disable-sync",
                "--disable-extensions",
                "--remote-debugging-port=0",
                f"--user-data-dir={profile}",
                "about:blank",
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            port_file = Path(profile) / "DevToolsActivePort"
            deadline = time.monotonic() + timeout
            while not (port_file.is_file() and len(port_file.read_text().splitlines()) >= 2):
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise RuntimeError("Chromium did not start its DevTools endpoint")
                time.sleep(0.1)
            port, path = port_file.read_text().splitlines()[:2]
            with connect(f"ws://127.0.0.1:{port}{path}", max_size=2**28, open_timeout=timeout) as ws:
                s = _Session(ws)
                target = s.send("Target.createTarget", {"url": "about:blank"})["targetId"]
                sid = s.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
                for domain in ("Page", "Runtime", "Network", "Log"):
                    s.send(f"{domain}.enable", session=sid)
                s.send(
                    "Emulation.setDeviceMetricsOverride",
                    {"width": width, "height": height, "deviceScaleFactor": 1, "mobile": False},
                    session=sid,
                )
                s.send("Page.navigate", {"url": url}, session=sid)
                deadline = time.monotonic() + timeout
                while time.monotonic() < deadline:
                    got = s.send(
                        "Runtime.evaluate",
                        {"expression": "document.body && document.body.dataset.ready", "returnByValue": True},
                        session=sid,
                    )
                    if got.get("result", {}).get("value") == "1":
                        check.ready = True
                        break
                    s.pump(0.2)
                draw = "window.tflReport ? window.tflReport.drawAll() : 0"
                s.send("Runtime.evaluate", {"expression": draw, "returnByValue": True}, session=sid)
                count = (
                    "JSON.stringify([document.querySelectorAll('.js-plotly-plot .main-svg').length ? "
                    "document.querySelectorAll('.js-plotly-plot').length : 0,"
                    " document.querySelectorAll('div.fig').length, document.body ? document.body.innerText : ''])"
                )
                deadline = time.monotonic() + timeout
                while True:  # until every figure is drawn (plotly draws asynchronously), or the time is up
                    s.send("Runtime.evaluate", FRAMES_PAINTED, session=sid)
                    got = s.send("Runtime.evaluate", {"expression": count, "returnByValue": True}, session=sid)
                    check.plots, check.figures, check.text = json.loads(got["result"]["value"])
                    if check.plots == check.figures or time.monotonic() > deadline:
                        break
                    s.pump(0.1)
                if screenshot is not None:
                    s.send("Runtime.evaluate", {"expression": "window.scrollTo(0, 0)"}, session=sid)
                    s.send("Runtime.evaluate", FRAMES_PAINTED, session=sid)
                    shot = s.send("Page.captureScreenshot", {"format": "png"}, session=sid)
                    import base64

                    Path(screenshot).write_bytes(base64.b64decode(shot["data"]))
                    check.screenshot = Path(screenshot)
                for e in s.events:
                    method, params = e.get("method"), e.get("params", {})
                    if method == "Network.requestWillBeSent":
                        check.requests.append(params["request"]["url"])
                    elif method == "Network.loadingFailed":
                        check.failed_requests.append(f"{params.get('errorText')}: request {params.get('requestId')}")
                    elif method == "Runtime.exceptionThrown":
                        d = params.get("exceptionDetails", {})
                        check.exceptions.append(d.get("exception", {}).get("description") or d.get("text", "?"))
                    elif method == "Runtime.consoleAPICalled" and params.get("type") == "error":
                        check.console_errors.append(
                            " ".join(str(a.get("value", a.get("description", ""))) for a in params.get("args", []))
                        )
                    elif method == "Log.entryAdded" and params.get("entry", {}).get("level") == "error":
                        check.console_errors.append(params["entry"].get("text", "?"))
        finally:
            _end_group(proc)
    return check


def _end_group(proc: subprocess.Popen) -> None:
    """End Chromium and every process it started (SIGTERM, then SIGKILL after 10 s)."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=10)
            return
        except subprocess.TimeoutExpired:
            continue


if __name__ == "__main__":
    page, out = Path(sys.argv[1]).resolve(), sys.argv[2]
    width = int(sys.argv[3]) if len(sys.argv) > 3 else 1280
    height = int(sys.argv[4]) if len(sys.argv) > 4 else 2000
    result = open_page(page.as_uri(), out, width, height)
    print(
        json.dumps(
            {k: v for k, v in result.__dict__.items() if k != "text"} | {"text_chars": len(result.text)}, default=str, indent=1
        )
    )
