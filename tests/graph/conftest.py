"""Fixtures for tests that run real ROS 2 nodes: each test gets its own ROS_DOMAIN_ID.

A domain is taken by an exclusive fcntl lock on /tmp/hdd-ros-domain-<id>.lock, so parallel test runs on this
machine (two CI runs, xdist workers) never hear each other. Discovery stays on localhost (env.sh sets it).
"""
from __future__ import annotations

import fcntl
import os
import random
from collections.abc import Iterator

import pytest


def _take_domain() -> tuple[int, int]:
    ids = list(range(1, 102))
    random.shuffle(ids)
    for domain in ids:
        fd = os.open(f"/tmp/hdd-ros-domain-{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, fd
        except OSError:
            os.close(fd)
    raise RuntimeError("no free ROS_DOMAIN_ID in 1..101")


@pytest.fixture
def ros_domain() -> Iterator[int]:
    """A free ROS_DOMAIN_ID, exported for the test and the processes it starts."""
    domain, fd = _take_domain()
    old = os.environ.get("ROS_DOMAIN_ID")
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    try:
        yield domain
    finally:
        if old is None:
            os.environ.pop("ROS_DOMAIN_ID", None)
        else:
            os.environ["ROS_DOMAIN_ID"] = old
        os.close(fd)
