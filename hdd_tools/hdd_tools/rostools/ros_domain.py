"""A ROS_DOMAIN_ID of our own, so that parallel runs and tests on this machine never hear each other.

A domain is taken by an exclusive fcntl lock on /tmp/hdd-ros-domain-<id>.lock, held as long as the returned
file descriptor is open (the lock dies with the process, so a crash frees it).
"""
from __future__ import annotations

import fcntl
import os
import random

DOMAIN_IDS = range(1, 102)  # 0-101 are safe with Fast-DDS's default ports; 0 is left to interactive users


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


def ensure_own_domain() -> int:
    """Keep ROS_DOMAIN_ID when the user set it; otherwise take a free one for this process and its children."""
    if os.environ.get("ROS_DOMAIN_ID"):
        return int(os.environ["ROS_DOMAIN_ID"])
    domain, _fd = take_free_domain()  # the fd stays open until the process exits
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    return domain
