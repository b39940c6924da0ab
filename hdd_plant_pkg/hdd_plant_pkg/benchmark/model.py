"""The benchmark plant: a sum of second-order modes, input current [A] -> head position [track], with the 10 us
input delay; its variations (resonance model x loop gain) and their exact discretisation.

Following SetPlantModel.m and make_plant.m: mode i is  g_i / (s^2 + 2 zeta_i w_i s + w_i^2)  (w_i = 2 pi f_i), the
plant is Kg/Tp times their sum. In seek mode the rigid-body mode becomes 1/s^2 (SetPlantModel.m lines 32-37).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hdd_common.lti import StateSpace, discretize_zoh, lift_inputs
from hdd_plant_pkg.benchmark.parameter_sets import (
    INPUT_DELAY,
    LOOP_GAIN_VARIATION_PERCENT,
    PLANT_SETS,
    SAMPLE_TIME,
    TRACK_PITCH,
    PlantParameterSet,
)


@dataclass(frozen=True)
class Mode:
    """One mechanical mode: frequency [Hz], damping ratio, modal gain (signed)."""

    frequency_hz: float
    damping: float
    gain: float


@dataclass(frozen=True)
class Variation:
    """One plant of the benchmark's set: resonance model ``model`` (0-based row of pert_idx) and loop gain."""

    index: int
    model: int
    loop_gain: float
    modes: tuple[Mode, ...]


def plant_set(param_set: int) -> PlantParameterSet:
    """The hdd_plantparam_v{param_set}.m data; ValueError for any other number."""
    if param_set not in PLANT_SETS:
        raise ValueError(f"benchmark parameter set must be one of {sorted(PLANT_SETS)}, got {param_set!r}")
    return PLANT_SETS[param_set]


def resonance_models(param_set: int, seek: bool = False) -> tuple[tuple[Mode, ...], ...]:
    """Modes of every row of pert_idx: f = f0 (1 + dF/100), zeta = zeta0 (1 + dZ/100), g = g0 (1 + dG/100)
    (hdd_plantparam_v*.m, last three lines); row 0 is the nominal full-order model Pf."""
    p = plant_set(param_set)
    models = []
    for f_row, z_row, g_row in p.variation_rows:
        modes = []
        for i in range(len(p.frequency_hz)):
            f = p.frequency_hz[i] * (1.0 + p.delta_frequency_percent[f_row - 1][i] / 100.0)
            z = p.damping[i] * (1.0 + p.delta_damping_percent[z_row - 1][i] / 100.0)
            g = p.gain[i] * (1.0 + p.delta_gain_percent[g_row - 1][i] / 100.0)
            if i == 0 and seek:
                f, z, g = 0.0, 0.0, 1.0
            modes.append(Mode(f, z, g))
        models.append(tuple(modes))
    return tuple(models)


def num_variations(param_set: int) -> int:
    """Resonance models x loop gains: 10 x 3 = 30 (v1), 18 x 3 = 54 (v2)."""
    return len(plant_set(param_set).variation_rows) * len(LOOP_GAIN_VARIATION_PERCENT)


def variation(param_set: int, index: int, seek: bool = False) -> Variation:
    """Variation ``index`` (0-based) in example1/evperf.m's order: loop gain outer (nominal, +10 %, -10 %),
    resonance model inner, i.e. index = gain_index * num_models + model (evperf.m lines 59-61)."""
    models = resonance_models(param_set, seek)
    count = len(models) * len(LOOP_GAIN_VARIATION_PERCENT)
    if isinstance(index, bool) or not isinstance(index, int) or not 0 <= index < count:
        raise ValueError(f"benchmark variation must be an integer in [0, {count - 1}] for parameter set "
                         f"{param_set}, got {index!r}")
    gain_index, model = divmod(index, len(models))
    loop_gain = 1.0 + LOOP_GAIN_VARIATION_PERCENT[gain_index] / 100.0
    return Variation(index, model, loop_gain, models[model])


def continuous_plant(param_set: int, modes: tuple[Mode, ...]) -> StateSpace:
    """Continuous model [A] -> [track]: states (x_i, x_i') per mode, x_i'' = -w^2 x_i - 2 zeta w x_i' + g_i Kg/Tp u,
    y = sum x_i (make_plant.m lines 26-38, scaled by (1/Tp) Kg as SetPlantModel.m line 54; the whole scale is put
    on B so the states are in tracks and tracks/s). No delay here: see discrete_plant."""
    scale = plant_set(param_set).input_gain / TRACK_PITCH
    n = 2 * len(modes)
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    C = np.zeros((1, n))
    for i, mode in enumerate(modes):
        w = 2.0 * math.pi * mode.frequency_hz
        A[2 * i, 2 * i + 1] = 1.0
        A[2 * i + 1, 2 * i] = -w * w
        A[2 * i + 1, 2 * i + 1] = -2.0 * mode.damping * w
        B[2 * i + 1, 0] = mode.gain * scale
        C[0, 2 * i] = 1.0
    return StateSpace(A, B, C, np.zeros((1, 1)), 0.0)


def discrete_plant(param_set: int, index: int, input_rate_factor: int = 2, input_delay: float = INPUT_DELAY,
                   seek: bool = False) -> StateSpace:
    """Variation ``index`` as a discrete state space at the PES rate Ts with ``input_rate_factor`` inputs per
    sample: the plant is discretised exactly (ZOH, input delay as extra states) at Tu = Ts/factor, then lifted to
    Ts, so input j acts over [k Ts + j Tu, k Ts + (j+1) Tu) (+ delay) and the output is the position at k Ts. The
    benchmark's parameter files use factor 2 (Tu = Ts/2, evperf.m line 64: c2d(sys_P, Tu)); factor 1 is a
    single-rate plant. The loop-gain variation multiplies the input (the "loopgain" block in front of the plant in
    example1/SimTrackFollowing.mdl). D = 0, so the output never depends on the current input."""
    if isinstance(input_rate_factor, bool) or not isinstance(input_rate_factor, int) or input_rate_factor < 1:
        raise ValueError(f"input rate factor must be an integer >= 1, got {input_rate_factor!r}")
    var = variation(param_set, index, seek)
    fast = discretize_zoh(continuous_plant(param_set, var.modes), SAMPLE_TIME / input_rate_factor, input_delay)
    return lift_inputs(fast, input_rate_factor).scaled_input(var.loop_gain)
