"""``read_series``: a bag's topics as numpy columns, decoded from the definitions in the bag."""

from __future__ import annotations

import os

import numpy as np

from .cdr import CdrError, Columns, decode_columns
from .msgdefs import full_type_name, parse_definition
from .reader import Bag, open_bag

TIME_TYPE = "builtin_interfaces/msg/Time"


def topic_series(bag: Bag, topic: str) -> Columns:
    """Decode one topic: every field (dotted names for nested ones), plus ``t`` in seconds
    from ``stamp`` when the type has a Time stamp, and ``log_time``/``publish_time`` in ns."""
    info = bag.topics[topic]
    type_name = full_type_name(info.type)
    defs = parse_definition(type_name, info.schema_text)
    raw = bag.raw(topic)
    cols = decode_columns(type_name, defs, raw.data)
    stamp = next((f for f in defs[type_name] if f.name == "stamp"), None)
    if stamp is not None and stamp.base == TIME_TYPE and stamp.array_size is None:
        cols["t"] = cols["stamp.sec"].astype(np.float64) + cols["stamp.nanosec"] * 1e-9
    cols["log_time"] = np.asarray(raw.log_times, dtype=np.int64)
    cols["publish_time"] = np.asarray(raw.publish_times, dtype=np.int64)
    return cols


def read_series(
    bag: Bag | str | os.PathLike[str], topics: list[str] | None = None
) -> dict[str, Columns]:
    """Decode the topics of ``bag`` (an opened Bag or a path) into ``{topic: {field: array}}``.

    Rows are in recording (file) order, which for our lock-step loop is sample order. Topics whose
    schema is not ``ros2msg`` are skipped; with ``topics=None``, so are topics the fast decoder
    cannot handle (arrays of messages, e.g. /parameter_events), while a named one raises CdrError."""
    opened = bag if isinstance(bag, Bag) else open_bag(bag)
    names = topics if topics is not None else list(opened.topics)
    out: dict[str, Columns] = {}
    for name in names:
        if name not in opened.topics or opened.topics[name].schema_encoding != "ros2msg":
            continue
        try:
            out[name] = topic_series(opened, name)
        except CdrError:
            if topics is not None:
                raise
    return out
