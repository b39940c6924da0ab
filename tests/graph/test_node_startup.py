"""`ros2 run` starts the nodes; bad start-up input is refused with one line and a non-zero exit."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def _start(cmd: list[str]) -> subprocess.Popen:
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})


def _wait_for_line(proc: subprocess.Popen, needle: str, timeout: float = 20.0) -> list[str]:
    lines: list[str] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line and proc.poll() is not None:
            break
        lines.append(line)
        if needle in line:
            return lines
    raise AssertionError(f"{needle!r} not seen; output: {''.join(lines)}")


def _run(cmd: list[str], timeout: float = 30.0) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("executable", ["rise_nn", "pd"])
def test_ros2_run_starts_the_controller_with_its_type(ros_domain, executable):
    proc = _start(["ros2", "run", "hdd_controller_pkg", executable])
    try:
        _wait_for_line(proc, f"{executable} controller ready")
    finally:
        proc.send_signal(signal.SIGINT)
        code = proc.wait(15)
        assert code == 0, proc.stdout.read()


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["-p", "controller_type:=lqr"], "controller_type: 'lqr' is not allowed, must be one of rise_nn, pd"),
        (["-p", "rise.ks:=-5.0"], "rise.ks"),
        (["-p", "sample_time:=0.0"], "sample_time"),
        (["-p", "sample_time:=-1.0"], "sample_time"),
        (["-p", "pd.kp:=fast"], "pd.kp: wrong type"),
        (["-p", "no_such_gain:=1.0"], "unknown parameter(s) no_such_gain"),
        (["--params-file", "/nonexistent/params.yaml"], "/nonexistent/params.yaml"),
    ],
)
def test_bad_controller_start_up_is_refused_in_one_line(ros_domain, args, expected):
    out = _run(["ros2", "run", "hdd_controller_pkg", "rise_nn", "--ros-args", *args])
    assert out.returncode == 2, out.stderr + out.stdout
    assert expected in out.stderr
    assert "Traceback" not in out.stderr + out.stdout
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_malformed_params_file_is_refused(ros_domain, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("hdd_controller:\n  ros__parameters:\n    rise.ks: [1, 2\n")
    out = _run(["ros2", "run", "hdd_controller_pkg", "rise_nn", "--ros-args", "--params-file", str(bad)])
    assert out.returncode == 2 and "bad.yaml" in out.stderr and len(out.stderr.strip().splitlines()) == 1
    assert "Traceback" not in out.stderr


def test_plant_and_controller_with_different_sample_times_both_refuse(ros_domain):
    ctrl = _start(["ros2", "run", "hdd_controller_pkg", "pd", "--ros-args", "-p", "sample_time:=1e-05"])
    try:
        _wait_for_line(ctrl, "controller ready")
        plant = _run(["ros2", "run", "hdd_plant_pkg", "plant", "--ros-args", "-p", "command_timeout:=5.0"])
        assert plant.returncode == 2, plant.stderr
        assert "sample_time mismatch: plant 5e-05 s, controller 1e-05 s" in plant.stderr
        rest, _ = ctrl.communicate(timeout=30)  # its own ack wait (5 s) + clean-up (ros_runtime.CLEANUP_LIMIT)
        assert ctrl.returncode == 2
        assert "sample_time mismatch: controller 1e-05 s, plant 5e-05 s" in rest
    finally:
        if ctrl.poll() is None:
            ctrl.kill()


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--controller", "lqr"], "invalid choice: 'lqr'"),
        (["-p", "rise.ks:=-1.0"], "rise.ks: -1.0 is out of range, must be >= 0"),
        (["-p", "hdd_plant:sample_time:=1e-05"], "sample_time differs"),
        (["--params-file", "/nonexistent.yaml"], "/nonexistent.yaml"),
        (["-p", "nonsense:=3"], "no node has a parameter 'nonsense'"),
    ],
)
def test_bringup_refuses_bad_input_before_starting_anything(args, expected, tmp_path):
    out = _run([sys.executable, str(REPO / "bringup_scripts" / "run_scenario.py"), "--out", str(tmp_path / "r"),
                *args])
    assert out.returncode == 2
    assert expected in out.stderr
    assert "Traceback" not in out.stderr
    assert not (tmp_path / "r").exists()
