"""Gain tuning on the HDD benchmark plant with the benchmark's own cost: the worst NRPE 3 sigma [% track] over a
few plant variations, every disturbance on, through the batch engine (benchmark_study.score_runs).

    python -m hdd_tools.experiments.pes_tuner --controller pd --seed 1 --maxiter 12

scipy's differential evolution in log10 of each gain (seeded, the grid search's GRID_GAINS in the initial
population, one engine batch per generation). A gain set the controller rejects, or one unstable on any variation, costs INVALID.
The experiments/tuner.py cost (settling time, overshoot on the paper's scenarios) does not apply to track following.
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hdd_controller_pkg.parameters import validate_values
from hdd_plant_pkg.benchmark import SECTORS_PER_REVOLUTION
from hdd_tools.experiments.benchmark_study import GRID_GAINS, GRID_REVOLUTIONS, GRID_VARIATIONS, controller_values, \
    plant_values, score_runs

INVALID = 1e4
# Search spaces (log10), around the hand-derived PD-like gains of docs/hdd-benchmark.md section 7.
SPACES: dict[str, dict[str, tuple[float, float]]] = {
    "pd": {"pd.kp": (1e3, 1e5), "pd.kd": (0.5, 20.0), "derivative_cutoff_hz": (1000.0, 10000.0)},
    "rise_nn": {"rise.alpha1": (1e2, 1e4), "rise.ks": (0.5, 20.0), "rise.alpha2": (10.0, 1e4),
                "rise.beta1": (1e-4, 1.0), "derivative_cutoff_hz": (1000.0, 10000.0)},
}


@dataclass
class PesCost:
    """J(gains) = max over GRID_VARIATIONS of NRPE 3 sigma; vectorised over candidates (columns of a (D, S) array)."""

    controller: str
    seed: int = 1
    revolutions: int = GRID_REVOLUTIONS
    workers: int = 1

    def gains(self, x: Sequence[float]) -> dict[str, object]:
        tuned = {name: float(10.0 ** v) for name, v in zip(SPACES[self.controller], x)}
        return {**GRID_GAINS[self.controller], **tuned}

    def __call__(self, xs: np.ndarray) -> np.ndarray:
        xs = np.asarray(xs, dtype=float).reshape(len(SPACES[self.controller]), -1)
        n = self.revolutions * SECTORS_PER_REVOLUTION
        costs = np.full(xs.shape[1], INVALID)
        runs, owners = [], []
        for j in range(xs.shape[1]):
            cv = controller_values(self.controller, {self.controller: self.gains(xs[:, j])})
            if validate_values(cv):
                continue
            for v in GRID_VARIATIONS:
                runs.append((plant_values("all", v, 1, self.seed, n), cv))
                owners.append(j)
        if runs:
            with np.errstate(all="ignore"):
                scores = score_runs(runs, self.workers)
            worst: dict[int, float] = {}
            for j, s in zip(owners, scores):
                worst[j] = max(worst.get(j, 0.0), math.inf if s is None else s.nrpe_3sigma)
            for j, w in worst.items():
                costs[j] = w if math.isfinite(w) else INVALID
        return costs


def tune_pes(controller: str, seed: int = 1, maxiter: int = 12, popsize: int = 6, workers: int = 1
             ) -> tuple[dict[str, object], float, float]:
    """(best gains, their cost, GRID_GAINS' cost)."""
    from scipy.optimize import differential_evolution

    cost = PesCost(controller, seed, workers=workers)
    names = list(SPACES[controller])
    start = np.array([math.log10(float(GRID_GAINS[controller][name])) for name in names])
    baseline = float(cost(start.reshape(-1, 1))[0])
    t0 = time.monotonic()

    def callback(intermediate_result) -> None:
        print(f"  best J {intermediate_result.fun:.4f}  "
              + " ".join(f"{k}={v:.4g}" for k, v in cost.gains(intermediate_result.x).items())
              + f"  ({time.monotonic() - t0:.0f} s)", flush=True)

    res = differential_evolution(cost, [(math.log10(lo), math.log10(hi)) for lo, hi in SPACES[controller].values()],
                                 seed=seed, maxiter=maxiter, popsize=popsize, tol=0.0, atol=0.0, polish=False,
                                 updating="deferred", vectorized=True, init="latinhypercube", x0=start,
                                 callback=callback)
    return cost.gains(res.x), float(res.fun), baseline


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controller", choices=tuple(SPACES), required=True)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--maxiter", type=int, default=12)
    parser.add_argument("--popsize", type=int, default=6)
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args(argv)
    if args.seed < 0 or args.maxiter < 1 or args.popsize < 1 or args.workers < 1:
        parser.error("--seed must be >= 0, --maxiter, --popsize and --workers >= 1")
    gains, best, baseline = tune_pes(args.controller, args.seed, args.maxiter, args.popsize, args.workers)
    print(f"{args.controller}: worst NRPE 3 sigma over variations {list(GRID_VARIATIONS)} ({GRID_REVOLUTIONS} "
          f"revolutions): grid gains {baseline:.3f} -> tuned {best:.3f} %track")
    print("gains:", {k: (round(v, 6) if isinstance(v, float) else v) for k, v in gains.items()})
    return 0


if __name__ == "__main__":
    sys.exit(main())
