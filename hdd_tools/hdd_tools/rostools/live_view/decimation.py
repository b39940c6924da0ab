"""Reading the messages the live view shows (stamps, sample indices) and the plot page's batches (no rclpy).

A display needs a few hundred points per second, the loop makes thousands of samples per second: the loop nodes
mirror at most display_rate samples a second (hdd_common.display), and the live view forwards those.
"""
from __future__ import annotations

import math
import struct

from hdd_common.ros import wire

# Every loop message starts with the CDR header, stamp.sec, stamp.nanosec and the sample index (hdd_common.ros.wire).
_STAMP_AND_SAMPLE = struct.Struct("<iIQ")


def stamp_and_sample(data: bytes) -> tuple[int, int]:
    """(stamp in ns, sample index) of a loop message's CDR bytes; ValueError when too short."""
    try:
        sec, nanosec, sample = _STAMP_AND_SAMPLE.unpack_from(data, 4)
    except struct.error:
        raise ValueError(f"loop message of {len(data)} bytes has no stamp and sample index") from None
    return sec * 1_000_000_000 + nanosec, sample


class PlotBatch:
    """Decimated (sample, t, r, y, e, u) points gathered between two sends to the plot page."""

    FIELDS = ("sample", "t", "r", "y", "e", "u")

    def __init__(self) -> None:
        self.columns: dict[str, list] = {name: [] for name in self.FIELDS}

    def add_controller_state(self, data: bytes) -> None:
        """Add one /hdd/controller_state message: r = qd, y, e = e1 (= qd - y, the controller's own), u."""
        state = wire.decode_controller_state(data)
        sec, nanosec, sample, qd, y, e1, u = state[0], state[1], state[2], state[4], state[7], state[8], state[-1]
        for name, value in zip(self.FIELDS, (sample, sec + nanosec * 1e-9, qd, y, e1, u)):
            # JSON has no NaN or infinity: a non-finite value (a diverging loop) is sent as null, a gap in the plot
            self.columns[name].append(value if math.isfinite(value) else None)

    def take(self) -> dict | None:
        """The gathered points as a JSON-ready dict (None when empty); starts a new batch."""
        if not self.columns["sample"]:
            return None
        batch, self.columns = self.columns, {name: [] for name in self.FIELDS}
        return batch
