"""In-process lock-step simulation: the same loop the node graph runs, without ROS.

for k in range(N): s = plant.measure(k); out = ctrl.update(k, s.y); plant.advance(out.u)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from hdd_controller_pkg.controllers import make_controller
from hdd_controller_pkg.controllers import retuned as retuned_controller
from hdd_controller_pkg.parameters import defaults as controller_defaults
from hdd_plant_pkg.parameters import defaults as plant_defaults
from hdd_plant_pkg.plant import make_plant
from hdd_plant_pkg.plant import retuned as retuned_plant

_SERIES = ("t", "y", "q", "q_dot", "z", "friction", "w_in", "w_out", "noise")
_CONTROL = ("u", "u_raw", "qd", "e1", "e2", "mu", "nn_output", "weight_norm")


@dataclass(slots=True)
class Trajectory:
    """One run, one row per sample k (u[k] is the command answering y[k])."""

    controller_type: str
    sample_time: float
    t: np.ndarray
    y: np.ndarray
    q: np.ndarray
    q_dot: np.ndarray
    z: np.ndarray
    friction: np.ndarray
    w_in: np.ndarray
    w_out: np.ndarray
    noise: np.ndarray
    u: np.ndarray
    u_raw: np.ndarray
    qd: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    mu: np.ndarray
    nn_output: np.ndarray
    weight_norm: np.ndarray
    weights: np.ndarray  # shape (N, L+1); (N, 0) for PD
    saturated: np.ndarray


def simulate(
    plant_values: Mapping[str, object],
    controller_values: Mapping[str, object],
    num_samples: int | None = None,
    changes: Mapping[int, tuple[Mapping[str, object], Mapping[str, object]]] | None = None,
) -> Trajectory:
    """Run plant and controller in lock-step for ``num_samples`` (default: plant num_samples).

    ``changes`` maps a sample k to (plant changes, controller changes) applied as the nodes apply a
    parameter set at run time: the plant's between advancing sample k-1 and measuring k, the
    controller's just before it computes u_k."""
    te_plant = float(plant_values.get("sample_time", plant_defaults()["sample_time"]))  # type: ignore[arg-type]
    te_ctrl = float(controller_values.get("sample_time", controller_defaults()["sample_time"]))  # type: ignore[arg-type]
    if te_plant != te_ctrl:
        raise ValueError(f"sample_time mismatch: plant {te_plant!r} s, controller {te_ctrl!r} s")
    plant = make_plant(plant_values)
    ctrl = make_controller(controller_values)
    n = int(plant_values.get("num_samples", plant_defaults()["num_samples"])  # type: ignore[call-overload]
            if num_samples is None else num_samples)
    if n < 1:
        raise ValueError(f"num_samples must be >= 1, got {n}")
    rows_p: list[tuple[float, ...]] = []
    rows_c: list[tuple[float, ...]] = []
    weights: list[tuple[float, ...]] = []
    saturated: list[bool] = []
    plant_values, controller_values = dict(plant_values), dict(controller_values)
    for k in range(n):
        if changes and k in changes:
            plant_change, controller_change = changes[k]
            if plant_change:
                plant_values.update(plant_change)
                plant = retuned_plant(plant, plant_values)
            if controller_change:
                controller_values.update(controller_change)
                ctrl = retuned_controller(ctrl, controller_values)
        s = plant.measure(k)
        out = ctrl.update(k, s.y)
        plant.advance(out.u)
        rows_p.append((s.t, s.y, s.q, s.q_dot, s.z, s.friction, s.w_in, s.w_out, s.noise))
        rows_c.append((out.u, out.u_raw, out.qd, out.e1, out.e2, out.mu, out.nn_output,
                       out.weight_norm))
        weights.append(out.weights)
        saturated.append(out.saturated)
    p = np.array(rows_p).T
    c = np.array(rows_c).T
    return Trajectory(
        ctrl.controller_type, te_plant,
        **dict(zip(_SERIES, p)), **dict(zip(_CONTROL, c)),
        weights=np.array(weights, dtype=float).reshape(n, -1) if weights[0] else np.zeros((n, 0)),
        saturated=np.array(saturated, dtype=bool),
    )
