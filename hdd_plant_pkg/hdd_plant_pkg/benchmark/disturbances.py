"""The benchmark's four disturbances as per-sample sequences for a run of n PES samples.

Scaling (as the benchmark does it): every random disturbance is white noise of a fixed one-sided power spectral
density, so its power does not depend on the rate it is sampled at. whitenoise.m draws randn(N,1)/sqrt(2 T): unit
one-sided PSD at sample time T. The files' amplitudes carry the factor scl = sqrt(2 Ts) (hdd_distparam_v*.m line
24), so a disturbance sampled at T has standard deviation  sigma * sqrt(Ts / T)  where sigma is the file's number
(the standard deviation at the PES rate). The force noise is sampled at the plant-input rate Tu = Ts/factor.

Random streams: each disturbance (and each flutter mode) has its own numpy Generator(PCG64) seeded from
SeedSequence((seed, key[, mode])), key = the benchmark's Seed_* number (1 force, 2 sensor, 3 flutter, 4 RRO). So a
run's sequences depend only on its seed, never on the batch it is in, switching one disturbance off leaves the
others unchanged, and the first n samples of a longer run equal a run of n samples.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hdd_common.lti import StateSpace, discretize_zoh, simulate
from hdd_plant_pkg.benchmark.parameter_sets import (
    RPM,
    SAMPLE_TIME,
    SECTORS_PER_REVOLUTION,
    DisturbanceParameterSet,
)
from hdd_plant_pkg.benchmark.rro_sequence import RRO_SEQUENCE

FloatArray = NDArray[np.float64]


def stream(seed: int, key: int, *sub: int) -> np.random.Generator:
    """The run's random stream for one disturbance: Generator(PCG64(SeedSequence((seed, key, *sub))))."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence((int(seed), key, *sub))))


def white_noise(rng: np.random.Generator, count: int, sample_time: float) -> FloatArray:
    """White noise of unit one-sided PSD at ``sample_time``: standard normal / sqrt(2 T) (whitenoise.m line 18)."""
    return rng.standard_normal(count) / math.sqrt(2.0 * sample_time)


def psd_scale() -> float:
    """scl = sqrt(2 Ts) of hdd_distparam_v*.m line 24: file sigma at Ts -> amplitude of sqrt(one-sided PSD)."""
    return math.sqrt(2.0 * SAMPLE_TIME)


def _check_count(n: int) -> None:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0:
        raise ValueError(f"number of samples must be an integer >= 0, got {n!r}")


def sensor_noise(dist: DisturbanceParameterSet, n: int, seed: int, sigma: float | None = None) -> FloatArray:
    """Sensor noise at the PES [track] (SetSensorNoise.m line 27): AmpSensorNoise * whitenoise(N, Ts), with
    AmpSensorNoise = sigma * scl (sigma: the file's 1.5e-2 track unless given)."""
    _check_count(n)
    level = dist.sensor_noise_sigma if sigma is None else sigma
    return white_noise(stream(seed, dist.seed_sensor), n, SAMPLE_TIME) * (level * psd_scale())


def force_noise(dist: DisturbanceParameterSet, n: int, seed: int, input_rate_factor: int = 2,
                sigma: float | None = None) -> FloatArray:
    """Force noise at the plant input [A], shape (n, factor): sample j of row k acts over the j-th plant-input
    period of PES sample k (SetForceDist.m line 31: AmpForceDist * whitenoise(N, Tu) at Tu = Ts/factor), with
    AmpForceDist = sigma * scl (sigma: the file's 1.0e-4 A at the PES rate unless given)."""
    _check_count(n)
    if isinstance(input_rate_factor, bool) or not isinstance(input_rate_factor, int) or input_rate_factor < 1:
        raise ValueError(f"input rate factor must be an integer >= 1, got {input_rate_factor!r}")
    tu = SAMPLE_TIME / input_rate_factor
    noise = white_noise(stream(seed, dist.seed_force), n * input_rate_factor, tu)
    level = dist.force_noise_sigma if sigma is None else sigma
    return (noise * (level * psd_scale())).reshape(n, input_rate_factor)


def flutter_mode_filter(frequency_hz: float, damping: float, peak: float) -> StateSpace:
    """peak 2 zeta w^2 / (s^2 + 2 zeta w s + w^2) (SetFlutterDist.m line 33): |H| = peak at w."""
    w = 2.0 * math.pi * frequency_hz
    A = np.array([[0.0, 1.0], [-w * w, -2.0 * damping * w]])
    return StateSpace(A, np.array([[0.0], [1.0]]), np.array([[peak * 2.0 * damping * w * w, 0.0]]),
                      np.zeros((1, 1)), 0.0)


def flutter(dist: DisturbanceParameterSet, n: int, seed: int, gain: float = 1.0) -> FloatArray:
    """Disk flutter and suspension modes at the PES [track]: the sum over modes of unit-PSD white noise at Ts
    through each mode filter, from rest (SetFlutterDist.m lines 40-48, lsim; here the exact ZOH, each noise
    sample held over Ts)."""
    _check_count(n)
    total = np.zeros(n)
    scl = psd_scale()
    for i, (f, z, a) in enumerate(zip(dist.flutter_frequency_hz, dist.flutter_damping, dist.flutter_amplitude)):
        mode = discretize_zoh(flutter_mode_filter(f, z, gain * a * scl), SAMPLE_TIME)
        total = total + simulate(mode, white_noise(stream(seed, dist.seed_flutter, i), n, SAMPLE_TIME))[:, 0]
    return total


def rro_revolution(dist: DisturbanceParameterSet, seed: int, gain: float = 1.0,
                   written_in: bool = True) -> FloatArray:
    """One revolution of RRO [track] per sector (SetRRO.m lines 25-36): sum_i A_i sin(2 pi f_i t_s + phi_i) at
    t_s = s Ts, phi_i uniform in [0, 2 pi) (rand, drawn in harmonic order), plus the written-in RROSequence."""
    rng = stream(seed, dist.seed_rro)
    t = np.arange(SECTORS_PER_REVOLUTION) * SAMPLE_TIME
    revolution = np.zeros(SECTORS_PER_REVOLUTION)
    for harmonic, amplitude in zip(dist.rro_harmonics, dist.rro_amplitude):
        phase = rng.random() * 2.0 * math.pi
        revolution = revolution + np.sin(2.0 * math.pi * harmonic * (RPM / 60.0) * t + phase) * amplitude
    if written_in:
        revolution = revolution + np.asarray(RRO_SEQUENCE)
    return revolution * gain


def rro(dist: DisturbanceParameterSet, n: int, seed: int, gain: float = 1.0, written_in: bool = True) -> FloatArray:
    """RRO for n samples from sector 0: the revolution repeated (SetRRO.m lines 37-42)."""
    _check_count(n)
    revolution = rro_revolution(dist, seed, gain, written_in)
    return np.resize(revolution, n)


@dataclass(frozen=True)
class BenchmarkDisturbances:
    """A run's disturbance sequences. ``output`` is what is added to the head position to give the PES, summed in
    the order of example1/SimTrackFollowing.mdl's Sum1 (flutter + sensor + RRO); ``force`` is added to the
    controller's output before the loop gain, one column per plant-input period."""

    force: FloatArray
    sensor: FloatArray
    flutter: FloatArray
    rro: FloatArray

    @property
    def output(self) -> FloatArray:
        return (self.flutter + self.sensor) + self.rro
