"""Hand-written CDR encoders/decoders for the loop messages (raw publish / ``raw=True`` subscriptions).

Wire format: XCDR1 (plain CDR) little-endian, exactly what ``rclpy.serialization.serialize_message`` gives
with rmw_fastrtps_cpp: a 4-byte encapsulation header ``00 01 00 00``, then the fields with natural
alignment counted from the byte after the header. Offsets below are absolute (header included).
Every type starts with the stamp and (except Clock) the sample index::

    0  header 00 01 00 00      4  int32 stamp.sec      8  uint32 stamp.nanosec      12  uint64 sample

    Measurement (36 B):     20 sample_time  28 y
    VcmCommand (52 + 8*n B, n = len(u_inputs)):
                            20 sample_time  28 u  36 u_raw  44 bool saturated  45..47 padding (to the uint32)
                            48 uint32 n  52 n float64 u_inputs (52 - 4 = 48: already 8-aligned)
    PlantState (84 B):      20 q  28 q_dot  36 z  44 friction  52 w_in  60 w_out  68 noise  76 u_applied
    Clock (12 B):           0 header  4 int32 clock.sec  8 uint32 clock.nanosec
    ControllerState (132 + pad + 8*n B, n = len(weights), L = len(controller_type utf-8) + 1):
        20 uint32 L   24 chars + NUL   padding to p = 4 + roundup8(20 + L)
        p qd  p+8 qd_dot  p+16 qd_ddot  p+24 y  p+32 e1  p+40 e1_dot  p+48 e2  p+56 mu  p+64 nn_output
        p+72 weight_norm  p+80 uint32 n  p+84 padding  p+88 n float64 weights  then u_raw, u

The PlantState and ControllerState fields after the sample index are the layouts' PLANT_STATE_FIELDS and
CONTROLLER_STATE_FIELDS (hdd_common.layouts), in that order; ``encode_plant_sample`` and ``encode_control_output``
send those records (tests/unit/test_layouts.py checks the encoders' order against the layouts and the .msg files).

Padding bytes: rclpy/Fast-CDR leaves them uninitialised (they differ from call to call); we write zeros,
so our bytes equal serialize_message's everywhere except padding, and have the same length.
Decoders return plain tuples (orders in each docstring) and raise ValueError naming the problem for any
other encapsulation (big-endian ``00 00``, XCDR2 ``00 06``..``00 0b``, options != 0) or a wrong length;
``decode_or_fallback`` then hands the bytes to rclpy (which reads big-endian and XCDR2 too).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from hdd_common.layouts.controller_output import CONTROLLER_STATE_FIELDS, O_W_NORM, ControlOutput
from hdd_common.layouts.plant_measurement import PLANT_STATE_FIELDS, PlantSample

HEADER = b"\x00\x01\x00\x00"
_HDR = 0x100  # HEADER read as a little-endian uint32

_MEAS = struct.Struct("<IiIQdd")
_VCM = struct.Struct("<IiIQddd?3xI")  # up to len(u_inputs); the float64 elements follow at 52
_PLANT = struct.Struct(f"<IiIQ{len(PLANT_STATE_FIELDS)}d")
_CLOCK = struct.Struct("<IiI")
_CS_HEAD = struct.Struct("<IiIQI")  # header, sec, nanosec, sample, string length (incl. NUL)
_CS_SCALARS = O_W_NORM + 1  # qd .. weight_norm: the output row's head
_CS_MID = struct.Struct(f"<{_CS_SCALARS}dI4x")  # qd .. weight_norm, len(weights), padding to 8
_CS_TAIL_N = len(CONTROLLER_STATE_FIELDS) - _CS_SCALARS - 2  # u_raw, u: after the law's name, scalars and weights
_CS_TAIL = struct.Struct(f"<{_CS_TAIL_N}d")

_CS_ENC: dict[tuple[int, int], struct.Struct] = {}  # (padded string field size, n) -> whole-message Struct
_F64S: dict[int, struct.Struct] = {}  # n -> "<nd"

_ENCAPSULATIONS = {
    0x0000: "big-endian XCDR1 (CDR_BE)",
    0x0002: "big-endian parameter-list XCDR1 (PL_CDR_BE)",
    0x0003: "parameter-list XCDR1 (PL_CDR_LE)",
    0x0006: "big-endian XCDR2 (CDR2_BE)",
    0x0007: "XCDR2 (CDR2_LE)",
    0x0008: "big-endian delimited XCDR2 (D_CDR2_BE)",
    0x0009: "delimited XCDR2 (D_CDR2_LE)",
    0x000A: "big-endian parameter-list XCDR2 (PL_CDR2_BE)",
    0x000B: "parameter-list XCDR2 (PL_CDR2_LE)",
}


def _bad(data: bytes, what: str, expected: str) -> ValueError:
    """A ValueError saying why ``data`` is not a little-endian XCDR1 ``what`` of ``expected`` bytes."""
    n = len(data)
    if n == 0:
        return ValueError(f"{what}: empty buffer, expected {expected} bytes of little-endian XCDR1")
    if n < 4:
        return ValueError(f"{what}: truncated, {n} bytes is shorter than the 4-byte encapsulation header")
    head = bytes(data[:4])
    if head != HEADER:
        kind = int.from_bytes(head[:2], "big")
        if kind == 0x0001:
            name = f"little-endian XCDR1 with options {head[2:].hex()} (expected 0000)"
        else:
            name = _ENCAPSULATIONS.get(kind, f"unknown encapsulation 0x{kind:04x}")
        return ValueError(f"{what}: encapsulation header {head.hex()} is {name}, not 00010000 (little-endian XCDR1)")
    return ValueError(f"{what}: {n} bytes, expected {expected} (truncated or not this message type)")


# --- Measurement -----------------------------------------------------------------------------------------


def encode_measurement(sec: int, nanosec: int, sample: int, sample_time: float, y: float) -> bytes:
    """hdd_interfaces/Measurement as CDR bytes (36 B)."""
    return _MEAS.pack(_HDR, sec, nanosec, sample, sample_time, y)


def decode_measurement(data: bytes) -> tuple[int, int, int, float, float]:
    """(sec, nanosec, sample, sample_time, y) of a Measurement (all its fields)."""
    try:
        t = _MEAS.unpack(data)
    except struct.error:
        raise _bad(data, "Measurement", "36") from None
    if t[0] != _HDR:
        raise _bad(data, "Measurement", "36")
    return t[1:]


decode_measurement_full = decode_measurement


# --- VcmCommand ------------------------------------------------------------------------------------------


def encode_vcm_command(
    sec: int, nanosec: int, sample: int, sample_time: float, u: float, u_raw: float, saturated: bool,
    u_inputs: Sequence[float] = (),
) -> bytes:
    """hdd_interfaces/VcmCommand as CDR bytes (52 + 8 len(u_inputs) B)."""
    n = len(u_inputs)
    head = _VCM.pack(_HDR, sec, nanosec, sample, sample_time, u, u_raw, saturated, n)
    return head + _f64s(n).pack(*u_inputs) if n else head


def _vcm_fields(data: bytes) -> tuple:
    """The fixed fields (header .. len(u_inputs)) of a VcmCommand whose length matches its u_inputs; else a
    ValueError naming the problem."""
    try:
        t = _VCM.unpack_from(data)
    except (struct.error, TypeError):
        raise _bad(data, "VcmCommand", "52 + 8 len(u_inputs)") from None
    if t[0] != _HDR:
        raise _bad(data, "VcmCommand", "52 + 8 len(u_inputs)")
    expected = _VCM.size + 8 * t[-1]
    if len(data) != expected:
        raise _bad(data, "VcmCommand", f"{expected} (52 + 8 x {t[-1]} u_inputs)")
    return t


def _vcm_inputs(data: bytes, n: int) -> tuple[float, ...]:
    return _f64s(n).unpack_from(data, _VCM.size) if n else ()


def decode_vcm_command(data: bytes) -> tuple[int, int, int, float, float]:
    """(sec, nanosec, sample, sample_time, u) of a VcmCommand: what a one-input plant needs."""
    return _vcm_fields(data)[1:6]


def decode_vcm_command_inputs(data: bytes) -> tuple[int, int, int, float, float, tuple[float, ...]]:
    """(sec, nanosec, sample, sample_time, u, u_inputs) of a VcmCommand: what the plant node applies."""
    t = _vcm_fields(data)
    return (*t[1:6], _vcm_inputs(data, t[-1]))


def decode_vcm_command_full(data: bytes) -> tuple[int, int, int, float, float, float, bool, tuple[float, ...]]:
    """(sec, nanosec, sample, sample_time, u, u_raw, saturated, u_inputs) of a VcmCommand (nonzero bool byte =
    True)."""
    t = _vcm_fields(data)
    return (*t[1:8], _vcm_inputs(data, t[-1]))


# --- PlantState ------------------------------------------------------------------------------------------


def encode_plant_state(
    sec: int, nanosec: int, sample: int, q: float, q_dot: float, z: float, friction: float,
    w_in: float, w_out: float, noise: float, u_applied: float,
) -> bytes:
    """hdd_interfaces/PlantState as CDR bytes (84 B)."""
    return _PLANT.pack(_HDR, sec, nanosec, sample, q, q_dot, z, friction, w_in, w_out, noise, u_applied)


def encode_plant_sample(sec: int, nanosec: int, s: PlantSample) -> bytes:
    """The PlantState of a plant's record: its sample index and PLANT_STATE_FIELDS (named one by one: an
    attrgetter of the tuple costs twice as much per sample; tests/unit/test_layouts.py checks the order)."""
    return _PLANT.pack(_HDR, sec, nanosec, s.sample, s.q, s.q_dot, s.z, s.friction, s.w_in, s.w_out, s.noise,
                       s.u_applied)


def decode_plant_state(data: bytes) -> tuple[Any, ...]:
    """(sec, nanosec, sample, q, q_dot, z, friction, w_in, w_out, noise, u_applied) of a PlantState."""
    try:
        t = _PLANT.unpack(data)
    except struct.error:
        raise _bad(data, "PlantState", "84") from None
    if t[0] != _HDR:
        raise _bad(data, "PlantState", "84")
    return t[1:]


# --- rosgraph_msgs/Clock ---------------------------------------------------------------------------------


def encode_clock(sec: int, nanosec: int) -> bytes:
    """rosgraph_msgs/Clock as CDR bytes (12 B)."""
    return _CLOCK.pack(_HDR, sec, nanosec)


def decode_clock(data: bytes) -> tuple[int, int]:
    """(sec, nanosec) of a Clock."""
    try:
        t = _CLOCK.unpack(data)
    except struct.error:
        raise _bad(data, "Clock", "12") from None
    if t[0] != _HDR:
        raise _bad(data, "Clock", "12")
    return t[1:]


# --- ControllerState -------------------------------------------------------------------------------------


def _f64s(n: int) -> struct.Struct:
    s = _F64S.get(n)
    if s is None:
        s = _F64S[n] = struct.Struct(f"<{n}d")
    return s


def encode_controller_state(
    sec: int, nanosec: int, sample: int, controller_type: str, qd: float, qd_dot: float, qd_ddot: float,
    y: float, e1: float, e1_dot: float, e2: float, mu: float, nn_output: float, weight_norm: float,
    weights: Sequence[float], u_raw: float, u: float,
) -> bytes:
    """hdd_interfaces/ControllerState as CDR bytes (layout in the module docstring)."""
    text = controller_type.encode()
    n = len(weights)
    field = ((len(text) + 28) & ~7) - 20  # chars + NUL + padding to 8 (the chars start 20 B into the data)
    s = _CS_ENC.get((field, n))
    if s is None:
        s = _CS_ENC[(field, n)] = struct.Struct(f"<IiIQI{field}s{_CS_SCALARS}dI4x{n}d{_CS_TAIL_N}d")
    return s.pack(
        _HDR, sec, nanosec, sample, len(text) + 1, text, qd, qd_dot, qd_ddot, y, e1, e1_dot, e2, mu,
        nn_output, weight_norm, n, *weights, u_raw, u,
    )


def encode_control_output(sec: int, nanosec: int, sample: int, o: ControlOutput) -> bytes:
    """The ControllerState of sample ``sample``'s controller record: its CONTROLLER_STATE_FIELDS (named one by one,
    as in encode_plant_sample)."""
    return encode_controller_state(sec, nanosec, sample, o.controller_type, o.qd, o.qd_dot, o.qd_ddot, o.y, o.e1,
                                   o.e1_dot, o.e2, o.mu, o.nn_output, o.weight_norm, o.weights, o.u_raw, o.u)


def decode_controller_state(data: bytes) -> tuple[Any, ...]:
    """(sec, nanosec, sample, controller_type, qd, qd_dot, qd_ddot, y, e1, e1_dot, e2, mu, nn_output,
    weight_norm, weights (tuple of float), u_raw, u) of a ControllerState."""
    size = len(data)
    if size < 132:
        raise _bad(data, "ControllerState", "at least 132")
    hdr, sec, nanosec, sample, length = _CS_HEAD.unpack_from(data)
    if hdr != _HDR:
        raise _bad(data, "ControllerState", "at least 132")
    p = 4 + ((20 + length + 7) & ~7)
    if p + _CS_MID.size + _CS_TAIL.size > size:
        raise ValueError(f"ControllerState: string length {length} runs past the end of {size} bytes")
    raw = bytes(data[24 : 24 + length])
    if raw.endswith(b"\x00"):
        raw = raw[:-1]
    try:
        text = raw.decode()
    except UnicodeDecodeError as exc:
        raise ValueError(f"ControllerState: controller_type is not UTF-8 ({exc})") from None
    mid = _CS_MID.unpack_from(data, p)
    n = mid[_CS_SCALARS]
    end = p + _CS_MID.size + 8 * n + _CS_TAIL.size
    if end != size:
        raise ValueError(f"ControllerState: {size} bytes, but {n} weights need {end}")
    weights = _f64s(n).unpack_from(data, p + _CS_MID.size)
    return (sec, nanosec, sample, text, *mid[:_CS_SCALARS], weights,
            *_CS_TAIL.unpack_from(data, p + _CS_MID.size + 8 * n))


# --- fallback --------------------------------------------------------------------------------------------

T = TypeVar("T")


def decode_or_fallback(data: bytes, fast_decoder: Callable[[bytes], T], msg_type: type) -> T:
    """``fast_decoder(data)``; on its ValueError, let rclpy read ``data`` as ``msg_type`` (big-endian, XCDR2,
    extra trailing bytes...) and decode rclpy's own re-serialisation, so the tuple is the same either way.
    Raises ValueError when rclpy cannot read ``data`` either."""
    try:
        return fast_decoder(data)
    except ValueError as fast_error:
        from rclpy.serialization import deserialize_message, serialize_message

        try:
            msg = deserialize_message(bytes(data), msg_type)
        except Exception as exc:  # rclpy raises RMWError (a RuntimeError) for bad CDR
            raise ValueError(f"{fast_error}; rclpy cannot deserialize it either: {exc}") from exc
        return fast_decoder(serialize_message(msg))
