"""Lanes (hdd_tools.rostools.managed_lanes.run_lanes): every job runs once, on one lane, each lane takes the next job
when it is done with one, and a failure stops every lane from taking more."""
from __future__ import annotations

import threading

import pytest

from hdd_tools.rostools.managed_lanes import run_lanes


def test_every_job_runs_once_and_each_lane_takes_them_in_queue_order():
    done: dict[str, list[int]] = {"a": [], "b": []}
    both_busy = threading.Barrier(2, timeout=30)

    def work(job: int, lane: str) -> None:
        if job < 2:
            both_busy.wait()  # the first two jobs run at the same time, one on each lane
        done[lane].append(job)

    run_lanes(list(range(10)), ["a", "b"], work)  # type: ignore[list-item]
    assert sorted(done["a"] + done["b"]) == list(range(10))
    assert done["a"] and done["b"]
    assert all(lane == sorted(lane) for lane in done.values())


def test_a_failure_stops_the_other_lanes_and_is_raised():
    started: list[int] = []
    failing = threading.Event()

    def work(job: int, lane: str) -> None:
        started.append(job)
        if job == 0:
            failing.set()
            raise RuntimeError("run 0 failed")
        failing.wait(30)

    with pytest.raises(RuntimeError, match="run 0 failed"):
        run_lanes(list(range(50)), ["a", "b"], work)  # type: ignore[list-item]
    assert len(started) < 50  # the other lane took at most the job it had, not the rest of the queue
