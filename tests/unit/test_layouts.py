"""hdd_common.layouts: each record's field tuple gives its row's index constants, its dataclass and its wire order."""

import dataclasses
import inspect
import math
from pathlib import Path

import pytest

from hdd_common.layouts import controller_output as co
from hdd_common.layouts import field_names, fields_are
from hdd_common.layouts import plant_measurement as pm
from hdd_common.ros import wire
from hdd_controller_pkg import kernels as controller_kernels
from hdd_controller_pkg.controllers import make_controller
from hdd_plant_pkg import kernels as plant_kernels
from hdd_plant_pkg.factory import make_plant

MSG_DIR = Path(__file__).resolve().parents[2] / "hdd_interfaces" / "msg"

# Each index constant and the field it names (the names are the kernels'; q_dot is M_V, nn_output O_NN).
MEASUREMENT_CONSTANTS = {"M_T": "t", "M_Y": "y", "M_Q": "q", "M_V": "q_dot", "M_Z": "z", "M_FRICTION": "friction",
                         "M_W_IN": "w_in", "M_W_OUT": "w_out", "M_NOISE": "noise", "M_U_APPLIED": "u_applied"}
OUTPUT_CONSTANTS = {"O_QD": "qd", "O_QD_DOT": "qd_dot", "O_QD_DDOT": "qd_ddot", "O_Y": "y", "O_E1": "e1",
                    "O_E1_DOT": "e1_dot", "O_E2": "e2", "O_MU": "mu", "O_NN": "nn_output", "O_W_NORM": "weight_norm",
                    "O_U_RAW": "u_raw", "O_U": "u", "O_SATURATED": "saturated"}


def msg_fields(name: str) -> tuple[str, ...]:
    """The field names of hdd_interfaces/msg/<name>.msg, in order."""
    names = []
    for line in (MSG_DIR / f"{name}.msg").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            names.append(line.split()[1])
    return tuple(names)


def encoder_fields(encode) -> tuple[str, ...]:
    """An encoder's argument names after (sec, nanosec): the message's fields after its stamp."""
    names = tuple(inspect.signature(encode).parameters)
    assert names[:2] == ("sec", "nanosec")
    return names[2:]


@pytest.mark.parametrize("layout, fields, constants, kernels", [
    (pm, pm.MEASUREMENT_FIELDS, MEASUREMENT_CONSTANTS, plant_kernels),
    (co, co.OUTPUT_FIELDS, OUTPUT_CONSTANTS, controller_kernels),
])
def test_index_constants_are_the_tuples_positions(layout, fields, constants, kernels) -> None:
    assert sorted(constants.values()) == sorted(fields) and len(set(fields)) == len(fields)
    for name, field in constants.items():
        assert getattr(layout, name) == fields.index(field), name
        assert getattr(kernels, name) == getattr(layout, name), f"{kernels.__name__}.{name}"
    assert plant_kernels.MEASUREMENT_FIELDS is pm.MEASUREMENT_FIELDS
    assert controller_kernels.OUTPUT_FIELDS is co.OUTPUT_FIELDS


def test_dataclass_fields_are_the_tuples() -> None:
    assert field_names(pm.PlantSample) == ("sample", *pm.MEASUREMENT_FIELDS)
    assert field_names(co.ControlOutput) == (*co.CONTROLLER_STATE_FIELDS, "saturated", "u_inputs")
    assert set(co.OUTPUT_FIELDS) <= set(field_names(co.ControlOutput))  # every row field is in the record
    assert co.Command._fields == ("u", "u_raw", "saturated", "u_inputs")
    assert set(co.Command._fields) <= set(field_names(co.ControlOutput))
    with pytest.raises(TypeError, match="differ from its layout"):
        @fields_are(("a", "b"))
        @dataclasses.dataclass
        class Swapped:
            b: float
            a: float


def test_wire_order_is_the_msg_order_and_the_tuples() -> None:
    assert msg_fields("PlantState") == ("stamp", "sample", *pm.PLANT_STATE_FIELDS)
    assert encoder_fields(wire.encode_plant_state) == ("sample", *pm.PLANT_STATE_FIELDS)
    assert pm.PLANT_STATE_FIELDS == pm.MEASUREMENT_FIELDS[pm.M_Q:]
    assert msg_fields("ControllerState") == ("stamp", "sample", *co.CONTROLLER_STATE_FIELDS)
    assert encoder_fields(wire.encode_controller_state) == ("sample", *co.CONTROLLER_STATE_FIELDS)
    assert msg_fields("Measurement") == ("stamp", "sample", "sample_time", "y")
    vcm = msg_fields("VcmCommand")
    assert [f for f in vcm if f in co.Command._fields] == ["u", "u_raw", "saturated", "u_inputs"]


def test_plant_sample_round_trip_through_the_wire() -> None:
    # Distinct values in every slot: a swapped pair of fields anywhere would show.
    sample = pm.PlantSample.of_row(7, [0.5 + i for i in range(pm.MEASUREMENT_SIZE)])
    decoded = wire.decode_plant_state(wire.encode_plant_sample(3, 4, sample))
    assert decoded == (3, 4, 7, *[getattr(sample, name) for name in pm.PLANT_STATE_FIELDS])
    assert decoded[3:] == tuple(0.5 + i for i in range(pm.M_Q, pm.MEASUREMENT_SIZE))
    # A plant's own record: the kernel's row read back field by field.
    plant = make_plant({"noise.std": 1e-9, "noise.seed": 3, "input_disturbance.kind": "sine",
                        "input_disturbance.frequency": 900.0, "input_disturbance.amplitude": 0.1})
    for k in range(5):
        plant.measure(k)
        plant.advance(0.5)
    y = plant.measure(5)
    s = plant.last_sample
    assert (s.sample, s.y, s.t) == (5, y, pytest.approx(5 * plant.sample_time))
    assert s.y == s.q + s.w_out + s.noise and s.u_applied == 0.5 and s.q_dot != 0.0
    assert wire.decode_plant_state(wire.encode_plant_sample(1, 2, s)) == (
        1, 2, 5, s.q, s.q_dot, s.z, s.friction, s.w_in, s.w_out, s.noise, s.u_applied)


@pytest.mark.parametrize("law", ["rise_nn", "pd"])
def test_control_output_round_trip_through_the_wire(law: str) -> None:
    row = [0.25 + i for i in range(co.OUTPUT_SIZE)]
    out = co.ControlOutput.of_row("rise_nn", row, (1.5, -2.5))
    assert (out.qd, out.weight_norm, out.u_raw, out.u, out.saturated) == (0.25, 9.25, 10.25, 11.25, True)
    decoded = wire.decode_controller_state(wire.encode_control_output(3, 4, 9, out))
    assert decoded == (3, 4, 9, "rise_nn", *row[:co.O_W_NORM + 1], (1.5, -2.5), row[co.O_U_RAW], row[co.O_U])
    ctrl = make_controller({"controller_type": law, "reference.type": "sine"})
    for k in range(4):
        command = ctrl.update(k, 1e-7 * math.sin(k))
    last = ctrl.last_output
    assert last is not None and command == (last.u, last.u_raw, last.saturated, last.u_inputs)
    decoded = wire.decode_controller_state(wire.encode_control_output(1, 2, 3, last))
    assert decoded == (1, 2, 3, *[getattr(last, name) for name in co.CONTROLLER_STATE_FIELDS])
    assert decoded[3] == law and len(decoded[14]) == (28 if law == "rise_nn" else 0)
