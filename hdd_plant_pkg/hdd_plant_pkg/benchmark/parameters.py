"""Parameters of the benchmark plant and its disturbances (flat ROS-style names under ``benchmark.``).

Defaults are the benchmark's own (parameter set 1, the set of example1 and of the IEEJ 2005 benchmark session;
every disturbance on at the files' level). The ``*.gain`` factors are example1's g_torque, g_sensor, g_flutter and
g_rro (followdemo.m lines 89-92); ``*.sigma`` are the files' standard deviations at the PES rate.
"""
from __future__ import annotations

from collections.abc import Mapping

from hdd_common.param_spec import ParamSpec, defaults_of, merged_or_raise
from hdd_plant_pkg.benchmark.model import num_variations
from hdd_plant_pkg.benchmark.parameter_sets import DISTURBANCE_V1, INPUT_DELAY, REVOLUTIONS_PER_RUN

MAX_INPUT_RATE_FACTOR = 8

PARAMETERS: tuple[ParamSpec, ...] = (
    ParamSpec("benchmark.parameter_set", 1, "hdd_plantparam_v#/hdd_distparam_v# (1: 30 variations, 2: 54)", "",
              min=1, max=2),
    ParamSpec("benchmark.variation", 0, "plant variation: loop-gain index * models + resonance model", "", min=0),
    ParamSpec("benchmark.input_rate_factor", 2, "plant-input samples per PES sample (benchmark: Tu = Ts/2)", "",
              min=1, max=MAX_INPUT_RATE_FACTOR),
    ParamSpec("benchmark.input_delay", INPUT_DELAY, "plant input delay Td", "s", min=0.0, max=1e-3),
    ParamSpec("benchmark.seek_mode", False, "rigid-body mode as 1/s^2 instead of the 90 Hz pivot (seek model)"),
    ParamSpec("benchmark.revolutions", REVOLUTIONS_PER_RUN, "run length in revolutions (220 samples each)", "",
              min=1, max=1_000_000),
    ParamSpec("benchmark.seed", 1, "seed of the run's random streams", "", min=0),
    ParamSpec("benchmark.force_noise.enabled", True, "force noise at the plant input"),
    ParamSpec("benchmark.force_noise.sigma", DISTURBANCE_V1.force_noise_sigma,
              "force noise standard deviation at the PES rate (PSD fixed)", "A", min=0.0),
    ParamSpec("benchmark.sensor_noise.enabled", True, "sensor noise at the PES"),
    ParamSpec("benchmark.sensor_noise.sigma", DISTURBANCE_V1.sensor_noise_sigma,
              "sensor noise standard deviation at the PES rate", "track", min=0.0),
    ParamSpec("benchmark.flutter.enabled", True, "disk flutter / suspension modes at the PES"),
    ParamSpec("benchmark.flutter.gain", 1.0, "factor on every flutter mode amplitude", "", min=0.0),
    ParamSpec("benchmark.rro.enabled", True, "repeatable runout at the PES"),
    ParamSpec("benchmark.rro.gain", 1.0, "factor on the RRO (harmonics and written-in sequence)", "", min=0.0),
    ParamSpec("benchmark.rro.written_in", True, "add the benchmark's written-in RRO sequence to the harmonics"),
)


def _variation_in_range(values: Mapping[str, object]) -> list[str]:
    count = num_variations(int(values["benchmark.parameter_set"]))
    index = int(values["benchmark.variation"])
    if index >= count:
        return [f"benchmark.variation: {index} is out of range, parameter set "
                f"{values['benchmark.parameter_set']} has {count} variations (0..{count - 1})"]
    return []


CHECKS = (_variation_in_range,)


def defaults() -> dict[str, object]:
    """Every benchmark parameter at its default."""
    return dict(defaults_of(PARAMETERS))


def validated(values: Mapping[str, object]) -> dict[str, object]:
    """Defaults overlaid with ``values``; ValueError with every reason if any value is refused."""
    return merged_or_raise(PARAMETERS, values, CHECKS)
