"""The HDD benchmark study: the benchmark's baseline, PD and RISE-NN on the IEEJ/NSS benchmark plant, through the
engine (simulate_batch), scored as the benchmark does (NRPE 3 sigma, RPE p-p in % of track; mean and worst over the
plant variations), with every disturbance and with each one alone.

    python -m hdd_tools.experiments.benchmark_study --revolutions 100 --seed 1 --markdown table.md
    python -m hdd_tools.experiments.benchmark_study -r 1000 --workers 2 --markdown docs/results/benchmark_table.md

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
from hdd_tools.engine.benchmark_runs import run_benchmark_series
from hdd_tools.analysis.benchmark_reference import EVPERF_RANGES
from hdd_tools.analysis.pes import PesScore, PesSummary, position_error_tracks, score_pes, summarise, \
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
"""The study's gains: from GRID_GAINS by the PES tuner (python -m hdd_tools.experiments.pes_tuner --controller pd
(rise_nn) --seed 1 --maxiter 12; docs/hdd-benchmark.md section 7)."""
SAMPLES_PER_BATCH = 16_000_000  # runs x samples of one engine batch: ~50 bytes a sample (y, qd, disturbances)
UNSTABLE_PES_TRACKS = 10.0  # a run whose |PES| exceeds 10 tracks is counted unstable (no score)


@dataclass(frozen=True)
class StudyRow:
    controller: str
    case: str
    summary: PesSummary | None  # None: unstable on some variation
    unstable: tuple[int, ...]
    nrpe_range: tuple[float, float] = (math.nan, math.nan)  # smallest and largest over the variations
    rpe_range: tuple[float, float] = (math.nan, math.nan)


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
    """PES score of each run through the engine (None for an unstable one), in batches of SAMPLES_PER_BATCH
    (run_benchmark_series: the engine's loop, y and qd kept, bit for bit simulate_batch's)."""
    n = int(runs[0][0]["num_samples"])  # type: ignore[call-overload]
    per_batch = max(1, SAMPLES_PER_BATCH // n)
    skip = transient_samples(SAMPLE_TIME)
    scores: list[PesScore | None] = []
    for lo in range(0, len(runs), per_batch):
        bt = run_benchmark_series(runs[lo:lo + per_batch], workers=workers)
        for i in range(bt.y.shape[0]):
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
            if unstable:
                rows.append(StudyRow(controller, case, None, unstable))
                continue
            nrpe = [s.nrpe_3sigma for s in scores]  # type: ignore[union-attr]
            rpe = [s.rpe_pp for s in scores]  # type: ignore[union-attr]
            rows.append(StudyRow(controller, case, summarise(scores), unstable,  # type: ignore[arg-type]
                                 (min(nrpe), max(nrpe)), (min(rpe), max(rpe))))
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


def reference_text(row: StudyRow, parameter_set: int = 1) -> str:
    """What the benchmark publishes beside our row: for its own example controller with every disturbance on
    parameter set 1, example1/evperf.m's plot ranges, and whether each of our variations lies inside them."""
    if row.controller != "benchmark_baseline" or row.case != "all" or parameter_set != 1 or row.summary is None:
        return ""
    (n_lo, n_hi), (r_lo, r_hi) = EVPERF_RANGES["nrpe_3sigma"], EVPERF_RANGES["rpe_pp"]
    inside = (n_lo <= row.nrpe_range[0] and row.nrpe_range[1] <= n_hi and r_lo <= row.rpe_range[0]
              and row.rpe_range[1] <= r_hi)
    return (f"NRPE 3σ {n_lo:g}-{n_hi:g}, RPE p-p {r_lo:g}-{r_hi:g} on every variation (example1/evperf.m lines "
            f"100, 111); ours {row.nrpe_range[0]:.2f}-{row.nrpe_range[1]:.2f} and {row.rpe_range[0]:.2f}-"
            f"{row.rpe_range[1]:.2f}: {'inside' if inside else 'NOT inside'}")


def format_table(rows: Sequence[StudyRow], parameter_set: int = 1) -> str:
    """Markdown: one line per (case, controller), with the benchmark's reference where it publishes one."""
    lines = ["| disturbances | controller | NRPE 3σ mean | NRPE 3σ worst | RPE p-p mean | RPE p-p worst | "
             "total 3σ mean / worst | benchmark's reference |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r.summary is None:
            lines.append(f"| {r.case} | {r.controller} | unstable on variations {list(r.unstable)} | | | | | |")
            continue
        s = r.summary
        lines.append(f"| {r.case} | {r.controller} | {s.nrpe_3sigma_mean:.3f} | {s.nrpe_3sigma_worst:.3f} | "
                     f"{s.rpe_pp_mean:.3f} | {s.rpe_pp_worst:.3f} | {s.total_3sigma_mean:.3f} / "
                     f"{s.total_3sigma_worst:.3f} | {reference_text(r, parameter_set)} |")
    return "\n".join(lines) + "\n"


def study_document(rows: Sequence[StudyRow], command: str, revolutions: int, seed: int, parameter_set: int,
                   wall_s: float) -> str:
    """The table as a Markdown file: what was run, the gains, the table."""
    gains = "; ".join(f"{c}: " + (", ".join(f"{k} = {v:g}" if isinstance(v, float) else f"{k} = {v}"
                                            for k, v in GAINS[c].items()) or "the benchmark's (followdemo.m)")
                      for c in GAINS)
    return "\n".join([
        "# HDD benchmark: the controller table", "",
        f"Command: `{command}` (generated; {wall_s:.0f} s here).", "",
        f"Parameter set {parameter_set} (hdd_plantparam_v{parameter_set}.m), all {num_variations(parameter_set)} "
        f"variations, {revolutions} revolutions of {SECTORS_PER_REVOLUTION} sectors, seed {seed} (one disturbance "
        "realisation for every variation, as the benchmark does), the first 10 ms skipped; scores in % of the "
        "254 nm track pitch (example1/evperf.m, PES_PlotTD.m); every run through the engine. \"all\": every "
        "disturbance; the other rows: that disturbance alone.", "",
        f"Gains: {gains} (benchmark_study.GAINS, PES-tuned on parameter set 1; docs/hdd-benchmark.md section 7).",
        "", format_table(rows, parameter_set),
        "The benchmark publishes no table of results; the only numbers it gives for its example controller are the "
        "axis ranges of evperf.m's two summary plots over the 30 v1 variations, shown beside the baseline's row.",
        ""])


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
    import shlex
    import time

    t0 = time.monotonic()
    rows = run_study(args.revolutions, args.seed, args.parameter_set, args.controllers, args.cases, args.workers)
    table = format_table(rows, args.parameter_set)
    print(f"HDD benchmark v{args.parameter_set}, {args.revolutions} revolutions, seed {args.seed}, "
          f"{num_variations(args.parameter_set)} variations; % of track pitch\n")
    print(table, end="")
    if args.markdown:
        command = shlex.join(["python", "-m", "hdd_tools.experiments.benchmark_study",
                              *(sys.argv[1:] if argv is None else argv)])
        with open(args.markdown, "w", encoding="utf-8") as out:
            out.write(study_document(rows, command, args.revolutions, args.seed, args.parameter_set,
                                     time.monotonic() - t0))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
