"""The channels of the live view: the loop topics as a ROS 2 engineer's Foxglove expects them (no rclpy).

Each loop topic is advertised with its ROS type name, schema encoding ``ros2msg`` (the full .msg text with its
dependencies, exactly what rosbag2 stores in an MCAP bag) and message encoding ``cdr``, as foxglove_bridge does.
Why CDR and not JSON: the bytes received from DDS are forwarded untouched (no decode/encode per message, so the
live view costs the loop as little as possible, and a client sees exactly what the bag holds), and Foxglove and
PlotJuggler decode ros2msg/cdr natively, showing the real field names and types. The plot page gets its own small
JSON channel (PLOT_TOPIC) instead, so that a browser needs no CDR decoder.

Each channel carries the loop topic's name and type, and is fed from the topic's display mirror
(hdd_common.display: /hdd/_display/<name>, the same bytes at the nodes' display_rate), never from the loop topic:
a reader of a loop topic would cost the loop a delivery at every sample.
"""
from __future__ import annotations

from dataclasses import dataclass

from hdd_common import topics
from hdd_tools.bag import message_definition

ROS2MSG = "ros2msg"
CDR = "cdr"

# topic -> ROS type, for every topic the live view streams
LOOP_TYPES: dict[str, str] = {
    topics.MEASUREMENT: "hdd_interfaces/msg/Measurement",
    topics.COMMAND: "hdd_interfaces/msg/VcmCommand",
    topics.PLANT_STATE: "hdd_interfaces/msg/PlantState",
    topics.CONTROLLER_STATE: "hdd_interfaces/msg/ControllerState",
}

# The plot page's channel: batches of decimated (t, r, y, e, u) from /hdd/controller_state.
PLOT_TOPIC = "/live_view/loop_plot"
PLOT_SCHEMA: dict = {
    "type": "object",
    "title": "hdd_live_view/LoopPlotBatch",
    "description": "Decimated samples of the loop: simulated time [s], reference r = qd [m], measurement y [m], "
                   "tracking error e = e1 = qd - y [m], saturated command u [V].",
    "properties": {name: {"type": "array", "items": {"type": "number"}} for name in ("t", "r", "y", "e", "u")}
                  | {"sample": {"type": "array", "items": {"type": "integer"}}},
    "required": ["sample", "t", "r", "y", "e", "u"],
}


@dataclass(frozen=True)
class ChannelSpec:
    """What one Foxglove channel is advertised with."""

    topic: str
    schema_name: str
    schema_encoding: str
    schema_text: str
    message_encoding: str


def loop_channel_specs(topic_names: list[str] | None = None) -> list[ChannelSpec]:
    """ChannelSpecs of the given loop topics (all of LOOP_TYPES by default); raises KeyError naming an unknown one
    and MessageDefinitionError when a .msg file cannot be found."""
    names = list(LOOP_TYPES) if topic_names is None else topic_names
    specs = []
    for name in names:
        if name not in LOOP_TYPES:
            raise KeyError(f"{name} is not a loop topic (choose from {', '.join(LOOP_TYPES)})")
        type_name = LOOP_TYPES[name]
        specs.append(ChannelSpec(name, type_name, ROS2MSG, message_definition(type_name), CDR))
    return specs
