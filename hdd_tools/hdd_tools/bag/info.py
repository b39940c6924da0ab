"""``ros2 bag info`` for our MCAP bags, in the layout of rosbag2 Jazzy's ``format_bag_meta_data``.

Times use rosbag2's nanosecond formatting (``<sec>.<9 digits>``, local time for Start/End),
sizes its binary units with one decimal, topics are listed by name. A bag whose log times are simulated time
(recorded with ``--use-sim-time``: custom_data ``log_time: simulated``, or stamps within the first year of the epoch
for bags without it) shows Start/End as seconds of simulated time instead of a 1970 date.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Sequence

from .errors import BagError, read_error_line
from .reader import Bag, open_bag

_INDENT = " " * 19  # "Topic information: " is the longest label


def format_file_size(size: int) -> str:
    """rosbag2's size: B without decimals, then KiB/MiB/GiB/TiB with one decimal."""
    value, index = float(size), 0
    units = ("B", "KiB", "MiB", "GiB", "TiB")
    while value >= 1024 and index < 4:
        value /= 1024
        index += 1
    return f"{value:.0f} {units[index]}" if index == 0 else f"{value:.1f} {units[index]}"


def _seconds(ns: int) -> str:
    sec, frac = divmod(ns, 1_000_000_000)
    return f"{sec}.{frac:09d}"


def format_time_point(ns: int) -> str:
    """``Mon dd yyyy HH:MM:SS.nnnnnnnnn (sec.nnnnnnnnn)`` in local time, like rosbag2."""
    sec, frac = divmod(ns, 1_000_000_000)
    local = time.localtime(sec)
    date = f"{time.strftime('%b', local)} {local.tm_mday:2d} {local.tm_year}"
    return f"{date} {time.strftime('%H:%M:%S', local)}.{frac:09d} ({_seconds(ns)})"


SIMULATED_LOG_TIME = "simulated"  # custom_data["log_time"] written by the recorder with --use-sim-time
_ONE_YEAR_NS = 365 * 86400 * 1_000_000_000


def is_simulated_time(bag: Bag) -> bool:
    """Are the bag's log times simulated time (/clock) rather than wall-clock time?"""
    if "log_time" in bag.custom_data:
        return bag.custom_data["log_time"] == SIMULATED_LOG_TIME
    return bag.message_count > 0 and bag.end_ns < _ONE_YEAR_NS


def format_simulated_time_point(ns: int) -> str:
    """``<sec.nnnnnnnnn> s simulated time (sec.nnnnnnnnn)``: rosbag2's layout, no calendar date."""
    return f"{_seconds(ns)} s simulated time ({_seconds(ns)})"


def format_info(bag: Bag) -> str:
    """The text ``ros2 bag info`` prints for ``bag`` (starts with an empty line, as rosbag2)."""
    lines = [""]
    names = [f.name for f in bag.files]
    lines.append("Files:             " + (names[0] if names else ""))
    lines += [_INDENT + n for n in names[1:]]
    lines.append("Bag size:          " + format_file_size(bag.size_bytes))
    lines.append("Storage id:        " + bag.storage_id)
    lines.append("ROS Distro:        " + bag.ros_distro)
    lines.append("Duration:          " + _seconds(bag.duration_ns) + "s")
    point = format_simulated_time_point if is_simulated_time(bag) else format_time_point
    lines.append("Start:             " + point(bag.start_ns))
    lines.append("End:               " + point(bag.end_ns))
    lines.append(f"Messages:          {bag.message_count}")
    topics = [
        f"Topic: {t.name} | Type: {t.type} | Count: {t.count} | "
        f"Serialization Format: {t.serialization_format}"
        for t in bag.topics.values()
    ]
    lines.append("Topic information: " + (topics[0] if topics else ""))
    lines += [_INDENT + t for t in topics[1:]]
    lines.append("Service:           0")
    lines.append("Service information: ")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """``ros2 bag info BAG``: print the bag summary. Exit 1 with one line on bad input, 2 when
    the bag is truncated (the summary of what was read is still printed)."""
    parser = argparse.ArgumentParser(
        prog="ros2 bag info", description="Print information about a bag to the screen."
    )
    parser.add_argument("bag_path", help="bag directory or .mcap file")
    args = parser.parse_args(argv)
    try:
        bag = open_bag(args.bag_path)
    except (BagError, OSError) as exc:
        print(read_error_line("ros2 bag info", args.bag_path, exc), file=sys.stderr)
        return 1
    print(format_info(bag))
    if bag.truncated:
        print(f"ros2 bag info: warning: {bag.truncation_message}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
