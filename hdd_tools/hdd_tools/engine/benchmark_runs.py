"""Runs on the HDD benchmark plant (plant_model = hdd_benchmark) as the engine's arrays and loop.

The plant's arrays are hdd_plant_pkg.benchmark.plant.BenchmarkBatch (matrices per run, disturbances per run from
its seed: a run's sequences are the same in any batch); the controllers are packed by make_controller as for the
VCM; the loop is hdd_tools.engine.loop.run_benchmark_loop (measure, control, advance, as the nodes). A batch is
all benchmark runs (no mix with the LuGre VCM) of one plant size (parameter set, input_rate_factor).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from hdd_common.jit import set_threads
from hdd_common.lti import StateSpace
from hdd_common.param_spec import merged_or_raise
from hdd_controller_pkg import kernels as ck
from hdd_controller_pkg.benchmark_baseline import error_to_command
from hdd_controller_pkg.controllers import SampledController, make_controller
from hdd_plant_pkg import parameters as plant_parameters
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME, TRACK_PITCH
from hdd_plant_pkg.benchmark.plant import BenchmarkBatch
from hdd_tools.engine.loop import run_benchmark_loop
from hdd_tools.engine.packing import batch_length, shared
from hdd_tools.engine.records import Records

BENCHMARK_MODEL = "hdd_benchmark"


def is_benchmark(plant_values: Mapping[str, object]) -> bool:
    """Whether a plant parameter dict selects the benchmark plant."""
    return plant_values.get("plant_model", "lugre_vcm") == BENCHMARK_MODEL


@lru_cache(maxsize=1)
def baseline_model() -> StateSpace:
    """The benchmark's example controller from the error [track] to (u_0, u_1) [A] at Ts (benchmark_baseline)."""
    return error_to_command(SAMPLE_TIME)


@dataclass(slots=True)
class BenchmarkResult:
    """What the loop filled: the records, the commands per plant input (N, n, m) and the runs' controllers."""

    records: Records
    commands: np.ndarray
    controller_types: list[str]
    controller_state: np.ndarray
    nn_size: int


def run_benchmark_batch(runs: Sequence[tuple[Mapping[str, object], Mapping[str, object]]],
                        num_samples: int | None, keep_weights: bool, workers: int) -> BenchmarkResult:
    """Validate, pack and run benchmark runs; ValueError naming the run for a bad one."""
    plants: list[dict[str, object]] = []
    controllers: list[SampledController] = []
    lengths = set()
    for i, (pv, cv) in enumerate(runs):
        try:
            if not is_benchmark(pv):
                raise ValueError("a batch cannot mix plant_model lugre_vcm and hdd_benchmark")
            plants.append(merged_or_raise(plant_parameters.PARAMETERS, pv, plant_parameters.CHECKS))
            controllers.append(make_controller(cv))
        except ValueError as exc:
            raise ValueError(f"run {i}: {exc}") from None
        c = controllers[-1]
        if c.sample_time != SAMPLE_TIME:
            raise ValueError(f"run {i}: sample_time mismatch: plant {SAMPLE_TIME!r} s (hdd_benchmark), controller "
                             f"{c.sample_time!r} s")
        lengths.add(int(plants[-1]["num_samples"]) if num_samples is None else int(num_samples))  # type: ignore[call-overload]
    n = batch_length(lengths)
    nn_size = shared({c.nn_size for c in controllers}, "nn.neurons (network size)")
    batch = BenchmarkBatch.from_values(plants, n)
    baseline = baseline_model()
    for i, c in enumerate(controllers):
        if c.controller_type == "benchmark_baseline" and batch.num_inputs != baseline.num_outputs:
            raise ValueError(f"run {i}: controller_type benchmark_baseline needs benchmark.input_rate_factor = "
                             f"{baseline.num_outputs}, got {batch.num_inputs}")
    N, m, nb = len(runs), batch.num_inputs, baseline.num_states
    records = Records.allocate(N, n, nn_size, keep_weights)
    commands = np.zeros((N, n, m))
    cp = np.array([c.parameters for c in controllers])
    cs = np.tile(ck.initial_state(nn_size), (N, 1))
    set_threads(int(workers))
    run_benchmark_loop(batch.measure_arguments(), batch.advance_arguments(), cp, cs, 0, n, records.meas,
                       records.ctrl, records.weights, keep_weights, records.diverged_at, np.zeros((N, m)), commands,
                       (baseline.A, baseline.B, baseline.C, baseline.D),
                       (np.zeros((N, nb)), np.zeros((N, nb)), np.zeros((N, 1))), TRACK_PITCH)
    records.mark_diverged()
    return BenchmarkResult(records, commands, [c.controller_type for c in controllers], cs, nn_size)
