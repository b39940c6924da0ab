"""Runs as the engine's arrays: each (plant values, controller values) validated and packed once per distinct set.

The packing itself is the plant's and the controller's own (hdd_plant_pkg.factory.make_plant,
hdd_controller_pkg.controllers.make_controller); this module only stacks the vectors of many runs and draws each
run's noise from its own seed (hdd_plant_pkg.disturbances.noise_draws), so a run's stream is the same in any batch.
"""
from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hdd_controller_pkg import kernels as controller_kernels
from hdd_controller_pkg.controllers import SampledController, make_controller
from hdd_common.param_spec import spec_map
from hdd_plant_pkg import kernels as plant_kernels
from hdd_plant_pkg import parameters as plant_parameters
from hdd_plant_pkg.disturbances import noise_draws, noise_generator
from hdd_plant_pkg.plant import VcmPlant
from hdd_plant_pkg.factory import make_plant
from hdd_tools.engine.records import pooled_empty

RunValues = tuple[Mapping[str, object], Mapping[str, object]]


def _key(values: Mapping[str, object], skip: str = "") -> Hashable:
    """Equal for equal parameter sets (the value's type included: 1, 1.0 and True validate differently); a set
    written in another key order only misses the cache (it is validated again). ~8 us for 80 values (sorting and
    repr-ing them took ~60 us, a third of a 4096-run batch's time)."""
    if skip in values:
        values = dict(values)
        del values[skip]
    try:
        key = (tuple(values.items()), tuple(map(type, values.values())))
        hash(key)
    except TypeError:  # an unhashable value (a list): its repr
        return repr(sorted((k, repr(v)) for k, v in values.items()))
    return key


class NoiseCache:
    """The noise rows of recent (seed, std, samples): a tuner or a sweep runs the same seeds again and again, and a
    row costs ~15 us to draw (seeding PCG64 is most of it). Rows are noise_draws' own, stored read-only."""

    def __init__(self, max_values: int = 8_000_000) -> None:  # 64 MB
        self._rows: OrderedDict[tuple[int, float, int], np.ndarray] = OrderedDict()
        self._values = 0
        self._max_values = max_values
        self._lock = threading.Lock()

    def row(self, seed: int, std: float, count: int) -> np.ndarray:
        """noise_draws(noise_generator(seed), std, count), drawn once."""
        key = (seed, std, count)
        with self._lock:
            row = self._rows.get(key)
            if row is not None:
                self._rows.move_to_end(key)
                return row
        row = noise_draws(noise_generator(seed), std, count)
        row.flags.writeable = False
        with self._lock:
            if count <= self._max_values and key not in self._rows:
                self._rows[key] = row
                self._values += count
                while self._values > self._max_values:
                    self._values -= self._rows.popitem(last=False)[1].size
        return row

    def clear(self) -> None:
        """Forget every row."""
        with self._lock:
            self._rows.clear()
            self._values = 0


NOISE_CACHE = NoiseCache()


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
        out = pooled_empty((self.num_runs, self.num_samples))
        n = self.num_samples
        for i, (std, seed) in enumerate(zip(self.noise_std.tolist(), self.noise_seed)):
            if std == 0.0:
                out[i] = 0.0
            else:
                out[i] = NOISE_CACHE.row(seed, std, n)
        return out


def refuse_excitation(controller: SampledController) -> SampledController:
    """ValueError for an active excitation: it is added by the node's law object (controllers.SampledController),
    not by the kernels the engine steps."""
    if controller.excitation is not None:
        raise ValueError("excitation.kind: the engine runs no excitation (measure frequency responses through "
                         "the node's objects or the nodes: docs/workbench.md)")
    return controller


def vcm_controller(controller: SampledController) -> SampledController:
    """``controller`` if the LuGre VCM loop (run_loop) can step its law; ValueError for state_space."""
    refuse_excitation(controller)
    if controller.state_space_law is not None:
        raise ValueError("controller_type state_space runs on plant_model hdd_benchmark only (its commands per "
                         "sample are the benchmark plant's inputs)")
    return controller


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


class SeedVariants:
    """Recognises plant values equal to the last ones remembered but for their noise seed, with two comparisons
    done in C (the values, then their types: 1, 1.0 and True validate differently) instead of _key's tuple of
    every value and its hash (~8 us a run): a batch of seeds of one set is the common case. A set that does not
    match (another key order included) takes _key's path."""

    def __init__(self) -> None:
        self._probe: dict[str, object] | None = None
        self._types: tuple[type, ...] = ()
        self.plant: VcmPlant | None = None
        self.length = 0

    def remember(self, values: Mapping[str, object], plant: VcmPlant, length: int) -> None:
        if SEED in values:
            self._probe = dict(values)
            self._types = tuple(map(type, values.values()))
            self.plant, self.length = plant, length

    def matches(self, values: Mapping[str, object]) -> bool:
        probe = self._probe
        if probe is None or len(values) != len(probe) or SEED not in values:
            return False
        probe[SEED] = values[SEED]
        return values == probe and tuple(map(type, values.values())) == self._types


SEED = "noise.seed"


def pack_runs(runs: Sequence[RunValues], num_samples: int | None = None) -> PackedRuns:
    """Validate and stack ``runs``; ValueError naming the run for a bad one or for runs that cannot share a batch
    (every run needs the same sample time, RK4 sub-steps, number of samples and NN size)."""
    if not runs:
        raise ValueError("a batch needs at least one run")
    plants: dict[Hashable, VcmPlant] = {}
    controllers: dict[Hashable, SampledController] = {}
    chosen_p: list[VcmPlant] = []
    chosen_c: list[SampledController] = []
    seeds: list[int] = []
    seed_spec = spec_map(plant_parameters.PARAMETERS)[SEED]
    default_n = plant_parameters.defaults()["num_samples"]
    lengths = set()
    # The controller of each values dict seen in this call, by id (a batch often repeats one dict; the runs hold
    # the dicts for the whole call, so an id stays theirs).
    by_id: dict[int, SampledController] = {}
    variants = SeedVariants()
    for i, (pv, cv) in enumerate(runs):
        try:
            # Runs differing only in their noise seed share one validated plant; the seed is checked on its own.
            if variants.matches(pv):
                plant, length = variants.plant, variants.length
            else:
                kp = _key(pv, SEED)
                if kp not in plants:
                    plants[kp] = make_plant(pv)
                plant = plants[kp]
                length = int(pv.get("num_samples", default_n)) if num_samples is None else int(num_samples)  # type: ignore[call-overload]
                variants.remember(pv, plant, length)
            controller = by_id.get(id(cv))
            if controller is None:
                kc = _key(cv)
                if kc not in controllers:
                    controllers[kc] = vcm_controller(make_controller(cv))
                controller = by_id[id(cv)] = controllers[kc]
            seed = pv.get(SEED, seed_spec.default)
            reason = seed_spec.check(seed)
            if reason:
                raise ValueError(reason)
        except ValueError as exc:
            raise ValueError(f"run {i}: {exc}") from None
        chosen_p.append(plant)
        chosen_c.append(controller)
        seeds.append(int(seed))  # type: ignore[call-overload]
        lengths.add(length)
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
