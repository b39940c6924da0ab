"""The live view's plot page in headless Chromium (Debian's `chromium`), driven through the DevTools protocol.

A PD run (separate processes, not recorded) streams into `ros2 run hdd_tools live_view`; Chromium opens the page
the same process serves, which connects to the Foxglove WebSocket and plots r, y, e and u with uPlot. The test
waits until the page has plotted points (window.liveView.points, set by the page), takes a screenshot and checks
that each curve's colour is drawn in it, and that the page's console and the browser's log report no error.
Needs chromium (apt-get install chromium; .ci/run installs it) and the page's npm packages (env.sh runs `npm ci`).
"""
from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("foxglove")
from hdd_tools.rostools.processes import terminate
from hdd_tools.rostools.live_view.launch import start_live_view
from hdd_tools.rostools.live_view.web import WEB_ROOT, WebAssetsMissing, check_assets
from websockets.sync.client import connect

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--remote-debugging-port=0", "--window-size=1200,800", "about:blank"]
# the page's stroke colours (hdd_tools/web/live.js): r, y, e, u
CURVES = {"r": (0x1F, 0x77, 0xB4), "y": (0xD6, 0x27, 0x28), "e": (0x2C, 0xA0, 0x2C), "u": (0x94, 0x67, 0xBD)}


def _page_assets_problem() -> str | None:
    try:
        check_assets(WEB_ROOT)
    except WebAssetsMissing as exc:
        return str(exc)
    return None


pytestmark = [
    pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install chromium)"),
    pytest.mark.skipif(_page_assets_problem() is not None, reason=str(_page_assets_problem())),
]


class DevTools:
    """One page target of a Chromium started with --remote-debugging-port=0 (Chrome DevTools Protocol)."""

    def __init__(self, browser_log: Path, timeout: float = 60.0) -> None:
        deadline = time.monotonic() + timeout
        while "DevTools listening on ws://" not in browser_log.read_text(errors="replace"):
            if time.monotonic() > deadline:
                raise TimeoutError(f"chromium did not start: {browser_log.read_text(errors='replace')[-2000:]}")
            time.sleep(0.1)
        line = next(ln for ln in browser_log.read_text().splitlines() if "DevTools listening on ws://" in ln)
        port = int(line.split("ws://")[1].split("/")[0].rsplit(":", 1)[1])
        targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=30))
        page = next(t for t in targets if t["type"] == "page")
        self._cm = connect(page["webSocketDebuggerUrl"], max_size=None, open_timeout=timeout)
        self.ws = self._cm.__enter__()
        self.next_id = 0
        self.events: list[dict] = []

    def close(self) -> None:
        self._cm.__exit__(None, None, None)

    def call(self, method: str, timeout: float = 60.0, **params: object) -> dict:
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        deadline = time.monotonic() + timeout
        while True:
            msg = json.loads(self.ws.recv(timeout=max(deadline - time.monotonic(), 0.01)))
            if msg.get("id") == self.next_id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg["result"]
            self.events.append(msg)

    def evaluate(self, expression: str) -> object:
        return self.call("Runtime.evaluate", expression=expression, returnByValue=True)["result"].get("value")

    def errors(self) -> list[str]:
        out = []
        for ev in self.events:
            method, params = ev.get("method"), ev.get("params", {})
            if method == "Runtime.exceptionThrown":
                out.append(f"exception: {params['exceptionDetails']}")
            elif method == "Runtime.consoleAPICalled" and params.get("type") in ("error", "assert"):
                out.append(f"console.{params['type']}: {params.get('args')}")
            elif method == "Log.entryAdded" and params["entry"]["level"] == "error":
                out.append(f"log: {params['entry'].get('text')} {params['entry'].get('url', '')}")
        return out


def _stop_group(proc: subprocess.Popen) -> None:
    terminate(proc, 20, group=True)


def test_page_plots_r_y_e_u_of_a_running_loop_without_errors(ros_domain, tmp_path):
    live = start_live_view(tmp_path / "live_view.log", ["--port", "0", "--http-port", "0"])
    run_log = open(tmp_path / "run.log", "wb")
    run = subprocess.Popen([sys.executable, str(REPO / "bringup_scripts" / "run_scenario.py"), "--scenario", "step",
                            "--controller", "pd", "--no-record", "-p", "num_samples:=2000000",
                            "--out", str(tmp_path / "run")], stdout=run_log, stderr=subprocess.STDOUT,
                           start_new_session=True)
    browser_log = tmp_path / "chromium.log"
    with open(browser_log, "wb") as blog:
        browser = subprocess.Popen([CHROMIUM, f"--user-data-dir={tmp_path / 'chromium-profile'}", *CHROMIUM_FLAGS],
                                   stdout=blog, stderr=subprocess.STDOUT, start_new_session=True)
    devtools = None
    try:
        devtools = DevTools(browser_log)
        for domain in ("Runtime", "Log", "Page"):
            devtools.call(f"{domain}.enable")
        devtools.call("Page.navigate", url=live.page_url)
        deadline = time.monotonic() + 240
        while (devtools.evaluate("window.liveView ? window.liveView.points : -1") or 0) < 400:
            assert run.poll() is None, (tmp_path / "run.log").read_text()
            assert time.monotonic() < deadline, f"page plotted {devtools.evaluate('JSON.stringify(window.liveView)')}"
            time.sleep(0.3)
        time.sleep(0.5)  # one more redraw with what has arrived
        status = devtools.evaluate("document.getElementById('status').textContent")
        png = base64.b64decode(devtools.call("Page.captureScreenshot", format="png")["data"])
        shot = tmp_path / "live_view_page.png"
        shot.write_bytes(png)
        errors = devtools.errors()
    finally:
        if devtools is not None:
            devtools.close()
        _stop_group(browser)
        _stop_group(run)
        run_log.close()
        live.stop()
    assert status.startswith("receiving: "), status
    assert not errors, errors
    import matplotlib.image

    pixels = (matplotlib.image.imread(shot)[:, :, :3] * 255).round().astype(int)
    for name, rgb in CURVES.items():
        drawn = int(np.all(np.abs(pixels - np.array(rgb)) <= 12, axis=-1).sum())
        assert drawn > 150, f"curve {name}: {drawn} pixels of its colour in {shot}"
    if os.environ.get("HDD_LIVE_VIEW_SCREENSHOT"):  # keep a copy (docs/figures/live-view-page.png is one)
        shutil.copy(shot, os.environ["HDD_LIVE_VIEW_SCREENSHOT"])
