"""The benchmark's plant and disturbances as one discrete model at the PES rate, for design and analysis.

Everything is at Ts with the plant's two half-sample inputs (u_0, u_1) [A] and built from the benchmark's own
modules (hdd_plant_pkg.benchmark: model.py for the plant, disturbances.py and parameter_sets.py for the noise
levels and the flutter filters), so a design sees exactly the models the simulation runs:

    plant    xp+ = Ap xp + Bp (u + w_force),  y = Cp xp  (head position at k Ts [track]),
             y_mid = Cm xp + Dm u            (head position at k Ts + Ts/2: the fast model one half-sample on)
    flutter  xf+ = Af xf + Bf w_flutter,      d_f = Cf xf   (the ZOH filters of disturbances.flutter, exact)
    PES      = y + d_f + d_rro + v_sensor

Noise: w_force (2,) white, each half-sample std force_noise_sigma sqrt(2) (the benchmark's PSD scaling at Tu =
Ts/2); w_flutter (one per mode) unit white; v_sensor white, std sensor_noise_sigma. The RRO is periodic (its three
spindle harmonics with seed-drawn phases and the written-in sequence); it is not part of the stochastic model.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hdd_common.lti import StateSpace, discretize_zoh, lift_inputs
from hdd_plant_pkg.benchmark.disturbances import flutter_mode_filter
from hdd_plant_pkg.benchmark.model import Mode, continuous_plant, variation
from hdd_plant_pkg.benchmark.parameter_sets import DISTURBANCE_SETS, INPUT_DELAY, SAMPLE_TIME

INPUT_RATE_FACTOR = 2


@dataclass(frozen=True)
class PlantModel:
    """A variation's plant at Ts: the lifted model (two inputs, output at k Ts) and the mid-sample output map."""

    lifted: StateSpace
    mid_C: np.ndarray  # (1, n): y_mid = mid_C x + mid_D u
    mid_D: np.ndarray  # (1, 2)
    fast: StateSpace  # the model at Tu = Ts/2 (one input) it was lifted from
    param_set: int
    index: int


@dataclass(frozen=True)
class DisturbanceModel:
    """The stochastic disturbances at Ts: flutter as a state space with unit white inputs, noise levels."""

    flutter: StateSpace  # inputs: one unit white noise per mode, output d_f [track]
    force_std: float  # std of each half-sample force noise [A]
    sensor_std: float  # [track]


def plant_model(param_set: int, index: int, input_delay: float = INPUT_DELAY) -> PlantModel:
    """Variation ``index`` of ``param_set`` as model.discrete_plant builds it, with the mid-sample output."""
    var = variation(param_set, index)
    return plant_of_modes(param_set, var.modes, var.loop_gain, index, input_delay)


def plant_of_modes(param_set: int, modes: tuple[Mode, ...], loop_gain: float = 1.0, index: int = -1,
                   input_delay: float = INPUT_DELAY) -> PlantModel:
    """The plant of any modes (a design model: e.g. the nominal modes with more damping), at Ts with the mid-sample
    output, exactly as model.discrete_plant discretises a variation."""
    fast = discretize_zoh(continuous_plant(param_set, modes), SAMPLE_TIME / INPUT_RATE_FACTOR, input_delay)
    fast = fast.scaled_input(loop_gain)
    lifted = lift_inputs(fast, INPUT_RATE_FACTOR)
    mid_C = fast.C @ fast.A
    mid_D = np.hstack([fast.C @ fast.B, np.zeros((1, 1))])
    return PlantModel(lifted, mid_C, mid_D, fast, param_set, index)


def spread_modes(modes: tuple[Mode, ...], spreads: tuple[float, ...], drop_gain_below: float = 0.0
                 ) -> tuple[Mode, ...]:
    """A multi-model design plant: each resonance (all but mode 0) replaced by copies at f (1 + s) for s in
    ``spreads``, each with 1/len(spreads) of its gain, so the design sees the resonance over the band the plant
    set spans (a controller that inverts the nominal resonance exactly is not robust to a 15 % shift); modes with
    |gain| < drop_gain_below are left out (the benchmark's small 3 and 5 kHz modes flip sign between
    variations: their mean is zero)."""
    out = [modes[0]]
    for m in modes[1:]:
        if abs(m.gain) < drop_gain_below:
            continue
        out.extend(Mode(m.frequency_hz * (1.0 + s), m.damping, m.gain / len(spreads)) for s in spreads)
    return tuple(out)


def damped_modes(modes: tuple[Mode, ...], factor: float) -> tuple[Mode, ...]:
    """The modes with every resonance's damping (all but the rigid-body mode 0) times ``factor``."""
    return (modes[0], *(Mode(m.frequency_hz, m.damping * factor, m.gain) for m in modes[1:]))


def disturbance_model(param_set: int = 1) -> DisturbanceModel:
    """The flutter modes of disturbances.flutter (each unit-PSD white noise held over Ts through its filter, i.e.
    the filter with peak a driven by unit-variance white noise) stacked, and the noise levels."""
    dist = DISTURBANCE_SETS[param_set]
    blocks = [discretize_zoh(flutter_mode_filter(f, z, a), SAMPLE_TIME)
              for f, z, a in zip(dist.flutter_frequency_hz, dist.flutter_damping, dist.flutter_amplitude)]
    n = sum(b.num_states for b in blocks)
    A, B, C = np.zeros((n, n)), np.zeros((n, len(blocks))), np.zeros((1, n))
    i = 0
    for j, b in enumerate(blocks):
        s = b.num_states
        A[i:i + s, i:i + s], B[i:i + s, j:j + 1], C[:, i:i + s] = b.A, b.B, b.C
        i += s
    flutter = StateSpace(A, B, C, np.zeros((1, len(blocks))), SAMPLE_TIME)
    force_std = dist.force_noise_sigma * math.sqrt(INPUT_RATE_FACTOR)
    return DisturbanceModel(flutter, force_std, dist.sensor_noise_sigma)


@dataclass(frozen=True)
class AugmentedModel:
    """Plant and flutter in one state x = (xp, xf), with the noise covariances and the error outputs.

        x+ = A x + B u + G w,   w = (w_force (2), w_flutter (modes)), E[w w'] = W
        pes = C x + v,  E[v^2] = V
        z = (sampled error C x, mid-sample error Cz_mid x + Dz_mid u)  (without the sensor noise)
    """

    A: np.ndarray
    B: np.ndarray
    G: np.ndarray
    W: np.ndarray
    C: np.ndarray
    V: float
    mid_C: np.ndarray
    mid_D: np.ndarray
    num_plant_states: int


def rro_oscillators(harmonics_hz: tuple[float, ...], radius: float, noise_std: float) -> StateSpace:
    """The RRO's spindle harmonics as lightly damped discrete oscillators (pole radius ``radius`` < 1 at each
    frequency) driven by white noise of std ``noise_std`` [track]: in a design model, the estimator tracks them
    and the regulator cancels them (a peak filter at each harmonic in the controller)."""
    n = 2 * len(harmonics_hz)
    A, B, C = np.zeros((n, n)), np.zeros((n, len(harmonics_hz))), np.zeros((1, n))
    for i, f in enumerate(harmonics_hz):
        w = 2.0 * math.pi * f * SAMPLE_TIME
        A[2 * i:2 * i + 2, 2 * i:2 * i + 2] = radius * np.array([[math.cos(w), -math.sin(w)],
                                                                  [math.sin(w), math.cos(w)]])
        B[2 * i, i] = noise_std
        C[0, 2 * i] = 1.0
    return StateSpace(A, B, C, np.zeros((1, len(harmonics_hz))), SAMPLE_TIME)


def with_output_disturbance(dist: DisturbanceModel, extra: StateSpace) -> DisturbanceModel:
    """``dist`` whose output disturbance also has ``extra`` (unit white inputs), e.g. rro_oscillators."""
    F = dist.flutter
    n1, n2, q1, q2 = F.num_states, extra.num_states, F.num_inputs, extra.num_inputs
    A = np.zeros((n1 + n2, n1 + n2))
    A[:n1, :n1], A[n1:, n1:] = F.A, extra.A
    B = np.zeros((n1 + n2, q1 + q2))
    B[:n1, :q1], B[n1:, q1:] = F.B, extra.B
    C = np.hstack([F.C, extra.C])
    return DisturbanceModel(StateSpace(A, B, C, np.zeros((1, q1 + q2)), SAMPLE_TIME), dist.force_std,
                            dist.sensor_std)


def augmented(plant: PlantModel, dist: DisturbanceModel) -> AugmentedModel:
    """The design model of one variation."""
    P, F = plant.lifted, dist.flutter
    n_p, n_f, m, q = P.num_states, F.num_states, P.num_inputs, F.num_inputs
    n = n_p + n_f
    A = np.zeros((n, n))
    A[:n_p, :n_p], A[n_p:, n_p:] = P.A, F.A
    B = np.vstack([P.B, np.zeros((n_f, m))])
    G = np.zeros((n, m + q))
    G[:n_p, :m], G[n_p:, m:] = P.B, F.B
    W = np.diag([dist.force_std ** 2] * m + [1.0] * q)
    C = np.hstack([P.C, F.C])
    mid_C = np.hstack([plant.mid_C, F.C])  # the flutter of sample k held to the half-sample
    return AugmentedModel(A, B, G, W, C, dist.sensor_std ** 2, mid_C, plant.mid_D.copy(), n_p)
