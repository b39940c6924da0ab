"""`ros2 bag record -a` onto a small filesystem while a loop runs: it stops recording safely when the disk is full.

A 6 MiB tmpfs (`mount -t tmpfs -o size=6m`; CI runs as root, skipped with the reason where mounting is not
permitted); recorder, controller and plant are real subprocesses of our ros2cli_lite on the test's domain, the plant
asked for far more samples than fit. Expected: exit code 3 (recorder_node.EXIT_DISK_FULL), one error line naming
the bag file and the space left, no traceback; a disk_full fault event of rosbag2_recorder in the bag; the bag
closed (metadata.yaml, summary) with its complete chunks, the measurements one run's consecutive samples.
"""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytest.importorskip("rclpy")
from graph_helpers import fault_events, ros2cli_lite, start_logged, stop_groups
from hdd_tools.bag import open_bag, read_series
from hdd_tools.standins.recorder_node import DISK_FULL_KIND, EXIT_DISK_FULL

from hdd_common import topics


def test_recorder_stops_safely_on_a_full_disk(ros_domain, mount_tmpfs, tmp_path):
    small_disk = mount_tmpfs(6)
    env = dict(os.environ, HDD_FORCE_ROS2CLI_LITE="1", PYTHONUNBUFFERED="1")
    bag = small_disk / "bag"
    procs = []
    try:
        recorder = subprocess.Popen(ros2cli_lite("bag", "record", "-a", "-o", str(bag)), env=env, stdout=subprocess.PIPE,
                                    stderr=subprocess.STDOUT, text=True, stdin=subprocess.DEVNULL,
                                    start_new_session=True)
        procs.append(recorder)
        for name, args in (("controller", ["run", "hdd_controller_pkg", "pd"]),
                           ("plant", ["run", "hdd_plant_pkg", "plant", "--ros-args", "-p", "num_samples:=50000000"])):
            procs.append(start_logged(ros2cli_lite(*args), tmp_path / f"{name}.log", env))
        output, _ = recorder.communicate(timeout=300)
    finally:
        stop_groups(procs)
    assert recorder.returncode == EXIT_DISK_FULL, output
    assert "Traceback" not in output, output
    errors = [line for line in output.splitlines() if "no space left" in line]
    assert len(errors) == 1 and str(bag / "bag_0.mcap") in errors[0] and " free)" in errors[0], output
    assert (bag / "metadata.yaml").is_file() and not open_bag(bag).truncated
    events = fault_events(bag, node="rosbag2_recorder", kinds=(DISK_FULL_KIND,))
    assert len(events) == 1 and events[0].action == "stop" and str(bag) in events[0].detail
    samples = read_series(bag, [topics.MEASUREMENT])[topics.MEASUREMENT]["sample"]
    assert len(samples) > 1000 and all(b == a + 1 for a, b in zip(samples, samples[1:]))


COMPOSED_ON_A_FULL_DISK = """
import sys
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.rostools.composed import run_composed
from hdd_tools.rostools.graph_runner import RunFailed
cfg = build_run_config("step", "pd", [], ["num_samples:=2000000"])
try:
    run_composed(cfg, sys.argv[1], record=True, timeout=300)
except RunFailed as exc:
    print(f"FAILED: {exc}")
    sys.exit(1)
print("ran to the end")
"""


def test_composed_run_stops_when_the_recorder_stops_on_a_full_disk(ros_domain, mount_tmpfs):
    """In one process the plant must not run on to num_samples once the recorder stopped for a full disk."""
    small_disk = mount_tmpfs(6)
    done = subprocess.run([sys.executable, "-c", COMPOSED_ON_A_FULL_DISK, str(small_disk / "run")],
                          capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    out = done.stdout + done.stderr
    assert done.returncode == 1, out
    assert f"recorder stopped with code {EXIT_DISK_FULL}" in out, out
    stopped_at = int(out.split("recorder stopped with code 3 at sample ")[1].split()[0])
    assert stopped_at < 2_000_000, out
    assert "Traceback" not in out, out
