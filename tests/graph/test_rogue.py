"""Only the controller commands the plant, only the plant feeds the controller.

A real rogue participant (a small rclpy node in its own process, same ROS_DOMAIN_ID) answers every measurement with
its own command, or every command with its own measurement. Each test checks the bag: the fault events naming both
publishers, and that no rogue value reached the plant (its state's applied command) or the law (the controller
state's y) after the detection. The rogue's values are chosen so that the loop never produces them by itself.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
from hdd_common.topics import FAULT
from hdd_tools.bag import open_bag, read_series
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.rostools.graph_runner import GraphRun, RunFailed

from graph_helpers import BackgroundRun, fault_events, wait_for

# command_timeout: generous, so that a slow first sample on a busy machine is no command-timeout fault
FAST = ["command_timeout:=3.0", "fault.recovery_timeout:=0.5", "fault.step_period:=0.01"]
GUARD_KINDS = ("several_publishers", "second_publisher", "publisher_replaced", "publisher_trusted")
ROGUE_U = -2.718281828  # V: inside the limit, so only the guard can refuse it
ROGUE_Y = 7.389056e-6  # m

ROGUE_SOURCE = textwrap.dedent('''
    import sys
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from hdd_interfaces.msg import Measurement, VcmCommand

    role, value = sys.argv[1], float(sys.argv[2])
    rclpy.init()
    node = Node("rogue_" + role)
    qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
    first = []
    if role == "commander":  # answers every measurement before (or after) the controller does
        pub = node.create_publisher(VcmCommand, "/hdd/command", qos)
        def on_measurement(m):
            c = VcmCommand(stamp=m.stamp, sample=m.sample, sample_time=m.sample_time, u=value, u_raw=value)
            pub.publish(c)
            if not first:
                first.append(m.sample)
                print(f"rogue first command for sample {m.sample}", flush=True)
            elif m.sample - first[-1] >= 10:  # every 10th sample: how far it got, without flooding the log
                first.append(m.sample)
                print(f"rogue command for sample {m.sample}", flush=True)
        node.create_subscription(Measurement, "/hdd/measurement", on_measurement, qos)
    else:  # races the plant with a fake measurement of the next sample
        pub = node.create_publisher(Measurement, "/hdd/measurement", qos)
        def on_command(c):
            k = c.sample + 1
            m = Measurement(sample=k, sample_time=c.sample_time, y=value)
            ns = int(round(k * c.sample_time * 1e9))
            m.stamp.sec, m.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
            pub.publish(m)
            if not first:
                first.append(k)
                print(f"rogue first measurement for sample {k}", flush=True)
        node.create_subscription(VcmCommand, "/hdd/command", on_command, qos)
    print("rogue up", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
''')


class Rogue:
    """The rogue process; its output goes to a log file the test waits on."""

    def __init__(self, tmp: Path, role: str, value: float) -> None:
        script = tmp / "rogue.py"
        script.write_text(ROGUE_SOURCE)
        self.log = tmp / f"rogue_{role}.log"
        with open(self.log, "wb") as out:
            self.popen = subprocess.Popen([sys.executable, str(script), role, repr(value)], stdout=out,
                                          stderr=subprocess.STDOUT, start_new_session=True,
                                          env={**os.environ, "PYTHONUNBUFFERED": "1"})
        wait_for(lambda: "rogue up" in self.text(), f"the rogue to start ({self.log})")

    def text(self) -> str:
        return self.log.read_text(errors="replace") if self.log.exists() else ""

    def first_sample(self) -> int | None:
        """The sample of the rogue's first message, as it printed it (None: it sent nothing)."""
        for line in self.text().splitlines():
            if line.startswith("rogue first"):
                return int(line.rsplit(" ", 1)[1])
        return None

    def last_sample(self) -> int | None:
        """The latest sample the rogue said it answered (it says so every 10th sample)."""
        done = [int(line.rsplit(" ", 1)[1]) for line in self.text().splitlines() if line.startswith("rogue ")
                and " for sample " in line]
        return max(done) if done else None

    def stop(self) -> None:
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGTERM)
            try:
                self.popen.wait(15)
            except subprocess.TimeoutExpired:
                os.killpg(self.popen.pid, signal.SIGKILL)
                self.popen.wait()


def faults(bag: Path, node: str | None = None, guard_only: bool = False) -> list:
    """The bag's fault events (of one node, of the publisher guard only)."""
    return fault_events(bag, node, GUARD_KINDS if guard_only else None)


def applied(series: dict) -> tuple[np.ndarray, np.ndarray]:
    """(sample k, command applied over [t_k, t_k+1)) from the plant state (u_applied of k+1 is the command of k)."""
    state = series["/hdd/plant_state"]
    return state["sample"][1:] - 1, state["u_applied"][1:]


def detected_at(plant_log: Path) -> int:
    """The sample of the plant's first ``second_publisher`` fault, from its log."""
    match = re.search(r"fault second_publisher at sample (\d+)", plant_log.read_text(errors="replace"))
    assert match, plant_log
    return int(match.group(1))


def cfg_for(n: int, extra: list[str] = ()):
    return build_run_config("step", "pd", overrides=[f"num_samples:={n}", *FAST, *extra])


def detection_window(detected: int, first_sent: int | None, recorded: np.ndarray) -> int:
    """Samples between the rogue's first message (as it printed it, or as recorded) and the detection; 0 when it
    was detected before its first message."""
    firsts = [int(x) for x in ([first_sent] if first_sent is not None else []) + ([recorded.min()] if recorded.size
                                                                                   else [])]
    return max(0, detected - min(firsts)) if firsts else 0


def rogue_commands(series: dict) -> np.ndarray:
    cmd = series["/hdd/command"]
    return cmd["sample"][cmd["u"] == ROGUE_U]


def run_with_a_rogue_mid_run(tmp_path, kind: str, value: float):  # (Path, Rogue)
    """A 40,000-sample run with a rogue of ``kind`` started once the plant runs; the run must end with the plant's
    fault-stop code 4. Returns its bag and the (stopped) rogue."""
    run = BackgroundRun(GraphRun(cfg_for(40000), tmp_path / "run", timeout=120))
    wait_for(lambda: run.log_has("plant", "starting"), "the plant to start")
    rogue = Rogue(tmp_path, kind, value)
    try:
        result, error = run.join()
    finally:
        rogue.stop()
    assert isinstance(error, RunFailed) and error.exit_codes.get("plant") == 4, (result, error)
    return tmp_path / "run" / "bag", rogue


# --- rogue commanders ---------------------------------------------------------------------------------------------
def test_rogue_commander_mid_run_stops_the_run_before_any_later_rogue_command(ros_domain, tmp_path):
    bag, rogue = run_with_a_rogue_mid_run(tmp_path, "commander", ROGUE_U)
    events = faults(bag)
    ours = faults(bag, "hdd_plant", guard_only=True)
    assert [(e.kind, e.action) for e in ours] == [("second_publisher", "stop")], [(e.kind, e.detail) for e in events]
    ev = ours[0]
    assert len(ev.publishers) == 2 and "/hdd_controller gid=" in ev.publishers[0], ev.publishers
    assert "/rogue_commander gid=" in ev.publishers[1], ev.publishers
    series = read_series(bag)
    k, u = applied(series)
    assert k.size and k[-1] < ev.sample  # stopped: nothing applied from the detection on
    window = detection_window(ev.sample, rogue.first_sample(), rogue_commands(series))
    print(f"rogue commander: first message for sample {rogue.first_sample()}, detected at sample {ev.sample}: "
          f"window {window} samples, {int(np.sum(u == ROGUE_U))} rogue commands applied")
    assert window <= 50, window  # detected when its writer matches ours, before or at its first commands
    assert np.sum(u == ROGUE_U) <= window


def test_rogue_commander_hold_refuses_every_command_then_trusts_the_controller_again(ros_domain, tmp_path):
    # Long enough that a rogue started after the plant has surely been discovered before the run ends, on a busy
    # machine too (6000 samples ended before a rogue's discovery with both cores busy).
    n = 40000
    cfg = cfg_for(n, ["fault.commander_action:=hold", "fault.recovery_timeout:=60.0"])
    run = BackgroundRun(GraphRun(cfg, tmp_path / "run", timeout=120))
    wait_for(lambda: run.log_has("plant", "starting"), "the plant to start")
    rogue = Rogue(tmp_path, "commander", ROGUE_U)
    try:
        wait_for(lambda: run.log_has("plant", "fault second_publisher"), "the plant to see the rogue")
        seen = detected_at(run.graph.run_dir / "logs" / "plant.log")
        # Its reader can match the plant's writer before the plant's reader matches its writer (its first answers
        # then go nowhere): wait until it has answered measurements from the detection on.
        wait_for(lambda: (rogue.last_sample() or -1) >= seen, "the rogue to answer after the detection")
    finally:
        rogue.stop()
    result, error = run.join()
    assert error is not None and error.exit_codes.get("plant") == 5, (result, error)  # complete, with faults
    bag = tmp_path / "run" / "bag"
    plant_events = faults(bag, "hdd_plant", guard_only=True)
    kinds = [(e.kind, e.action) for e in plant_events]
    assert kinds == [("second_publisher", "hold"), ("publisher_trusted", "resume")], kinds
    detected, resumed = plant_events[0].sample, plant_events[1].sample
    series = read_series(bag)
    k, u = applied(series)
    assert k[-1] == n - 2  # every sample run (the last state shows the command of sample n - 2)
    assert rogue.last_sample() >= detected  # the rogue answered measurements from the detection on...
    assert not np.any(u == ROGUE_U)  # ...but none of its commands was applied, before or after the detection
    held = u[(k >= detected) & (k <= resumed)]
    assert held.size >= 1 and np.all(held == held[0])  # one held command while untrusted
    # afterwards the controller's own commands again: each applied command is the controller's for that sample
    ctrl = series["/hdd/controller_state"]
    by_sample = dict(zip(ctrl["sample"].tolist(), ctrl["u"].tolist()))
    late = k > resumed
    assert late.sum() > 100 and all(by_sample[int(s)] == v for s, v in zip(k[late], u[late]))


def test_rogue_commander_before_the_loop_begins_no_sample_is_run(ros_domain, tmp_path):
    rogue = Rogue(tmp_path, "commander", ROGUE_U)
    try:
        result, error = BackgroundRun(GraphRun(cfg_for(4000), tmp_path / "run", timeout=120)).join()
    finally:
        rogue.stop()
    assert isinstance(error, RunFailed) and error.exit_codes.get("plant") == 4, (result, error)
    bag = tmp_path / "run" / "bag"
    plant_events = faults(bag, "hdd_plant", guard_only=True)
    assert plant_events and plant_events[0].action == "stop", plant_events
    ev = plant_events[0]
    # Normally both are seen at once (several_publishers, before sample 0); if the rogue happened to be matched
    # alone first it was trusted, and the controller is then the second publisher.
    assert ev.kind in ("several_publishers", "second_publisher"), ev
    labels = " ".join(ev.publishers)
    assert "/rogue_commander gid=" in labels and "/hdd_controller gid=" in labels, labels
    # Either way before sample 0: the plant looks for fault.discovery_wait (3.5 s) before starting, longer than
    # a participant already on the domain takes to be discovered (up to one 3 s announcement period).
    series = read_series(bag)
    assert ev.sample == 0 and series["/hdd/plant_state"]["sample"].size == 0, ev


# --- a rogue plant (measurement publisher) -----------------------------------------------------------------------
def test_rogue_measurement_publisher_stops_the_controller_and_the_plant_fails_safe(ros_domain, tmp_path):
    bag, rogue = run_with_a_rogue_mid_run(tmp_path, "measurement", ROGUE_Y)
    events = faults(bag)
    ctrl_events = faults(bag, "hdd_controller", guard_only=True)
    assert [(e.kind, e.action) for e in ctrl_events] == [("second_publisher", "stop")], events
    ev = ctrl_events[0]
    assert "/hdd_plant gid=" in ev.publishers[0] and "/rogue_measurement gid=" in ev.publishers[1], ev.publishers
    plant_kinds = [e.kind for e in faults(bag, "hdd_plant")]
    assert plant_kinds[-2:] == ["command_timeout", "recovery_timeout"], plant_kinds  # then the plant's safe action
    series = read_series(bag)
    ctrl = series["/hdd/controller_state"]
    assert ctrl["sample"].size and ctrl["sample"][-1] < ev.sample  # the law saw nothing from the detection on
    meas = series["/hdd/measurement"]
    window = detection_window(ev.sample, rogue.first_sample(), meas["sample"][meas["y"] == ROGUE_Y])
    print(f"rogue measurement publisher: first message for sample {rogue.first_sample()}, detected at sample "
          f"{ev.sample}: window {window} samples, {int(np.sum(ctrl['y'] == ROGUE_Y))} rogue measurements used")
    assert window <= 50, window
    assert np.sum(ctrl["y"] == ROGUE_Y) <= window
    cmds = series["/hdd/command"]
    assert cmds["sample"].max() < ev.sample  # no command after the detection


# --- readers are fine ---------------------------------------------------------------------------------------------
def test_a_second_recorder_is_not_a_fault(ros_domain, tmp_path):
    # Started once the loop runs: before, it would count as the recorder the nodes wait for (their start-up counts
    # subscribers, not the recorder itself), and the run's own recorder could miss the first samples.
    n = 12000
    second = tmp_path / "second_bag"
    log = tmp_path / "second_recorder.log"
    run = BackgroundRun(GraphRun(cfg_for(n), tmp_path / "run", timeout=120))
    wait_for(lambda: run.log_has("plant", "starting"), "the plant to start")
    with open(log, "wb") as out:
        reader = subprocess.Popen([sys.executable, "-m", "hdd_tools.standins.recorder_node", "-a", "-o", str(second)],
                                  stdout=out, stderr=subprocess.STDOUT, start_new_session=True,
                                  env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        wait_for(lambda: "Subscribed to topic '/hdd/command'" in log.read_text(errors="replace"),
                 "the second recorder to subscribe")
        result, error = run.join()
    finally:
        reader.send_signal(signal.SIGTERM)
        reader.wait(30)
    assert error is None and result.exit_codes["plant"] == 0, error
    assert "0 fault events" in (tmp_path / "run" / "logs" / "plant.log").read_text()
    for bag in (tmp_path / "run" / "bag", second):
        # (the second one may also hold the controller's plant_gone at the end of the run: it outlives the loop)
        events = faults(bag, guard_only=True) if FAULT in open_bag(bag).topics else []
        assert events == [], [(e.node, e.kind, e.detail) for e in events]
    full = read_series(tmp_path / "run" / "bag")
    assert np.array_equal(full["/hdd/command"]["sample"], np.arange(n))
    late = read_series(second)["/hdd/command"]["sample"]  # it heard the loop too, from some sample on
    assert late.size and np.array_equal(late, np.arange(late[0], late[0] + late.size))


# --- composed mode ------------------------------------------------------------------------------------------------
def test_composed_loop_reports_a_rogue_commander_it_cannot_hear(ros_domain, tmp_path):
    """Composed: the loop topics travel intra-process, so an outside commander never reaches the plant; the plant
    still sees it in the graph and reports it (action refuse), and the run completes with the controller's commands
    only."""
    from hdd_tools.rostools.composed import run_composed

    n = 20000
    rogue = Rogue(tmp_path, "commander", ROGUE_U)
    try:
        run_composed(cfg_for(n), tmp_path / "run", timeout=120, quiet=True)
    except RunFailed as exc:
        # the plant completed (code 0), but the recorder also holds the rogue's commands (it answers the DDS copy
        # of the measurements once it is matched), so the runner's bag check refuses the run
        assert f"does not hold {n} messages per loop topic: {{'/hdd/command'" in str(exc), exc
    finally:
        rogue.stop()
    bag = tmp_path / "run" / "bag"
    events = faults(bag, "hdd_plant", guard_only=True)
    assert events and {e.action for e in events} == {"refuse"}, events
    assert any("/rogue_commander gid=" in p for e in events for p in e.publishers), events
    series = read_series(bag)
    print(f"composed: the rogue sent {rogue_commands(series).size} recorded commands (first for sample "
          f"{rogue.first_sample()})")
    k, u = applied(series)
    ctrl = series["/hdd/controller_state"]
    assert k.size == n - 1 and np.array_equal(u, ctrl["u"][:-1])  # every applied command is the controller's


if __name__ == "__main__":  # the rogue itself: python tests/graph/test_rogue.py commander|measurement VALUE
    exec(compile(ROGUE_SOURCE, "rogue", "exec"))
