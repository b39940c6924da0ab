"""Start `ros2 run hdd_tools live_view` as a child process and wait until it serves (for bringups and tests)."""
from __future__ import annotations

import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from hdd_tools.rostools.graph_runner import stop_process

READY = "live view ready: "


@dataclass
class LiveViewProcess:
    popen: subprocess.Popen
    log: Path
    ws_url: str
    page_url: str | None

    def stop(self, grace: float = 10.0) -> int:
        """SIGTERM (a clean rclpy shutdown), SIGKILL to its group after ``grace`` s; the exit code."""
        return stop_process(self.popen, grace)


def start_live_view(log: Path, args: list[str] = (), env: dict[str, str] | None = None,
                    timeout: float = 60.0) -> LiveViewProcess:
    """Start the live view (its own session, output to ``log``); RuntimeError with its last lines if it does not
    get ready within ``timeout`` s."""
    log = Path(log)
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "wb") as out:
        popen = subprocess.Popen([sys.executable, "-m", "hdd_tools.rostools.live_view.main", *args], stdout=out,
                                 stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True,
                                 env=dict(os.environ if env is None else env, PYTHONUNBUFFERED="1"))
    deadline = time.monotonic() + timeout
    while True:
        text = log.read_text(errors="replace")
        ready = [line for line in text.splitlines() if line.startswith(READY)]
        if ready:
            break
        if popen.poll() is not None or time.monotonic() > deadline:
            proc = LiveViewProcess(popen, log, "", None)
            proc.stop()
            last = " | ".join(text.strip().splitlines()[-3:])
            raise RuntimeError(f"live view did not start (exit code {popen.returncode}): {last}")
        time.sleep(0.05)
    line = ready[0][len(READY):]
    ws_url = line.split("Foxglove WebSocket ")[1].split(",")[0].strip()
    page_url = line.split("plot page ")[1].strip() if "plot page " in line else None
    return LiveViewProcess(popen, log, ws_url, page_url)
