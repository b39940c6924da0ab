"""The node executables' command line (hdd_common.node_cli): help generated from the ParamSpec tables, arguments
outside --ros-args refused. Pure Python: no ROS start-up."""
from __future__ import annotations

import pytest
from hdd_common.node_cli import (NodeUsage, TopicUse, handle_command_line, help_text, parameter_lines,
                                  user_arguments)
from hdd_common.param_spec import ParamSpec
from hdd_controller_pkg import parameters as controller_parameters
from hdd_plant_pkg import parameters as plant_parameters

SPECS = (ParamSpec("gain", 2.5, "a gain", "V/m", min=0.0, max=10.0),
         ParamSpec("mode", "a", "a mode", choices=("a", "b")),
         ParamSpec("count", 3, "a count", min=1, read_only=True),
         ParamSpec("flag", True, "a flag"))
USAGE = NodeUsage(program="ros2 run pkg exe", node_name="node", summary="A node.",
                  parameter_groups=(("parameters", SPECS),),
                  topics=(TopicUse("pub", "/out", "std_msgs/msg/Float64", "output"),),
                  exit_codes=((0, "done"), (2, "bad input")))


@pytest.mark.parametrize("argv, outside", [
    (["exe"], []),
    (["exe", "-p", "controller_type:=pd"], ["-p", "controller_type:=pd"]),  # the README's old line
    (["exe", "--ros-args", "-p", "controller_type:=pd"], []),
    (["exe", "--ros-args", "-p", "a:=1", "--", "extra"], ["extra"]),
    (["exe", "foo:=bar", "--ros-args", "-r", "x:=y"], ["foo:=bar"]),
    (["exe", "--ros-args", "--params-file", "f.yaml", "--", "--ros-args", "-p", "b:=2"], []),
])
def test_user_arguments_follow_rcl_scopes(argv: list[str], outside: list[str]) -> None:
    assert user_arguments(argv) == outside


def test_help_lists_every_parameter_with_unit_range_default(capsys: pytest.CaptureFixture[str]) -> None:
    assert handle_command_line(USAGE, ["exe", "--help"]) == 0
    text = capsys.readouterr().out
    assert text == help_text(USAGE) + "\n"
    gain = next(line for line in text.splitlines() if line.strip().startswith("gain"))
    assert "double" in gain and "default 2.5 V/m" in gain and ">= 0 and <= 10" in gain
    mode = next(line for line in text.splitlines() if line.strip().startswith("mode"))
    assert "one of a, b" in mode and "default a" in mode
    assert "(read-only at run time)" in text and "default true" in text
    assert "/out" in text and "std_msgs/msg/Float64" in text
    assert "  2  bad input" in text


def test_unused_arguments_refused_with_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert handle_command_line(USAGE, ["exe", "-p", "controller_type:=pd"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1
    assert "'-p controller_type:=pd'" in lines[0] and "--ros-args -p controller_type:=pd" in lines[0]


def test_ros_arguments_only_start_the_node() -> None:
    assert handle_command_line(USAGE, ["exe", "--ros-args", "-p", "gain:=1.0"]) is None
    assert handle_command_line(USAGE, ["exe", "--ros-args", "-p", "x:=--help"]) is None  # inside the scope


@pytest.mark.parametrize("specs", [controller_parameters.PARAMETERS + controller_parameters.NODE_PARAMETERS,
                                   plant_parameters.PARAMETERS + plant_parameters.NODE_PARAMETERS])
def test_project_tables_each_parameter_once(specs: tuple[ParamSpec, ...]) -> None:
    lines = parameter_lines(specs)
    heads = [line.split()[0] for line in lines if not line.startswith("      ")]
    assert heads == [spec.name for spec in specs]
    for spec in specs:
        head = next(line for line in lines if line.split()[0] == spec.name)
        if spec.unit:
            assert f" {spec.unit}" in head
        if not isinstance(spec.default, bool):
            assert spec.range_text() in head
