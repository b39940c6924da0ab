"""Runs as the engine's arrays: each (plant values, controller values) validated and packed once per distinct set.

The packing itself is the plant's and the controller's own (hdd_plant_pkg.plant.make_plant,
hdd_controller_pkg.controllers.make_controller); this module only stacks the vectors of many runs and draws each
run's noise from its own seed (hdd_plant_pkg.disturbances.noise_draws), so a run's stream is the same in any batch.
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hdd_controller_pkg import kernels as controller_kernels
from hdd_controller_pkg.controllers import SampledController, make_controller
from hdd_common.param_spec import spec_map
from hdd_plant_pkg import kernels as plant_kernels
from hdd_plant_pkg import parameters as plant_parameters
from hdd_plant_pkg.disturbances import noise_draws, noise_generator
from hdd_plant_pkg.plant import VcmPlant, make_plant

RunValues = tuple[Mapping[str, object], Mapping[str, object]]


def _key(values: Mapping[str, object], skip: str = "") -> tuple:
    return tuple(sorted((k, repr(v)) for k, v in values.items() if k != skip))


@dataclass(slots=True)
class PackedRuns:
    """Stacked vectors of N runs: parameters and initial states (rows = runs) and what the records need."""

    plant_parameters: np.ndarray  # (PLANT_PARAMS, N): one column per run
    plant_state: np.ndarray  # (PLANT_STATE, N)
    controller_parameters: np.ndarray  # (N, C)
    controller_state: np.ndarray  # (N, X)
    controller_types: list[str]
    noise_std: np.ndarray  # (N,)
    noise_seed: list[int]
    sample_time: float
    num_samples: int
    nn_size: int

    @property
    def num_runs(self) -> int:
        return self.plant_state.shape[1]

    def noise(self) -> np.ndarray:
        """(N, n) noise of every run, each drawn from its own seed (zeros where std = 0, as a single run)."""
        out = np.zeros((self.num_runs, self.num_samples))
        for i in np.flatnonzero(self.noise_std != 0.0):
            out[i] = noise_draws(noise_generator(self.noise_seed[i]), float(self.noise_std[i]), self.num_samples)
        return out


def shared(values: set, what: str) -> object:
    """The one value every run of a batch has; ValueError naming ``what`` when they differ."""
    if len(values) != 1:
        raise ValueError(f"runs of a batch need the same {what}, got {sorted(values)}")
    return next(iter(values))


def batch_length(lengths: set[int]) -> int:
    """The runs' common number of samples (>= 1)."""
    n = int(shared(lengths, "num_samples"))  # type: ignore[call-overload]
    if n < 1:
        raise ValueError(f"num_samples must be >= 1, got {n}")
    return n


def pack_runs(runs: Sequence[RunValues], num_samples: int | None = None) -> PackedRuns:
    """Validate and stack ``runs``; ValueError naming the run for a bad one or for runs that cannot share a batch
    (every run needs the same sample time, RK4 sub-steps, number of samples and NN size)."""
    if not runs:
        raise ValueError("a batch needs at least one run")
    plants: dict[tuple, VcmPlant] = {}
    controllers: dict[tuple, SampledController] = {}
    chosen_p: list[VcmPlant] = []
    chosen_c: list[SampledController] = []
    seeds: list[int] = []
    seed_spec = spec_map(plant_parameters.PARAMETERS)["noise.seed"]
    default_n = plant_parameters.defaults()["num_samples"]
    lengths = set()
    for i, (pv, cv) in enumerate(runs):
        # Runs differing only in their noise seed share one validated plant; the seed is checked on its own.
        kp, kc = _key(pv, "noise.seed"), _key(cv)
        try:
            if kp not in plants:
                plants[kp] = make_plant(pv)
            if kc not in controllers:
                controllers[kc] = make_controller(cv)
            seed = pv.get("noise.seed", seed_spec.default)
            reason = seed_spec.check(seed)
            if reason:
                raise ValueError(reason)
        except ValueError as exc:
            raise ValueError(f"run {i}: {exc}") from None
        chosen_p.append(plants[kp])
        chosen_c.append(controllers[kc])
        seeds.append(int(seed))  # type: ignore[call-overload]
        lengths.add(int(pv.get("num_samples", default_n)) if num_samples is None else int(num_samples))  # type: ignore[call-overload]
    te = {p.sample_time for p in chosen_p} | {c.sample_time for c in chosen_c}
    if len(te) != 1:
        raise ValueError(f"sample_time mismatch in the batch: {sorted(te)} s (plant and controller, every run)")
    shared({p.substeps for p in chosen_p}, "substeps")
    n = batch_length(lengths)
    nn_size = shared({c.nn_size for c in chosen_c}, "nn.neurons (network size)")
    N = len(runs)
    return PackedRuns(
        np.ascontiguousarray(np.array([p.parameters for p in chosen_p]).T), plant_kernels.initial_state(N),
        np.array([c.parameters for c in chosen_c]), np.tile(controller_kernels.initial_state(nn_size), (N, 1)),
        [c.controller_type for c in chosen_c], np.array([p.noise.std for p in chosen_p], dtype=float),
        seeds, te.pop(), n, nn_size)
