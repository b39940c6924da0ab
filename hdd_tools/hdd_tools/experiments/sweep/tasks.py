"""One Dask task: a batch of sweep runs through the batch simulator, every row scored as its bag would be.

On the paper plant a row has the scorer's metrics (score_signals, as score_bag), or, ``online``, the same
accumulated while the batch steps (analysis.online_scores: no trajectory kept; energy, RMS and PES 3 sigma to its
ONLINE_RTOL, the rest bit for bit); on the HDD benchmark plant its PES
scores (scorer.pes_of_run, as ``score_bag(..., pes=True)``) from y and qd of engine.benchmark_runs.run_benchmark_series
(the engine's loop without records of the whole run), or, ``online``, from the PES sums the loop accumulates
(run_benchmark_pes_sums, scorer.pes_of_sums: no y or qd kept; NRPE and total 3 sigma to pes.ONLINE_RTOL, the rest
bit for bit). Plain functions of picklable arguments (RunSpec lists), importable on any worker that has the project
on its path.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hdd_plant_pkg.benchmark import SAMPLE_TIME
from hdd_tools.engine.batch_simulator import BatchTrajectory, simulate_batch
from hdd_tools.engine.benchmark_runs import (BenchmarkPesSums, BenchmarkSeries, run_benchmark_pes_sums,
                                             run_benchmark_series)
from hdd_tools.engine.run_config import RunConfig, build_run_config, run_description, scenario_file
from hdd_tools.analysis.online_scores import ONLINE_ROUNDED_SCORES, online_applies, simulate_scores
from hdd_tools.analysis.online_scores import ONLINE_RTOL as SCORES_RTOL
from hdd_tools.analysis.pes import ONLINE_RTOL
from hdd_tools.analysis.run_metrics import RunSetting
from hdd_tools.analysis.scorer import pes_of_run, pes_of_sums, pes_sums_arguments, score_signals

from .plan import BENCHMARK_SCENARIO, RunSpec, controller_types, seed_parameter, seedless

# The scorer's numeric metrics kept per row (those a scenario does not define are NaN).
METRICS = ("settling_ms", "settling_5pct_ms", "settling_2pct_ms", "overshoot_pct", "recovery_ms",
           "disturbance_peak_pct", "max_abs_u", "energy", "rms_error_um", "peak_error_um", "pes_3sigma_um")
# The benchmark plant's row: column -> key of scorer.pes_of_run (all in % of the track pitch).
PES_METRICS: dict[str, str] = {"nrpe_3sigma_pct": "nrpe_3sigma_percent_track", "rpe_pp_pct": "rpe_pp_percent_track",
                               "total_3sigma_pct": "total_3sigma_percent_track",
                               "tpe_pp_pct": "tpe_pp_percent_track"}


def metrics_of(scenario: str) -> tuple[str, ...]:
    """The metric columns of a sweep of ``scenario``."""
    return tuple(PES_METRICS) if scenario == BENCHMARK_SCENARIO else METRICS


_BUILT: dict[tuple, RunConfig] = {}
"""The worker's seedless builds, kept across its tasks (a benchmark sweep's tasks are one seed each of the same
variations); keyed with the scenario file's size and modification time, so an edited file is read again."""
_MAX_BUILT = 4096


def _seedless_build(scenario: str, version: tuple[int, int], controller: str, overrides: tuple[str, ...]
                    ) -> RunConfig:
    """``version``: the scenario file's (modification time, size)."""
    key = (scenario, *version, controller, overrides)
    base = _BUILT.get(key)
    if base is None:
        base = build_run_config(scenario, controller, overrides=list(overrides))
        if len(_BUILT) >= _MAX_BUILT:
            _BUILT.clear()
        _BUILT[key] = base
    return base


def run_configs(scenario: str, specs: Sequence[RunSpec]) -> list[RunConfig]:
    """The RunConfig of each run, equal to ``build_run_config(scenario, spec.controller, spec.overrides)``.

    Runs that differ only by their seed share one build (validation parses YAML: ~2 ms a run, more than the
    simulation of a short run), in this task and the worker's later ones; the seed, a plain validated integer, is
    then set in a copy."""
    out = []
    stat = scenario_file(scenario).stat()  # once a task: finding the file asks the ament index
    for spec in specs:
        base = _seedless_build(scenario, (stat.st_mtime_ns, stat.st_size), spec.controller, seedless(spec.overrides))
        out.append(RunConfig(scenario, {**base.plant, seed_parameter(scenario): int(spec.seed)},
                             dict(base.controller)))
    return out


def score_row(cfg: RunConfig, bt: BatchTrajectory, i: int) -> dict[str, float]:
    """Row i of a batch scored by the scorer (the same function as a recorded bag of that run)."""
    score = score_signals(bt.t, bt.e1[i], bt.u[i], bt.y[i], bt.qd[i], run_description(cfg),
                          bt.q[i], bt.w_out[i])
    return {m: float(score.get(m, math.nan)) for m in METRICS}


# The series score_row reads: the batch records these alone (the others read NaN).
SCORED_FIELDS = ("e1", "u", "y", "qd", "q", "w_out")


def online_rows(scenario: str, specs: Sequence[RunSpec]) -> tuple[list[dict[str, float]], int, np.ndarray] | None:
    """score_row's rows of a LuGre batch from the scores accumulated while it steps (online_scores: no trajectory
    kept; the sums to its ONLINE_RTOL), with the samples per run and diverged_at; None where that does not apply
    (a disturbance before the step)."""
    cfgs = run_configs(scenario, specs)
    settings = [RunSetting.of(c.controller, c.plant) for c in cfgs]
    if not online_applies(settings):
        return None
    with np.errstate(all="ignore"):
        scored = simulate_scores([c.physics() for c in cfgs], settings)
    num_samples = cfgs[0].num_samples if cfgs else 0
    return ([{m: float(r.metrics.get(m, math.nan)) for m in METRICS} for r in scored], num_samples,
            np.array([r.diverged_at for r in scored], dtype=np.int64))


def simulate_runs(scenario: str, specs: Sequence[RunSpec]) -> tuple[list[RunConfig], BatchTrajectory]:
    """The batch of ``specs``, recording the series score_row reads (SCORED_FIELDS)."""
    cfgs = run_configs(scenario, specs)
    return cfgs, simulate_batch([c.physics() for c in cfgs], fields=SCORED_FIELDS)


def pes_row(series: BenchmarkSeries, i: int) -> dict[str, float]:
    """Row i of a benchmark batch scored as ``score_bag(bag, pes=True)["pes"]`` scores its bag (NaN: diverged)."""
    if series.diverged_at[i] >= 0 or not np.all(np.isfinite(series.y[i])):
        return {m: math.nan for m in PES_METRICS}
    pes = pes_of_run(series.y[i], series.qd[i], SAMPLE_TIME)
    return {m: float(pes[key]) for m, key in PES_METRICS.items()}


def simulate_benchmark_runs(specs: Sequence[RunSpec]) -> tuple[list[RunConfig], BenchmarkSeries]:
    cfgs = run_configs(BENCHMARK_SCENARIO, specs)
    return cfgs, run_benchmark_series([c.physics() for c in cfgs])


def pes_sums_row(sums: BenchmarkPesSums, i: int) -> dict[str, float]:
    """pes_row from the online sums of the batch (NaN: diverged)."""
    if sums.diverged_at[i] >= 0:
        return {m: math.nan for m in PES_METRICS}
    pes = pes_of_sums(sums.sums, i, SAMPLE_TIME)
    return {m: float(pes[key]) for m, key in PES_METRICS.items()}


# The online sums' NRPE and total 3 sigma equal the recorded scores to pes.ONLINE_RTOL; the p-p scores bit for bit.
ONLINE_ROUNDED = ("nrpe_3sigma_pct", "total_3sigma_pct")


def scores_agree(a: dict[str, float], b: dict[str, float], metrics: Sequence[str], rounded: Sequence[str],
                 rtol: float) -> bool:
    """Whether two rows agree on ``metrics`` (NaN equals NaN): bit for bit, those of ``rounded`` to ``rtol``."""
    for m in metrics:
        x, y = float(a[m]), float(b[m])
        if math.isnan(x) or math.isnan(y):
            if not (math.isnan(x) and math.isnan(y)):
                return False
        elif x != y and not (m in rounded and abs(x - y) <= rtol * max(abs(x), abs(y))):
            return False
    return True


def same_pes_scores(a: dict[str, float], b: dict[str, float]) -> bool:
    """Whether two rows' PES scores agree as the online and recorded paths do (NaN equals NaN)."""
    return scores_agree(a, b, tuple(PES_METRICS), ONLINE_ROUNDED, ONLINE_RTOL)


def same_scores(a: dict[str, float], b: dict[str, float]) -> bool:
    """Whether two LuGre rows' scores agree as the online and recorded paths do (online_scores.ONLINE_RTOL)."""
    return scores_agree(a, b, METRICS, ONLINE_ROUNDED_SCORES, SCORES_RTOL)


def simulate_benchmark_scores(specs: Sequence[RunSpec]) -> tuple[list[RunConfig], BenchmarkPesSums]:
    """The batch's online PES sums (no trajectory kept), accumulated as pes_row's scores need them."""
    cfgs = run_configs(BENCHMARK_SCENARIO, specs)
    return cfgs, run_benchmark_pes_sums([c.physics() for c in cfgs], **pes_sums_arguments(SAMPLE_TIME))


def run_batch(scenario: str, specs: Sequence[RunSpec], online: bool = False) -> dict[str, np.ndarray]:
    """Simulate and score one batch: columns ``row``, ``num_samples``, ``diverged_at`` and every metric of
    ``metrics_of(scenario)``, in specs order. ``online``: scores accumulated while the batch steps, no trajectory
    kept (the benchmark plant: the PES sums, pes.ONLINE_RTOL; the LuGre plant: online_rows,
    online_scores.ONLINE_RTOL); otherwise from the records, as a re-run scores them."""
    if scenario == BENCHMARK_SCENARIO:
        if online:
            cfgs, sums = simulate_benchmark_scores(specs)
            rows = [pes_sums_row(sums, i) for i in range(len(specs))]
            num_samples, diverged_at = sums.num_samples, sums.diverged_at
        else:
            cfgs, series = simulate_benchmark_runs(specs)
            rows = [pes_row(series, i) for i in range(len(specs))]
            num_samples, diverged_at = series.y.shape[1], series.diverged_at
        columns = {"row": np.array([s.row for s in specs], dtype=np.int64),
                   "num_samples": np.full(len(specs), num_samples, dtype=np.int64),
                   "diverged_at": np.asarray(diverged_at, dtype=np.int64)}
        columns.update({m: np.array([r[m] for r in rows], dtype=np.float64) for m in PES_METRICS})
        return columns
    online_scored = online_rows(scenario, specs) if online else None
    if online_scored is not None:
        scores, num_samples, diverged_at = online_scored
    else:
        cfgs, bt = simulate_runs(scenario, specs)
        scores = [score_row(cfg, bt, i) for i, cfg in enumerate(cfgs)]
        num_samples, diverged_at = bt.y.shape[1], bt.diverged_at
    columns = {"row": np.array([s.row for s in specs], dtype=np.int64),
               "num_samples": np.full(len(specs), num_samples, dtype=np.int64),
               "diverged_at": np.asarray(diverged_at, dtype=np.int64)}
    columns.update({m: np.array([s[m] for s in scores], dtype=np.float64) for m in METRICS})
    return columns


def warm_up(scenario: str = "step") -> float:
    """Load (or compile) the numba kernels and build a config in this process, before any timed task; seconds."""
    import time

    t0 = time.perf_counter()
    if scenario == BENCHMARK_SCENARIO:
        from .plan import MIN_BENCHMARK_SAMPLES, controller_overrides

        runs = [build_run_config(scenario, c, overrides=[*controller_overrides(scenario, c),
                                                         f"num_samples:={MIN_BENCHMARK_SAMPLES}"]).physics()
                for c in controller_types(scenario)]
        run_benchmark_series(runs)
        run_benchmark_pes_sums(runs, **pes_sums_arguments(SAMPLE_TIME))
    else:
        simulate_batch([build_run_config(scenario, c, overrides=["num_samples:=20"]).physics()
                        for c in controller_types(scenario)])
    return time.perf_counter() - t0
