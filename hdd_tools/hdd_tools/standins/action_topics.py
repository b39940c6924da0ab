"""Which topics a recording takes, as rosbag2 Jazzy (0.26) decides, and the definitions of actions' hidden topics.

rosbag2 Jazzy (rosbag2_transport/src/rosbag2_transport/topic_filter.cpp, ros2bag/verb/record.py):
- a topic is *hidden* when any of its name's tokens starts with '_' (as rclpy's topic_or_service_is_hidden);
- hidden topics are recorded only with ``--include-hidden-topics``, whether they were asked for by ``-a`` or by
  name (the check comes after the name and type filters; rosbag2 warns once "Hidden topics are not recorded.
  Enable them with --include-hidden-topics");
- an action ``/a`` shows on the graph as the topics ``/a/_action/feedback`` (``pkg/action/A_FeedbackMessage``)
  and ``/a/_action/status`` (``action_msgs/msg/GoalStatusArray``) plus its goal, result and cancel *services*,
  which Jazzy records only as service events (``/_service_event``, when introspection is on: rclpy 7.1's action
  server has none); Jazzy has no action recording of its own (``--all-actions`` came later).
- service event topics (``.../_service_event``) are services to rosbag2, not topics; this recorder records topics
  only and leaves them out.

One deviation: rosbag2 Jazzy cannot resolve the type name ``pkg/action/A_FeedbackMessage`` (its type search knows
``msg/`` and ``srv/`` only) and writes an empty definition of encoding "unknown", which no reader can decode. Here
the definition is built from the ``.action`` file, in ros2msg form (the message rosidl generates: the goal id and
the feedback section), so that the bag's feedback is readable (ours; rosbags, which also checks it against the
recorded RIHS01 type hash).
"""
from __future__ import annotations

import os
import re
from collections.abc import Sequence

from hdd_tools.bag.msgdefs import (SEPARATOR, MessageDefinitionError, default_search_prefixes, message_definition,
                                   parse_dependencies, split_type_name)
from hdd_tools.standins.topic_names import is_service_event_topic, topic_is_hidden

__all__ = ["HIDDEN_TOPICS_WARNING", "action_message_definition", "excluded", "is_service_event_topic", "message_class",
           "topic_is_hidden", "wanted"]

HIDDEN_TOPICS_WARNING = "Hidden topics are not recorded. Enable them with --include-hidden-topics"
GOAL_ID_TYPE = "unique_identifier_msgs/msg/UUID"
ACTION_SECTIONS = {"_Goal": 0, "_Result": 1, "_Feedback": 2}


def wanted(name: str, topics: set[str], include_hidden: bool) -> bool:
    """Whether a recording of ``topics`` (empty: ``-a``) takes topic ``name``."""
    if is_service_event_topic(name):
        return False
    if topics and name not in topics:
        return False
    return include_hidden or not topic_is_hidden(name)


def excluded(name: str, topics: list[str], pattern: re.Pattern | None) -> bool:
    """Whether ``--exclude-topics`` / ``--exclude-regex`` (a match anywhere in the name, as rosbag2's
    regex_search) leave topic ``name`` out."""
    return name in topics or (pattern is not None and pattern.search(name) is not None)


def message_class(type_name: str) -> type:
    """The Python class of ``pkg/msg/T``, ``pkg/T`` or an action's ``pkg/action/A_Goal|_Result|_Feedback|
    _FeedbackMessage`` (rosidl puts the last under ``A.Impl``). ImportError or AttributeError when there is none."""
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ImportError(f"malformed type name {type_name!r}")
    package, namespace, name = parts
    module = __import__(f"{package}.{namespace}", fromlist=["_"])
    if namespace == "action":
        for suffix, owner, attr in (("_FeedbackMessage", "Impl", "FeedbackMessage"), ("_Goal", "", "Goal"),
                                    ("_Result", "", "Result"), ("_Feedback", "", "Feedback")):
            if name.endswith(suffix):
                cls = getattr(module, name[: -len(suffix)])
                return getattr(getattr(cls, owner) if owner else cls, attr)
    return getattr(module, name)


def _action_file(package: str, action: str, extra_paths: Sequence[str | os.PathLike[str]]) -> str:
    for root in default_search_prefixes(extra_paths):
        for candidate in (root / "share" / package / "action" / f"{action}.action",
                          root / package / "action" / f"{action}.action"):
            if candidate.is_file():
                return candidate.read_text(encoding="utf-8")
    raise MessageDefinitionError(f"no .action definition found for {package}/action/{action}")


def action_message_definition(type_name: str, extra_paths: Sequence[str | os.PathLike[str]] = ()) -> str:
    """The ros2msg definition of an action's message type ``pkg/action/A_Goal|_Result|_Feedback|_FeedbackMessage``
    (MessageDefinitionError for another type)."""
    package, namespace, name = split_type_name(type_name)
    if namespace != "action":
        raise MessageDefinitionError(f"{type_name} is not an action type")
    if name.endswith("_FeedbackMessage"):
        # Full pkg/action/... names: the type hash readers compute from this text (rosbags checks it) then equals
        # the publisher's RIHS01 hash. (mcap_ros2's rosidl .msg parser refuses any action message type name: its
        # name rule allows no '_'.)
        action = name[: -len("_FeedbackMessage")]
        feedback = f"{package}/action/{action}_Feedback"
        root = f"{GOAL_ID_TYPE} goal_id\n{feedback} feedback\n"
        sections = {feedback: action_message_definition(feedback, extra_paths),
                    GOAL_ID_TYPE: message_definition(GOAL_ID_TYPE, extra_paths)}
        return root + "".join(f"{SEPARATOR}\nMSG: {dep}\n{text}\n" for dep, text in sections.items()).rstrip("\n")
    suffix = next((s for s in ACTION_SECTIONS if name.endswith(s)), None)
    if suffix is None:
        raise MessageDefinitionError(f"{type_name}: not a goal, result, feedback or feedback message type")
    parts = _action_file(package, name[: -len(suffix)], extra_paths).split("\n---")
    text = parts[ACTION_SECTIONS[suffix]].lstrip("\n") if len(parts) == 3 else ""
    if len(parts) != 3:
        raise MessageDefinitionError(f"{type_name}: the .action file does not have three sections")
    for dep in parse_dependencies(text, package):
        text += f"\n{SEPARATOR}\nMSG: {dep}\n" + message_definition(dep, extra_paths)
    return text
