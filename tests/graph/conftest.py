"""Fixtures for tests that run real ROS 2 nodes: each test gets its own ROS_DOMAIN_ID.

A domain is taken by an exclusive fcntl lock on /tmp/hdd-ros-domain-<id>.lock, so parallel test runs on this
machine (two CI runs, xdist workers) never hear each other. Discovery stays on localhost (env.sh sets it).
"""
from __future__ import annotations

import os
from collections.abc import Iterator

import pytest
from hdd_tools.rostools.ros_domain import take_free_domain


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Every test under tests/graph starts ROS 2 nodes: mark it `graph` (`-m "not graph"` leaves them out)."""
    here = os.path.dirname(__file__)
    for item in items:
        if str(item.path).startswith(here + os.sep):
            item.add_marker(pytest.mark.graph)


@pytest.fixture
def ros_domain() -> Iterator[int]:
    """A free ROS_DOMAIN_ID, exported for the test and the processes it starts."""
    domain, fd = take_free_domain()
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
