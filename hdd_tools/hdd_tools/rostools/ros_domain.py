"""Which ROS_DOMAIN_ID a bringup runs on.

A bringup a user starts by hand (run_scenario.py) runs on the user's ROS_DOMAIN_ID, or on the default domain 0 when
none is set, as `ros2 launch` does: `ros2 param get /hdd_controller ...` from a second shell then reaches its nodes.
Tests and parallel batch runs (the study, the tuner, the rogue experiment, run_scenario.py --private-domain) take a
private domain, so that they never hear each other, and say so on stderr.

A private domain is taken by an exclusive fcntl lock on /tmp/hdd-ros-domain-<id>.lock, held as long as the returned
file descriptor is open (the lock dies with the process, so a crash frees it).
"""
from __future__ import annotations

import fcntl
import os
import random
import sys

DOMAIN_IDS = range(1, 102)  # 0-101 are safe with Fast-DDS's default ports; 0 is left to interactive users
DEFAULT_DOMAIN = 0  # what rmw uses when ROS_DOMAIN_ID is unset or empty


def take_free_domain() -> tuple[int, int]:
    """(domain id, lock fd); close the fd to release the domain."""
    ids = list(DOMAIN_IDS)
    random.shuffle(ids)
    for domain in ids:
        fd = os.open(f"/tmp/hdd-ros-domain-{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, fd
        except OSError:
            os.close(fd)
    raise RuntimeError("no free ROS_DOMAIN_ID in 1..101")


def user_domain() -> int:
    """The domain a hand-started bringup runs on: ROS_DOMAIN_ID if set, else the default domain 0 (exported, so that
    every child and the line the bringup prints agree)."""
    text = os.environ.get("ROS_DOMAIN_ID", "").strip()
    domain = int(text) if text else DEFAULT_DOMAIN
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    return domain


def ensure_own_domain(program: str = "hdd") -> int:
    """Keep ROS_DOMAIN_ID when the user set it; otherwise take a free private one for this process and its children
    and print it on stderr (a batch run's nodes are then reached with `ROS_DOMAIN_ID=<n> ros2 ...`)."""
    if os.environ.get("ROS_DOMAIN_ID", "").strip():
        return int(os.environ["ROS_DOMAIN_ID"])
    domain, _fd = take_free_domain()  # the fd stays open until the process exits
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    print(f"{program}: private ROS_DOMAIN_ID={domain} (set ROS_DOMAIN_ID to choose one)", file=sys.stderr)
    return domain
