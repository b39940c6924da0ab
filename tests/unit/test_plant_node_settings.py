"""hdd_plant_pkg.node_settings: a run-time change split into the node's settings, display_rate and physics."""

from hdd_plant_pkg import parameters
from hdd_plant_pkg.node_settings import DISPLAY_RATE, RUN_TIME_SETTINGS, split_changes


def test_every_setting_is_a_node_parameter_of_its_type() -> None:
    specs = {spec.name: spec for spec in parameters.NODE_PARAMETERS}
    assert DISPLAY_RATE in specs
    for name, _attr, kind in RUN_TIME_SETTINGS:
        assert name in specs and not specs[name].read_only, name
        assert type(kind(specs[name].default)) is type(specs[name].default), name
    assert not {name for name, _, _ in RUN_TIME_SETTINGS} & {spec.name for spec in parameters.PARAMETERS}


def test_split_changes_hand_worked() -> None:
    changes = {"command_timeout": 2, "fault.safe_action": "zero", "fault.accept_restarted_commander": False,
               "display_rate": 10, "noise.std": 1e-9, "num_samples": 500}
    settings, display_rate, physics = split_changes(changes)
    assert settings == {"command_timeout": 2.0, "safe_action": "zero", "accept_restarted": False}
    assert type(settings["command_timeout"]) is float and display_rate == 10.0
    assert physics == {"noise.std": 1e-9, "num_samples": 500}
    assert changes["command_timeout"] == 2  # the caller's dict is left alone
    assert split_changes({"lugre.fc": 0.5}) == ({}, None, {"lugre.fc": 0.5})
