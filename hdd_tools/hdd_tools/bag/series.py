"""``read_series``: a bag's topics as numpy columns, decoded from the definitions in the bag."""

from __future__ import annotations

import os
from collections.abc import Collection, Iterator, Mapping

import numpy as np

from .cdr import CdrError, Columns, decode_columns
from .msgdefs import full_type_name, parse_definition
from ._mcapscan import ChannelMessages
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


class TopicDecoder:
    """Decodes one topic's messages, a chunk at a time, into numpy columns (the fields of its definition in the
    bag, dotted names for nested ones), plus ``t`` in seconds from a Time ``stamp`` and ``log_time`` /
    ``publish_time`` in ns. ``fields``: keep these columns only (log_time and publish_time only if named)."""

    def __init__(self, bag: Bag, topic: str, fields: Collection[str] | None = None) -> None:
        info = bag.topics[topic]
        self.type_name = full_type_name(info.type)
        self.defs = parse_definition(self.type_name, info.schema_text)
        self.fields = fields
        self.keep = None if fields is None else {*fields, *(STAMP_FIELDS if "t" in fields else ())}
        stamp = next((f for f in self.defs[self.type_name] if f.name == "stamp"), None)
        self.stamped = stamp is not None and stamp.base == TIME_TYPE and stamp.array_size is None and (
            fields is None or "t" in fields)

    def decode(self, raw: ChannelMessages | None) -> Columns:
        """The columns of ``raw``'s messages (None: of no message, with their dtypes)."""
        cols = decode_columns(self.type_name, self.defs, [] if raw is None else raw.data)
        if self.keep is not None:
            cols = {k: v for k, v in cols.items() if k in self.keep}
        if self.stamped:
            cols["t"] = cols["stamp.sec"].astype(np.float64) + cols["stamp.nanosec"] * 1e-9
        if self.fields is not None:
            cols = {k: v for k, v in cols.items() if k in self.fields}
        for name in ("log_time", "publish_time"):
            if self.fields is None or name in self.fields:
                times = [] if raw is None else getattr(raw, name + "s")
                cols[name] = np.asarray(times, dtype=np.int64)
        return cols


def topic_series(bag: Bag, topic: str, fields: Collection[str] | None = None) -> Columns:
    """Decode one topic: every field (dotted names for nested ones), plus ``t`` in seconds
    from ``stamp`` when the type has a Time stamp, and ``log_time``/``publish_time`` in ns.

    Decoded chunk by chunk: the bag's messages are never all in memory as Python objects, only one chunk's and
    the columns. ``fields``: keep these columns only (log_time and publish_time included only if named), each
    chunk's others dropped once decoded, so a long run's scoring holds the columns it uses."""
    decoder = TopicDecoder(bag, topic, fields)
    parts = [decoder.decode(raw) for raw in bag.iter_chunks(topic)]
    if not parts:
        return decoder.decode(None)
    if len(parts) == 1:
        return parts[0]
    return {name: _concatenate([p.pop(name) for p in parts]) for name in list(parts[0])}


def iter_row_blocks(bag: Bag, fields: Mapping[str, Collection[str] | None]) -> Iterator[tuple[int, dict[str, Columns]]]:
    """The topics of ``fields`` ({topic: columns to keep}, as topic_series) decoded in one pass over the bag, chunk
    by chunk: ``(first row, {topic: columns})`` blocks that hold the same rows (the same message indices) of every
    topic, in file order. Rows past the end of the shortest topic are not yielded."""
    decoders = {topic: TopicDecoder(bag, topic, wanted) for topic, wanted in fields.items()}
    pending: dict[str, list[Columns]] = {topic: [] for topic in decoders}
    lengths = dict.fromkeys(decoders, 0)
    row = 0
    for chunk in bag.iter_topic_chunks(decoders):
        for topic, raw in chunk.items():
            pending[topic].append(decoders[topic].decode(raw))
            lengths[topic] += len(raw.data)
        ready = min(lengths.values())
        if ready == 0:
            continue
        block: dict[str, Columns] = {}
        for topic, parts in pending.items():
            cols = parts[0] if len(parts) == 1 else {k: _concatenate([p[k] for p in parts]) for k in parts[0]}
            block[topic] = {k: v[:ready] for k, v in cols.items()}
            rest = {k: v[ready:] for k, v in cols.items()}
            lengths[topic] -= ready
            pending[topic] = [rest] if lengths[topic] else []
        yield row, block
        row += ready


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
