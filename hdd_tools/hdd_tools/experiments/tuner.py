"""Automatic gain tuning: search controller gains that minimise a stated cost over a set of scenarios.

Runs the in-process simulator (the same code as the nodes) at Te = 50 us and scipy.optimize in log10 of each gain.

Cost (lower is better), summed over the scenarios of the set, each term in milliseconds:

    J = sum_s [ T_s + W_OS * OS_s + W_SAT * f_sat,s + W_U * mean|u|_s ] + P_weights

* T_s: 5 % settling time [ms] (step, inertia +-80 %), recovery time after the output impulse (disturbance), time
  after which |e1| stays below 5 % of A (sine) -- exactly the scorer's definitions (score_trajectory).
* OS_s: overshoot [% of the step] (disturbance: peak deviation of the head after the impulse, sine: peak |e1|
  after the first period, in % of A); W_OS = 0.2 ms per %.
* f_sat: fraction of samples with |u| at u_max = 3 V (saturation is in the loop; this penalises living on it);
  W_SAT = 10 ms per unit fraction.  W_U = 1 ms per volt of mean |u| (energy weight).
* Stability: a run that has not settled by the end of its window (or whose signals are not finite) costs
  UNSETTLED_MS = 100 ms plus 10 ms x log10(1 + peak late error / band), so a diverging run ranks below every
  settling one and worse divergence ranks lower still.
* Bounded NN weights: P_weights = 100 ms x (max |W| / W_NORM_MAX - 1) when max |W| > W_NORM_MAX = 100.
* A gain set the controller rejects (e.g. Te K kappa >= 1) costs INVALID = 1e4.

Usage: ``python -m hdd_tools.experiments.tuner --controller rise_nn --seed 1 --maxiter 20 --out hdd_tools/config/tuned_rise_nn.yaml``
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from hdd_common.params_file import dump_params_file
from hdd_tools.engine.run_config import CONTROLLER_NODE, RunConfig, build_run_config
from hdd_controller_pkg import parameters as controller_parameters
from hdd_controller_pkg.parameters import validate_values
from hdd_tools.engine.batch_simulator import simulate_batch
from hdd_tools.engine.simulator import Trajectory
from hdd_tools.analysis.online_scores import OnlineRun, online_applies, simulate_scores
from hdd_tools.analysis.run_metrics import RunSetting, run_metrics

SAMPLE_TIME = 5e-5  # the realistic, sampled case
METHODS = ("de", "nelder-mead", "de+nm")

W_OS = 0.2  # ms per % overshoot
W_SAT = 10.0  # ms per unit fraction of samples saturated
W_U = 1.0  # ms per volt of mean |u|
UNSETTLED_MS = 100.0
W_NORM_MAX = 100.0
INVALID = 1e4


@dataclass(frozen=True)
class TuningScenario:
    """One term of the cost: a paper scenario, extra overrides, and the (short) window used while tuning."""

    label: str
    scenario: str
    overrides: tuple[str, ...]
    tune_samples: int


SCENARIO_SET: dict[str, TuningScenario] = {s.label: s for s in (
    TuningScenario("step", "step", (), 400),  # 20 ms
    TuningScenario("inertia", "inertia", (), 600),  # +80 %, 30 ms
    TuningScenario("inertia_minus", "inertia", ("inertia_error:=-0.8",), 400),  # -80 %, 20 ms
    TuningScenario("disturbance", "disturbance", (), 1000),  # impulse at 40 ms, 10 ms to recover
    TuningScenario("sine", "sine", (), 600),  # 3 periods
    # Not in the default set: the step with the command limited to the paper's RISE-NN max |u| (both nodes).
    TuningScenario("step_u1.07", "step", ("u_max:=1.07",), 400),
)}
DEFAULT_SCENARIOS = ("step", "inertia", "inertia_minus", "disturbance", "sine")


@dataclass(frozen=True)
class Gain:
    name: str
    low: float
    high: float


# Search space, in log10 of each gain (every gain is positive and spans decades).
SPACES: dict[str, tuple[Gain, ...]] = {
    "pd": (Gain("pd.kp", 1e6, 1e9), Gain("pd.kd", 1e2, 1e5)),
    "rise_nn": (Gain("rise.alpha1", 1e2, 3e4), Gain("rise.alpha2", 1e2, 3e4), Gain("rise.ks", 1e2, 3e4),
                Gain("rise.beta1", 1e-2, 30.0), Gain("nn.K", 1e5, 1e8), Gain("nn.kappa", 1e-6, 1e-2),
                Gain("nn.width", 0.2, 2.0)),
}

# Table 1 (step row) and the NN defaults: the start of Nelder-Mead and the baseline.
TABLE1: dict[str, dict[str, float]] = {
    "pd": {"pd.kp": 2e7, "pd.kd": 1e3},
    "rise_nn": {"rise.alpha1": 1500.0, "rise.alpha2": 1500.0, "rise.ks": 1850.0, "rise.beta1": 1.0,
                "nn.K": 5e6, "nn.kappa": 1e-4, "nn.width": 0.5},
}


def to_gains(controller: str, x: Sequence[float]) -> dict[str, float]:
    return {g.name: float(10.0 ** v) for g, v in zip(SPACES[controller], x)}


def to_x(controller: str, gains: dict[str, float]) -> np.ndarray:
    return np.array([math.log10(gains[g.name]) for g in SPACES[controller]])


def bounds(controller: str) -> list[tuple[float, float]]:
    return [(math.log10(g.low), math.log10(g.high)) for g in SPACES[controller]]


def gain_overrides(gains: dict[str, object]) -> list[str]:
    return [f"{k}:={v!r}" if not isinstance(v, bool) else f"{k}:={'true' if v else 'false'}"
            for k, v in gains.items()]


# ---------------------------------------------------------------------------------------------------------------
# Scoring a trajectory exactly as the scorer scores the bag of the same run


def score_trajectory(cfg: RunConfig, tr: Trajectory, band: float = 0.05) -> dict[str, float]:
    """The scorer's metrics (run_metrics, which score_bag runs on a bag) of an in-process Trajectory: the same
    extraction on the same signals (output = q + w_out, head = q)."""
    return run_metrics(RunSetting.of(cfg.controller, cfg.plant), tr.t, tr.e1, tr.u, tr.q + tr.w_out, tr.q, band)


# ---------------------------------------------------------------------------------------------------------------
# The cost


def scenario_config(ts: TuningScenario, controller: str, gains: dict[str, object],
                    num_samples: int | None = None, params_files: list[str] | None = None) -> RunConfig:
    overrides = [*ts.overrides, f"sample_time:={SAMPLE_TIME!r}", *gain_overrides(gains)]
    if num_samples is not None:
        overrides.append(f"num_samples:={num_samples}")
    return build_run_config(ts.scenario, controller, params_files, overrides)


# The series a generation's batches record on the records path (evaluate_population(online=False)).
COST_FIELDS = ("q", "w_out", "e1", "u", "saturated", "weight_norm")


def run_summary(cfg: RunConfig, tr: Trajectory) -> OnlineRun:
    """What scenario_terms reads of a run, from its trajectory (the records path); the online path's
    online_scores.simulate_scores gives the same (its sums to online_scores.ONLINE_RTOL)."""
    finite = bool(all(np.all(np.isfinite(a)) for a in (tr.q, tr.u, tr.e1)))
    if not finite:
        return OnlineRun({}, False, math.nan, math.nan, math.nan, math.nan, -1)
    return OnlineRun(score_trajectory(cfg, tr), True, float(np.mean(tr.saturated)), float(np.mean(np.abs(tr.u))),
                     float(np.max(np.abs(tr.e1[3 * tr.e1.size // 4:]))),
                     float(np.max(tr.weight_norm)) if tr.weight_norm.size else 0.0, -1)


def scenario_terms(ts: TuningScenario, cfg: RunConfig, run: OnlineRun) -> dict[str, float]:
    """The cost terms of one run (see the module docstring), in ms, plus the metrics they came from."""
    finite = run.finite
    m = run.metrics if finite else {}
    disturbed = "recovery_ms" in m
    time_ms = m.get("recovery_ms" if disturbed else "settling_ms", float("nan"))
    over = m.get("disturbance_peak_pct" if disturbed else "overshoot_pct", float("nan"))
    terms: dict[str, float] = {}
    if not (finite and math.isfinite(time_ms) and math.isfinite(over)):
        # Not settled within the window (or blew up): large penalty, graded by the late error.
        if finite:
            scale = (abs(float(cfg.controller["reference.amplitude"])) if cfg.controller["reference.type"] == "sine"
                     else abs(float(cfg.controller["reference.target"])))
            grade = min(math.log10(1.0 + run.late_error / (0.05 * scale)), 10.0)
        else:
            grade = 10.0
        terms["time"] = UNSETTLED_MS + 10.0 * grade
        terms["overshoot"] = W_OS * min(over, 1000.0) if math.isfinite(over) else W_OS * 1000.0
    else:
        terms["time"] = time_ms
        terms["overshoot"] = W_OS * over
    terms["saturation"] = W_SAT * run.saturated_fraction if finite else W_SAT
    terms["effort"] = W_U * run.mean_abs_u if finite else W_U * 3.0
    wmax = run.max_weight_norm if finite else 0.0
    terms["weights"] = 100.0 * (wmax / W_NORM_MAX - 1.0) if wmax > W_NORM_MAX else 0.0
    if not np.isfinite(wmax):
        terms["weights"] = INVALID
    terms["total"] = sum(terms.values())
    return {**terms, **{f"m.{k}": v for k, v in m.items()}, "m.max_weight_norm": wmax}


def _scored_batch(configs: list[RunConfig], workers: int, online: bool
                  ) -> tuple[list[int], Callable[[int], OnlineRun]]:
    """(diverged_at of every run of one batch, the summary of run i): online (no trajectory kept) or from the
    records (a summary made when asked for, for the runs that did not diverge)."""
    settings = [RunSetting.of(c.controller, c.plant) for c in configs]
    with np.errstate(all="ignore"):
        if online and online_applies(settings):
            scored = simulate_scores([c.physics() for c in configs], settings, workers=workers)
            return [r.diverged_at for r in scored], scored.__getitem__
        batch = simulate_batch([c.physics() for c in configs], workers=workers, fields=COST_FIELDS)

    def summary(row: int) -> OnlineRun:
        return run_summary(configs[row], batch.row(row))

    return [int(k) for k in batch.diverged_at], summary


def evaluate_population(controller: str, population: Sequence[dict[str, object]],
                        scenarios: Sequence[str] = DEFAULT_SCENARIOS, full_length: bool = False,
                        workers: int = 1, online: bool = True) -> list[dict[str, Any]]:
    """The cost of every gain set of ``population``, each scenario's runs in one batch of the engine (a batch row
    equals the run alone, so a candidate's cost does not depend on the others): a list of
    {'cost': J, 'scenarios': {label: terms}}; INVALID (with 'error') for a gain set the controller rejects or a run
    that diverges. ``online``: the scores accumulated while the batch steps (analysis.online_scores, no
    trajectory kept; the sums to its ONLINE_RTOL), else from the recorded COST_FIELDS."""
    results: list[dict[str, Any]] = [{"cost": 0.0, "scenarios": {}} for _ in population]
    for label in scenarios:
        ts = SCENARIO_SET[label]
        live = [i for i, r in enumerate(results) if r["cost"] != INVALID]
        base = scenario_config(ts, controller, {}, None if full_length else ts.tune_samples)
        configs: dict[int, RunConfig] = {}
        for i in live:
            # The scenario's config with the candidate's gains, checked as build_run_config checks an override.
            values = {**base.controller, **population[i]}
            reasons = validate_values({s.name: values[s.name] for s in controller_parameters.PARAMETERS})
            if reasons:
                results[i] = {"cost": INVALID, "scenarios": {}, "error": "; ".join(reasons)}
            else:
                configs[i] = replace(base, controller=values)
        if not configs:
            continue
        order = list(configs)
        diverged, summary = _scored_batch([configs[i] for i in order], workers, online)
        for row, (i, diverged_at) in enumerate(zip(order, diverged)):
            if diverged_at >= 0:
                results[i] = {"cost": INVALID, "scenarios": {},
                              "error": f"{label}: measurement not finite at sample {diverged_at}"}
                continue
            terms = scenario_terms(ts, configs[i], summary(row))
            results[i]["scenarios"][label] = terms
            results[i]["cost"] += terms["total"]
    return results


def evaluate(controller: str, gains: dict[str, object], scenarios: Sequence[str] = DEFAULT_SCENARIOS,
             full_length: bool = False) -> dict[str, Any]:
    """The cost of one gain set: {'cost': J, 'scenarios': {label: terms}} (INVALID if the gains are rejected)."""
    return evaluate_population(controller, [gains], scenarios, full_length)[0]


@dataclass
class Cost:
    """J(x) over log10 gains; called with a (D, S) array (scipy's vectorized form) it evaluates the S candidates
    in one batch per scenario."""

    controller: str
    scenarios: tuple[str, ...] = DEFAULT_SCENARIOS
    fixed: dict[str, object] = field(default_factory=dict)  # e.g. {"nn.enabled": False}
    workers: int = 1  # threads of the batch engine

    def gains(self, x: Sequence[float]) -> dict[str, object]:
        return {**to_gains(self.controller, x), **self.fixed}

    def __call__(self, x: Sequence[float] | np.ndarray) -> float | np.ndarray:
        xs = np.asarray(x, dtype=float)
        if xs.ndim == 1:
            return float(evaluate(self.controller, self.gains(xs), self.scenarios)["cost"])
        costs = evaluate_population(self.controller, [self.gains(col) for col in xs.T], self.scenarios,
                                    workers=self.workers)
        return np.array([c["cost"] for c in costs])


# ---------------------------------------------------------------------------------------------------------------
# The search


@dataclass
class TuneResult:
    controller: str
    method: str
    seed: int
    maxiter: int
    gains: dict[str, float]
    cost: float
    baseline_cost: float
    nfev: int
    iterations: int
    wall_time: float
    history: list[tuple[int, int, float]]  # (iteration, nfev so far, best cost)
    scenarios: tuple[str, ...] = DEFAULT_SCENARIOS


def tune(controller: str, method: str = "de", seed: int = 1, maxiter: int = 20, popsize: int = 6,
         scenarios: Sequence[str] = DEFAULT_SCENARIOS, workers: int = 1,
         progress: Callable[[str], None] = print, polish_iter: int = 150) -> TuneResult:
    """Minimise the cost; 'de' = differential_evolution (seeded, Table 1 in the initial population),
    'nelder-mead' = Nelder-Mead from Table 1 (log space, bounded), 'de+nm' = DE for ``maxiter`` generations,
    then Nelder-Mead for ``polish_iter`` iterations from the DE best. Same seed and budget -> same result."""
    from scipy.optimize import differential_evolution, minimize

    cost = Cost(controller, tuple(scenarios), workers=workers)
    x0 = to_x(controller, TABLE1[controller])
    baseline = cost(x0)
    progress(f"tuner: {controller}, {method}, seed {seed}, maxiter {maxiter}, scenarios {', '.join(scenarios)}; "
             f"Table 1 cost {baseline:.4g}")
    t0 = time.monotonic()
    nfev = [0]
    history: list[tuple[int, int, float]] = []
    best = [baseline, x0]

    def counted(x: Sequence[float]) -> float:
        nfev[0] += 1
        return cost(x)

    def report(xk: np.ndarray, fk: float) -> None:
        if fk < best[0]:
            best[0], best[1] = fk, np.array(xk)
        history.append((len(history) + 1, nfev[0], best[0]))
        g = to_gains(controller, best[1])
        progress(f"  iter {len(history):3d}  nfev {nfev[0]:5d}  best J {best[0]:9.4f}  "
                 + " ".join(f"{k.split('.')[-1]}={v:.4g}" for k, v in g.items())
                 + f"  ({time.monotonic() - t0:.1f} s)")

    def callback(intermediate_result: Any) -> None:  # the name tells scipy to pass an OptimizeResult
        report(intermediate_result.x, float(intermediate_result.fun))

    res = None
    if method in ("de", "de+nm"):
        def population_cost(xs: np.ndarray) -> np.ndarray:  # (D, S) -> (S,): one batch per scenario
            nfev[0] += xs.shape[1]
            return cost(xs)

        res = differential_evolution(
            population_cost, bounds(controller), seed=seed, maxiter=maxiter, popsize=popsize, tol=0.0,
            atol=0.0, polish=False, updating="deferred", vectorized=True, init="latinhypercube", x0=x0,
            mutation=(0.5, 1.0), recombination=0.7, callback=callback)
    elif method != "nelder-mead":
        raise ValueError(f"unknown method {method!r}, must be one of {', '.join(METHODS)}")
    if res is not None and res.fun < best[0]:
        best[0], best[1] = float(res.fun), np.array(res.x)
    if method in ("nelder-mead", "de+nm"):
        start = x0 if method == "nelder-mead" else best[1]
        iters = maxiter if method == "nelder-mead" else polish_iter
        if method == "de+nm":
            progress(f"tuner: Nelder-Mead polish from the DE best, {iters} iterations")
        upper = np.array([hi for _, hi in bounds(controller)])
        step = np.where(start + 0.3 <= upper, 0.3, -0.3)  # stay inside the box (log10 units)
        res = minimize(counted, start, method="Nelder-Mead", bounds=bounds(controller),
                       options={"maxiter": iters, "xatol": 1e-4, "fatol": 1e-6, "initial_simplex":
                                np.vstack([start, start + np.diag(step)])},
                       callback=callback)
        if res.fun < best[0]:
            best[0], best[1] = float(res.fun), np.array(res.x)
    wall = time.monotonic() - t0
    # The params file holds 6 significant digits: report the cost of exactly those gains.
    gains = {k: float(f"{v:.6g}") for k, v in to_gains(controller, best[1]).items()}
    final = float(evaluate(controller, gains, scenarios)["cost"])
    progress(f"tuner: done in {wall:.1f} s, {nfev[0]} evaluations: J {baseline:.4g} (Table 1) -> {final:.4g}")
    return TuneResult(controller, method, seed, maxiter, gains, final, baseline, nfev[0],
                      len(history), wall, history, tuple(scenarios))


# ---------------------------------------------------------------------------------------------------------------
# Output


def params_yaml(result: TuneResult, command: str = "") -> str:
    """ROS params file with the tuned gains (section hdd_controller), usable with --params-file."""
    values: dict[str, object] = {"controller_type": result.controller}
    if result.controller == "rise_nn":
        values["nn.enabled"] = True
    values.update({k: float(f"{v:.6g}") for k, v in result.gains.items()})  # already rounded by tune()
    header = [
        f"# Tuned {result.controller} gains (hdd_tools.experiments.tuner): Te = 50 us, {result.method}, seed "
        f"{result.seed}, maxiter {result.maxiter}.",
        f"# Cost J over {', '.join(result.scenarios)}: Table 1 {result.baseline_cost:.4g} -> {result.cost:.4g} "
        f"({result.nfev} evaluations, {result.wall_time:.0f} s). See docs/tuning.md.",
    ]
    if command:
        header.append(f"# Made by: {command}")
    header.append("# Use: python bringup_scripts/run_scenario.py --scenario step --params-file <this file>")
    return "\n".join(header) + "\n" + dump_params_file({CONTROLLER_NODE: values})


def write_params(result: TuneResult, path: Path, command: str = "") -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(params_yaml(result, command), encoding="utf-8")
    return path


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hdd_tools.experiments.tuner",
                                     description="Tune PD or RISE-NN gains in process (Te = 50 us).")
    parser.add_argument("--controller", choices=tuple(SPACES), default="rise_nn")
    parser.add_argument("--method", choices=METHODS, default="de+nm")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--maxiter", type=int, default=20, help="generations (DE) / iterations (NM)")
    parser.add_argument("--polish-iter", type=int, default=150, help="Nelder-Mead iterations after DE (de+nm)")
    parser.add_argument("--popsize", type=int, default=6, help="DE population = popsize x number of gains")
    parser.add_argument("--workers", type=int, default=1, help="threads of the batch engine evaluating a generation")
    parser.add_argument("--scenarios", default=",".join(DEFAULT_SCENARIOS),
                        help=f"comma-separated subset of {', '.join(SCENARIO_SET)}")
    parser.add_argument("--out", help="write the tuned gains as a ROS params file here")
    args = parser.parse_args(argv)
    scenarios = [s for s in args.scenarios.split(",") if s]
    unknown = [s for s in scenarios if s not in SCENARIO_SET]
    if unknown:
        parser.error(f"unknown scenario(s) {', '.join(unknown)}")
    result = tune(args.controller, args.method, args.seed, args.maxiter, args.popsize, scenarios, args.workers,
                  polish_iter=args.polish_iter)
    for k, v in result.gains.items():
        print(f"  {k} = {v:.6g}")
    if args.out:
        cmd = "python -m hdd_tools.experiments.tuner " + " ".join(argv if argv is not None else sys.argv[1:])
        print(f"wrote {write_params(result, Path(args.out), cmd)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
