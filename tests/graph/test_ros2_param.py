"""`ros2 param` (hdd_tools.ros2cli_lite.param) against a live /hdd_controller node (`ros2 run hdd_controller_pkg rise_nn`).

One node for the module, on a ROS_DOMAIN_ID locked the same way as conftest.py's `ros_domain` fixture (a
module-scoped fixture cannot use the function-scoped one, so it reuses conftest's `_take_domain`). Every command is
a real subprocess: `python -m hdd_tools.ros2cli_lite param ...` with HDD_FORCE_ROS2CLI_LITE=1, so this tests our
verb even where a real ros2cli is installed. Tests that change a parameter put it back.

Run: cd /work/main && source bringup_scripts/env.sh && PYTEST_DISABLE_PLUGIN_AUTOLOAD=1 python -m pytest tests/graph/test_ros2_param.py -q
"""
from __future__ import annotations

import importlib.util
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytest.importorskip("rclpy")

NODE = "/hdd_controller"
KS_DEFAULT = 1850.0


def _load_conftest_helpers():
    spec = importlib.util.spec_from_file_location("_graph_conftest", Path(__file__).with_name("conftest.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def ros_env():
    """Environment for the node and the CLI: a locked free ROS_DOMAIN_ID, localhost discovery, our ros2cli_lite."""
    domain, fd = _load_conftest_helpers()._take_domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               HDD_FORCE_ROS2CLI_LITE="1", PYTHONUNBUFFERED="1")
    try:
        yield env
    finally:
        os.close(fd)


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
        return True
    except ProcessLookupError:
        return False


@pytest.fixture(scope="module")
def controller(ros_env, tmp_path_factory):
    """`ros2 run hdd_controller_pkg rise_nn` in its own session; SIGINT at the end, nothing left running."""
    log_path = tmp_path_factory.mktemp("ros2_param") / "rise_nn.log"
    with open(log_path, "wb") as log:
        proc = subprocess.Popen([sys.executable, "-m", "hdd_tools.ros2cli_lite", "run", "hdd_controller_pkg", "rise_nn"],
                                env=ros_env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 20.0
        while b"controller ready" not in log_path.read_bytes():
            if proc.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"rise_nn did not start (rc={proc.poll()}):\n{log_path.read_text(errors='replace')}")
            time.sleep(0.05)
        yield proc
        assert proc.poll() is None, f"rise_nn died during the tests:\n{log_path.read_text(errors='replace')}"
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)  # `ros2 run` forwards it to the node
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        deadline = time.monotonic() + 5.0
        while _group_alive(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = _group_alive(proc.pid)
        if left:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=5)
        assert not left, "processes of the rise_nn session were still running after SIGINT"


def ros2_param(env, *args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    result = subprocess.run([sys.executable, "-m", "hdd_tools.ros2cli_lite", "param", *args], env=env,
                            capture_output=True, text=True, timeout=timeout)
    assert "Traceback" not in result.stderr, result.stderr
    return result


@pytest.fixture
def param(ros_env, controller):
    return lambda *args, **kw: ros2_param(ros_env, *args, **kw)


def test_list_node_parameters(param):
    result = param("list", NODE)
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert "  rise.ks" in lines and "  pd.kp" in lines and "  sample_time" in lines
    assert lines == sorted(lines) and all(line.startswith("  ") for line in lines)  # no header with a node given


def test_list_all_nodes_filter_and_types(param):
    result = param("list", "--filter", "rise\\.", "--param-type")
    assert result.returncode == 0, result.stderr
    assert f"{NODE}:" in result.stdout.splitlines()
    assert "  rise.ks (type: double)" in result.stdout.splitlines()
    assert "pd.kp" not in result.stdout
    result = param("list", "hdd_controller", "--param-prefixes", "pd")  # no leading slash
    assert result.stdout.splitlines() == ["  pd.kd", "  pd.kp"]


def test_get_double(param):
    result = param("get", NODE, "rise.ks")
    assert (result.returncode, result.stdout) == (0, f"Double value is: {KS_DEFAULT}\n"), result.stderr


def test_get_several_and_unknown(param):
    result = param("get", "hdd_controller", "rise.ks", "controller_type", "nn.enabled")
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [f"rise.ks: Double value is: {KS_DEFAULT}",
                                          "controller_type: String value is: rise_nn",
                                          "nn.enabled: Boolean value is: True"]
    result = param("get", NODE, "no_such_parameter")
    assert result.returncode == 1 and result.stderr.strip() == "Parameter not set"


def test_set_then_get(param):
    try:
        result = param("set", NODE, "rise.ks", "2000.0")
        assert (result.returncode, result.stdout) == (0, "Set parameter successful\n"), result.stderr
        assert param("get", NODE, "rise.ks").stdout == "Double value is: 2000.0\n"
    finally:
        assert param("set", NODE, "rise.ks", str(KS_DEFAULT)).stdout == "Set parameter successful\n"


def test_set_out_of_range_is_refused(param):
    result = param("set", NODE, "rise.ks", "-1.0")
    # ros2param prints the refusal on stderr and exits 0
    assert result.returncode == 0 and result.stdout == ""
    assert result.stderr.startswith("Setting parameter failed: Parameter rise.ks out of range")
    assert "Min: 0.0" in result.stderr and "value: -1.0" in result.stderr
    assert param("get", NODE, "rise.ks").stdout == f"Double value is: {KS_DEFAULT}\n"


def test_set_integer_on_double_is_refused(param):
    result = param("set", NODE, "rise.ks", "2000")
    assert result.stderr.strip() == ("Setting parameter failed: Wrong parameter type, expected 'Type.DOUBLE' got "
                                     "'Type.INTEGER'")
    assert param("get", NODE, "rise.ks").stdout == f"Double value is: {KS_DEFAULT}\n"


def test_set_read_only_is_refused(param):
    result = param("set", NODE, "sample_time", "1e-5")
    assert result.stderr.strip() == "Setting parameter failed: Trying to set a read-only parameter: sample_time."


def test_describe(param):
    result = param("describe", NODE, "rise.ks", "sample_time")
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [
        "Parameter name: rise.ks",
        "  Type: double",
        "  Description: RISE ks [V s/m]",
        "  Constraints:",
        "    Min value: 0.0",
        "    Max value: inf",
        "Parameter name: sample_time",
        "  Type: double",
        "  Description: controller sample time Te (must equal the plant's) [s]",
        "  Constraints:",
        "    Read only: true",
        "    Min value: 0.0",
        "    Max value: inf",
        "    Additional constraints: > 0",
    ]


def test_dump_change_load_restores(param, tmp_path):
    result = param("dump", NODE)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"{NODE}:\n  ros__parameters:\n")
    dumped = yaml.safe_load(result.stdout)
    assert dumped[NODE]["ros__parameters"]["rise"]["ks"] == KS_DEFAULT
    assert dumped[NODE]["ros__parameters"]["pd"] == {"kd": 1000.0, "kp": 2e7}
    saved = tmp_path / "hdd_controller.yaml"
    saved.write_text(result.stdout)
    try:
        assert param("set", NODE, "rise.ks", "1234.5").stdout == "Set parameter successful\n"
        assert param("get", NODE, "rise.ks").stdout == "Double value is: 1234.5\n"
        result = param("load", NODE, str(saved))
        assert result.returncode == 0
        assert "Set parameter rise.ks successful" in result.stdout.splitlines()
        # read-only parameters in the dump are refused one by one, as ros2param prints them
        assert "Set parameter sample_time failed: Trying to set a read-only parameter: sample_time." in result.stderr
        assert param("get", NODE, "rise.ks").stdout == f"Double value is: {KS_DEFAULT}\n"
    finally:
        param("set", NODE, "rise.ks", str(KS_DEFAULT))


def test_unknown_node(param):
    started = time.monotonic()
    for args in (("get", "/no_such_node", "rise.ks"), ("set", "no_such_node", "rise.ks", "1.0")):
        result = param(*args, "--timeout", "1")
        assert result.returncode != 0 and result.stderr.strip() == "Node not found" and result.stdout == ""
    assert time.monotonic() - started < 12.0


def test_user_errors_without_traceback(param, tmp_path):
    result = param("load", NODE, str(tmp_path / "missing.yaml"))
    assert result.returncode == 1 and "No such file or directory" in result.stderr
    result = param("set", NODE, "rise.ks")
    assert result.returncode == 1 and "name/value pairs" in result.stderr
