"""hdd_common.params_file without ROS: what it writes reads back equal, errors name line and column, sections
match node names as ROS matches them (tests/graph/test_params_files.py checks the typing against rclpy)."""
from __future__ import annotations

import math

import pytest
from hdd_common.params_file import (ParamsFileError, dump_params_file, parse_params_text, parse_value_text,
                                    section_matches)

TRICKY = {"s.on": "on", "s.num": "1e-8", "s.empty": "", "s.space": "a b", "s.colon": "a: b", "s.quote": "it's",
          "s.none": "none", "s.tilde": "~", "f.inf": math.inf, "f.ninf": -math.inf, "f.tiny": 1e-300,
          "f.int_valued": 3000.0, "f.neg": -2.5e-5, "i.big": 2**62, "i.neg": -3, "b.t": True, "b.f": False,
          "l.f": [1.0, 2e-3], "l.s": ["yes", "b"], "l.i": [1, 2]}


def test_what_is_written_reads_back_with_the_same_values_and_types():
    text = dump_params_file({"hdd_plant": TRICKY, "/**": {"x": 1.5}})
    back = parse_params_text(text)
    assert back["hdd_plant"] == TRICKY and back["/**"] == {"x": 1.5}
    assert {k: type(v) for k, v in back["hdd_plant"].items()} == {k: type(v) for k, v in TRICKY.items()}
    nan = parse_params_text(dump_params_file({"n": {"v": math.nan}}))["n"]["v"]
    assert isinstance(nan, float) and math.isnan(nan)


@pytest.mark.parametrize(("text", "where"), [
    ("hdd_plant:\n  ros__parameters:\n    u_max: [1.0, 2.0\n", "f.yaml:4:1: malformed YAML"),
    ("hdd_plant:\n  ros__parameters:\n    u_max:\n", "f.yaml:3:11: no value"),
    ("hdd_plant:\n  ros__parameters:\n    a: &x 1\n    b: *x\n", "f.yaml:4:8: YAML aliases"),
    ("hdd_plant:\n  ros__parameters:\n    u_max: [1, 2.0]\n", "f.yaml:3:16: a list holds one type"),
    ("hdd_plant:\n  u_max: 1.0\n", "f.yaml:2:10: node section 'hdd_plant/u_max' has no 'ros__parameters'"),
    ("hdd_plant:\n  params: {}\n", "f.yaml:2:3: node section 'hdd_plant/params' has no 'ros__parameters'"),
    ("ros__parameters:\n  a: 1\n", "f.yaml:1:1: no node name before ros__parameters"),
    ("- 1\n", "f.yaml:1:1: expected a mapping"),
    ("", "f.yaml: empty params file"),
])
def test_errors_are_one_line_with_line_and_column(text, where):
    with pytest.raises(ParamsFileError) as info:
        parse_params_text(text, "f.yaml")
    assert str(info.value).startswith(where) and "\n" not in str(info.value), str(info.value)


def test_override_values_follow_the_same_rules():
    assert parse_value_text("1e-05") == 1e-5 and parse_value_text("3000") == 3000
    assert parse_value_text("'3000'") == "3000" and parse_value_text("[1.0, 2.0]") == [1.0, 2.0]
    with pytest.raises(ParamsFileError, match="no value"):
        parse_value_text("")


@pytest.mark.parametrize(("section", "node", "applies"), [
    ("hdd_plant", "/hdd_plant", True), ("/hdd_plant", "/hdd_plant", True), ("/**", "/ns/hdd_plant", True),
    ("/*", "/hdd_plant", True), ("/*", "/ns/hdd_plant", False), ("/**/hdd_plant", "/ns/a/hdd_plant", True),
    ("/**/hdd_plant", "/hdd_plant", True), ("ns/hdd_plant", "/hdd_plant", False), ("hdd_*", "/hdd_plant", False),
    ("hdd_controler", "/hdd_controller", False),
])
def test_sections_match_node_names_as_ros_matches_them(section, node, applies):
    assert section_matches(section, node) is applies
