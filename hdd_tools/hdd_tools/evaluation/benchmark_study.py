"""The HDD benchmark study: the benchmark's baseline, PD and RISE-NN on the IEEJ/NSS benchmark plant, through the
engine (simulate_batch), scored as the benchmark does (NRPE 3 sigma, RPE p-p in % of track; mean and worst over the
plant variations), with every disturbance and with each one alone.

    python -m hdd_tools.evaluation.benchmark_study --revolutions 100 --seed 1 --markdown table.md

PD and RISE-NN run with gains tuned for this plant (GAINS): a coarse grid search (``--grid pd``, ``--grid rise_nn``)
gave GRID_GAINS, the PES tuner (evaluation.pes_tuner) refined them; cost: the worst NRPE 3 sigma over three
variations. The paper plant's gains are for a 1 kg mass in metres and volts and are unstable here.
"""
from __future__ import annotations

import argparse
import itertools
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from hdd_plant_pkg.benchmark import SAMPLE_TIME, SECTORS_PER_REVOLUTION, TRACK_PITCH, num_variations
from hdd_tools.engine.batch_simulator import simulate_batch
from hdd_tools.evaluation.pes import PesScore, PesSummary, position_error_tracks, score_pes, summarise, \
    transient_samples

DISTURBANCES = ("force_noise", "sensor_noise", "flutter", "rro")
CASES = ("all", *DISTURBANCES)
TRACK_FOLLOWING: dict[str, object] = {"sample_time": SAMPLE_TIME, "reference.type": "step", "reference.target": 0.0}
GRID_GAINS: dict[str, dict[str, object]] = {
    "benchmark_baseline": {},
    "pd": {"pd.kp": 5.0e3, "pd.kd": 4.0, "derivative_cutoff_hz": 3000.0},
    "rise_nn": {"rise.alpha1": 1250.0, "rise.ks": 3.0, "rise.alpha2": 1000.0, "rise.beta1": 0.01,
                "nn.enabled": True, "derivative_cutoff_hz": 3000.0},
}
"""The best of the grid search (``--grid``): the PES tuner's start."""
GAINS: dict[str, dict[str, object]] = {
    "benchmark_baseline": {},
    "pd": {"pd.kp": 5145.827649, "pd.kd": 6.599102, "derivative_cutoff_hz": 1585.093501},
    "rise_nn": {"rise.alpha1": 122.846509, "rise.ks": 9.03255, "rise.alpha2": 55.173322, "rise.beta1": 0.00536,
                "nn.enabled": True, "derivative_cutoff_hz": 1092.596202},
}
"""The study's gains: from GRID_GAINS by the PES tuner (python -m hdd_tools.evaluation.pes_tuner --controller pd
(rise_nn) --seed 1 --maxiter 12; docs/hdd-benchmark.md section 7)."""
SAMPLES_PER_BATCH = 2_000_000  # runs x samples of one engine batch: bounds the records' memory (~0.4 GB)
UNSTABLE_PES_TRACKS = 10.0  # a run whose |PES| exceeds 10 tracks is counted unstable (no score)


@dataclass(frozen=True)
class StudyRow:
    controller: str
    case: str
    summary: PesSummary | None  # None: unstable on some variation
    unstable: tuple[int, ...]


def plant_values(case: str, variation: int, parameter_set: int, seed: int, n: int) -> dict[str, object]:
    """The benchmark plant of one run: ``case`` "all" or the one disturbance kept."""
    if case not in CASES:
        raise ValueError(f"unknown case {case!r}, must be one of {', '.join(CASES)}")
    values: dict[str, object] = {"plant_model": "hdd_benchmark", "sample_time": SAMPLE_TIME, "num_samples": n,
                                 "benchmark.parameter_set": parameter_set, "benchmark.variation": variation,
                                 "benchmark.seed": seed}
    for name in DISTURBANCES:
        values[f"benchmark.{name}.enabled"] = case in ("all", name)
    return values


def controller_values(controller: str, gains: Mapping[str, Mapping[str, object]] = GAINS) -> dict[str, object]:
    return {**TRACK_FOLLOWING, "controller_type": controller, **gains[controller]}


def score_runs(runs: Sequence[tuple[dict[str, object], dict[str, object]]], workers: int = 1
               ) -> list[PesScore | None]:
    """PES score of each run through the engine (None for an unstable one), in batches of SAMPLES_PER_BATCH."""
    n = int(runs[0][0]["num_samples"])  # type: ignore[call-overload]
    per_batch = max(1, SAMPLES_PER_BATCH // n)
    skip = transient_samples(SAMPLE_TIME)
    scores: list[PesScore | None] = []
    for lo in range(0, len(runs), per_batch):
        bt = simulate_batch(runs[lo:lo + per_batch], workers=workers)
        for i in range(bt.num_runs):
            pes = position_error_tracks(bt.y[i], bt.qd[i], TRACK_PITCH)
            stable = (bt.diverged_at[i] < 0 and np.all(np.isfinite(pes))
                      and np.max(np.abs(pes)) < UNSTABLE_PES_TRACKS)
            scores.append(score_pes(pes, SECTORS_PER_REVOLUTION, skip) if stable else None)
    return scores


def run_study(revolutions: int = 100, seed: int = 1, parameter_set: int = 1,
              controllers: Sequence[str] = tuple(GAINS), cases: Sequence[str] = CASES, workers: int = 1,
              gains: Mapping[str, Mapping[str, object]] = GAINS) -> list[StudyRow]:
    """Every controller on every variation of the parameter set, for each case; the same disturbance realisation
    (seed) for every variation, as the benchmark does."""
    if revolutions < 4:
        raise ValueError(f"revolutions must be >= 4, got {revolutions}")
    n = revolutions * SECTORS_PER_REVOLUTION
    variations = range(num_variations(parameter_set))
    rows = []
    for case in cases:
        for controller in controllers:
            cv = controller_values(controller, gains)
            scores = score_runs([(plant_values(case, v, parameter_set, seed, n), cv) for v in variations], workers)
            unstable = tuple(v for v, s in zip(variations, scores) if s is None)
            rows.append(StudyRow(controller, case, None if unstable else summarise(scores), unstable))  # type: ignore[arg-type]
    return rows


GRIDS: dict[str, dict[str, tuple[object, ...]]] = {
    "pd": {"pd.kp": (5e3, 1e4, 2e4), "pd.kd": (2.0, 4.0, 8.0), "derivative_cutoff_hz": (0.0, 3000.0, 6000.0)},
    "rise_nn": {"rise.alpha1": (1250.0,), "rise.ks": (3.0,), "rise.alpha2": (10.0, 100.0, 1000.0),
                "rise.beta1": (0.0, 1e-3, 1e-2), "nn.enabled": (False, True), "derivative_cutoff_hz": (3000.0,)},
}
GRID_VARIATIONS = (0, 14, 24)  # nominal; model 5 at nominal gain; model 5 at -10 % gain
GRID_REVOLUTIONS = 30


def grid_search(controller: str, seed: int = 1, workers: int = 1) -> list[tuple[dict[str, object], list[float]]]:
    """How GAINS were chosen: every gain set of GRIDS[controller] on GRID_VARIATIONS (parameter set 1, every
    disturbance, GRID_REVOLUTIONS), NRPE 3 sigma per variation (inf: unstable), best (smallest worst) first."""
    names = list(GRIDS[controller])
    sets = [dict(zip(names, combo)) for combo in itertools.product(*GRIDS[controller].values())]
    n = GRID_REVOLUTIONS * SECTORS_PER_REVOLUTION
    runs = [(plant_values("all", v, 1, seed, n), controller_values(controller, {controller: g}))
            for g in sets for v in GRID_VARIATIONS]
    scores = score_runs(runs, workers)
    per = len(GRID_VARIATIONS)
    out = [(g, [math.inf if s is None else s.nrpe_3sigma for s in scores[i * per:(i + 1) * per]])
           for i, g in enumerate(sets)]
    return sorted(out, key=lambda item: max(item[1]))


def format_table(rows: Sequence[StudyRow]) -> str:
    """Markdown: one line per (case, controller)."""
    lines = ["| disturbances | controller | NRPE 3σ mean | NRPE 3σ worst | RPE p-p mean | RPE p-p worst | "
             "total 3σ mean / worst |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        if r.summary is None:
            lines.append(f"| {r.case} | {r.controller} | unstable on variations {list(r.unstable)} | | | | |")
            continue
        s = r.summary
        lines.append(f"| {r.case} | {r.controller} | {s.nrpe_3sigma_mean:.3f} | {s.nrpe_3sigma_worst:.3f} | "
                     f"{s.rpe_pp_mean:.3f} | {s.rpe_pp_worst:.3f} | {s.total_3sigma_mean:.3f} / "
                     f"{s.total_3sigma_worst:.3f} |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("-r", "--revolutions", type=int, default=100, help="run length (>= 4)")
    parser.add_argument("-s", "--seed", type=int, default=1)
    parser.add_argument("-p", "--parameter-set", type=int, choices=(1, 2), default=1)
    parser.add_argument("--controllers", nargs="+", choices=tuple(GAINS), default=list(GAINS))
    parser.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    parser.add_argument("--workers", type=int, default=1, help="engine threads")
    parser.add_argument("--markdown", metavar="OUT", default=None, help="also write the table to OUT")
    parser.add_argument("--grid", choices=tuple(GRIDS), default=None,
                        help="instead: the grid search that chose this controller's GAINS")
    args = parser.parse_args(argv)
    if args.revolutions < 4:
        parser.error(f"--revolutions must be >= 4, got {args.revolutions}")
    if args.seed < 0 or args.workers < 1:
        parser.error("--seed must be >= 0 and --workers >= 1")
    if args.grid:
        print(f"{args.grid} on variations {list(GRID_VARIATIONS)}, {GRID_REVOLUTIONS} revolutions, seed {args.seed}: "
              "NRPE 3 sigma [% track] per variation (inf: unstable), best worst case first")
        for gains, nrpe in grid_search(args.grid, args.seed, args.workers):
            print(f"{gains}  {[round(x, 3) for x in nrpe]}")
        return 0
    rows = run_study(args.revolutions, args.seed, args.parameter_set, args.controllers, args.cases, args.workers)
    table = format_table(rows)
    print(f"HDD benchmark v{args.parameter_set}, {args.revolutions} revolutions, seed {args.seed}, "
          f"{num_variations(args.parameter_set)} variations; % of track pitch\n")
    print(table, end="")
    if args.markdown:
        with open(args.markdown, "w", encoding="utf-8") as out:
            out.write(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
