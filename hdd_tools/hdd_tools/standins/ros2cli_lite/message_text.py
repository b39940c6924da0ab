"""Messages as text, as `ros2 topic echo` prints them (rosidl_runtime_py.convert, which has no wheel here):
YAML of an ordered mapping of the fields (sequences and strings truncated after --truncate-length), or one CSV line
of every recursive field. No rclpy import.
"""
from __future__ import annotations

import array
import sys
from collections import OrderedDict
from typing import Any

import yaml

DEFAULT_TRUNCATE_LENGTH = 128


def _is_message(value: Any) -> bool:
    return hasattr(value, "get_fields_and_field_types")


def _is_sequence(value: Any) -> bool:
    return isinstance(value, (list, tuple, array.array)) or type(value).__name__ == "ndarray"


def _plain(value: Any) -> Any:
    """A numpy scalar as the Python number it holds; anything else unchanged."""
    item = getattr(value, "item", None)
    return item() if callable(item) and not isinstance(value, (bytes, str)) else value


def convert_value(value: Any, truncate_length: int | None = None) -> Any:
    """A field value as YAML-ready Python data (nested messages as ordered mappings)."""
    if isinstance(value, bytes):
        cut = truncate_length is not None and len(value) > truncate_length
        text = "".join(chr(c) for c in (value[:truncate_length] if cut else value))
        return text + "..." if cut else text
    if isinstance(value, str):
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + "..."
        return value
    if _is_sequence(value):
        kind = tuple if isinstance(value, tuple) else list
        items = list(value)
        if truncate_length is not None and len(items) > truncate_length:
            return kind([convert_value(v, truncate_length) for v in items[:truncate_length]] + ["..."])
        return kind(convert_value(v, truncate_length) for v in items)
    if _is_message(value):
        return message_to_ordereddict(value, truncate_length)
    return _plain(value)


def message_to_ordereddict(msg: Any, truncate_length: int | None = None) -> OrderedDict:
    """The fields in their .msg order."""
    return OrderedDict((name, convert_value(getattr(msg, name), truncate_length))
                       for name in msg.get_fields_and_field_types())


class _OrderedDumper(yaml.SafeDumper):
    pass


_OrderedDumper.add_representer(
    OrderedDict, lambda dumper, data: dumper.represent_mapping("tag:yaml.org,2002:map", data.items()))
_OrderedDumper.add_representer(tuple, lambda dumper, data: dumper.represent_list(data))


def message_to_yaml(msg: Any, truncate_length: int | None = DEFAULT_TRUNCATE_LENGTH,
                    flow_style: bool = False) -> str:
    """YAML of a message (or of a field value, for --field), ending with a newline."""
    data = message_to_ordereddict(msg, truncate_length) if _is_message(msg) else convert_value(msg, truncate_length)
    return yaml.dump(data, Dumper=_OrderedDumper, allow_unicode=True, width=sys.maxsize,
                     default_flow_style=flow_style)


def message_to_csv(msg: Any, truncate_length: int | None = DEFAULT_TRUNCATE_LENGTH) -> str:
    """Every recursive field, comma-separated, in .msg order."""

    def text(value: Any) -> str:
        if _is_sequence(value):
            parts = []
            for i, item in enumerate(value):
                if truncate_length is not None and i >= truncate_length:
                    parts.append("...")
                    break
                parts.append(text(item))
            return ",".join(parts)
        if _is_message(value):
            return message_to_csv(value, truncate_length)
        if isinstance(value, (bytes, str)) and truncate_length is not None and len(value) > truncate_length:
            value = value[:truncate_length] + (b"..." if isinstance(value, bytes) else "...")
        return str(_plain(value))

    if not _is_message(msg):
        return text(msg)
    return ",".join(text(getattr(msg, name)) for name in msg.get_fields_and_field_types())
