"""In-process lock-step simulation of one run: the engine's compiled loop (a batch of one) without ROS.

for k in range(N): y = plant.measure(k); command = ctrl.update(k, y); plant.advance(command.u) -- the nodes' loop,
with the same kernels, so a run here equals the node graph's bit for bit.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from hdd_controller_pkg.controllers import make_controller
from hdd_controller_pkg.controllers import retuned as retuned_controller
from hdd_controller_pkg.parameters import defaults as controller_defaults
from hdd_plant_pkg.disturbances import noise_draws, noise_generator
from hdd_plant_pkg.parameters import defaults as plant_defaults
from hdd_plant_pkg.factory import make_plant
from hdd_plant_pkg.factory import retuned as retuned_plant
from hdd_tools.engine.benchmark_runs import is_benchmark
from hdd_tools.engine.loop import run_loop
from hdd_tools.engine.packing import vcm_controller
from hdd_tools.engine.records import Records
from hdd_tools.engine.trajectory import CONTROL_SERIES, PLANT_SERIES, Trajectory, series_fields

__all__ = ["CONTROL_SERIES", "PLANT_SERIES", "Trajectory", "simulate"]

def simulate(
    plant_values: Mapping[str, object],
    controller_values: Mapping[str, object],
    num_samples: int | None = None,
    changes: Mapping[int, tuple[Mapping[str, object], Mapping[str, object]]] | None = None,
) -> Trajectory:
    """Run plant and controller in lock-step for ``num_samples`` (default: plant num_samples).

    ``changes`` maps a sample k to (plant changes, controller changes) applied as the nodes apply a
    parameter set at run time: the plant's between advancing sample k-1 and measuring k, the
    controller's just before it computes u_k. ValueError at the first non-finite measurement (as the node).
    On plant_model hdd_benchmark: the benchmark engine's loop as a batch of one, without run-time changes."""
    if is_benchmark(plant_values):
        return _simulate_benchmark(plant_values, controller_values, num_samples, changes)
    te_plant = float(plant_values.get("sample_time", plant_defaults()["sample_time"]))  # type: ignore[arg-type]
    te_ctrl = float(controller_values.get("sample_time", controller_defaults()["sample_time"]))  # type: ignore[arg-type]
    if te_plant != te_ctrl:
        raise ValueError(f"sample_time mismatch: plant {te_plant!r} s, controller {te_ctrl!r} s")
    plant = make_plant(plant_values)
    ctrl = vcm_controller(make_controller(controller_values))
    n = int(plant_values.get("num_samples", plant_defaults()["num_samples"])  # type: ignore[call-overload]
            if num_samples is None else num_samples)
    if n < 1:
        raise ValueError(f"num_samples must be >= 1, got {n}")
    plant_values, controller_values = dict(plant_values), dict(controller_values)
    changes = dict(changes or {})
    records = Records.allocate(1, n, ctrl.nn_size, keep_weights=True)
    noise = np.zeros((1, n))
    laws = {ctrl.controller_type}
    edges = sorted({0, n, *(k for k in changes if 0 <= k < n)})
    for k0, k1 in zip(edges[:-1], edges[1:]):
        plant_change, controller_change = changes.get(k0, ({}, {}))
        if plant_change:
            plant_values.update(plant_change)
            plant = retuned_plant(plant, plant_values)
        if controller_change:
            controller_values.update(controller_change)
            new = vcm_controller(retuned_controller(ctrl, controller_values))
            if new.nn_size != ctrl.nn_size:
                raise ValueError(f"sample {k0}: simulate() cannot change the network size (nn.neurons) mid-run")
            ctrl = new
            laws.add(ctrl.controller_type)
        if plant.noise.std != 0.0:
            noise[0, k0:k1] = noise_draws(noise_generator(plant.noise.seed), plant.noise.std, k1)[k0:k1]
        else:
            noise[0, k0:k1] = 0.0
        pp, ps = plant.kernel_arrays()
        cp, cs = ctrl.kernel_arrays()
        run_loop(pp, ps, cp, cs, noise, k0, k1, *records.loop_arguments(keep_weights=True))
        if records.diverged_at[0] >= 0:
            k = int(records.diverged_at[0])
            raise ValueError(f"update({k}): measurement must be finite, got {records.meas[0, k, 1]!r}")
    weights = records.weights[0] if "rise_nn" in laws else np.zeros((n, 0))
    return Trajectory(**series_fields(records, te_plant, 0), controller_type=ctrl.controller_type,
                      sample_time=te_plant, weights=weights)


def _simulate_benchmark(plant_values: Mapping[str, object], controller_values: Mapping[str, object],
                        num_samples: int | None, changes: Mapping[int, object] | None) -> Trajectory:
    from hdd_tools.engine.batch_simulator import simulate_batch  # it builds on this module

    if changes:
        raise ValueError("simulate(): run-time changes are not supported on plant_model hdd_benchmark")
    bt = simulate_batch([(plant_values, controller_values)], num_samples, keep_weights=True)
    if bt.diverged_at[0] >= 0:
        k = int(bt.diverged_at[0])
        raise ValueError(f"update({k}): measurement must be finite, got {bt.y[0, k]!r}")
    return bt.row(0)
