"""One Dask task: a batch of sweep runs through the batch simulator, every row scored as its bag would be.

Plain functions of picklable arguments (RunSpec lists), importable on any worker that has the project on its path.
"""
from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from hdd_tools.engine.batch_simulator import BatchTrajectory, simulate_batch
from hdd_tools.engine.run_config import RunConfig, build_run_config, run_description
from hdd_tools.evaluation.scorer import score_signals

from .plan import SEED_PARAMETER, RunSpec, seedless

# The scorer's numeric metrics kept per row (those a scenario does not define are NaN).
METRICS = ("settling_ms", "settling_5pct_ms", "settling_2pct_ms", "overshoot_pct", "recovery_ms",
           "disturbance_peak_pct", "max_abs_u", "energy", "rms_error_um", "peak_error_um", "pes_3sigma_um")


def run_configs(scenario: str, specs: Sequence[RunSpec]) -> list[RunConfig]:
    """The RunConfig of each run, equal to ``build_run_config(scenario, spec.controller, spec.overrides)``.

    Runs that differ only by their seed share one build (validation parses YAML: ~2 ms a run, more than the
    simulation of a short run); the seed, a plain validated integer, is then set in a copy."""
    built: dict[tuple, RunConfig] = {}
    out = []
    for spec in specs:
        key = (spec.controller, seedless(spec.overrides))
        base = built.get(key)
        if base is None:
            base = built[key] = build_run_config(scenario, spec.controller, overrides=list(key[1]))
        out.append(RunConfig(scenario, {**base.plant, SEED_PARAMETER: int(spec.seed)}, dict(base.controller)))
    return out


def score_row(cfg: RunConfig, bt: BatchTrajectory, i: int) -> dict[str, float]:
    """Row i of a batch scored by the scorer (the same function as a recorded bag of that run)."""
    score = score_signals(bt.t, bt.e1[i], bt.u[i], bt.y[i], bt.qd[i], run_description(cfg),
                          bt.q[i], bt.w_out[i])
    return {m: float(score.get(m, math.nan)) for m in METRICS}


def simulate_runs(scenario: str, specs: Sequence[RunSpec]) -> tuple[list[RunConfig], BatchTrajectory]:
    cfgs = run_configs(scenario, specs)
    return cfgs, simulate_batch([c.physics() for c in cfgs])


def run_batch(scenario: str, specs: Sequence[RunSpec]) -> dict[str, np.ndarray]:
    """Simulate and score one batch: columns ``row``, ``num_samples``, ``diverged_at`` and every METRICS entry, in
    specs order."""
    cfgs, bt = simulate_runs(scenario, specs)
    scores = [score_row(cfg, bt, i) for i, cfg in enumerate(cfgs)]
    columns = {"row": np.array([s.row for s in specs], dtype=np.int64),
               "num_samples": np.full(len(specs), bt.y.shape[1], dtype=np.int64),
               "diverged_at": np.asarray(bt.diverged_at, dtype=np.int64)}
    columns.update({m: np.array([s[m] for s in scores], dtype=np.float64) for m in METRICS})
    return columns


def warm_up(scenario: str = "step") -> float:
    """Load (or compile) the numba kernels and build a config in this process, before any timed task; seconds."""
    import time

    t0 = time.perf_counter()
    simulate_batch([build_run_config(scenario, c, overrides=["num_samples:=20"]).physics() for c in ("pd", "rise_nn")])
    return time.perf_counter() - t0
