"""RIHS01 type hashes (REP 2011) computed from parsed .msg definitions, without ROS.

Same algorithm as rosidl_generator_type_description: a JSON type description (fields with
``type_id``/``capacity``/``string_capacity``/``nested_type_name``, referenced types sorted by
name, no default values), SHA-256 of its compact dump, prefixed ``RIHS01_``.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from .msgdefs import Field, parse_definition

# type_description_interfaces/msg/FieldType ids; .msg 'char' is uint8 and 'byte' is octet.
_TYPE_IDS = {
    "int8": 2, "uint8": 3, "char": 3, "int16": 4, "uint16": 5, "int32": 6, "uint32": 7,
    "int64": 8, "uint64": 9, "float32": 10, "float64": 11, "bool": 15, "byte": 16,
    "string": 17, "wstring": 18,
}
_BOUNDED = {"string": 21, "wstring": 22}
_ARRAY, _BOUNDED_SEQ, _UNBOUNDED_SEQ = 48, 96, 144


def _field_description(field: Field) -> dict[str, Any]:
    if field.is_primitive:
        tid = _BOUNDED[field.base] if field.string_bound else _TYPE_IDS[field.base]
        nested = ""
    else:
        tid, nested = 1, field.base
    capacity = 0
    if field.array_size is not None and not field.is_sequence:
        tid, capacity = tid + _ARRAY, field.array_size
    elif field.is_sequence and field.array_size:
        tid, capacity = tid + _BOUNDED_SEQ, field.array_size
    elif field.is_sequence:
        tid += _UNBOUNDED_SEQ
    return {
        "name": field.name,
        "type": {
            "type_id": tid,
            "capacity": capacity,
            "string_capacity": field.string_bound,
            "nested_type_name": nested,
        },
    }


def _type_description(name: str, fields: list[Field]) -> dict[str, Any]:
    # rosidl gives empty messages a placeholder member
    described = fields or [Field("structure_needs_at_least_one_member", "uint8")]
    return {"type_name": name, "fields": [_field_description(f) for f in described]}


def type_hash(type_name: str, schema_text: str) -> str:
    """RIHS01 hash of ``type_name`` given its complete ``ros2msg`` definition text."""
    defs = parse_definition(type_name, schema_text)
    root = next(iter(defs))
    referenced: dict[str, list[Field]] = {}

    def collect(name: str) -> None:
        for field in defs[name]:
            if not field.is_primitive and field.base not in referenced:
                referenced[field.base] = defs[field.base]
                collect(field.base)

    collect(root)
    doc = {
        "type_description": _type_description(root, defs[root]),
        "referenced_type_descriptions": [
            _type_description(n, referenced[n]) for n in sorted(referenced) if n != root
        ],
    }
    text = json.dumps(doc, separators=(", ", ": "))
    return "RIHS01_" + hashlib.sha256(text.encode("utf-8")).hexdigest()
