"""hdd_common.ros.wire: hand-written CDR matches rclpy's serialize_message / deserialize_message."""

import itertools
import math
import os
import struct
import subprocess
import sys
from pathlib import Path

import pytest

rclpy_serialization = pytest.importorskip("rclpy.serialization")
from builtin_interfaces.msg import Time
from hdd_interfaces.msg import ControllerState, Measurement, PlantState, VcmCommand
from rosgraph_msgs.msg import Clock

from hdd_common.ros import wire

serialize_message = rclpy_serialization.serialize_message
deserialize_message = rclpy_serialization.deserialize_message

STAMPS = [(0, 0), (0, 999_999_999), (-1, 999_999_999), (2**31 - 1, 999_999_999), (-(2**31), 0), (12, 345)]
SAMPLES = [0, 1, 20_000, 2**32 + 7, 2**63 - 1, 2**63, 2**64 - 1]
FLOATS = [0.0, -0.0, 1.5, -2.5e-9, 5e-5, 1e308, -1.7976931348623157e308, 5e-324, math.nan, math.inf, -math.inf]
WEIGHT_COUNTS = [0, 1, 11, 28]
INPUT_COUNTS = [0, 1, 2, 3, 5]  # VcmCommand.u_inputs: empty, odd and even lengths (8-byte alignment after the uint32)


def floats(start: int, n: int) -> list[float]:
    """n values cycling through FLOATS from position start (every value lands in every field somewhere)."""
    return [FLOATS[(start + i) % len(FLOATS)] for i in range(n)]


def cases(n_floats: int) -> list[tuple[int, int, int, list[float]]]:
    """(sec, nanosec, sample, floats) covering every stamp, sample and float in every position."""
    count = max(len(STAMPS), len(SAMPLES), len(FLOATS))
    return [
        (*STAMPS[i % len(STAMPS)], SAMPLES[i % len(SAMPLES)], floats(i, n_floats)) for i in range(2 * count)
    ]


def same(a: object, b: object) -> bool:
    """Field equality with NaN == NaN and -0.0 != 0.0; sequences element-wise."""
    if isinstance(a, float) or isinstance(b, float):
        if isinstance(a, float) and isinstance(b, float) and math.isnan(a):
            return math.isnan(b)
        return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)
    if isinstance(a, (tuple, list)) or isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and a == b


def assert_same(got: tuple, want: tuple) -> None:
    assert same(tuple(got), tuple(want)), f"\n got  {got}\n want {want}"


def masked(data: bytes, spans: list[tuple[int, int]]) -> bytes:
    """data with the padding spans zeroed (rclpy leaves padding bytes uninitialised)."""
    out = bytearray(data)
    for a, b in spans:
        out[a:b] = bytes(b - a)
    return bytes(out)


def controller_padding(controller_type: str, n: int) -> list[tuple[int, int]]:
    chars_end = 24 + len(controller_type.encode()) + 1
    p = 4 + -(-(chars_end - 4) // 8) * 8
    return [(chars_end, p), (p + 84, p + 88)]


# --- per type: values <-> message objects ----------------------------------------------------------------


def measurement_msg(sec, nanosec, sample, sample_time, y):
    return Measurement(stamp=Time(sec=sec, nanosec=nanosec), sample=sample, sample_time=sample_time, y=y)


def measurement_fields(m):
    return (m.stamp.sec, m.stamp.nanosec, m.sample, m.sample_time, m.y)


def vcm_msg(sec, nanosec, sample, sample_time, u, u_raw, saturated, u_inputs=()):
    return VcmCommand(
        stamp=Time(sec=sec, nanosec=nanosec), sample=sample, sample_time=sample_time, u=u, u_raw=u_raw,
        saturated=saturated, u_inputs=list(u_inputs),
    )


def vcm_fields(m):
    return (m.stamp.sec, m.stamp.nanosec, m.sample, m.sample_time, m.u, m.u_raw, m.saturated, tuple(m.u_inputs))


PLANT_NAMES = ("q", "q_dot", "z", "friction", "w_in", "w_out", "noise", "u_applied")


def plant_msg(sec, nanosec, sample, *values):
    return PlantState(stamp=Time(sec=sec, nanosec=nanosec), sample=sample, **dict(zip(PLANT_NAMES, values)))


def plant_fields(m):
    return (m.stamp.sec, m.stamp.nanosec, m.sample, *(getattr(m, k) for k in PLANT_NAMES))


CS_NAMES = ("qd", "qd_dot", "qd_ddot", "y", "e1", "e1_dot", "e2", "mu", "nn_output", "weight_norm")


def cs_msg(sec, nanosec, sample, controller_type, *rest):
    values, weights, u_raw, u = rest[:10], rest[10], rest[11], rest[12]
    return ControllerState(
        stamp=Time(sec=sec, nanosec=nanosec), sample=sample, controller_type=controller_type,
        weights=list(weights), u_raw=u_raw, u=u, **dict(zip(CS_NAMES, values)),
    )


def cs_fields(m):
    return (
        m.stamp.sec, m.stamp.nanosec, m.sample, m.controller_type, *(getattr(m, k) for k in CS_NAMES),
        tuple(m.weights), m.u_raw, m.u,
    )


def measurement_values():
    return [(s, ns, k, *f) for s, ns, k, f in cases(2)]


def vcm_values():
    out = []
    for i, ((s, ns, k, f), n) in enumerate(zip(cases(3), itertools.cycle(INPUT_COUNTS))):
        out.append((s, ns, k, *f, bool(i % 2), tuple(floats(k % 7, n))))
    return out


def plant_values():
    return [(s, ns, k, *f) for s, ns, k, f in cases(8)]


def cs_values():
    out = []
    kinds = [("pd", 0)] + [("rise_nn", n) for n in WEIGHT_COUNTS] + [("", 0), ("x" * 9, 3), ("vitesse-é", 2)]
    for (s, ns, k, f), (kind, n) in zip(cases(12), itertools.cycle(kinds)):
        weights = tuple(floats(k % 5, n))
        out.append((s, ns, k, kind, *f[:10], weights, f[10], f[11]))
    for (kind, n), (s, ns) in itertools.product(kinds, STAMPS[:2]):  # every kind with plain values too
        out.append((s, ns, 7, kind, *[0.25 * i for i in range(10)], tuple(0.5 * i for i in range(n)), -3.0, 3.0))
    return out


TYPES = {
    "Measurement": (wire.encode_measurement, wire.decode_measurement, measurement_msg, measurement_fields,
                    Measurement, measurement_values, lambda v: []),
    "VcmCommand": (wire.encode_vcm_command, wire.decode_vcm_command_full, vcm_msg, vcm_fields, VcmCommand,
                   vcm_values, lambda v: [(45, 48)]),  # between the bool and len(u_inputs)
    "PlantState": (wire.encode_plant_state, wire.decode_plant_state, plant_msg, plant_fields, PlantState,
                   plant_values, lambda v: []),
    "ControllerState": (wire.encode_controller_state, wire.decode_controller_state, cs_msg, cs_fields,
                        ControllerState, cs_values, lambda v: controller_padding(v[3], len(v[14]))),
    "Clock": (wire.encode_clock, wire.decode_clock,
              lambda sec, nanosec: Clock(clock=Time(sec=sec, nanosec=nanosec)),
              lambda m: (m.clock.sec, m.clock.nanosec), Clock, lambda: list(STAMPS), lambda v: []),
}  # fmt: skip


@pytest.mark.parametrize("name", list(TYPES))
def test_matches_rclpy(name: str) -> None:
    encode, decode, make_msg, fields_of, msg_type, values, padding = TYPES[name]
    for v in values():
        ours = encode(*v)
        theirs = serialize_message(make_msg(*v))
        assert isinstance(ours, bytes)
        spans = padding(v)
        assert len(ours) == len(theirs) and len(ours) % 4 == 0, (v, len(ours), len(theirs))
        assert ours == masked(ours, spans), f"our padding is not zero: {ours.hex()}"
        assert ours == masked(theirs, spans), f"{v}\n ours   {ours.hex()}\n rclpy  {theirs.hex()}"
        assert_same(fields_of(deserialize_message(ours, msg_type)), v)
        assert_same(decode(theirs), v)
        assert_same(decode(ours), v)
        assert_same(wire.decode_or_fallback(theirs, decode, msg_type), v)


def test_hot_decoders() -> None:
    lengths = set()
    for v in vcm_values():
        data = serialize_message(vcm_msg(*v))
        lengths.add(len(data))
        assert_same(wire.decode_vcm_command(data), v[:5])  # (sec, nanosec, sample, sample_time, u)
        assert_same(wire.decode_vcm_command_inputs(data), (*v[:5], v[7]))  # what the plant node applies
    assert lengths == {52 + 8 * n for n in INPUT_COUNTS}
    for v in measurement_values():
        assert_same(wire.decode_measurement(serialize_message(measurement_msg(*v))), v)
    assert wire.decode_measurement_full is wire.decode_measurement


def test_vcm_command_u_inputs_layout() -> None:
    """len(u_inputs) is a uint32 at 48 (aligned to 4 after the bool), its float64s from 52 (8-aligned counted from
    the byte after the header); the commands of a sample keep their order."""
    data = wire.encode_vcm_command(0, 0, 5, 5e-5, 1.0, 2.0, True, (0.25, -0.5, 3.0))
    assert len(data) == 76 and struct.unpack_from("<I3d", data, 48) == (3, 0.25, -0.5, 3.0)
    assert wire.encode_vcm_command(0, 0, 5, 5e-5, 1.0, 2.0, True)[48:] == bytes(4)  # empty: u for the whole sample
    assert tuple(deserialize_message(data, VcmCommand).u_inputs) == (0.25, -0.5, 3.0)


def test_vcm_command_of_the_old_layout_is_refused() -> None:
    """The 48-byte VcmCommand of before u_inputs (and its unpadded 45 bytes) is not this message: refused with a
    reason; a length field that runs past the end is too."""
    old = struct.pack("<IiIQddd?3x", 0x100, 1, 2, 3, 5e-5, 1.0, 1.0, False)
    for data in (old, old[:45]):
        with pytest.raises(ValueError, match=f"VcmCommand: {len(data)} bytes, expected 52 "):
            wire.decode_vcm_command(data)
    good = wire.encode_vcm_command(1, 2, 3, 4.0, 5.0, 6.0, True, (7.0,))
    for n in (2, 2**32 - 1):
        with pytest.raises(ValueError, match=rf"VcmCommand: 60 bytes, expected {52 + 8 * n} \(52 \+ 8 x {n}"):
            wire.decode_vcm_command_full(good[:48] + struct.pack("<I", n) + good[52:])


# --- bad input -------------------------------------------------------------------------------------------

DECODERS = [
    ("Measurement", wire.decode_measurement, wire.encode_measurement(1, 2, 3, 4.0, 5.0)),
    ("VcmCommand", wire.decode_vcm_command, wire.encode_vcm_command(1, 2, 3, 4.0, 5.0, 6.0, True)),
    ("VcmCommand", wire.decode_vcm_command_full, wire.encode_vcm_command(1, 2, 3, 4.0, 5.0, 6.0, True)),
    ("VcmCommand", wire.decode_vcm_command_inputs, wire.encode_vcm_command(1, 2, 3, 4.0, 5.0, 6.0, True, (7.0,) * 3)),
    ("PlantState", wire.decode_plant_state, wire.encode_plant_state(1, 2, 3, *range(8))),
    ("Clock", wire.decode_clock, wire.encode_clock(1, 2)),
    ("ControllerState", wire.decode_controller_state,
     wire.encode_controller_state(1, 2, 3, "rise_nn", *range(10), [1.0, 2.0], 6.0, 7.0)),
]  # fmt: skip


@pytest.mark.parametrize("name,decode,good", DECODERS, ids=[d[1].__name__ for d in DECODERS])
def test_bad_input_raises_clear_value_error(name, decode, good) -> None:
    with pytest.raises(ValueError, match=f"{name}: empty buffer"):
        decode(b"")
    with pytest.raises(ValueError, match=f"{name}: truncated, 3 bytes"):
        decode(good[:3])
    for cut in (4, 10, len(good) - 8, len(good) - 1):
        with pytest.raises(ValueError, match=f"{name}: .*{cut} bytes"):
            decode(good[:cut])
    with pytest.raises(ValueError, match=f"{name}: .*{len(good) + 4} bytes"):
        decode(good + b"\x00" * 4)
    for header, what in [
        (b"\x00\x00\x00\x00", "big-endian XCDR1"),
        (b"\x00\x07\x00\x00", "XCDR2"),
        (b"\x00\x06\x00\x00", "big-endian XCDR2"),
        (b"\x00\x09\x00\x00", "delimited XCDR2"),
        (b"\x00\x01\x00\x02", "little-endian XCDR1 with options 0002"),
        (b"\x7f\x01\x00\x00", "unknown encapsulation 0x7f01"),
    ]:
        with pytest.raises(ValueError, match=f"{name}: encapsulation header {header.hex()} is {what}"):
            decode(header + good[4:])


def test_controller_state_inner_lengths() -> None:
    good = wire.encode_controller_state(1, 2, 3, "rise_nn", *range(10), [1.0, 2.0], 6.0, 7.0)
    huge_string = good[:20] + struct.pack("<I", 10_000) + good[24:]
    with pytest.raises(ValueError, match="string length 10000 runs past the end"):
        wire.decode_controller_state(huge_string)
    p = 4 + 32
    too_many = good[: p + 80] + struct.pack("<I", 3) + good[p + 84 :]
    with pytest.raises(ValueError, match="3 weights need"):
        wire.decode_controller_state(too_many)
    not_utf8 = good[:24] + b"\xff" + good[25:]
    with pytest.raises(ValueError, match="controller_type is not UTF-8"):
        wire.decode_controller_state(not_utf8)


# --- fallback through rclpy ------------------------------------------------------------------------------


def big_endian(name: str, v: tuple) -> bytes:
    """Hand-built big-endian XCDR1 (header 00 00 00 00): same offsets, bytes swapped."""
    head = b"\x00\x00\x00\x00"
    if name == "Measurement":
        return head + struct.pack(">iIQdd", *v)
    if name == "VcmCommand":
        return head + struct.pack(f">iIQddd?3xI{len(v[7])}d", *v[:7], len(v[7]), *v[7])
    if name == "PlantState":
        return head + struct.pack(">iIQ8d", *v)
    if name == "Clock":
        return head + struct.pack(">iI", *v)
    text = v[3].encode() + b"\x00"
    body = struct.pack(">iIQI", *v[:3], len(text)) + text
    body += bytes(-len(body) % 8) + struct.pack(">10dI", *v[4:14], len(v[14]))
    body += bytes(-len(body) % 8) + struct.pack(f">{len(v[14])}d2d", *v[14], v[15], v[16])
    return head + body


@pytest.mark.parametrize("name", list(TYPES))
def test_fallback_reads_big_endian_through_rclpy(name: str) -> None:
    """rclpy (Fast-CDR) honours the endianness byte of the header, so big-endian CDR decodes via the fallback."""
    _encode, decode, _make, fields_of, msg_type, values, _padding = TYPES[name]
    for v in values()[:12]:
        data = big_endian(name, v)
        with pytest.raises(ValueError, match="big-endian XCDR1"):
            decode(data)
        assert_same(fields_of(deserialize_message(data, msg_type)), v)
        assert_same(wire.decode_or_fallback(data, decode, msg_type), v)


def test_fallback_hot_decoder_and_trailing_bytes() -> None:
    v = (-1, 999_999_999, 2**63, 5e-5, math.nan, 3.0, True, (1.0, -2.0))
    assert_same(wire.decode_or_fallback(big_endian("VcmCommand", v), wire.decode_vcm_command, VcmCommand), v[:5])
    m = (4, 5, 6, 5e-5, -1e-7)
    padded = wire.encode_measurement(*m) + b"\x00" * 8  # rclpy ignores trailing bytes, we do not
    with pytest.raises(ValueError):
        wire.decode_measurement(padded)
    assert_same(wire.decode_or_fallback(padded, wire.decode_measurement, Measurement), m)


def test_fallback_error_when_rclpy_fails_too() -> None:
    for data in (b"", b"\x00\x00\x00\x00\x01\x02", wire.encode_measurement(1, 2, 3, 4.0, 5.0)[:-1]):
        with pytest.raises(ValueError, match="Measurement: .*; rclpy cannot deserialize it either: .*Fast CDR"):
            wire.decode_or_fallback(data, wire.decode_measurement, Measurement)


def test_wire_imports_no_rclpy() -> None:
    root = Path(__file__).resolve().parents[2]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root / "hdd_common"), os.environ.get("PYTHONPATH", "")]))
    code = "import sys, hdd_common.ros.wire; assert 'rclpy' not in sys.modules, 'rclpy imported'"
    subprocess.run([sys.executable, "-c", code], env=env, check=True)
