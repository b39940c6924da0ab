"""The loop fails safe. Processes killed or interrupted mid-run, bad messages, bad parameters, parallel
runs. Each test runs its nodes on its own ROS domain (ros_domain fixture). The slower variants (every signal to
every process, the zero safe action) carry the `slow` marker: they run in the suite, `-m "not slow"` leaves them out.
Kills and signals wait for an event (a line in a log, a chunk of measurements on disk), never for a fixed time.
"""
from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from hdd_tools.bag import open_bag, read_series
from hdd_tools.rostools.graph_runner import GraphRun, RunFailed, shm_in_use, shm_names
from hdd_common.topics import LOCKSTEP_DEPTH
from hdd_tools.engine.run_config import build_run_config

from graph_helpers import BackgroundRun, fault_events, wait_recorded

REPO = Path(__file__).resolve().parents[2]
FAST = ["command_timeout:=0.5", "fault.recovery_timeout:=0.5", "fault.step_period:=0.01"]
# The slower cases run in the README's test command too; `-m "not slow"` leaves them out of a quick run.
slow = pytest.mark.slow
# How far the recorder may lag the loop without losing a message: the depth of the loop writers' history. On a
# loaded 2-core machine it lags by thousands of samples; what it had not taken is lost with a killed process.
RECORDER_LAG = LOCKSTEP_DEPTH


# --- helpers ---------------------------------------------------------------------------------------------------
def _other_domains_port(name: str, domain: int) -> bool:
    """A Fast-DDS port segment (or its mutex) that is not our domain's alone: the machine is shared with other
    sessions, whose killed processes leave their own port files. A domain's ports are 7400 + 250 * domain + an
    offset < 250; those below 7400 (7001, 7008: every participant here opens 7001, whatever its domain) are
    shared by all domains and cannot be told apart."""
    m = re.fullmatch(r"(?:sem\.)?fastrtps_port(\d+)(?:_mutex)?", name)
    return m is not None and (int(m.group(1)) - 7400) // 250 != domain


def leftover_shm(before: set[str], domain: int) -> set[str]:
    """Fast-DDS files created since `before` that no living process uses: what our processes (on `domain`) left
    behind (asked again for up to 10 s: an exiting process may still be removing its files)."""
    deadline = time.monotonic() + 10.0
    while True:
        new = {n for n in shm_names() - before if not _other_domains_port(n, domain)}
        left = new - shm_in_use()
        # A port's mutex may be created by whoever opens the port (another session's port included): count it
        # only when its port segment is ours and left too.
        left = {n for n in left if not (n.startswith("sem.") and n[4:].rsplit("_mutex", 1)[0] not in left)}
        if not left or time.monotonic() > deadline:
            return left
        time.sleep(0.1)


def processes_on_domain(domain: int) -> list[int]:
    """PIDs (other than this test process) whose environment has our ROS_DOMAIN_ID."""
    needle = f"ROS_DOMAIN_ID={domain}\0".encode()
    me = {os.getpid(), os.getppid()}
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        if int(pid) in me:
            continue
        try:
            with open(f"/proc/{pid}/environ", "rb") as f:
                env = f.read()
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read()
        except OSError:
            continue
        if (b"\0" + needle in env or env.startswith(needle)) and b"pytest" not in cmd:
            found.append(int(pid))
    return found


def cfg_for(controller: str, n: int, extra: list[str] = ()):
    return build_run_config("step", controller, overrides=[f"num_samples:={n}", *FAST, *extra])


def finalised(bag: Path) -> bool:
    return (bag / "metadata.yaml").is_file() and not open_bag(bag).truncated


# --- processes killed ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("action", ["hold", "stop"])
def test_controller_killed_plant_applies_safe_action_and_records_the_fault(ros_domain, tmp_path, action):
    before = shm_names()
    # The hold runs for fault.recovery_timeout of wall time, one held sample per fault.step_period. FAST's 0.5 s
    # holds only a sample or two when the plant is descheduled for half a second on a busy machine; 3 s leaves
    # room for more than 5 held samples under load.
    cfg = cfg_for("pd", 40000, [f"fault.safe_action:={action}", "fault.recovery_timeout:=3.0"])
    run = BackgroundRun(GraphRun(cfg, tmp_path / "run", timeout=60))
    run.wait_log("plant", "starting")
    run.wait_recorded()
    os.kill(run.proc("controller").popen.pid, signal.SIGKILL)
    result, error = run.join()
    assert result is None and isinstance(error, RunFailed), error
    assert error.exit_codes["plant"] == 4 and error.exit_codes["controller"] == -9, error.exit_codes
    bag = tmp_path / "run" / "bag"
    assert finalised(bag)
    series = read_series(bag)
    answered = series["/hdd/command"]["sample"]
    measured = series["/hdd/measurement"]["sample"]
    n_cmd = len(answered)
    assert 100 < n_cmd < 40000 and np.array_equal(answered, np.arange(n_cmd))  # every command up to the kill
    assert np.all(np.isfinite(series["/hdd/plant_state"]["q"]))
    events = fault_events(bag)
    kinds = [(e.kind, e.action) for e in events]
    assert kinds[0] == ("command_timeout", action), kinds
    k_fault = events[0].sample  # the sample the plant waited on
    print(f"controller killed ({action}): fault at sample {k_fault}; bag: {len(measured)} measurements, "
          f"{n_cmd} commands, {len(events)} fault events")
    # Commands the controller sent but the recorder had not yet taken die with the killed process (its lag). And
    # the other way: a command the writer gave the recorder but not yet the plant when the kill came (seen under
    # load: 1,899 recorded, the plant waiting on sample 1898). Lock-step makes that at most one: the controller
    # answers sample k only once the plant has applied k - 1 and measured k.
    assert n_cmd - 1 <= k_fault <= n_cmd + RECORDER_LAG, (n_cmd, k_fault)
    if action == "stop":
        assert np.array_equal(measured, np.arange(k_fault + 1))  # every measurement up to the fault, none after
    else:  # held the last command for fault.recovery_timeout, then stopped
        assert kinds[-1] == ("recovery_timeout", "stop")
        assert len(measured) > k_fault + 5 and np.array_equal(measured, np.arange(len(measured)))
        u_applied = series["/hdd/plant_state"]["u_applied"]  # command applied over [t_(k-1), t_k)
        assert np.all(u_applied[k_fault + 1:] == u_applied[k_fault])
    assert not leftover_shm(before, ros_domain)
    assert not processes_on_domain(ros_domain)


@slow  # 15-30 s: the new controller gets its measurements late while the killed one is still matched
def test_controller_restarted_loop_resumes_and_the_bag_shows_the_gap(ros_domain, tmp_path):
    cfg = cfg_for("pd", 8000, ["fault.recovery_timeout:=20.0"])
    run = BackgroundRun(GraphRun(cfg, tmp_path / "run", timeout=90, restart_controller=1))
    run.wait_log("plant", "starting")
    run.wait_recorded()
    os.kill(run.proc("controller").popen.pid, signal.SIGKILL)
    result, error = run.join()
    assert error is None, error
    assert result.exit_codes["plant"] == 5 and result.restarts == 1, result.exit_codes
    series = read_series(result.bag)
    measured = series["/hdd/measurement"]["sample"]
    answered = series["/hdd/command"]["sample"]
    assert np.array_equal(measured, np.arange(8000))
    gaps = np.nonzero(np.diff(answered) > 1)[0]
    assert len(gaps) == 1, answered
    first_missing, restart_at = answered[gaps[0]] + 1, answered[gaps[0] + 1]
    assert np.array_equal(answered, np.r_[np.arange(first_missing), np.arange(restart_at, 8000)])
    kinds = [(e.kind, e.action, e.sample) for e in fault_events(result.bag)]
    assert kinds[0][:2] == ("command_timeout", "hold"), kinds
    assert kinds[1][:2] == ("controller_resumed", "resume"), kinds
    k_fault, resumed = kinds[0][2], kinds[1][2]
    # The new controller starts at the first measurement it gets; answers to samples already run with the safe
    # command are ignored by the plant (it pauses its fault steps meanwhile) until it answers the current one.
    assert restart_at <= resumed
    # The bag may miss the last commands the killed controller sent (not yet taken by the recorder). And it may hold
    # one the plant never got (seen in CI: 1719 recorded, the plant timed out on 1719), as in the test above.
    assert first_missing - 1 <= k_fault < resumed, (first_missing, k_fault, resumed)
    u_applied = series["/hdd/plant_state"]["u_applied"]
    assert np.all(u_applied[k_fault + 1:resumed + 1] == u_applied[k_fault])  # held while no controller


def test_plant_killed_controller_and_recorder_stop_and_the_bag_is_finalised(ros_domain, tmp_path):
    before = shm_names()
    run = BackgroundRun(GraphRun(cfg_for("pd", 40000), tmp_path / "run", timeout=60))
    run.wait_log("plant", "starting")
    run.wait_recorded()
    os.kill(run.proc("plant").popen.pid, signal.SIGKILL)
    _, error = run.join()
    assert isinstance(error, RunFailed) and error.exit_codes["plant"] == -9, error
    assert error.exit_codes["controller"] == 0 and error.exit_codes["recorder"] == 0, error.exit_codes
    bag = tmp_path / "run" / "bag"
    assert finalised(bag)
    counts = {t: i.count for t, i in open_bag(bag).topics.items()}
    series = read_series(bag)
    meas, cmd = series["/hdd/measurement"]["sample"], series["/hdd/command"]["sample"]
    # Measurements still in the killed plant's writer die with it (seen under load: 1,671 of them recorded against
    # 2,292 commands), so only a prefix of each stream is promised: no gap, and no measurement the loop could not
    # have published (the plant sends k + 1 only after command k).
    assert meas.size > 100 and np.array_equal(meas, np.arange(meas.size)), meas
    assert np.array_equal(cmd, np.arange(cmd.size)) and meas.size <= cmd.size + 1, (meas.size, cmd.size)
    print(f"plant killed: bag {counts}")
    assert not leftover_shm(before, ros_domain)
    assert not processes_on_domain(ros_domain)


def test_recorder_killed_partial_bag_readable_and_reindexed(ros_domain, tmp_path):
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    run = BackgroundRun(GraphRun(cfg_for("rise_nn", 40000), tmp_path / "run", timeout=60))
    run.wait_log("plant", "starting")
    on_disk = run.wait_recorded(1001)  # a complete chunk (~1,500 RISE-NN samples) holds measurements
    os.kill(run.proc("recorder").popen.pid, signal.SIGKILL)
    _, error = run.join()
    assert isinstance(error, RunFailed) and error.exit_codes.get("recorder") == -9, error
    controller_log = (tmp_path / "run" / "logs" / "controller.log").read_text()
    sent = int(controller_log.split("stopped at sample ")[1].split(":")[0])  # samples answered before the stop
    bag = tmp_path / "run" / "bag"
    partial = open_bag(bag)
    assert partial.truncated and not (bag / "metadata.yaml").exists()
    kept = partial.topics["/hdd/measurement"].count
    # Lost: the chunk in progress (in memory, < 768 KiB: ~1,500 RISE-NN samples), what the recorder had not yet
    # received (its lag, at most the writers' history) and the few samples run while the runner stopped the loop.
    assert on_disk <= kept <= sent and sent - kept <= RECORDER_LAG + 2000, (on_disk, sent, kept)
    print(f"recorder killed: {sent} samples sent, {kept} kept")
    total = partial.message_count
    out = subprocess.run(["ros2", "bag", "reindex", str(bag)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert finalised(bag) and open_bag(bag).message_count == total
    with open(next(bag.glob("*.mcap")), "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics.message_count == total
    with AnyReader([bag]) as reader:
        assert reader.message_count == total
        assert sum(1 for _ in reader.messages()) == total
    samples = read_series(bag, ["/hdd/measurement"])["/hdd/measurement"]["sample"]
    assert np.array_equal(samples, np.arange(kept))


# --- signals ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("target", "sig"), [("controller", signal.SIGTERM), ("recorder", signal.SIGINT)])
def test_signal_to_a_node_stops_everything_cleanly(ros_domain, tmp_path, target, sig):
    before = shm_names()
    run = BackgroundRun(GraphRun(cfg_for("pd", 40000), tmp_path / "run", timeout=60))
    run.wait_log("plant", "starting")
    run.wait_recorded()
    os.kill(run.proc(target).popen.pid, sig)
    _, error = run.join()
    assert isinstance(error, RunFailed), error
    assert finalised(tmp_path / "run" / "bag")
    print(f"{signal.Signals(sig).name} to {target}: {error}; exit codes {error.exit_codes}; bag "
          f"{ {t: i.count for t, i in open_bag(tmp_path / 'run' / 'bag').topics.items() if t.startswith('/hdd')} }")
    assert not leftover_shm(before, ros_domain)
    assert not processes_on_domain(ros_domain)


def test_sigint_to_the_bringup_stops_every_process(ros_domain, tmp_path):
    before = shm_names()
    out = tmp_path / "r"
    proc = subprocess.Popen([sys.executable, str(REPO / "bringup_scripts" / "run_scenario.py"), "--out", str(out),
                             "--controller", "pd", "-p", "num_samples:=40000"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    log = out / "logs" / "plant.log"
    deadline = time.monotonic() + 30
    while not (log.exists() and "starting" in log.read_text()):
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.05)
    wait_recorded(out / "bag", running=lambda: proc.poll() is None)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "every process stopped" in err, err
    assert finalised(out / "bag")
    assert not leftover_shm(before, ros_domain)
    assert not processes_on_domain(ros_domain)


# --- bad messages ----------------------------------------------------------------------------------------------
_FAKE_CONTROLLER = textwrap.dedent('''
    import math, struct, sys, time
    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from hdd_interfaces.msg import FaultEvent, Measurement, PlantState, VcmCommand
    rclpy.init()
    node = rclpy.create_node("fake_controller")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(VcmCommand, "/hdd/command", qos)
    bad = {2: math.nan, 3: math.inf, 4: -1e6}
    states, events = [], []
    def cmd(k, u):
        c = VcmCommand(sample=k, sample_time=5e-5, u=u, u_raw=u)
        pub.publish(c)
    def on_meas(m):
        k = m.sample
        if k in bad:
            cmd(k, bad[k]); return
        if k == 10:
            pub.publish(bytes([0, 1, 0, 0]) + bytes([255]) * 5)  # unreadable CDR (truncated): ignored, counted
        if k == 12:  # the same command as big-endian CDR (another RMW's layout): decoded through rclpy, applied
            be = struct.pack(">4siIQddd?3xI", bytes(4), 0, 0, 12, 5e-5, 0.3, 0.3, False, 0)  # u_inputs: empty
            pub.publish(be); return
        if k == 6:
            cmd(5, 0.2)  # stale
        if k == 8:
            cmd(9, 0.2)  # early (out of order)
        cmd(k, 0.2)
        if k == 7:
            cmd(7, 0.2)  # duplicate
    node.create_subscription(Measurement, "/hdd/measurement", on_meas, qos)
    node.create_subscription(PlantState, "/hdd/plant_state", lambda s: states.append(s), qos)
    node.create_subscription(FaultEvent, "/hdd/fault", lambda e: events.append(e), QoSProfile(
        depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    end = time.monotonic() + 30
    while time.monotonic() < end and len(states) < 30:
        rclpy.spin_once(node, timeout_sec=0.05)
    while time.monotonic() < end and len(events) < 3:  # the three refused commands' fault events
        rclpy.spin_once(node, timeout_sec=0.05)
    print("STATES", len(states), all(math.isfinite(s.q) and math.isfinite(s.q_dot) for s in states))
    print("APPLIED", [round(s.u_applied, 3) for s in states[:8]])
    print("APPLIED13", round(states[13].u_applied, 3))
    for e in events:
        print("EVENT", e.kind, e.action, e.sample, e.refused, e.ignored)
''')


def test_bad_commands_refused_counted_and_plant_stays_finite(ros_domain, tmp_path):
    script = tmp_path / "fake_controller.py"
    script.write_text(_FAKE_CONTROLLER)
    fake = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, start_new_session=True)
    try:
        plant = subprocess.run(["ros2", "run", "hdd_plant_pkg", "plant", "--ros-args", "-p", "num_samples:=30",
                                "-p", "fault.safe_action:=zero", "-p", "command_timeout:=5.0"],
                               capture_output=True, text=True, timeout=60)
        out, _ = fake.communicate(timeout=60)
    finally:
        if fake.poll() is None:
            fake.kill()
    assert plant.returncode == 5, plant.stderr
    assert "run complete: 30 samples" in plant.stderr and "3 refused" in plant.stderr, plant.stderr
    assert "4 commands ignored" in plant.stderr, plant.stderr  # stale, early, duplicate, unreadable: never applied
    assert "unreadable command ignored" in plant.stderr, plant.stderr
    assert "APPLIED13 0.3" in out, out  # the big-endian command of sample 12 was read and applied
    assert "STATES 30 True" in out, out
    # u_applied of sample k is the command applied over [t_(k-1), t_k): zero for the refused samples 2, 3, 4
    assert "APPLIED [0.0, 0.2, 0.2, 0.0, 0.0, 0.0, 0.2, 0.2]" in out, out
    events = [line.split()[1:] for line in out.splitlines() if line.startswith("EVENT")]
    assert [e[:3] for e in events] == [["bad_command", "zero", str(k)] for k in (2, 3, 4)], out
    assert events[-1][3] == "3"


_FAKE_PLANT = textwrap.dedent('''
    import math, time
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from hdd_interfaces.msg import Measurement, VcmCommand
    rclpy.init()
    node = rclpy.create_node("fake_plant")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = node.create_publisher(Measurement, "/hdd/measurement", qos)
    got = []
    node.create_subscription(VcmCommand, "/hdd/command", lambda c: got.append((c.sample, c.u)), qos)
    end = time.monotonic() + 20
    while pub.get_subscription_count() < 1 or node.count_publishers("/hdd/command") < 1:
        rclpy.spin_once(node, timeout_sec=0.05)
        assert time.monotonic() < end
    time.sleep(0.3)  # our side matched; the controller's side may lag (the plant node waits two ticks for it)
    ys = [(0, 1e-7), (1, math.nan), (1, 2e-7), (2, math.inf), (3, 3e-7), (2, 3e-7), (4, 4e-7)]
    for k, y in ys:  # reliable and in order: the controller sees them in this order whatever the timing
        pub.publish(Measurement(sample=k, sample_time=5e-5, y=y))
        rclpy.spin_once(node, timeout_sec=0.02)
    end = time.monotonic() + 30
    while time.monotonic() < end and len(got) < 5:  # samples 0..4 answered once each
        rclpy.spin_once(node, timeout_sec=0.05)
    for _ in range(10):  # and nothing more (a duplicate answer would show here)
        rclpy.spin_once(node, timeout_sec=0.02)
    print("GOT", got)
''')


def test_bad_measurements_refused_and_controller_waits_for_the_next_plant_once_the_plant_is_gone(ros_domain,
                                                                                                  tmp_path):
    """The controller is a managed node that outlives plant runs (docs/lifecycle.md): once the plant is gone it
    says so and waits for the next one, until it is stopped."""
    script = tmp_path / "fake_plant.py"
    script.write_text(_FAKE_PLANT)
    log = tmp_path / "controller.log"
    with open(log, "w") as out:
        ctrl = subprocess.Popen(["ros2", "run", "hdd_controller_pkg", "pd"], stdout=out, stderr=subprocess.STDOUT,
                                text=True, start_new_session=True)
    try:
        fake = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=60)
        deadline = time.monotonic() + 60
        while "fault plant_gone" not in log.read_text():  # the plant left: the controller waits for the next
            assert ctrl.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.05)
        ctrl.send_signal(signal.SIGINT)
        ctrl.wait(60)
        rest = log.read_text()
    finally:
        if ctrl.poll() is None:
            ctrl.kill()
    assert ctrl.returncode == 0, rest
    got = eval(fake.stdout.split("GOT ")[1])  # our own script's repr
    samples = [k for k, _ in got]
    assert samples == [0, 1, 2, 3, 4], got  # each sample answered once; the duplicate 1 and stale 2 ignored
    assert all(math.isfinite(u) for _, u in got)  # the law got the last good y for samples 1 and 2
    assert "fault plant_gone" in rest and "2 measurements ignored, 2 refused" in rest, rest


# --- bad parameters --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["-p", "fault.safe_action:=explode"], "fault.safe_action: 'explode' is not allowed"),
        (["-p", "no_such_thing:=1.0"], "unknown parameter(s) no_such_thing"),
        (["-p", "command_timeout:=-1.0"], "command_timeout"),
        (["--params-file", "BAD_YAML"], "bad.yaml"),
    ],
)
def test_bad_plant_parameters_refused_in_one_line(ros_domain, tmp_path, args, expected):
    bad = tmp_path / "bad.yaml"
    bad.write_text("hdd_plant:\n  ros__parameters:\n    u_max: [1, 2\n")
    args = [str(bad) if a == "BAD_YAML" else a for a in args]
    out = subprocess.run(["ros2", "run", "hdd_plant_pkg", "plant", "--ros-args", *args], capture_output=True,
                         text=True, timeout=30)
    assert out.returncode == 2, out.stderr
    assert expected in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr


# --- parallel runs ---------------------------------------------------------------------------------------------
def test_eight_parallel_runs_on_distinct_domains_equal_the_simulator(tmp_path):
    from hdd_tools.rostools.ros_domain import take_free_domain
    from hdd_tools.engine.simulator import simulate

    n = 200
    domains = [take_free_domain() for _ in range(8)]
    cfgs = [build_run_config("step", ("pd", "rise_nn")[i % 2], overrides=[f"num_samples:={n}",
                                                                          f"noise.seed:={i + 1}"])
            for i in range(8)]
    results: list = [None] * 8

    def one(i: int) -> None:
        env = {**os.environ, "ROS_DOMAIN_ID": str(domains[i][0])}
        try:
            with GraphRun(cfgs[i], tmp_path / f"run{i}", env=env, timeout=120) as graph:
                results[i] = graph.run()
        except BaseException as exc:  # noqa: BLE001
            results[i] = exc

    try:
        threads = [threading.Thread(target=one, args=(i,)) for i in range(8)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(180)
    finally:
        for _, fd in domains:
            os.close(fd)
    for i, res in enumerate(results):
        assert not isinstance(res, BaseException) and res is not None, res
        series = read_series(res.bag)
        sim = simulate(*cfgs[i].physics())
        # To the last bit. The in-process simulator equals a run made alone to the last bit (test_loop_graph.py),
        # so this is also "eight runs together equal the same runs one at a time".
        np.testing.assert_array_equal(series["/hdd/measurement"]["sample"], np.arange(n))
        np.testing.assert_array_equal(series["/hdd/measurement"]["y"], sim.y)
        np.testing.assert_array_equal(series["/hdd/command"]["u"], sim.u)
        np.testing.assert_array_equal(series["/hdd/plant_state"]["q"], sim.q)


# --- the slower suite (marked slow; bringup_scripts/run_fault_suite.py runs this file whole) -------------------


@slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("target", ["controller", "plant", "recorder"])
def test_every_signal_to_every_node(ros_domain, tmp_path, target, sig):
    test_signal_to_a_node_stops_everything_cleanly(ros_domain, tmp_path, target, sig)


@slow
@pytest.mark.parametrize("delay", [0.0, 0.3, 1.5])
def test_sigterm_to_the_bringup_at_any_moment(ros_domain, tmp_path, delay):
    before = shm_names()
    out = tmp_path / "r"
    proc = subprocess.Popen([sys.executable, str(REPO / "bringup_scripts" / "run_scenario.py"), "--out", str(out),
                             "--controller", "rise_nn", "-p", "num_samples:=40000"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    time.sleep(delay)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    if proc.returncode == -signal.SIGTERM:  # before run_graph took the signal: nothing had been started yet
        assert not (out / "logs").exists()
    else:
        assert proc.returncode == 130, err
    if (out / "bag").exists():
        assert finalised(out / "bag")
    assert not leftover_shm(before, ros_domain)
    assert not processes_on_domain(ros_domain)


@slow
def test_controller_killed_with_zero_action(ros_domain, tmp_path):
    cfg = cfg_for("rise_nn", 40000, ["fault.safe_action:=zero"])
    run = BackgroundRun(GraphRun(cfg, tmp_path / "run", timeout=60))
    run.wait_log("plant", "starting")
    run.wait_recorded()
    os.kill(run.proc("controller").popen.pid, signal.SIGKILL)
    _, error = run.join()
    assert isinstance(error, RunFailed) and error.exit_codes["plant"] == 4, error
    series = read_series(tmp_path / "run" / "bag")
    k_fault = fault_events(tmp_path / "run" / "bag")[0].sample
    assert np.all(series["/hdd/plant_state"]["u_applied"][k_fault + 1:] == 0.0)
