"""Message definitions: rosbag2's schema text layout, .msg parsing and RIHS01 hashes."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

from hdd_tools.bag.errors import MessageDefinitionError
from hdd_tools.bag.msgdefs import SEPARATOR, message_definition, parse_definition, parse_msg
from hdd_tools.bag.typehash import type_hash

MSG_PATHS = [Path(__file__).resolve().parents[2] / "hdd_interfaces"]


def _prefix(tmp_path: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = tmp_path / "share" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return tmp_path


def test_rosbag2_dependent_case(tmp_path: Path) -> None:
    prefix = _prefix(tmp_path, {"pkg/msg/BasicMsg.msg": "float32 c\n",
                                "pkg/msg/Dependent.msg": "pkg/BasicMsg b\n"})
    expected = "pkg/BasicMsg b\n\n" + "=" * 80 + "\nMSG: pkg/BasicMsg\nfloat32 c\n"
    assert message_definition("pkg/msg/Dependent", [prefix]) == expected


def test_same_package_and_depth_first_sorted(tmp_path: Path) -> None:
    prefix = _prefix(tmp_path, {
        "pkg/msg/A.msg": "C c\npkg/B b\n",
        "pkg/msg/B.msg": "pkg/D[] d\n",
        "pkg/msg/C.msg": "int8 x\n",
        "pkg/msg/D.msg": "pkg/C[<=2] again\n",
    })
    text = message_definition("pkg/msg/A", [prefix])
    headers = [line for line in text.splitlines() if line.startswith("MSG: ")]
    # sorted deps of A are pkg/B, pkg/C; B's dep D comes right after B; C appears once
    assert headers == ["MSG: pkg/B", "MSG: pkg/D", "MSG: pkg/C"]
    assert text.count(SEPARATOR) == 3


def test_controller_state_includes_time() -> None:
    text = message_definition("hdd_interfaces/msg/ControllerState", MSG_PATHS)
    root = (MSG_PATHS[0] / "msg" / "ControllerState.msg").read_text()
    assert text.startswith(root)
    assert f"\n{SEPARATOR}\nMSG: builtin_interfaces/Time\n" in text
    assert text.rstrip().endswith("uint32 nanosec")


def test_missing_definition_raises(tmp_path: Path) -> None:
    with pytest.raises(MessageDefinitionError):
        message_definition("nopkg/msg/Nothing", [tmp_path])


def test_parse_field_forms() -> None:
    fields = parse_msg(
        "# comment line\n"
        "float64[] a   # trailing comment\n"
        "uint8[4] b\n"
        "string<=10 c\n"
        "int32 X=5\n"
        'string S="a#b"\n'
        "int32[<=3] d\n"
        "Time stamp\n"
        "builtin_interfaces/Time t2\n"
        "float32 with_default 1.5\n",
        "pkg",
    )
    got = {f.name: (f.base, f.array_size, f.is_sequence, f.string_bound) for f in fields}
    assert got == {
        "a": ("float64", 0, True, 0),
        "b": ("uint8", 4, False, 0),
        "c": ("string", None, False, 10),
        "d": ("int32", 3, True, 0),
        "stamp": ("pkg/msg/Time", None, False, 0),
        "t2": ("builtin_interfaces/msg/Time", None, False, 0),
        "with_default": ("float32", None, False, 0),
    }


def test_parse_definition_splits_sections() -> None:
    text = message_definition("hdd_interfaces/msg/Measurement", MSG_PATHS)
    defs = parse_definition("hdd_interfaces/msg/Measurement", text)
    assert list(defs) == ["hdd_interfaces/msg/Measurement", "builtin_interfaces/msg/Time"]
    assert [f.name for f in defs["hdd_interfaces/msg/Measurement"]] == [
        "stamp", "sample", "sample_time", "y"]


def test_type_hash_matches_ros() -> None:
    share = Path(sys.prefix) / "share" / "builtin_interfaces" / "msg"
    official = json.loads((share / "Time.json").read_text())["type_hashes"][0]["hash_string"]
    text = message_definition("builtin_interfaces/msg/Time")
    assert type_hash("builtin_interfaces/msg/Time", text) == official


@pytest.mark.parametrize("name", ["Measurement", "VcmCommand", "PlantState", "ControllerState"])
def test_type_hash_matches_rosbags(name: str) -> None:
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    typ = f"hdd_interfaces/msg/{name}"
    text = message_definition(typ, MSG_PATHS)
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, typ))
    assert type_hash(typ, text) == store.hash_rihs01(typ)
