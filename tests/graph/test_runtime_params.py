"""Runtime parameters of a running loop, changed from another process with `ros2 param`.

One recorded PD run; while it runs: a gain change, refused values, a PD -> RISE-NN -> PD switch, dump/load, and
finally a plant change that ends the run. The bag is then compared with the in-process simulator given the same
changes at the samples the nodes logged: equal to 1e-12, so each change acted exactly once, from its sample on.
"""
from __future__ import annotations

import ast
import re
import subprocess
import threading
import time

import numpy as np
import pytest
from hdd_controller_pkg import parameters as controller_parameters
from hdd_plant_pkg import parameters as plant_parameters
from hdd_tools.bag import open_bag, read_series
from hdd_tools.rostools.graph_runner import run_graph
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate
from rcl_interfaces.msg import ParameterEvent
from rclpy.serialization import deserialize_message

SWITCH_JUMP_BOUND = 1e-9  # V: the first command of the new law equals the last one of the old law


def ros2_param(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["ros2", "param", *args], capture_output=True, text=True, timeout=60)


def _applied(log: str) -> list[tuple[int, dict[str, object]]]:
    out = []
    for k, items in re.findall(r"sample (\d+): applied (.*)$", log, re.M):
        changes = {}
        for name, value in re.findall(r"([\w.]+)=('[^']*'|[^,]+)", items):
            changes[name] = ast.literal_eval(value)
        out.append((int(k), changes))
    return out


@pytest.fixture(scope="module")
def tuned_run(tmp_path_factory):
    from hdd_tools.rostools.ros_domain import take_free_domain
    import os

    domain, fd = take_free_domain()
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    run_dir = tmp_path_factory.mktemp("runtime") / "run"
    cfg = build_run_config("step", "pd", overrides=["num_samples:=200000"])
    result: dict = {}
    thread = threading.Thread(target=lambda: result.update(run=run_graph(cfg, run_dir, timeout=300)))
    thread.start()
    log = run_dir / "logs" / "plant.log"
    deadline = time.monotonic() + 60
    while not (log.exists() and "starting" in log.read_text()):
        assert time.monotonic() < deadline, "loop did not start"
        time.sleep(0.1)
    answers = {
        "gain": ros2_param("set", "/hdd_controller", "pd.kp", "1.0e+07"),
        "negative": ros2_param("set", "/hdd_controller", "pd.kp", "-1.0"),
        "nan": ros2_param("set", "/hdd_controller", "pd.kd", ".nan"),
        "type": ros2_param("set", "/hdd_controller", "pd.kp", "fast"),
        "read_only": ros2_param("set", "/hdd_controller", "sample_time", "1.0e-05"),
        "choice": ros2_param("set", "/hdd_controller", "controller_type", "lqr"),
        "consistency": ros2_param("set", "/hdd_plant", "lugre.fs", "0.5"),
        "to_rise": ros2_param("set", "/hdd_controller", "controller_type", "rise_nn"),
        "to_pd": ros2_param("set", "/hdd_controller", "controller_type", "pd"),
        "dump": ros2_param("dump", "/hdd_controller"),
    }
    dump_file = run_dir / "dump.yaml"
    dump_file.write_text(answers["dump"].stdout)
    answers["change_kd"] = ros2_param("set", "/hdd_controller", "pd.kd", "2000.0")
    answers["load"] = ros2_param("load", "/hdd_controller", str(dump_file))
    answers["get_kd"] = ros2_param("get", "/hdd_controller", "pd.kd")
    answers["end"] = ros2_param("set", "/hdd_plant", "num_samples", "1")  # ends the run at the next sample
    thread.join(120)
    os.close(fd)
    assert "run" in result, "the run did not finish"
    return cfg, result["run"], answers


def test_refused_values_give_their_reason_and_the_loop_keeps_running(tuned_run):
    _, run, answers = tuned_run
    assert answers["gain"].stdout.strip() == "Set parameter successful"
    refused = {
        "negative": "out of range",
        "nan": "pd.kd",
        "type": "Wrong parameter type",
        "read_only": "read-only",
        "choice": "controller_type: 'lqr' is not allowed, must be one of rise_nn, pd",
        "consistency": "lugre.fs: stiction force must be >= lugre.fc",
    }
    for key, reason in refused.items():
        assert "Setting parameter failed" in answers[key].stderr + answers[key].stdout, key
        assert reason in answers[key].stderr + answers[key].stdout, (key, answers[key])
    assert run.exit_codes["plant"] == 0  # the loop ran on to its (changed) end


def test_every_accepted_change_acts_once_from_its_sample_on(tuned_run):
    cfg, run, _ = tuned_run
    ctrl_changes = _applied((run.run_dir / "logs" / "controller.log").read_text())
    plant_changes = _applied((run.run_dir / "logs" / "plant.log").read_text())
    gain_changes = [k for k, changes in ctrl_changes if changes.get("pd.kp") == 1e7]
    switches = [changes["controller_type"] for _, changes in ctrl_changes if "controller_type" in changes]
    assert gain_changes and switches[:2] == ["rise_nn", "pd"]  # (the later load sets pd.kp again)
    series = read_series(run.bag, ["/hdd/command", "/hdd/controller_state", "/hdd/plant_state"])
    n = len(series["/hdd/command"]["u"])
    schedule: dict[int, tuple[dict, dict]] = {}
    # The simulator takes the physics and the law; a node's plumbing (display_rate, which `ros2 param load` of the
    # dump sets again) changes no sample.
    physics = ({s.name for s in plant_parameters.PARAMETERS}, {s.name for s in controller_parameters.PARAMETERS})
    for side, node_changes in ((0, plant_changes), (1, ctrl_changes)):
        for k, changes in node_changes:
            schedule.setdefault(k, ({}, {}))[side].update({n: v for n, v in changes.items() if n in physics[side]})
    plant_values, controller_values = cfg.physics()
    sim = simulate(plant_values, controller_values, num_samples=n, changes=schedule)
    np.testing.assert_array_equal(series["/hdd/command"]["u"], sim.u)
    np.testing.assert_array_equal(series["/hdd/plant_state"]["q"], sim.q)
    # Without the gain change the commands agree up to its sample and differ from it on.
    k_gain = gain_changes[0]
    plain = simulate(plant_values, controller_values, num_samples=k_gain + 1)
    u = series["/hdd/command"]["u"]
    np.testing.assert_array_equal(u[:k_gain], plain.u[:k_gain])
    assert u[k_gain] != plain.u[k_gain]


def test_controller_switch_is_bumpless(tuned_run):
    _, run, _ = tuned_run
    applied = _applied((run.run_dir / "logs" / "controller.log").read_text())
    switches = [k for k, c in applied if c.get("controller_type") in ("rise_nn", "pd")][:2]
    state = read_series(run.bag, ["/hdd/controller_state"])["/hdd/controller_state"]
    for k in switches:
        assert state["controller_type"][k] != state["controller_type"][k - 1]
        assert abs(state["u"][k] - state["u"][k - 1]) <= SWITCH_JUMP_BOUND


def test_dump_then_load_restores_the_parameters(tuned_run):
    _, _, answers = tuned_run
    assert "pd:" in answers["dump"].stdout and "kd: 1000.0" in answers["dump"].stdout
    assert answers["change_kd"].stdout.strip() == "Set parameter successful"
    assert answers["get_kd"].stdout.strip() == "Double value is: 1000.0"


def test_the_bag_records_the_parameter_events(tuned_run):
    _, run, _ = tuned_run
    bag = open_bag(run.bag)
    changed = []
    for msg in bag.messages(topics=["/parameter_events"]):
        event = deserialize_message(msg.data, ParameterEvent)
        changed += [(event.node, p.name) for p in event.changed_parameters]
    assert ("/hdd_controller", "pd.kp") in changed
    assert ("/hdd_controller", "controller_type") in changed
    assert ("/hdd_plant", "num_samples") in changed


def test_the_scorer_reports_segments_between_changes(tuned_run):
    from hdd_tools.bag import open_bag
    from hdd_tools.analysis.segments import segment_scores

    _, run, _ = tuned_run
    segments = segment_scores(open_bag(run.bag))
    opened = [c for s in segments for c in s["changes"]]
    assert any("pd.kp=10000000.0" in c for c in opened)
    assert any("controller_type='rise_nn'" in c for c in opened)
    assert sum(s["samples"] for s in segments) == len(read_series(run.bag, ["/hdd/command"])["/hdd/command"]["u"])
    assert all(s["start_ms"] < s["end_ms"] for s in segments[:-1])
