"""Topic selection as rosbag2 Jazzy records (hidden topics only with --include-hidden-topics), and the ros2msg
definition of an action's feedback message (standins/action_topics.py)."""
from __future__ import annotations

import pytest
from hdd_tools.bag.errors import MessageDefinitionError
from hdd_tools.bag.msgdefs import parse_definition
from hdd_common.display import DISPLAY_TOPIC_REGEX, display_topic
from hdd_tools.standins.action_topics import (action_message_definition, excluded, message_class, topic_is_hidden,
                                              wanted)
from hdd_tools.standins.recorder_node import parse_args

FEEDBACK, STATUS = "/hdd/seek/_action/feedback", "/hdd/seek/_action/status"


@pytest.mark.parametrize(("name", "hidden"), [(FEEDBACK, True), (STATUS, True), ("/_private", True),
                                              ("/hdd/_x/y", True), ("/hdd/seek", False), ("/hdd/a_b", False),
                                              ("/rosout", False)])
def test_a_topic_is_hidden_when_a_token_starts_with_an_underscore(name, hidden):
    assert topic_is_hidden(name) is hidden


def test_all_topics_leave_hidden_ones_out_unless_asked():
    assert wanted("/hdd/command", set(), include_hidden=False)
    assert not wanted(FEEDBACK, set(), include_hidden=False)
    assert wanted(FEEDBACK, set(), include_hidden=True) and wanted(STATUS, set(), include_hidden=True)


def test_a_hidden_topic_named_explicitly_still_needs_the_flag_as_in_jazzy():
    # topic_filter.cpp checks hidden topics after the name list: naming one is not enough.
    assert not wanted(FEEDBACK, {FEEDBACK}, include_hidden=False)
    assert wanted(FEEDBACK, {FEEDBACK}, include_hidden=True)
    assert not wanted(STATUS, {FEEDBACK}, include_hidden=True)  # not listed


def test_service_events_are_not_topics_to_this_recorder():
    assert not wanted("/hdd_controller/get_parameters/_service_event", set(), include_hidden=True)


def test_the_flag_is_parsed():
    assert parse_args(["-a", "--include-hidden-topics"]).include_hidden_topics
    assert not parse_args(["-a"]).include_hidden_topics


def test_exclusions_subtract_from_all_topics():
    args = parse_args(["-a", "--exclude-regex", DISPLAY_TOPIC_REGEX, "--exclude-topics", "/rosout", "/tf"])
    left_out = [name for name in ("/hdd/measurement", display_topic("/hdd/measurement"), "/rosout", "/tf",
                                  "/tf_static", "/x/hdd/display/y")
                if excluded(name, args.exclude_topics, args.exclude_pattern)]
    assert left_out == ["/hdd/_display/measurement", "/rosout", "/tf"]
    assert parse_args(["-a", "-x", "state$"]).exclude_pattern.search("/hdd/plant_state")  # anywhere, as rosbag2
    assert not excluded("/hdd/plant_state", [], parse_args(["-a"]).exclude_pattern)


def test_a_bad_exclude_regex_is_refused_with_the_reason(capsys):
    with pytest.raises(SystemExit) as exc:
        parse_args(["-a", "--exclude-regex", "([unclosed"])
    assert exc.value.code == 2
    assert "--exclude-regex '([unclosed'" in capsys.readouterr().err


def test_the_feedback_message_definition_parses_to_goal_id_and_feedback():
    type_name = "hdd_interfaces/action/Seek_FeedbackMessage"
    defs = parse_definition(type_name, action_message_definition(type_name))
    assert [f.name for f in defs[type_name]] == ["goal_id", "feedback"]
    feedback = defs[defs[type_name][1].base]
    assert [f.name for f in feedback] == ["sample", "mode", "track_error", "velocity"]
    assert [(f.base, f.array_size) for f in defs[defs[type_name][0].base]] == [("uint8", 16)]
    # The class the recorder subscribes with: rosidl puts it under Seek.Impl.
    assert message_class(type_name).__name__ == "Seek_FeedbackMessage"
    goal = parse_definition("hdd_interfaces/action/Seek_Goal",
                            action_message_definition("hdd_interfaces/action/Seek_Goal"))
    assert [f.name for f in goal["hdd_interfaces/action/Seek_Goal"]] == ["target_track", "target_position",
                                                                         "use_position"]


@pytest.mark.parametrize(("type_name", "reason"), [("hdd_interfaces/msg/Measurement", "not an action type"),
                                                   ("hdd_interfaces/action/Seek_Other", "not a goal"),
                                                   ("hdd_interfaces/action/Nope_Goal", "no .action definition")])
def test_other_types_are_refused_with_a_reason(type_name, reason):
    with pytest.raises(MessageDefinitionError, match=reason):
        action_message_definition(type_name)
