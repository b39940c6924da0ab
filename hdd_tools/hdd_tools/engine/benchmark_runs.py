"""Runs on the HDD benchmark plant (plant_model = hdd_benchmark) as the engine's arrays and loop.

The plant's arrays are hdd_plant_pkg.benchmark.plant.BenchmarkBatch (matrices per run, disturbances per run from
its seed: a run's sequences are the same in any batch); the controllers are packed by make_controller as for the
VCM; the loop is hdd_tools.engine.benchmark_loop.run_benchmark_loop (measure, control, advance, as the nodes). A batch is
all benchmark runs (no mix with the LuGre VCM) of one plant size (parameter set, input_rate_factor).
run_benchmark_series keeps y and qd of the whole run; run_benchmark_pes_sums keeps only the online PES sums
(engine.pes_sums) that PES scoring needs.
"""
from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from hdd_common.jit import set_threads
from hdd_common.lti import StateSpace
from hdd_common.param_spec import merged_or_raise
from hdd_controller_pkg import kernels as ck
from hdd_controller_pkg.benchmark_baseline import error_to_command
from hdd_controller_pkg.controllers import SampledController, make_controller
from hdd_plant_pkg import kernels as pk
from hdd_plant_pkg import parameters as plant_parameters
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME, TRACK_PITCH
from hdd_plant_pkg.benchmark.plant import BenchmarkBatch
from hdd_tools.engine.benchmark_loop import lanes_for, padded_blocks, run_benchmark_loop, run_benchmark_windows
from hdd_tools.engine.packing import batch_length, refuse_excitation, shared
from hdd_tools.engine.pes_sums import PesSums
from hdd_tools.engine.records import Records

BENCHMARK_MODEL = "hdd_benchmark"


def is_benchmark(plant_values: Mapping[str, object]) -> bool:
    """Whether a plant parameter dict selects the benchmark plant."""
    return plant_values.get("plant_model", "lugre_vcm") == BENCHMARK_MODEL


@lru_cache(maxsize=1)
def baseline_model() -> StateSpace:
    """The benchmark's example controller from the error [track] to (u_0, u_1) [A] at Ts (benchmark_baseline)."""
    return error_to_command(SAMPLE_TIME)


@dataclass(slots=True)
class BenchmarkResult:
    """What the loop filled: the records, the commands per plant input (N, n, m) and the runs' controllers."""

    records: Records
    commands: np.ndarray
    controller_types: list[str]
    controller_state: np.ndarray
    nn_size: int


WINDOW = 440
"""Samples per window of records in run_benchmark_series (2 revolutions): the records of a batch's window stay in
cache, and a long run needs no records of its whole length."""
Y_FIELD, QD_FIELD = pk.MEASUREMENT_FIELDS.index("y"), ck.OUTPUT_FIELDS.index("qd")


@dataclass(slots=True)
class PackedBenchmarkRuns:
    """A validated benchmark batch, ready for run_benchmark_loop."""

    batch: BenchmarkBatch
    controller_types: list[str]
    controller_parameters: np.ndarray
    controller_state: np.ndarray
    num_samples: int
    nn_size: int
    state_space: tuple = ()
    """run_benchmark_loop's state_space and state_space_state arguments (state_space_arrays)."""
    num_runs: int = 0
    """The runs asked for: the first num_runs of the batch; the others copies of the last, padding (0: none)."""
    lanes: int = 0
    """Runs per block of the loop for the padded batch (0: lanes_for's)."""

    @property
    def runs(self) -> int:
        """The runs asked for (the batch's first rows)."""
        return self.num_runs or len(self.controller_types)

    def loop_prefix(self) -> tuple:
        return self.batch.measure_arguments(), self.batch.advance_arguments(), self.controller_parameters, \
            self.controller_state

    def baseline_arguments(self) -> tuple:
        """(baseline matrices, a fresh baseline state per run, track pitch, the state_space laws' matrices and
        their state per run)."""
        baseline = baseline_model()
        N, nb = len(self.controller_types), baseline.num_states
        return ((baseline.A, baseline.B, baseline.C, baseline.D),
                (np.zeros((N, nb)), np.zeros((N, nb)), np.zeros((N, 1))), TRACK_PITCH, *self.state_space)


def state_space_arrays(controllers: Sequence[SampledController], m: int) -> tuple:
    """The state_space laws of a batch as run_benchmark_loop's per-run arrays, zero-padded to the largest state
    (the other runs' rows stay zero); ValueError naming the run whose law has not m commands per sample."""
    laws = [c.state_space_law for c in controllers]
    ns = max([law.model.num_states for law in laws if law is not None], default=0)
    N = len(controllers)
    A, B, C, D = np.zeros((N, ns, ns)), np.zeros((N, ns, 1)), np.zeros((N, m, ns)), np.zeros((N, m, 1))
    G, unit = np.zeros((N, ns, m)), np.ones(N)
    for i, law in enumerate(laws):
        if law is None:
            continue
        model, n = law.model, law.model.num_states
        if model.num_outputs != m:
            raise ValueError(f"run {i}: state_space.file has {model.num_outputs} commands per sample, the plant "
                             f"takes {m} (benchmark.input_rate_factor)")
        A[i, :n, :n], B[i, :n], C[i, :, :n], D[i] = model.A, model.B, model.C, model.D
        G[i, :n] = law.bumpless_gain()
        unit[i] = law.input_unit
    return (A, B, C, D, G), (np.zeros((N, ns)), np.zeros((N, ns)), np.zeros((N, 1)), unit)


def pack_benchmark_runs(runs: Sequence[tuple[Mapping[str, object], Mapping[str, object]]],
                        num_samples: int | None, threads: int = 0) -> PackedBenchmarkRuns:
    """Validate and pack benchmark runs; ValueError naming the run for a bad one. ``threads`` > 0: padded with
    copies of the last run to whole blocks of LANE_MULTIPLE lanes for a loop on that many threads (padded_blocks;
    a copy shares the last run's disturbances, and runs are independent: the first runs' bits are unchanged)."""
    asked, lanes = len(runs), 0
    if threads > 0 and asked > 0:
        padded, lanes = padded_blocks(asked, set_threads(threads))
        runs = [*runs, *[runs[-1]] * (padded - asked)]
    plants: list[dict[str, object]] = []
    controllers: list[SampledController] = []
    lengths = set()
    for i, (pv, cv) in enumerate(runs):
        try:
            if not is_benchmark(pv):
                raise ValueError("a batch cannot mix plant_model lugre_vcm and hdd_benchmark")
            plants.append(merged_or_raise(plant_parameters.PARAMETERS, pv, plant_parameters.CHECKS))
            controllers.append(refuse_excitation(make_controller(cv)))
        except ValueError as exc:
            raise ValueError(f"run {i}: {exc}") from None
        c = controllers[-1]
        if c.sample_time != SAMPLE_TIME:
            raise ValueError(f"run {i}: sample_time mismatch: plant {SAMPLE_TIME!r} s (hdd_benchmark), controller "
                             f"{c.sample_time!r} s")
        lengths.add(int(plants[-1]["num_samples"]) if num_samples is None else int(num_samples))  # type: ignore[call-overload]
    n = batch_length(lengths)
    nn_size = shared({c.nn_size for c in controllers}, "nn.neurons (network size)")
    batch = BenchmarkBatch.from_values(plants, n)
    baseline = baseline_model()
    for i, c in enumerate(controllers):
        if c.controller_type == "benchmark_baseline" and batch.num_inputs != baseline.num_outputs:
            raise ValueError(f"run {i}: controller_type benchmark_baseline needs benchmark.input_rate_factor = "
                             f"{baseline.num_outputs}, got {batch.num_inputs}")
    cp = np.array([c.parameters for c in controllers])
    cs = np.tile(ck.initial_state(nn_size), (len(runs), 1))
    return PackedBenchmarkRuns(batch, [c.controller_type for c in controllers], cp, cs, n, nn_size,
                               state_space_arrays(controllers, batch.num_inputs), asked, lanes)


def _block(runs: int, workers: int) -> int:
    """Runs per block of the parallel loop: one block per thread, at most MAX_LANES (the bits do not depend on
    it)."""
    return lanes_for(runs, set_threads(int(workers)))


def run_benchmark_batch(runs: Sequence[tuple[Mapping[str, object], Mapping[str, object]]],
                        num_samples: int | None, keep_weights: bool, workers: int) -> BenchmarkResult:
    """Validate, pack and run benchmark runs, every sample recorded; ValueError naming the run for a bad one."""
    packed = pack_benchmark_runs(runs, num_samples)
    N, n, m = len(runs), packed.num_samples, packed.batch.num_inputs
    records = Records.allocate(N, n, packed.nn_size, keep_weights)
    commands = np.zeros((N, n, m))
    run_benchmark_loop(*packed.loop_prefix(), 0, n, records.meas, records.ctrl, records.weights, keep_weights, True,
                       records.diverged_at, np.zeros((N, m)), commands, *packed.baseline_arguments(), 0,
                       _block(N, workers))
    records.mark_diverged()
    return BenchmarkResult(records, commands, packed.controller_types, packed.controller_state, packed.nn_size)


@dataclass(slots=True)
class BenchmarkSeries:
    """What PES scoring needs of each run: y and qd (N, n) [m], as run_benchmark_batch records them (NaN after a
    divergence, as Records.mark_diverged), and diverged_at (N,)."""

    y: np.ndarray
    qd: np.ndarray
    diverged_at: np.ndarray
    controller_types: list[str]


def run_benchmark_series(runs: Sequence[tuple[Mapping[str, object], Mapping[str, object]]],
                         num_samples: int | None = None, workers: int = 1, window: int = WINDOW) -> BenchmarkSeries:
    """The runs' y and qd, bit for bit those of run_benchmark_batch (the same loop), without records of the whole
    run: the loop steps through a window of ``window`` samples of records, reused, and only y and qd are kept
    (16 bytes a sample instead of about 200). For long runs and sweeps."""
    _check_window(window)
    return run_packed_benchmark_series(pack_benchmark_runs(runs, num_samples, workers), workers, window)


def _check_window(window: object) -> None:
    if isinstance(window, bool) or not isinstance(window, int) or window < 1:
        raise ValueError(f"window must be an integer >= 1, got {window!r}")


def _run_windows(packed: PackedBenchmarkRuns, workers: int, window: int, series: tuple, sums: PesSums | None,
                 pes: tuple) -> np.ndarray:
    """Step the packed runs from the first sample to the last through windows of ``window`` samples of records,
    reused (run_benchmark_windows: y and qd into ``series``, the window added to ``sums``); their diverged_at."""
    N, n, m = len(packed.controller_types), packed.num_samples, packed.batch.num_inputs
    w = min(window, max(1, n))
    records = Records.allocate(N, w, packed.nn_size, False)
    empty = np.zeros((0, 0))
    arrays = (empty,) * 6 + (np.zeros(0, dtype=np.bool_),) if sums is None else \
        (sums.sector_sum, sums.shift, sums.shifted_sum, sums.shifted_square, sums.tail, sums.extremes, sums.finite)
    run_benchmark_windows(*packed.loop_prefix(), n, w, records.meas, records.ctrl, records.weights,
                          records.diverged_at, np.zeros((N, m)), np.zeros((N, w, m)), *packed.baseline_arguments(),
                          packed.lanes or _block(N, workers), series, pes, arrays)
    return records.diverged_at


def run_packed_benchmark_series(packed: PackedBenchmarkRuns, workers: int = 1,
                                window: int = WINDOW) -> BenchmarkSeries:
    """run_benchmark_series on runs packed by pack_benchmark_runs (stepped in place: pack again to rerun)."""
    _check_window(window)
    N, n = len(packed.controller_types), packed.num_samples
    y, qd = np.empty((N, n)), np.empty((N, n))
    diverged_at = _run_windows(packed, workers, window, (y, qd), None, (0, 1, 0, 1.0, 1.0))
    N = packed.runs
    y, qd, diverged_at = y[:N], qd[:N], diverged_at[:N].copy()
    for i in np.flatnonzero(diverged_at >= 0):  # as Records.mark_diverged
        k = int(diverged_at[i])
        y[i, k + 1:] = np.nan
        qd[i, k:] = np.nan
    return BenchmarkSeries(y, qd, diverged_at, packed.controller_types[:N])


@dataclass(slots=True)
class BenchmarkPesSums:
    """What PES scoring needs of each run, accumulated online (engine.pes_sums.PesSums), and diverged_at (N,)."""

    sums: PesSums
    diverged_at: np.ndarray
    controller_types: list[str]
    num_samples: int


def run_benchmark_pes_sums(runs: Sequence[tuple[Mapping[str, object], Mapping[str, object]]], skip: int,
                           sectors: int, pitch: float, scale: float, num_samples: int | None = None,
                           workers: int = 1, window: int = WINDOW) -> BenchmarkPesSums:
    """The runs' online PES sums of x = ((y - qd) / pitch) * scale after ``skip`` samples, ``sectors`` a
    revolution: the loop of run_benchmark_series (the same y and qd), each window added to the sums
    (engine.pes_sums.accumulate_pes) instead of kept. A run that diverged has sums of its samples before and
    stale ones after: its diverged_at says so."""
    _check_window(window)
    if isinstance(sectors, bool) or not isinstance(sectors, int) or sectors < 1:
        raise ValueError(f"sectors per revolution must be an integer >= 1, got {sectors!r}")
    if isinstance(skip, bool) or not isinstance(skip, int) or skip < 0:
        raise ValueError(f"skip must be an integer >= 0, got {skip!r}")
    if not (math.isfinite(pitch) and pitch > 0.0 and math.isfinite(scale)):
        raise ValueError(f"pitch must be finite and > 0 and scale finite, got {pitch!r}, {scale!r}")
    packed = pack_benchmark_runs(runs, num_samples, workers)
    N, n = len(packed.controller_types), packed.num_samples
    sums = PesSums.allocate(N, n, skip, sectors)
    empty = np.zeros((0, 0))
    diverged_at = _run_windows(packed, workers, window, (empty, empty), sums,
                               (skip, sectors, sums.revolutions, float(pitch), float(scale)))
    asked = packed.runs
    sums = PesSums(*(a[:asked].copy() for a in (sums.sector_sum, sums.shift, sums.shifted_sum, sums.shifted_square,
                                              sums.tail, sums.extremes, sums.finite)),
                   sums.revolutions, sums.tail_samples)
    return BenchmarkPesSums(sums, diverged_at[:asked].copy(), packed.controller_types[:asked], n)
