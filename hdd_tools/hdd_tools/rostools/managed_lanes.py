"""Lanes: several managed graphs (hdd_tools.rostools.managed_graph) side by side, each a plant, a controller and a
recorder process of its own on a ROS domain of its own, taking the next run from one queue as each finishes one.

A lock-step run is one round trip after another, and each round trip waits for several thread wake-ups in three
processes: one lane leaves much of a second core idle. A run's bag depends on its parameters only (lock-step,
deterministic per seed), not on the lane or on what runs beside it. The first lane runs on this process's
ROS_DOMAIN_ID, as one managed graph does; each other lane on a private domain (ros_domain.take_free_domain), so
that no lane's plant ever sees another lane's controller: each trust check (fault.discovery_wait, the commander
guard) is that of one graph on its domain.
"""
from __future__ import annotations

import contextlib
import os
import threading
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import TypeVar

from hdd_tools.rostools.managed_graph import ManagedGraph
from hdd_tools.rostools.ros_domain import take_free_domain

Job = TypeVar("Job")


@contextlib.contextmanager
def managed_lanes(work_dir: Path, lanes: int, timeout: float = 600.0) -> Iterator[list[ManagedGraph]]:
    """``lanes`` managed graphs (the first in ``work_dir``, lane i in ``work_dir/lane<i>``), closed at the end."""
    with contextlib.ExitStack() as stack:
        graphs = []
        for lane in range(max(lanes, 1)):
            env = dict(os.environ)
            if lane:
                domain, fd = take_free_domain()
                stack.callback(os.close, fd)  # the domain is ours until the lane's processes are gone
                env["ROS_DOMAIN_ID"] = str(domain)
            graphs.append(stack.enter_context(ManagedGraph(Path(work_dir) / (f"lane{lane}" if lane else ""),
                                                           env=env, timeout=timeout)))
        yield graphs


def run_lanes(jobs: Sequence[Job], graphs: Sequence[ManagedGraph], work: Callable[[Job, ManagedGraph], None]) -> None:
    """``work(job, graph)`` for every job, in order, each lane taking the next job once it is done with one; the
    first failure stops every lane from taking more and is raised."""
    queue = deque(jobs)
    lock = threading.Lock()
    failed = threading.Event()

    def lane(graph: ManagedGraph) -> None:
        while not failed.is_set():
            with lock:
                if not queue:
                    return
                job = queue.popleft()
            try:
                work(job, graph)
            except BaseException:
                failed.set()
                raise

    with ThreadPoolExecutor(max_workers=len(graphs), thread_name_prefix="study-lane") as pool:
        for future in [pool.submit(lane, graph) for graph in graphs]:
            future.result()
