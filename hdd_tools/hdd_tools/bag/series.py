"""``read_series``: a bag's topics as numpy columns, decoded from the definitions in the bag."""

from __future__ import annotations

import os
from collections.abc import Collection, Mapping

import numpy as np

from .cdr import CdrError, Columns, decode_columns
from .msgdefs import full_type_name, parse_definition
from .reader import Bag, open_bag

TIME_TYPE = "builtin_interfaces/msg/Time"
STAMP_FIELDS = ("stamp.sec", "stamp.nanosec")


def _concatenate(arrays: list[np.ndarray]) -> np.ndarray:
    """The columns of consecutive chunks as one: a sequence field whose widths or types differ between chunks is
    ragged over the whole topic, padded with NaN to the longest as decode_columns pads it."""
    if arrays[0].ndim == 2 and len({(a.shape[1], a.dtype) for a in arrays}) > 1:
        width = max(a.shape[1] for a in arrays)
        out = np.full((sum(a.shape[0] for a in arrays), width), np.nan)
        row = 0
        for a in arrays:
            out[row:row + a.shape[0], :a.shape[1]] = a
            row += a.shape[0]
        return out
    return np.concatenate(arrays)


def topic_series(bag: Bag, topic: str, fields: Collection[str] | None = None) -> Columns:
    """Decode one topic: every field (dotted names for nested ones), plus ``t`` in seconds
    from ``stamp`` when the type has a Time stamp, and ``log_time``/``publish_time`` in ns.

    Decoded chunk by chunk: the bag's messages are never all in memory as Python objects, only one chunk's and
    the columns. ``fields``: keep these columns only (log_time and publish_time included only if named), each
    chunk's others dropped once decoded, so a long run's scoring holds the columns it uses."""
    info = bag.topics[topic]
    type_name = full_type_name(info.type)
    defs = parse_definition(type_name, info.schema_text)
    parts: list[Columns] = []
    log_times: list[np.ndarray] = []
    publish_times: list[np.ndarray] = []
    keep = None if fields is None else {*fields, *(STAMP_FIELDS if "t" in fields else ())}
    for raw in bag.iter_chunks(topic):
        part = decode_columns(type_name, defs, raw.data)
        parts.append(part if keep is None else {k: v for k, v in part.items() if k in keep})
        log_times.append(np.asarray(raw.log_times, dtype=np.int64))
        publish_times.append(np.asarray(raw.publish_times, dtype=np.int64))
    if not parts:
        cols = decode_columns(type_name, defs, [])
        if keep is not None:
            cols = {k: v for k, v in cols.items() if k in keep}
    elif len(parts) == 1:
        cols = parts[0]
    else:
        cols = {name: _concatenate([p[name] for p in parts]) for name in parts[0]}
    del parts
    stamp = next((f for f in defs[type_name] if f.name == "stamp"), None)
    if stamp is not None and stamp.base == TIME_TYPE and stamp.array_size is None:
        cols["t"] = cols["stamp.sec"].astype(np.float64) + cols["stamp.nanosec"] * 1e-9
    if fields is not None:
        cols = {k: v for k, v in cols.items() if k in fields}
    for name, times in (("log_time", log_times), ("publish_time", publish_times)):
        if fields is None or name in fields:
            cols[name] = np.concatenate(times) if times else np.zeros(0, dtype=np.int64)
    return cols


def read_series(
    bag: Bag | str | os.PathLike[str], topics: list[str] | None = None,
    fields: Mapping[str, Collection[str]] | None = None,
) -> dict[str, Columns]:
    """Decode the topics of ``bag`` (an opened Bag or a path) into ``{topic: {field: array}}``.

    Rows are in recording (file) order, which for our lock-step loop is sample order. Topics whose
    schema is not ``ros2msg`` are skipped; with ``topics=None``, so are topics the fast decoder
    cannot handle (arrays of messages, e.g. /parameter_events), while a named one raises CdrError.
    ``fields``: {topic: the columns to keep} (topic_series; a topic not in it keeps all)."""
    opened = bag if isinstance(bag, Bag) else open_bag(bag)
    names = topics if topics is not None else list(opened.topics)
    out: dict[str, Columns] = {}
    for name in names:
        if name not in opened.topics or opened.topics[name].schema_encoding != "ros2msg":
            continue
        try:
            out[name] = topic_series(opened, name, None if fields is None else fields.get(name))
        except CdrError:
            if topics is not None:
                raise
    return out
