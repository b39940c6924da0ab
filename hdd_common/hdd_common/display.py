"""Display mirrors of the loop topics: what a live view reads instead of the loop topics themselves (no rclpy).

A reader of a loop topic costs the loop at every sample: DDS delivers each message to every matched reader, and
the writer pays for each delivery whatever the reader keeps (benchmarks/bench_live_view.py: the loop topics read
by a live view cost the loop 14-31 % of its rate on 2 cores, docs/live-view.md). So the loop nodes decimate at the source: at most
``display_rate`` times a second of wall time, a node also publishes its sample's loop messages, the same bytes, on
``/hdd/_display/<name>`` (best effort, history of one), and only while a reader of that mirror is matched. A
display then costs the loop ``display_rate`` publishes a second per mirrored topic instead of one delivery per
sample per topic, and nothing while nobody watches.

Wall time, not sample count, decides which samples are mirrored, so that a display gets the same rate whether
the loop runs at 3k or 50k samples/s. The mirrors are for display only: which samples they carry depends on
timing, so they are never recorded and no result is computed from them. Their name is hidden (a token starting
with '_', rclpy's and rosbag2's rule), so `ros2 bag record -a` and `ros2 topic list` leave them out as rosbag2 and
ros2cli do (`--include-hidden-topics` shows them); the bringup's recorder, which takes hidden topics for the action
topics, excludes them by DISPLAY_TOPIC_REGEX.
"""
from __future__ import annotations

import time
from collections.abc import Callable

from hdd_common.param_spec import ParamSpec

DISPLAY_PREFIX = "/hdd/_display"
DISPLAY_TOPIC_REGEX = "^/hdd/_display/"  # for `ros2 bag record -a --exclude-regex`

DISPLAY_RATE = ParamSpec(
    "display_rate", 50.0, "how often a sample's loop messages are also published on the display mirrors "
    f"{DISPLAY_PREFIX}/<topic> (wall time, only while a reader such as the live view is matched; 0: never)",
    "Hz", min=0.0, max=1000.0)


def display_topic(topic: str) -> str:
    """The display mirror of a loop topic: /hdd/measurement -> /hdd/_display/measurement."""
    return f"{DISPLAY_PREFIX}/{topic.rsplit('/', 1)[-1]}"


class DisplayGate:
    """Decides once per sample, for all the loop topics of one node, whether that sample goes to the mirrors."""

    def __init__(self, rate: float, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self.due = False  # the current sample is mirrored (set by tick)
        self.set_rate(rate)

    def set_rate(self, rate: float) -> None:
        """Mirror at most ``rate`` samples per second of wall time (0: none); the next sample is mirrored."""
        reason = DISPLAY_RATE.check(rate)  # the parameter's own check, as the nodes apply it
        if reason is not None:
            raise ValueError(f"display_rate must be 0-{DISPLAY_RATE.max:g} Hz, got {rate!r} ({reason})")
        self._period = 1.0 / rate if rate > 0.0 else 0.0
        self._next = 0.0

    def tick(self) -> bool:
        """Call once per sample, before its messages are published: True when this sample is mirrored."""
        if self._period == 0.0:
            self.due = False
            return False
        now = self._clock()
        self.due = now >= self._next
        if self.due:
            # From now, not from the previous deadline: a stalled loop does not owe the display a burst.
            self._next = now + self._period
        return self.due
