"""One benchmark run from parameter values: the discrete plant of a variation and its disturbance sequences.

This is the function the engine wires: ``benchmark_run(values, variation, seed, n)``. Everything in the result is
a plain array or StateSpace, so a batch engine can stack runs and step them with hdd_common.lti.lti_step.
"""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from hdd_common.lti import StateSpace
from hdd_plant_pkg.benchmark.disturbances import BenchmarkDisturbances, flutter, force_noise, rro, sensor_noise
from hdd_plant_pkg.benchmark.model import Variation, discrete_plant, variation
from hdd_plant_pkg.benchmark.parameter_sets import DISTURBANCE_SETS, SAMPLE_TIME, SECTORS_PER_REVOLUTION
from hdd_plant_pkg.benchmark.parameters import validated


@dataclass(frozen=True)
class BenchmarkRun:
    """Plant (at Ts, ``input_rate_factor`` inputs [A], output head position [track], D = 0), its variation and
    the run's disturbances. Closed loop per sample k:
        pes[k] = (C x[k]) + disturbances.output[k]
        u[k]   = controller(pes[k])                      (input_rate_factor values)
        x[k+1] = A x[k] + B (u[k] + disturbances.force[k])."""

    plant: StateSpace
    variation: Variation
    disturbances: BenchmarkDisturbances
    sample_time: float
    sectors_per_revolution: int
    values: dict[str, object]


def benchmark_disturbances(values: Mapping[str, object], seed: int, n: int) -> BenchmarkDisturbances:
    """The four sequences for n samples; a disabled one is all zeros (its stream is not drawn)."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise ValueError(f"number of samples must be an integer >= 0, got {n!r}")
    v = validated(values)
    dist = DISTURBANCE_SETS[int(v["benchmark.parameter_set"])]
    factor = int(v["benchmark.input_rate_factor"])
    sigma_force = float(v["benchmark.force_noise.sigma"])  # type: ignore[arg-type]
    sigma_sensor = float(v["benchmark.sensor_noise.sigma"])  # type: ignore[arg-type]
    zeros = np.zeros(n)
    return BenchmarkDisturbances(
        force=force_noise(dist, n, seed, factor, sigma_force) if v["benchmark.force_noise.enabled"]
        else np.zeros((n, factor)),
        sensor=sensor_noise(dist, n, seed, sigma_sensor) if v["benchmark.sensor_noise.enabled"] else zeros,
        flutter=flutter(dist, n, seed, float(v["benchmark.flutter.gain"]))  # type: ignore[arg-type]
        if v["benchmark.flutter.enabled"] else zeros,
        rro=rro(dist, n, seed, float(v["benchmark.rro.gain"]),  # type: ignore[arg-type]
                bool(v["benchmark.rro.written_in"])) if v["benchmark.rro.enabled"] else zeros,
    )


def benchmark_run(values: Mapping[str, object], variation_index: int | None = None, seed: int | None = None,
                  n: int | None = None) -> BenchmarkRun:
    """The run of ``values`` (benchmark.* parameters), with the variation, seed and length (samples) taken from
    the arguments when given, else from benchmark.variation, benchmark.seed and benchmark.revolutions * 220."""
    overrides = dict(values)
    if variation_index is not None:
        overrides["benchmark.variation"] = variation_index
    if seed is not None:
        overrides["benchmark.seed"] = seed
    v = validated(overrides)
    if n is None:
        n = int(v["benchmark.revolutions"]) * SECTORS_PER_REVOLUTION
    param_set = int(v["benchmark.parameter_set"])
    index = int(v["benchmark.variation"])
    seek = bool(v["benchmark.seek_mode"])
    plant = discrete_plant(param_set, index, int(v["benchmark.input_rate_factor"]),
                           float(v["benchmark.input_delay"]), seek)  # type: ignore[arg-type]
    return BenchmarkRun(plant, variation(param_set, index, seek),
                        benchmark_disturbances(v, int(v["benchmark.seed"]), n),
                        SAMPLE_TIME, SECTORS_PER_REVOLUTION, v)
