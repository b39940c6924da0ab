"""The recorder's `--serve` protocol: one bag after another in one recorder process, switched over stdin/stdout.

A manager (hdd_tools.rostools.managed_graph) writes one JSON object per line on the recorder's stdin::

    {"output": "runs/step_pd/bag", "run_info": "runs/step_pd/run_info.json", "expect_samples": 600}

or ``{"close": true}`` once a run ended without every sample (a fault, a failure): the bag open then is
finalised with what it holds. The recorder answers one line per event on its stdout (its log goes to stderr):

- ``recording <output>``: the bag is open, every message from now on is recorded (the manager starts the run);
- ``closed <output> <code>``: the bag is finalised (summary, metadata.yaml), because it holds every sample (or
  all of a run the plant stopped on a fault); code 0, or 3 when the filesystem was full (recorder_node);
- ``idle``: a close request was done (after the ``closed`` line of the bag it closed, if one was open);
- ``error <reason>``: the request was refused (a bag is still open, bad output or run information).

End of stdin ends the recorder (the bag open then is finalised), as SIGINT/SIGTERM do. No rclpy import here.
"""
from __future__ import annotations

import json
import sys
import threading
from pathlib import Path
from typing import IO, Any

from hdd_tools.bag import BagError

RECORDING, CLOSED, IDLE, ERROR = "recording", "closed", "idle", "error"
CLOSE_REQUEST = json.dumps({"close": True}) + "\n"


def request_line(output: Path, run_info: Path | None, expect_samples: int) -> str:
    """The stdin line that opens bag ``output``."""
    return json.dumps({"output": str(output), "run_info": None if run_info is None else str(run_info),
                       "expect_samples": int(expect_samples)}) + "\n"


def parse_reply(line: str) -> tuple[str, str, int]:
    """(event, output or reason, code) of a reply line; ("", line, 0) for anything else."""
    event, _, rest = line.rstrip("\n").partition(" ")
    if event == CLOSED:
        output, _, code = rest.rpartition(" ")
        return event, output, int(code)
    if event in (RECORDING, IDLE, ERROR):
        return event, rest, 0
    return "", line, 0


class BagSwitch:
    """Reads the requests in a thread and opens each bag on ``node`` (a RecorderNode: ``open_bag``, ``writer``,
    ``done``, ``close_requested``, which its executor's thread answers with ``closed`` and ``idle``); the node calls
    ``closed`` when a bag is finalised."""

    def __init__(self, node: Any, requests: IO[str] | None = None, replies: IO[str] | None = None) -> None:
        self.node = node
        self.requests = sys.stdin if requests is None else requests
        self.replies = sys.stdout if replies is None else replies
        self.lock = threading.Lock()
        self.thread = threading.Thread(target=self._serve, name="bag-switch", daemon=True)
        self.thread.start()

    def _reply(self, *words: object) -> None:
        with self.lock:
            self.replies.write(" ".join(str(w) for w in words) + "\n")
            self.replies.flush()

    def _serve(self) -> None:
        for line in self.requests:
            if not line.strip():
                continue
            try:
                request = json.loads(line)
                if request.get("close") is True:
                    self.node.close_requested = True  # the executor's thread closes it: it writes the messages
                    continue
                output = str(request["output"])
                run_info = request.get("run_info")
                expect = int(request.get("expect_samples", 0))
            except (ValueError, KeyError, TypeError) as exc:
                self._reply(ERROR, f"unreadable request {line.strip()!r}: {exc}")
                continue
            if self.node.writer is not None:
                self._reply(ERROR, f"a bag is still open; not opening {output}")
                continue
            try:
                self.node.open_bag(output, None if run_info is None else str(run_info), expect, [])
            except (BagError, OSError, ValueError) as exc:
                self._reply(ERROR, str(exc).replace("\n", " "))
                continue
            self._reply(RECORDING, output)
        done = self.node.done
        if not done.done():
            done.set_result(0)  # stdin closed: the manager is gone

    def closed(self, bag: Path, code: int) -> None:
        self._reply(CLOSED, bag, code)

    def idle(self) -> None:
        self._reply(IDLE)

    def stop(self) -> None:
        """Nothing to join: the reading thread is a daemon, blocked on stdin until the process ends."""
