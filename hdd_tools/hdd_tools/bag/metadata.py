"""rosbag2 metadata: QoS profiles (v9 enum strings) and the ``metadata.yaml`` document (v9)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import yaml

METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
INFINITE = {"sec": 9223372036, "nsec": 854775807}  # rmw's "infinite" duration as rosbag2 dumps it

# v8 and older stored integer enums; map them so callers may pass either form.
_ENUMS: dict[str, dict[int, str]] = {
    "history": {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"},
    "reliability": {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown"},
    "durability": {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown"},
    "liveliness": {0: "system_default", 1: "automatic", 3: "manual_by_topic", 4: "unknown"},
}
_QOS_KEYS = (
    "history", "depth", "reliability", "durability", "deadline", "lifespan", "liveliness",
    "liveliness_lease_duration", "avoid_ros_namespace_conventions",
)


def qos_profile(
    depth: int = 10,
    reliability: str = "reliable",
    durability: str = "volatile",
    history: str = "keep_last",
) -> dict[str, Any]:
    """A complete QoS profile map in rosbag2's v9 key order (defaults: rclpy's default QoS)."""
    return normalize_qos(
        {"history": history, "depth": depth, "reliability": reliability, "durability": durability}
    )


def normalize_qos(profile: Mapping[str, Any]) -> dict[str, Any]:
    """Fill missing keys with rosbag2's defaults, turn integer enums into v9 strings, order keys."""
    out: dict[str, Any] = {
        "history": "keep_last", "depth": 10, "reliability": "reliable", "durability": "volatile",
        "deadline": dict(INFINITE), "lifespan": dict(INFINITE), "liveliness": "automatic",
        "liveliness_lease_duration": dict(INFINITE), "avoid_ros_namespace_conventions": False,
    }
    for key, value in profile.items():
        if key in _ENUMS and isinstance(value, int):
            value = _ENUMS[key][value]
        out[key] = value
    return {k: out[k] for k in _QOS_KEYS} | {k: v for k, v in out.items() if k not in _QOS_KEYS}


def dump_qos_profiles(profiles: list[Mapping[str, Any]]) -> str:
    """The YAML string rosbag2 stores in the MCAP channel's ``offered_qos_profiles``."""
    if not profiles:
        return ""
    return yaml.safe_dump(
        [normalize_qos(p) for p in profiles], sort_keys=False, default_flow_style=False
    )


def load_qos_profiles(value: str | list[Any] | None) -> list[dict[str, Any]]:
    """Parse ``offered_qos_profiles`` whether stored as a YAML string (v8-) or a list (v9)."""
    if not value:
        return []
    loaded = yaml.safe_load(value) if isinstance(value, str) else value
    return [normalize_qos(p) for p in loaded or []]


@dataclass
class TopicRecord:
    """One topic of the bag as metadata.yaml describes it."""

    name: str
    type: str
    serialization_format: str = "cdr"
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0


def build_metadata(
    relative_file: str,
    topics: list[TopicRecord],
    starting_time_ns: int,
    duration_ns: int,
    custom_data: Mapping[str, str],
    compression_format: str = "",
    compression_mode: str = "",
) -> dict[str, Any]:
    """The full v9 ``rosbag2_bagfile_information`` document for a one-file MCAP bag."""
    message_count = sum(t.message_count for t in topics)
    return {
        "rosbag2_bagfile_information": {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration_ns},
            "starting_time": {"nanoseconds_since_epoch": starting_time_ns},
            "message_count": message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": t.serialization_format,
                        "offered_qos_profiles": [normalize_qos(p) for p in t.offered_qos_profiles],
                        "type_description_hash": t.type_description_hash,
                    },
                    "message_count": t.message_count,
                }
                for t in topics
            ],
            "compression_format": compression_format,
            "compression_mode": compression_mode,
            "relative_file_paths": [relative_file],
            "files": [
                {
                    "path": relative_file,
                    "starting_time": {"nanoseconds_since_epoch": starting_time_ns},
                    "duration": {"nanoseconds": duration_ns},
                    "message_count": message_count,
                }
            ],
            "custom_data": {str(k): str(v) for k, v in custom_data.items()},
            "ros_distro": ROS_DISTRO,
        }
    }


def dump_metadata(doc: Mapping[str, Any]) -> str:
    """Serialise a metadata document as YAML (block style, keys in rosbag2's order)."""
    return yaml.safe_dump(dict(doc), sort_keys=False, default_flow_style=False)


def parse_metadata(text: str) -> dict[str, Any]:
    """Parse metadata.yaml text and return the inner ``rosbag2_bagfile_information`` map."""
    doc = yaml.safe_load(text)
    if not isinstance(doc, dict) or "rosbag2_bagfile_information" not in doc:
        raise ValueError("no rosbag2_bagfile_information")
    info = doc["rosbag2_bagfile_information"]
    if not isinstance(info, dict):
        raise ValueError("bad rosbag2_bagfile_information")
    return info
