"""The bringup runs on the user's ROS_DOMAIN_ID (or domain 0 when none is set), as `ros2 launch` does, and says which:
`ros2 param get /hdd_controller pd.kd` from another process reaches its controller while the loop runs."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from hdd_tools.rostools import ros_domain

REPO = Path(__file__).resolve().parents[2]


def test_user_domain_is_the_users_or_the_default(monkeypatch):
    monkeypatch.setenv("ROS_DOMAIN_ID", "42")
    assert ros_domain.user_domain() == 42
    monkeypatch.delenv("ROS_DOMAIN_ID")
    assert ros_domain.user_domain() == 0 and os.environ["ROS_DOMAIN_ID"] == "0"
    monkeypatch.setenv("ROS_DOMAIN_ID", "")
    assert ros_domain.user_domain() == 0


def test_run_scenario_uses_the_users_domain_and_answers_param_get_from_another_shell(ros_domain, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, str(REPO / "bringup_scripts" / "run_scenario.py"), "--controller", "pd",
                             "--no-record", "--out", str(out), "-p", "num_samples:=2000000", "-p", "pd.kd:=12345.0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        log = out / "logs" / "plant.log"
        deadline = time.monotonic() + 60
        while not (log.exists() and "starting" in log.read_text()):
            assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
            time.sleep(0.05)
        env = {**os.environ, "ROS_DOMAIN_ID": str(ros_domain)}  # another shell of the same user
        got = subprocess.run(["ros2", "param", "get", "/hdd_controller", "pd.kd"], capture_output=True, text=True,
                             timeout=60, env=env)
        assert got.returncode == 0, got.stderr
        assert got.stdout.strip() == "Double value is: 12345.0", got.stdout
        assert proc.poll() is None  # the loop still runs
    finally:
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    assert f"on ROS_DOMAIN_ID={ros_domain}:" in stdout, stdout
    assert "private ROS_DOMAIN_ID" not in stderr, stderr
