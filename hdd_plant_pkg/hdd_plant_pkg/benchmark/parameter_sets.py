"""The two parameter sets of the IEEJ/NSS HDD benchmark ver. 3.1 (single-stage VCM), as data.

Transcribed from macs-lab/NSS-HDD-Benchmark (commit 11e873a): hdd_plantparam_v1.m / hdd_plantparam_v2.m (plant)
and hdd_distparam_v1.m / hdd_distparam_v2.m (disturbances; the two files hold the same numbers). Line references
are in docs/hdd-benchmark.md. Percent perturbations are stored as the files write them (percent), and the
variation table ``pert_idx`` with the files' 1-based row indices.
"""
from __future__ import annotations

from dataclasses import dataclass

# The track pitch Tp [m] (line 16) is shared with the controller package: defined once, in hdd_common.
from hdd_common.drive_geometry import TRACK_PITCH as TRACK_PITCH

RPM = 7200.0
"""Spindle speed [rev/min] (hdd_plantparam_v*.m line 25)."""
SECTORS_PER_REVOLUTION = 220
"""Servo sectors per track (line 26)."""
SAMPLE_TIME = 60.0 / RPM / SECTORS_PER_REVOLUTION
"""PES sample time Ts = 60/rpm/num_servo = 1/26400 s (line 27)."""
INPUT_SAMPLE_TIME = SAMPLE_TIME / 2.0
"""Plant-input sample time Tu = Ts/2 of the parameter files (line 30): the 2x multirate input."""
INPUT_DELAY = 10.0e-6
"""Input delay Td [s] (line 31)."""
MASS = 1e-3
"""Equivalent mass of the head actuator [kg] (line 15)."""
LOOP_GAIN_VARIATION_PERCENT = (0.0, 10.0, -10.0)
"""DeltaKp [%] (line 22), in the files' order: nominal, +10 %, -10 %."""
REVOLUTIONS_PER_RUN = 1000
"""num_sim_revolution of hdd_distparam_v*.m line 21 (8.33 s)."""


@dataclass(frozen=True)
class PlantParameterSet:
    """One hdd_plantparam_v*.m: nominal modes, their percent perturbations and the variation index table."""

    name: str
    force_constant: float  # Kf [N/A]
    frequency_hz: tuple[float, ...]  # MechFn0; mode 0 is the rigid body (a 90 Hz pivot spring in following)
    damping: tuple[float, ...]  # MechZeta0
    gain: tuple[float, ...]  # MechGain0
    delta_frequency_percent: tuple[tuple[float, ...], ...]  # DeltaFn rows
    delta_damping_percent: tuple[tuple[float, ...], ...]  # DeltaZeta rows
    delta_gain_percent: tuple[tuple[float, ...], ...]  # DeltaGain rows
    variation_rows: tuple[tuple[int, int, int], ...]  # pert_idx: 1-based rows of DeltaFn, DeltaZeta, DeltaGain

    @property
    def input_gain(self) -> float:
        """Kg = Kf/m [m/(s^2 A)] (line 20)."""
        return self.force_constant / MASS


PLANT_V1 = PlantParameterSet(
    name="HDD Benchmark Model Ver.1.0",
    force_constant=0.9512,
    frequency_hz=(90.0, 4100.0, 8200.0, 12300.0, 16400.0, 3000.0, 5000.0),
    damping=(0.5, 0.02, 0.02, 0.02, 0.02, 0.005, 0.001),
    gain=(1.0, -1.0, 1.0, -1.0, 1.0, 0.01, 0.03),
    delta_frequency_percent=(
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        (0.0, 15.0, 15.0, 10.0, 10.0, 5.0, 5.0),
        (0.0, -15.0, -15.0, -10.0, -10.0, -5.0, -5.0),
        (0.0, 15.0, -15.0, -10.0, 10.0, 5.0, 5.0),
        (0.0, -15.0, 15.0, 10.0, -10.0, -5.0, -5.0),
    ),
    delta_damping_percent=((0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),),
    delta_gain_percent=(
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0, 0.0, 0.0, -200.0, -200.0),
    ),
    variation_rows=((1, 1, 1), (1, 1, 2), (2, 1, 1), (2, 1, 2), (3, 1, 1),
                    (3, 1, 2), (4, 1, 1), (4, 1, 2), (5, 1, 1), (5, 1, 2)),
)

PLANT_V2 = PlantParameterSet(
    name="HDD Benchmark Model Ver.2.0",
    force_constant=1.0,
    frequency_hz=(90.0, 3000.0, 4100.0, 5000.0, 7000.0, 12300.0, 16400.0),
    damping=(0.5, 0.01, 0.03, 0.01, 0.01, 0.005, 0.005),
    gain=(1.0, -0.01, -1.0, 0.3, -1.0, 1.0, -1.0),
    delta_frequency_percent=(
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        (0.0, 1.0, 2.5, 0.5, 0.5, 0.5, 0.5),
        (0.0, -2.0, -5.0, -2.0, -2.0, -2.0, -2.0),
    ),
    delta_damping_percent=(
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        (0.0, 0.0, 0.0, 0.0, -50.0, -50.0, -50.0),
        (0.0, 0.0, 0.0, 0.0, 100.0, 100.0, 100.0),
    ),
    delta_gain_percent=(
        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        (0.0, -200.0, 20.0, -200.0, 0.0, 0.0, 0.0),
    ),
    variation_rows=tuple((f, z, g) for f in (1, 2, 3) for z in (1, 2, 3) for g in (1, 2)),
)

PLANT_SETS: dict[int, PlantParameterSet] = {1: PLANT_V1, 2: PLANT_V2}


@dataclass(frozen=True)
class DisturbanceParameterSet:
    """One hdd_distparam_v*.m. Amplitudes are the files' numbers before their factor scl = sqrt(2 Ts): each is the
    standard deviation (or, for flutter, the peak of sqrt(PSD) over sqrt(2 Ts)) of the disturbance sampled at Ts.
    """

    sensor_noise_sigma: float  # AmpSensorNoise / scl [track]
    force_noise_sigma: float  # AmpForceDist / scl [A]
    flutter_frequency_hz: tuple[float, ...]  # FlutterFreq
    flutter_damping: tuple[float, ...]  # FlutterFreqZeta
    flutter_amplitude: tuple[float, ...]  # AmpFlutterDist / scl [track]
    rro_harmonics: tuple[float, ...]  # FreqRRO / (rpm/60)
    rro_amplitude: tuple[float, ...]  # AmpRRO [track]
    seed_force: int = 1  # Seed_ForceDist etc.: kept as the per-disturbance stream keys
    seed_sensor: int = 2
    seed_flutter: int = 3
    seed_rro: int = 4


DISTURBANCE_V1 = DisturbanceParameterSet(
    sensor_noise_sigma=1.5e-2,
    force_noise_sigma=1.0e-4,
    flutter_frequency_hz=(750.0, 780.0, 900.0, 1020.0, 1080.0, 1230.0, 1800.0, 3000.0, 5000.0),
    flutter_damping=(0.01, 0.01, 0.01, 0.01, 0.005, 0.01, 0.005, 0.002, 0.002),
    flutter_amplitude=(0.09, 0.17, 0.20, 0.17, 0.06, 0.09, 0.06, 0.06, 0.12),
    rro_harmonics=(1.0, 2.0, 3.0),
    rro_amplitude=(0.15, 0.03, 0.006),
)
DISTURBANCE_V2 = DISTURBANCE_V1  # hdd_distparam_v2.m holds the same numbers as _v1.m (lines 15-60 identical)

DISTURBANCE_SETS: dict[int, DisturbanceParameterSet] = {1: DISTURBANCE_V1, 2: DISTURBANCE_V2}
