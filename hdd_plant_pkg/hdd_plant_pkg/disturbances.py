"""Deterministic disturbances (functions of time only) and seeded measurement noise.

Input disturbance w_in(t) [V] is added to the applied command; output disturbance w_out(t) [m]
is added to the measurement only (y = q + w_out, the paper's eq. 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hdd_common.jit import jit

INPUT_KINDS = ("none", "constant", "step", "sine")


@jit
def input_disturbance_at(kind: int, amplitude: float, start_time: float, frequency: float, t: float) -> float:
    """w_in(t) for kind = INPUT_KINDS.index(name); the one implementation (InputDisturbance, the plant's RK4)."""
    if kind == 0:
        return 0.0
    if kind == 1:
        return amplitude
    if t < start_time:
        return 0.0
    if kind == 2:
        return amplitude
    return amplitude * math.sin(2.0 * math.pi * frequency * (t - start_time))


@dataclass(frozen=True, slots=True)
class InputDisturbance:
    """w_in(t): none -> 0; constant -> A; step -> A for t >= t0; sine -> A sin(2 pi f (t - t0))
    for t >= t0 (0 before, so the sine starts at zero without a jump)."""

    kind: str = "none"
    amplitude: float = 0.0
    start_time: float = 0.0
    frequency: float = 0.0

    def __post_init__(self) -> None:
        if self.kind not in INPUT_KINDS:
            raise ValueError(f"input disturbance kind must be one of {', '.join(INPUT_KINDS)}")

    @property
    def code(self) -> int:
        """Index of ``kind`` in INPUT_KINDS (what input_disturbance_at takes)."""
        return INPUT_KINDS.index(self.kind)

    def __call__(self, t: float) -> float:
        return input_disturbance_at(self.code, self.amplitude, self.start_time, self.frequency, t)


@jit
def output_pulse_at(amplitude: float, time: float, width: float, t: float) -> float:
    """w_out(t): ``amplitude`` on [time, time + width), else 0; the one implementation (OutputPulse, the kernels)."""
    if amplitude != 0.0 and time <= t < time + width:
        return amplitude
    return 0.0


@dataclass(frozen=True, slots=True)
class OutputPulse:
    """w_out(t): rectangular pulse of ``amplitude`` [m] on [time, time + width)."""

    amplitude: float = 0.0
    time: float = 40e-3
    width: float = 0.25e-3

    def __call__(self, t: float) -> float:
        return output_pulse_at(self.amplitude, self.time, self.width, t)


def noise_generator(seed: int) -> np.random.Generator:
    """The measurement noise's generator of one run: numpy's PCG64 seeded with the run's own seed."""
    return np.random.Generator(np.random.PCG64(seed))


def noise_draws(rng: np.random.Generator, std: float, count: int) -> np.ndarray:
    """The next ``count`` noise samples of a run's stream: std * standard normal, drawn by numpy's generator.

    numpy's Generator.standard_normal keeps no state between calls besides the bit generator's, so draws of
    any sizes in sequence give the same stream (tests/unit/test_plant.py checks it): a run's noise does not depend
    on the block size of the node or on the batch it is in."""
    return rng.standard_normal(count) * std


@dataclass(slots=True)
class MeasurementNoise:
    """Gaussian noise_k with std ``std`` [m] from PCG64(seed).

    Drawn in blocks for speed; noise_k depends only on (seed, std, k), not on how often or in
    which order samples were asked for, because blocks are always generated in sequence.
    """

    std: float
    seed: int
    block: int = 4096
    _rng: np.random.Generator = field(init=False, repr=False)
    _base: int = field(init=False, repr=False)
    _buf: list[float] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._restart()

    def _restart(self) -> None:
        self._rng = noise_generator(self.seed)
        self._base = 0
        self._buf = []

    def __call__(self, k: int) -> float:
        if self.std == 0.0:
            return 0.0
        if k < self._base:
            # Going back in time: replay the stream from the seed (rare; keeps memory bounded).
            self._restart()
        while k >= self._base + len(self._buf):
            self._base += len(self._buf)
            # tolist() converts to Python floats once per block: the hot path stays numpy-free.
            self._buf = noise_draws(self._rng, self.std, self.block).tolist()
        return self._buf[k - self._base]
