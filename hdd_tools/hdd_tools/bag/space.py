"""Free space for a bag: how much a run records, whether its filesystem holds it, and the one-line messages.

No ROS: a bringup calls :func:`check_free_space` before it starts any node, and the writer names the free space
when a write fails for want of it.
"""
from __future__ import annotations

import errno
import os
import shutil
from pathlib import Path

NO_SPACE_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)
# Bytes recorded per loop sample (MCAP message records of /clock, measurement, command, plant and controller
# state, their message indexes), by controller_type: bag file size / samples of composed 20,000-sample runs
# (`run_scenario.py --composed`, step for pd and rise_nn, benchmark for benchmark_baseline). The controller state
# is the biggest part and depends on the controller; one not measured takes the largest.
BYTES_PER_SAMPLE = {"pd": 555, "rise_nn": 790, "benchmark_baseline": 590}
DEFAULT_BYTES_PER_SAMPLE = max(BYTES_PER_SAMPLE.values())
FIXED_BYTES = 1 << 20  # schemas, run information, parameters, summary, metadata.yaml, the run's logs
MARGIN = 1.2


def is_disk_full(exc: BaseException) -> bool:
    return isinstance(exc, OSError) and exc.errno in NO_SPACE_ERRNOS


def free_bytes(path: str | os.PathLike[str]) -> int | None:
    """Bytes free for an unprivileged writer on the filesystem of ``path`` (its nearest existing parent)."""
    probe = Path(path).absolute()
    while not probe.exists() and probe != probe.parent:
        probe = probe.parent
    try:
        return shutil.disk_usage(probe).free
    except OSError:
        return None


def human_bytes(n: int | None) -> str:
    if n is None:
        return "unknown"
    x = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if abs(x) < 1024 or unit == "GiB":
            return f"{x:.0f} {unit}" if unit == "B" else f"{x:.1f} {unit}"
        x /= 1024
    return f"{x:.1f} TiB"  # unreachable; keeps the type checker content


def disk_full_message(path: str | os.PathLike[str], what: str = "bag") -> str:
    """One line: which path could not be written and how much space its filesystem has left."""
    return f"no space left on the device of {path} ({human_bytes(free_bytes(path))} free): {what} not fully written"


def expected_bag_bytes(num_samples: int, controller_type: str = "") -> int:
    """A run's bag size, with a margin: what the filesystem should have free before the run starts."""
    per_sample = BYTES_PER_SAMPLE.get(controller_type, DEFAULT_BYTES_PER_SAMPLE)
    return int(max(num_samples, 0) * per_sample * MARGIN) + FIXED_BYTES


def check_free_space(out_dir: str | os.PathLike[str], num_samples: int, controller_type: str = "") -> str | None:
    """None when the filesystem of ``out_dir`` has room for the run's bag, else the one-line reason."""
    need = expected_bag_bytes(num_samples, controller_type)
    free = free_bytes(out_dir)
    if free is None or free >= need:
        return None
    return (f"not enough free space for the run's bag in {out_dir}: {human_bytes(free)} free, "
            f"{human_bytes(need)} expected for {num_samples} samples ({controller_type or 'any controller'})")
