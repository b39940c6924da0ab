"""The true position error at the half-sample, from a benchmark run's recorded PES.

The engine records the PES at k Ts only. The plant is linear and its inputs are known (the controller's
commands, replayed from the PES through the controller's state space, plus the run's force noise), so its fast
model (Tu = Ts/2) replayed gives the head position at every half-sample; the replayed position at k Ts must equal
the recorded one (checked by the caller through ``replay_error``).

    mid-sample true error[k] = head position at k Ts + Ts/2 + flutter[k] + RRO[k]   (no sensor noise; the track's
                                                                                     runout of sample k held)
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hdd_common.lti import StateSpace, simulate
from hdd_plant_pkg.benchmark.run import BenchmarkRun
from hdd_tools.design.models import plant_model


@dataclass(frozen=True)
class MidSample:
    error: np.ndarray  # (n,) [track]
    replay_error: float  # max |replayed PES - recorded PES| [track]


def mid_sample_error(run: BenchmarkRun, pes: np.ndarray, controller: StateSpace) -> MidSample:
    """``pes`` [track] of ``run`` (a benchmark_run of the same values), ``controller`` PES -> (u_0, u_1)."""
    n = len(pes)
    values = run.values
    plant = plant_model(int(values["benchmark.parameter_set"]), int(values["benchmark.variation"]),  # type: ignore[call-overload]
                        float(values["benchmark.input_delay"]))  # type: ignore[arg-type]
    commands = simulate(controller, np.asarray(pes, float))
    fast_inputs = (commands + run.disturbances.force[:n]).reshape(-1)
    positions = simulate(plant.fast, fast_inputs)[:, 0]
    d = run.disturbances
    replayed = positions[0::2] + d.output[:n]
    error = positions[1::2] + d.flutter[:n] + d.rro[:n]
    return MidSample(error, float(np.max(np.abs(replayed - pes))))
