"""The plot page's HTTP server (standard library, a daemon thread): hdd_tools/web/ and uPlot from its npm install.

    GET /               index.html (the page: plots r, y, e and u live from the Foxglove WebSocket)
    GET /live.js        the page's script
    GET /config.json    where the page finds the WebSocket server {"ws_port": N}
    GET /vendor/uPlot.* uPlot's dist files from hdd_tools/web/node_modules (`npm ci --prefix hdd_tools/web`)
"""
from __future__ import annotations

import json
import threading
from functools import partial
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

# hdd_tools/hdd_tools/rostools/live_view/web.py -> hdd_tools/web (colcon's --symlink-install keeps the source path)
WEB_ROOT = Path(__file__).resolve().parents[3] / "web"
UPLOT_DIST = Path("node_modules") / "uplot" / "dist"
VENDOR_FILES = ("uPlot.iife.min.js", "uPlot.min.css")


class WebAssetsMissing(RuntimeError):
    """The page's npm packages are not installed: the message says which command installs them."""


def check_assets(root: Path = WEB_ROOT) -> None:
    missing = [name for name in VENDOR_FILES if not (root / UPLOT_DIST / name).is_file()]
    if not (root / "index.html").is_file():
        raise WebAssetsMissing(f"{root / 'index.html'} not found (is --web-root the hdd_tools/web folder?)")
    if missing:
        raise WebAssetsMissing(f"uPlot is not installed under {root / 'node_modules'}: run "
                               f"`npm ci --prefix {root}` (`source bringup_scripts/env.sh` does it when npm is installed)")


class _Handler(SimpleHTTPRequestHandler):
    def __init__(self, *args, root: Path, ws_port: int, **kwargs) -> None:
        self.ws_port = ws_port
        self.root = root
        super().__init__(*args, directory=str(root), **kwargs)

    def log_message(self, format: str, *args: object) -> None:  # the base class's name
        pass  # the page polls nothing; one line per asset would only be noise

    def do_GET(self) -> None:  # http.server's name
        path = self.path.split("?", 1)[0]
        if path == "/config.json":
            body = json.dumps({"ws_port": self.ws_port}).encode()
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)
            return
        if path.startswith("/vendor/") and path[len("/vendor/"):] in VENDOR_FILES:
            self.path = "/" + str(UPLOT_DIST / path[len("/vendor/"):])
        elif path not in ("/", "/index.html", "/live.js"):
            self.send_error(404, "not part of the live view page")
            return
        super().do_GET()


def start_web_server(host: str, port: int, ws_port: int, root: Path = WEB_ROOT) -> ThreadingHTTPServer:
    """Serve the page on host:port (0: any free port; the bound one is ``server.server_address[1]``)."""
    check_assets(root)
    server = ThreadingHTTPServer((host, port), partial(_Handler, root=root, ws_port=ws_port))
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, name="live-view-http", daemon=True).start()
    return server
