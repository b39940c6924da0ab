"""`ros2 param` (hdd_tools.standins.ros2cli_lite.param) against a live /hdd_controller node (`ros2 run hdd_controller_pkg rise_nn`).

One node for the module, on a ROS_DOMAIN_ID locked the same way as conftest.py's `ros_domain` fixture (a
module-scoped fixture cannot use the function-scoped one, so it calls the same hdd_tools.rostools.ros_domain.take_free_domain). Every command is
a real subprocess: `python -m hdd_tools.standins.ros2cli_lite param ...` with HDD_FORCE_ROS2CLI_LITE=1, so this tests our
verb even where a real ros2cli is installed. Tests that change a parameter put it back.

Run: cd /work/main && source bringup_scripts/env.sh && PYTEST_DISABLE_PLUGIN_AUTOLOAD=1 python -m pytest tests/graph/test_ros2_param.py -q
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

pytest.importorskip("rclpy")
from hdd_tools.rostools.ros_domain import take_free_domain  # (what conftest.py's ros_domain uses)

NODE = "/hdd_controller"
KS_DEFAULT = 1850.0


@pytest.fixture(scope="module")
def ros_env():
    """Environment for the node and the CLI: a locked free ROS_DOMAIN_ID, localhost discovery, our ros2cli_lite."""
    domain, fd = take_free_domain()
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
        proc = subprocess.Popen([sys.executable, "-m", "hdd_tools.standins.ros2cli_lite", "run", "hdd_controller_pkg", "rise_nn"],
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


def _cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "hdd_tools.standins.ros2cli_lite", "param", *args]


def _checked(result: subprocess.CompletedProcess) -> subprocess.CompletedProcess:
    assert "Traceback" not in result.stderr, result.stderr  # user errors never show one
    return result


def ros2_param(env, *args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    return _checked(subprocess.run(_cmd(*args), env=env, capture_output=True, text=True, timeout=timeout))


def ros2_param_parallel(env, commands: dict[str, tuple[str, ...]], timeout: float = 30.0):
    """Independent commands at once: a CLI run mostly waits for discovery (0-2.5 s here), so this saves wall time."""
    procs = {key: subprocess.Popen(_cmd(*args), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for key, args in commands.items()}
    results = {}
    try:
        for key, proc in procs.items():
            out, err = proc.communicate(timeout=timeout)
            results[key] = _checked(subprocess.CompletedProcess(proc.args, proc.returncode, out, err))
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
                proc.wait()
    return results


@pytest.fixture
def param(ros_env, controller):
    return lambda *args, **kw: ros2_param(ros_env, *args, **kw)


@pytest.fixture(scope="module")
def reads(ros_env, controller):
    """The read-only commands, run in parallel once, before any test changes a parameter (tests run in file order)."""
    return ros2_param_parallel(ros_env, {
        "list": ("list", NODE),
        "list_all": ("list", "--param-prefixes", "rise", "pd", "--filter", ".*k", "--param-type"),
        "get": ("get", NODE, "rise.ks"),
        "get_several": ("get", "hdd_controller", "rise.ks", "controller_type", "nn.enabled"),
        "get_unset": ("get", NODE, "no_such_parameter"),
        "describe": ("describe", NODE, "rise.ks", "sample_time"),
        "no_node": ("get", "/no_such_node", "rise.ks", "--timeout", "1"),
        "no_node_set": ("set", "no_such_node", "rise.ks", "1.0", "--timeout", "1"),
    })


def test_list_node_parameters(reads):
    result = reads["list"]
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert "  rise.ks" in lines and "  pd.kp" in lines and "  sample_time" in lines
    assert lines == sorted(lines) and all(line.startswith("  ") for line in lines)  # no header with a node given


def test_list_all_nodes_prefixes_filter_and_types(reads):
    result = reads["list_all"]
    assert result.returncode == 0, result.stderr
    # our own CLI node is hidden and has no parameter services: only the controller is listed
    assert result.stdout.splitlines() == [f"{NODE}:", "  pd.kd (type: double)", "  pd.kp (type: double)",
                                          "  rise.ks (type: double)"]


def test_get_double(reads):
    result = reads["get"]
    assert (result.returncode, result.stdout) == (0, f"Double value is: {KS_DEFAULT}\n"), result.stderr


def test_get_several_and_unset(reads):
    result = reads["get_several"]  # node name without the leading slash
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == [f"rise.ks: Double value is: {KS_DEFAULT}",
                                          "controller_type: String value is: rise_nn",
                                          "nn.enabled: Boolean value is: True"]
    result = reads["get_unset"]
    assert (result.returncode, result.stdout, result.stderr) == (1, "", "Parameter not set\n")


def test_describe(reads):
    result = reads["describe"]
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


def test_unknown_node(reads):
    for key in ("no_node", "no_node_set"):
        result = reads[key]
        assert (result.returncode, result.stdout, result.stderr) == (1, "", "Node not found\n")


def test_set_then_get(param):
    try:
        result = param("set", NODE, "rise.ks", "2000.0")
        assert (result.returncode, result.stdout) == (0, "Set parameter successful\n"), result.stderr
        assert param("get", NODE, "rise.ks").stdout == "Double value is: 2000.0\n"
    finally:
        assert param("set", NODE, "rise.ks", str(KS_DEFAULT)).stdout == "Set parameter successful\n"


def test_refused_sets(ros_env, param):
    results = ros2_param_parallel(ros_env, {
        "range": ("set", NODE, "rise.ks", "-1.0"),
        "integer": ("set", NODE, "rise.ks", "2000"),  # YAML parsing: an integer, refused by the double parameter
        "read_only": ("set", NODE, "sample_time", "1e-5"),
    })
    # ros2param prints a refusal on stderr and still exits 0
    assert all((r.returncode, r.stdout) == (0, "") for r in results.values()), results
    range_ = results["range"].stderr
    assert range_.startswith("Setting parameter failed: Parameter rise.ks out of range"), range_
    assert "Min: 0.0" in range_ and "value: -1.0" in range_
    assert results["integer"].stderr == ("Setting parameter failed: Wrong parameter type, expected 'Type.DOUBLE' "
                                         "got 'Type.INTEGER'\n")
    assert results["read_only"].stderr == ("Setting parameter failed: Trying to set a read-only parameter: "
                                           "sample_time.\n")
    result = param("get", NODE, "rise.ks", "sample_time")
    assert result.stdout.splitlines() == [f"rise.ks: Double value is: {KS_DEFAULT}",
                                          "sample_time: Double value is: 5e-05"]


def test_dump_change_load_restores(param, tmp_path):
    result = param("dump", NODE)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"{NODE}:\n  ros__parameters:\n") and "\n    controller_type: rise_nn\n" in result.stdout
    dumped = yaml.safe_load(result.stdout)
    assert dumped[NODE]["ros__parameters"]["rise"]["ks"] == KS_DEFAULT  # nested by the dots, as ros2param
    assert dumped[NODE]["ros__parameters"]["pd"] == {"kd": 1000.0, "kp": 2e7}
    saved = tmp_path / "hdd_controller.yaml"
    saved.write_text(result.stdout)
    restored = False
    try:
        assert param("set", NODE, "rise.ks", "1234.5").stdout == "Set parameter successful\n"
        result = param("load", NODE, str(saved))
        assert result.returncode == 0
        assert "Set parameter rise.ks successful" in result.stdout.splitlines()
        # read-only parameters in the dump are refused one by one, as ros2param prints them
        assert "Set parameter sample_time failed: Trying to set a read-only parameter: sample_time." in result.stderr
        assert param("get", NODE, "rise.ks").stdout == f"Double value is: {KS_DEFAULT}\n"
        restored = True
    finally:
        if not restored:
            param("set", NODE, "rise.ks", str(KS_DEFAULT))


def test_user_errors_without_traceback(param, tmp_path):
    result = param("load", NODE, str(tmp_path / "missing.yaml"))
    assert result.returncode == 1 and "params file not found" in result.stderr
    result = param("set", NODE, "rise.ks")
    assert result.returncode == 1 and "name/value pairs" in result.stderr
