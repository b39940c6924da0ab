"""Managed (lifecycle) plant and controller: nodes that outlive each other's runs, driven from another process with
`ros2 lifecycle` (our ros2cli_lite), each run bit for bit the run of freshly started nodes (oracle: the in-process
simulator, which equals a fresh graph run to the last bit, test_loop_graph.py). Every wait is for an event."""
from __future__ import annotations

import signal
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from hdd_tools.bag import read_series
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate
from hdd_tools.rostools.graph_runner import recorder_args

from graph_helpers import fault_events, wait_for

N = 400


class Node:
    """A node process whose stderr+stdout lines are collected as they come (to wait for a log line)."""

    def __init__(self, cmd: list[str]) -> None:
        self.popen = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                      start_new_session=True)
        self.lines: list[str] = []
        self.reader = threading.Thread(target=self._read, daemon=True)
        self.reader.start()

    def _read(self) -> None:
        for line in self.popen.stdout:
            self.lines.append(line)

    @property
    def text(self) -> str:
        return "".join(self.lines)

    def wait_line(self, needle: str, timeout: float = 60.0, count: int = 1) -> None:
        wait_for(lambda: self.text.count(needle) >= count, f"{needle!r} x{count} in the log of {self.popen.args[:3]}",
                 timeout, running=lambda: self.popen.poll() is None or self.text.count(needle) >= count)

    def stop(self, sig: int = signal.SIGINT, timeout: float = 30.0) -> int:
        if self.popen.poll() is None:
            self.popen.send_signal(sig)
        try:
            return self.popen.wait(timeout)
        finally:
            if self.popen.poll() is None:
                self.popen.kill()
            self.reader.join(5.0)


def ros2(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", *args], capture_output=True, text=True, timeout=60)


def params_file(tmp_path: Path, controller: str) -> tuple[object, Path]:
    cfg = build_run_config("step", controller, overrides=[f"num_samples:={N}"])
    path = tmp_path / "params.yaml"
    path.write_text(cfg.params_yaml())
    return cfg, path


def recorder(bag: Path) -> Node:
    info = bag.parent / "run_info.json"
    info.write_text("{}")
    return Node([sys.executable, "-m", "hdd_tools.standins.recorder_node", *recorder_args(bag, info, N)])


def assert_equals_fresh_run(bag: Path, cfg) -> None:
    series = read_series(bag)
    meas, cmd = series["/hdd/measurement"], series["/hdd/command"]
    state, ctrl = series["/hdd/plant_state"], series["/hdd/controller_state"]
    for topic in (meas, cmd, state, ctrl):
        np.testing.assert_array_equal(topic["sample"], np.arange(N))
    sim = simulate(*cfg.physics())
    np.testing.assert_array_equal(meas["y"], sim.y)
    np.testing.assert_array_equal(state["q"], sim.q)
    np.testing.assert_array_equal(cmd["u"], sim.u)
    np.testing.assert_array_equal(ctrl["e2"], sim.e2)


def test_three_plant_runs_against_one_controller_each_equal_a_fresh_controller(ros_domain, tmp_path):
    cfg, params = params_file(tmp_path, "rise_nn")
    ros_args = ["--ros-args", "--params-file", str(params), "-p", "wait_for_recorder:=true"]
    controller = Node(["ros2", "run", "hdd_controller_pkg", "rise_nn", *ros_args])
    recorders: list[Node] = []
    try:
        controller.wait_line("controller ready")
        for run in range(3):
            bag = tmp_path / f"run{run}" / "bag"
            bag.parent.mkdir()
            rec = recorder(bag)
            recorders.append(rec)
            plant = subprocess.run(["ros2", "run", "hdd_plant_pkg", "plant", *ros_args], capture_output=True,
                                   text=True, timeout=120)
            assert plant.returncode == 0, plant.stderr
            assert rec.popen.wait(60) == 0, rec.text
            assert_equals_fresh_run(bag, cfg)
            assert controller.popen.poll() is None, controller.text  # it stays up for the next plant
            controller.wait_line("fault plant_gone", count=run + 1)  # the plant left: the next run starts afresh
        assert not fault_events(tmp_path / "run2" / "bag")  # the controller's plant_gone comes after the bag's end
    finally:
        code = controller.stop()
        for rec in recorders:
            rec.stop()
    assert code == 0, controller.text
    assert "Traceback" not in controller.text


def lifecycle_state(node: str) -> str:
    got = ros2("lifecycle", "get", node)
    assert got.returncode == 0, got.stderr
    return got.stdout.strip()


def test_a_managed_plant_runs_three_times_for_three_controllers_through_ros2_lifecycle(ros_domain, tmp_path):
    cfg, params = params_file(tmp_path, "pd")
    ros_args = ["--ros-args", "--params-file", str(params), "-p", "wait_for_recorder:=true"]
    plant = Node(["ros2", "run", "hdd_plant_pkg", "plant", *ros_args, "-p", "autostart:=false"])
    others: list[Node] = []  # every process started, stopped whatever happens (none may outlive the test's domain)
    try:
        plant.wait_line("autostart:=false")
        assert lifecycle_state("/hdd_plant") == "unconfigured [1]"
        # Direct, with ros2cli's discovery spin: the daemon's graph can miss nodes (a known fault of the daemon).
        nodes = ros2("lifecycle", "nodes", "--no-daemon", "--spin-time", "3.0")
        assert nodes.returncode == 0 and nodes.stdout == "/hdd_plant\n", nodes
        listed = ros2("lifecycle", "list", "/hdd_plant")
        assert listed.returncode == 0, listed.stderr
        assert listed.stdout == ("- configure [1]\n\tStart: unconfigured\n\tGoal: configuring\n"
                                 "- shutdown [5]\n\tStart: unconfigured\n\tGoal: shuttingdown\n"), listed.stdout
        bad = ros2("lifecycle", "set", "/hdd_plant", "activate")
        assert bad.returncode == 1 and bad.stderr.startswith("Unknown transition requested, available ones are:\n"
                                                             "- configure [1]\n- shutdown [5]"), bad
        done = ros2("lifecycle", "set", "/hdd_plant", "configure")
        assert (done.returncode, done.stdout) == (0, "Transitioning successful\n"), done
        assert lifecycle_state("hdd_plant") == "inactive [2]"
        for run in range(3):
            bag = tmp_path / f"run{run}" / "bag"
            bag.parent.mkdir()
            rec = recorder(bag)
            controller = Node(["ros2", "run", "hdd_controller_pkg", "pd", *ros_args])
            others += [rec, controller]
            controller.wait_line("controller ready")
            done = ros2("lifecycle", "set", "/hdd_plant", "activate")
            assert (done.returncode, done.stdout) == (0, "Transitioning successful\n"), done
            plant.wait_line(f"run {run + 1} ended with exit code 0")
            assert rec.popen.wait(60) == 0, rec.text
            assert controller.stop() == 0, controller.text
            assert lifecycle_state("/hdd_plant") == "inactive [2]"
            assert_equals_fresh_run(bag, cfg)
        everyone = ros2("lifecycle", "get", "--no-daemon", "--spin-time", "3.0")
        assert everyone.returncode == 0 and everyone.stdout == "/hdd_plant: inactive [2]\n", everyone
        done = ros2("lifecycle", "set", "/hdd_plant", "shutdown")
        assert (done.returncode, done.stdout) == (0, "Transitioning successful\n"), done
        assert plant.popen.wait(30) == 0, plant.text  # finalized: the process ends
    finally:
        for node in (plant, *others):
            node.stop()
    assert "Traceback" not in plant.text


def test_ros2_lifecycle_user_errors(ros_domain):
    missing = ros2("lifecycle", "get", "/no_such_node")
    assert (missing.returncode, missing.stderr) == (1, "Node not found\n"), missing
    missing = ros2("lifecycle", "set", "/no_such_node", "configure")
    assert (missing.returncode, missing.stderr) == (1, "Node not found\n"), missing
    usage = ros2("lifecycle", "set", "/hdd_plant")
    assert usage.returncode == 2 and "the following arguments are required: transition" in usage.stderr, usage


def test_a_managed_controller_goes_through_every_transition(ros_domain, tmp_path):
    """configure, activate, deactivate, cleanup from another process; parameters are validated in every state."""
    controller = Node(["ros2", "run", "hdd_controller_pkg", "pd", "--ros-args", "-p", "autostart:=false"])
    try:
        controller.wait_line("autostart:=false")
        refused = ros2("param", "set", "/hdd_controller", "pd.kp", "-1.0")  # validated while unconfigured too
        assert refused.stderr.startswith("Setting parameter failed: Parameter pd.kp out of range"), refused
        done = ros2("lifecycle", "set", "/hdd_controller", "configure")
        assert (done.returncode, done.stdout) == (0, "Transitioning successful\n"), done
        assert lifecycle_state("/hdd_controller") == "inactive [2]"
        done = ros2("lifecycle", "set", "/hdd_controller", "activate")
        assert (done.returncode, done.stdout) == (0, "Transitioning successful\n"), done
        assert lifecycle_state("/hdd_controller") == "active [3]"
        done = ros2("lifecycle", "set", "/hdd_controller", "deactivate")
        assert done.returncode == 0 and lifecycle_state("/hdd_controller") == "inactive [2]"
        done = ros2("lifecycle", "set", "/hdd_controller", "cleanup")
        assert done.returncode == 0 and lifecycle_state("/hdd_controller") == "unconfigured [1]"
    finally:
        code = controller.stop()
    assert code == 0 and "Traceback" not in controller.text, controller.text


@pytest.mark.parametrize("new_controller", [True, False])
def test_ctrl_c_on_the_controller_pauses_the_plant_until_a_new_one(ros_domain, tmp_path, new_controller):
    """No fault hold and no exit 4: the plant pauses simulated time and a new controller resumes the run (exit 5,
    the run is not a clean one); with none, it stops after startup_timeout with exit 3."""
    wait = 60.0 if new_controller else 4.0  # (a controller's start-up takes seconds on a busy machine)
    plant = Node(["ros2", "run", "hdd_plant_pkg", "plant", "--ros-args", "-p", "num_samples:=4000000",
                  "-p", f"startup_timeout:={wait}", "-p", "fault.recovery_timeout:=60.0"])
    first = Node(["ros2", "run", "hdd_controller_pkg", "pd"])
    second = None
    try:
        plant.wait_line("starting ")
        assert first.stop(signal.SIGINT) == 0, first.text
        plant.wait_line("fault controller_left")
        if new_controller:
            second = Node(["ros2", "run", "hdd_controller_pkg", "pd"])
            plant.wait_line("fault controller_resumed", timeout=90.0)
            assert plant.popen.poll() is None
            got = ros2("param", "set", "/hdd_plant", "num_samples", "1")  # end the run at the next sample
            assert got.returncode == 0, got.stderr
            assert plant.popen.wait(60) == 5, plant.text
        else:
            assert plant.popen.wait(60) == 3, plant.text
            assert "after the controller left at sample" in plant.text
    finally:
        plant.stop()
        first.stop()
        if second is not None:
            second.stop()
    assert "fault command_timeout" not in plant.text and "fault recovery_timeout" not in plant.text
    assert "Traceback" not in plant.text
