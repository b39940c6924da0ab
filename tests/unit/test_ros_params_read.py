"""hdd_common.ros.ros_params.read_checked: what a configure or an activate of either node starts from, read from a
stand-in node's parameters and validated as a whole (the physics) and one by one (the plumbing)."""
from __future__ import annotations

from types import SimpleNamespace

import pytest
from hdd_common.param_spec import ParamSpec
from hdd_common.ros.ros_params import read_checked
from hdd_common.ros.ros_runtime import StartupError

PHYSICS = (ParamSpec("lugre.fc", 0.5, "Coulomb friction"), ParamSpec("lugre.fs", 0.6, "static friction"))
PLUMBING = (ParamSpec("fault.safe_action", "hold", "safe action", choices=("hold", "zero", "stop")),)


class Node:
    def __init__(self, **values: object) -> None:
        self.values = values

    def get_parameter(self, name: str) -> SimpleNamespace:
        return SimpleNamespace(value=self.values[name])


def fs_at_least_fc(physics) -> list[str]:
    return [] if physics["lugre.fs"] >= physics["lugre.fc"] else ["lugre.fs must be >= lugre.fc"]


def test_reads_the_values_in_effect():
    node = Node(**{"lugre.fc": 0.4, "lugre.fs": 0.7, "fault.safe_action": "zero"})
    assert read_checked(node, PHYSICS, PLUMBING, fs_at_least_fc) == (
        {"lugre.fc": 0.4, "lugre.fs": 0.7}, {"fault.safe_action": "zero"})


def test_names_every_invalid_value_in_one_line():
    node = Node(**{"lugre.fc": 0.8, "lugre.fs": 0.7, "fault.safe_action": "brake"})
    with pytest.raises(StartupError) as caught:
        read_checked(node, PHYSICS, PLUMBING, fs_at_least_fc)
    assert str(caught.value).startswith("lugre.fs must be >= lugre.fc; fault.safe_action")
