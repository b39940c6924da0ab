"""The benchmark plant as runs of the engine: its arrays for a batch (``BenchmarkBatch``) and one run with the
plant node's protocol (``BenchmarkPlant``: measure(k), last_sample, advance(u), like VcmPlant), both stepped by the kernels of
hdd_plant_pkg.benchmark.kernels. Positions are in metres (tracks x TRACK_PITCH), so every controller and scorer of
the project works on it unchanged; the PES in tracks is y / TRACK_PITCH.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from hdd_common.lti import StateSpace
from hdd_common.layouts.plant_measurement import MEASUREMENT_SIZE
from hdd_plant_pkg.benchmark import kernels
from hdd_plant_pkg.benchmark import parameters as benchmark_parameters
from hdd_plant_pkg.benchmark.model import discrete_plant, variation
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME
from hdd_plant_pkg.benchmark.disturbances import BenchmarkDisturbances
from hdd_plant_pkg.benchmark.run import benchmark_disturbances
from hdd_plant_pkg.plant import MeasuredPlant

BENCHMARK_NAMES = frozenset(spec.name for spec in benchmark_parameters.PARAMETERS)
MODEL_NAMES = frozenset(("benchmark.variation", "benchmark.input_delay", "benchmark.seek_mode"))
"""The benchmark.* names that choose the plant model only (the disturbances depend on the others)."""


def benchmark_values(plant_values: Mapping[str, object]) -> dict[str, object]:
    """The benchmark.* entries of a plant parameter dict."""
    return {name: value for name, value in plant_values.items() if name in BENCHMARK_NAMES}


@lru_cache(maxsize=256)
def _plant_of(param_set: int, index: int, factor: int, delay: float, seek: bool) -> tuple[StateSpace, np.ndarray]:
    """(discrete plant, velocity read-out Cv) of a variation; built once per distinct model (expm)."""
    plant = discrete_plant(param_set, index, factor, delay, seek)
    cv = np.zeros((1, plant.num_states))
    cv[0, 1:2 * len(variation(param_set, index, seek).modes):2] = 1.0  # states (x_i, x_i') per mode come first
    return plant, cv


@dataclass(slots=True)
class BenchmarkBatch:
    """N benchmark runs of n samples as the kernels' arrays (leading axis = run)."""

    A: np.ndarray
    B: np.ndarray
    Cy: np.ndarray  # (N, 2, nx): the plant's C (position [track]) and the velocity's [track/s]
    Dy: np.ndarray  # (N, 2, m): zeros (the plant has no feed-through)
    x: np.ndarray
    x_next: np.ndarray
    output: np.ndarray  # (D, n, 2): every output disturbance [track], its sensor-noise part [track]
    force: np.ndarray  # (D, n, m) force noise [A]
    held: np.ndarray  # (N,) first command of the last sample
    plant_input: np.ndarray  # (N, m) scratch
    y2: np.ndarray  # (N, 2) scratch
    zero_u: np.ndarray  # (1, m): the measurement's input (zeros)
    source: np.ndarray  # (N,): the run's disturbance set (row of output and force; runs may share one)

    @property
    def num_inputs(self) -> int:
        return int(self.B.shape[2])

    @classmethod
    def from_values(cls, runs: Sequence[Mapping[str, object]], n: int) -> BenchmarkBatch:
        """Arrays of the runs' plants (each a validated, complete plant parameter dict) for n samples; ValueError
        when their models differ in size (parameter set and input_rate_factor must be the same for a batch)."""
        models, source = [], []
        # The disturbances do not depend on the plant model: drawn and kept once per distinct set.
        drawn: dict[tuple, int] = {}
        sets: list[BenchmarkDisturbances] = []
        for values in runs:
            v: dict = benchmark_parameters.validated(benchmark_values(values))
            key = tuple(sorted((name, repr(value)) for name, value in v.items() if name not in MODEL_NAMES))
            models.append(_plant_of(int(v["benchmark.parameter_set"]), int(v["benchmark.variation"]),
                                    int(v["benchmark.input_rate_factor"]), float(v["benchmark.input_delay"]),
                                    bool(v["benchmark.seek_mode"])))
            if key not in drawn:
                drawn[key] = len(sets)
                sets.append(benchmark_disturbances(v, int(v["benchmark.seed"]), n))
            source.append(drawn[key])
        if any(np.any(p.D != 0.0) for p, _ in models):
            raise ValueError("the benchmark plant has a direct feed-through (D != 0): the loop would be algebraic")
        shapes = {(p.A.shape, p.B.shape) for p, _ in models}
        if len(shapes) != 1:
            raise ValueError(f"benchmark runs of a batch need plants of one size (same benchmark.parameter_set and "
                             f"input_rate_factor), got A, B shapes {sorted(shapes)}")
        N, nx, m = len(models), models[0][0].num_states, models[0][0].num_inputs
        stack = lambda arrays: np.ascontiguousarray(np.array(arrays, dtype=np.float64))  # noqa: E731
        output = np.zeros((len(sets), n, 2))
        for j, d in enumerate(sets):
            output[j, :, 0] = d.output
            output[j, :, 1] = d.sensor
        return cls(stack([p.A for p, _ in models]), stack([p.B for p, _ in models]),
                   stack([np.vstack([p.C, cv]) for p, cv in models]), np.zeros((N, 2, m)), np.zeros((N, nx)),
                   np.zeros((N, nx)), output, stack([d.force for d in sets]).reshape(len(sets), n, m), np.zeros(N),
                   np.zeros((N, m)), np.zeros((N, 2)), np.zeros((1, m)), np.array(source, dtype=np.int64))

    def measure_arguments(self) -> tuple:
        """benchmark_measure_batch's arguments before (meas, k, record, lo, hi) (Cy as kernels.sparse_entries)."""
        return kernels.sparse_entries(self.Cy), self.x, self.disturbances(), self.held, self.y2

    def advance_arguments(self) -> tuple:
        """benchmark_advance_batch's arguments (A, B, x, x_next) and (force, plant_input, held) around u (A and B
        as kernels.sparse_entries)."""
        return ((kernels.sparse_entries(self.A), kernels.sparse_entries(self.B), self.x, self.x_next),
                (self.disturbances(), self.plant_input, self.held))

    def disturbances(self) -> tuple:
        """The kernels' disturbances: (output, force, source)."""
        return self.output, self.force, self.source


class BenchmarkPlant(MeasuredPlant):
    """One benchmark run with VcmPlant's protocol: measure(k) gives y_k [m] (last_sample the whole measurement row,
    in metres); advance(u) holds u [A] on every
    plant input (a single-rate controller); advance_commands(us) gives one command per input."""

    def __init__(self, values: Mapping[str, object]) -> None:
        self.values = dict(values)
        self.sample_time = SAMPLE_TIME
        self.num_samples = int(values["num_samples"])  # type: ignore[call-overload]
        self.batch = BenchmarkBatch.from_values([values], self.num_samples)
        self._row = np.zeros((1, 1, MEASUREMENT_SIZE))
        self._row_view = memoryview(self._row[0, 0])
        self._u = np.zeros((1, self.batch.num_inputs))
        self._k = 0
        self._advanced()
        # The kernels' arguments, built once (the arrays are stepped in place): the node calls them every sample.
        self._measure_args = self.batch.measure_arguments()
        (A, B, x, x_next), (force, plant_input, held) = self.batch.advance_arguments()
        self._advance_args = (A, B, x, x_next, self._u, force, plant_input, held)

    @property
    def k(self) -> int:
        """Index of the next sample to be measured."""
        return self._k

    @property
    def num_inputs(self) -> int:
        return self.batch.num_inputs

    @property
    def state_vector(self) -> np.ndarray:
        """The plant's LTI state x (tracks, tracks/s, delayed inputs), a copy."""
        return self.batch.x[0].copy()

    def _measure_row(self, k: int) -> None:
        """k < num_samples: the disturbances are precomputed for the run."""
        if k >= self.num_samples:
            raise ValueError(f"measure({k}): the benchmark plant's disturbances end at num_samples = "
                             f"{self.num_samples}")
        kernels.benchmark_measure_batch(*self._measure_args, self._row, k, 0, 0, 1)

    def advance(self, u_command: float) -> None:
        """Hold u_command [A] over [t_k, t_k+1) on every plant input and step to sample k+1."""
        if not math.isfinite(u_command):
            raise ValueError(f"advance: command must be finite, got {u_command!r}")
        self._u.fill(u_command)
        self._step()

    def advance_commands(self, commands: Sequence[float]) -> None:
        """One command per plant input (input j acts over the j-th part of the sample)."""
        if len(commands) != self.num_inputs or not all(math.isfinite(c) for c in commands):
            raise ValueError(f"advance: need {self.num_inputs} finite commands, got {list(commands)!r}")
        self._u[0] = commands
        self._step()

    def _step(self) -> None:
        # The kernels index the disturbances by the sample: a batch of one at sample k.
        kernels.benchmark_advance_batch(*self._advance_args, self._k, 0, 1)
        self._k += 1
        self._advanced()

    def continue_from(self, old: BenchmarkPlant) -> None:
        """Take over ``old``'s run (state, last command, sample index); the models must have the same size."""
        if not isinstance(old, BenchmarkPlant) or old.batch.x.shape != self.batch.x.shape:
            raise ValueError("a run-time change cannot change plant_model, benchmark.parameter_set or "
                             "benchmark.input_rate_factor")
        self.batch.x[:] = old.batch.x
        self.batch.held[:] = old.batch.held
        self._k = old.k
        self._advanced()
