"""Sweeps over the HDD benchmark plant, in process: its plan (variations x seeds x controllers with the study's
gains), the windowed engine path (bit for bit the batch engine's y and qd), PES rows equal to the study's scores
(an independent path: simulate_batch + evaluation.pes), the table independent of batching, and the report."""
from __future__ import annotations

import json

import numpy as np
import pytest
from hdd_plant_pkg.benchmark import SAMPLE_TIME, SECTORS_PER_REVOLUTION, TRACK_PITCH
from hdd_tools.engine.batch_simulator import simulate_batch
from hdd_tools.engine.benchmark_runs import run_benchmark_series
from hdd_tools.engine.run_config import ConfigError, build_run_config
from hdd_tools.experiments.benchmark_study import GAINS, controller_values, plant_values
from hdd_tools.analysis.pes import position_error_tracks, score_pes, transient_samples
from hdd_tools.experiments.sweep.plan import VARIATION_GROUPS, SweepPlan, expand_variations, parse_axis
from hdd_tools.experiments.sweep.results import read_results, same_results, write_results
from hdd_tools.experiments.sweep.runner import batches, benchmark_batches, results_table
from hdd_tools.experiments.sweep.tasks import PES_METRICS, run_batch, run_configs

REVOLUTIONS = 4
VARIATIONS = ("nss_v1_00", "nss_v1_14", "nss_v1_29", "nss_v2_05", "nss_v2_53")


def plan(**kw) -> SweepPlan:
    base = dict(scenario="benchmark", controllers=("benchmark_baseline", "pd", "rise_nn"), seeds=(1, 2),
                plant_variations=VARIATIONS, overrides=(f"num_samples:={REVOLUTIONS * SECTORS_PER_REVOLUTION}",))
    return SweepPlan(**(base | kw))


def test_variations_and_runs_rebuild_from_their_overrides():
    assert len(VARIATION_GROUPS["nss_v1"]) == 30 and len(VARIATION_GROUPS["nss_v2"]) == 54
    assert expand_variations(["nss"]) == (*VARIATION_GROUPS["nss_v1"], *VARIATION_GROUPS["nss_v2"])
    runs = plan().runs()
    assert len(runs) == 5 * 3 * 2
    for r, cfg in zip(runs, run_configs("benchmark", runs)):
        ps, index = (int(x) for x in r.plant_variation[len("nss_v"):].split("_"))
        full = build_run_config("benchmark", r.controller, overrides=list(r.overrides))
        assert (cfg.plant, cfg.controller) == (full.plant, full.controller)
        assert full.plant["plant_model"] == "hdd_benchmark"
        assert (full.plant["benchmark.parameter_set"], full.plant["benchmark.variation"]) == (ps, index)
        assert full.plant["benchmark.seed"] == r.seed
        for name, value in GAINS[r.controller].items():  # the study's gains, not the scenario file's
            assert full.controller[name] == value


@pytest.mark.parametrize("kw, message", [
    (dict(plant_variations=("paper",)), "is not a plant of scenario benchmark"),
    (dict(plant_variations=("nss_v1_30",)), "unknown plant variation 'nss_v1_30'"),
    (dict(axes=(parse_axis("inertia_error", "0,0.5"),)), "paper's LuGre plant"),
    (dict(axes=(parse_axis("gain_scale", "0.9,1.1"),)), "benchmark_baseline has no gains"),
    (dict(controllers=("pid",)), "unknown controller 'pid' for scenario benchmark"),
    (dict(overrides=("num_samples:=600",)), "PES scoring needs at least 704 samples"),
    (dict(overrides=("num_samples:=880", "benchmark.seed:=4")), "benchmark.seed is an axis"),
    (dict(overrides=("num_samples:=880", "benchmark.variation:=3")), "set by the plant variations"),
    (dict(overrides=("num_samples:=880", "benchmark.flutter.gain:=-1.0")), "benchmark.flutter.gain"),
])
def test_bad_benchmark_plans_are_refused(kw, message):
    with pytest.raises(ConfigError, match=message):
        plan(**kw)


def test_series_equal_the_batch_engine_bit_for_bit():
    runs = [(plant_values("all", v, 1, s, 3 * SECTORS_PER_REVOLUTION), controller_values(c))
            for v, s, c in ((0, 1, "benchmark_baseline"), (14, 2, "pd"), (25, 1, "rise_nn"), (3, 3, "pd"))]
    whole = simulate_batch(runs)
    for window, workers in ((1, 1), (7, 2), (440, 1), (10_000, 2)):
        series = run_benchmark_series(runs, window=window, workers=workers)
        assert np.array_equal(series.y, whole.y) and np.array_equal(series.qd, whole.qd), (window, workers)
        assert np.array_equal(series.diverged_at, whole.diverged_at)
    with pytest.raises(ValueError, match="window must be an integer >= 1"):
        run_benchmark_series(runs, window=0)


def test_rows_are_the_studys_pes_scores_and_do_not_depend_on_batching(tmp_path):
    p = plan(plant_variations=("nss_v1_00", "nss_v1_14", "nss_v1_24"), seeds=(1,))
    runs = p.runs()
    two_sets = plan(plant_variations=("nss_v1_00", "nss_v1_14", "nss_v2_05"), controllers=("pd",)).runs()
    assert [[(r.plant_variation, r.seed) for r in b] for b in benchmark_batches(two_sets)] == [
        [("nss_v1_00", 1), ("nss_v1_14", 1)], [("nss_v1_00", 2), ("nss_v1_14", 2)], [("nss_v2_05", 1)],
        [("nss_v2_05", 2)]]  # one seed's variations of one parameter set a task
    whole = results_table(p, runs, [run_batch("benchmark", runs)])
    parts = [run_batch("benchmark", b) for b in batches(runs, 2)][::-1]
    assert same_results(results_table(p, runs, parts), whole)
    # Oracle: the batch engine with every sample recorded (simulate_batch), the study's own plant and controller
    # values, scored by evaluation.pes directly.
    n = REVOLUTIONS * SECTORS_PER_REVOLUTION
    bt = simulate_batch([(plant_values("all", int(r.plant_variation[-2:]), 1, 1, n), controller_values(r.controller))
                         for r in runs])
    nrpe, rpe = whole.column("nrpe_3sigma_pct").to_numpy(), whole.column("rpe_pp_pct").to_numpy()
    total = whole.column("total_3sigma_pct").to_numpy()
    for i in range(len(runs)):
        score = score_pes(position_error_tracks(bt.y[i], bt.qd[i], TRACK_PITCH), SECTORS_PER_REVOLUTION,
                          transient_samples(SAMPLE_TIME))
        assert (nrpe[i], rpe[i], total[i]) == (score.nrpe_3sigma, score.rpe_pp, score.total_3sigma)
    assert 5.0 < nrpe.min() and nrpe.max() < 12.0  # every disturbance on, stable: the benchmark's range
    assert whole.column("parameter_set").to_pylist() == [1] * 9
    assert set(whole.column_names) >= {"plant_variation", "variation", "seed", "overrides", *PES_METRICS}
    path = write_results(whole, tmp_path / "results.parquet", {"plan": p.describe()})
    table, info = read_results(path)
    assert same_results(table, whole) and info["plan"]["scenario"] == "benchmark"
    assert "benchmark.seed:=1" == json.loads(table.column("overrides")[0].as_py())[-1]


def test_benchmark_report_and_figures(tmp_path):
    from hdd_tools.experiments.sweep.pes_report import over_variations
    from hdd_tools.experiments.sweep.report import write_report

    p = plan(controllers=("benchmark_baseline", "pd"))
    runs = p.runs()
    table = results_table(p, runs, [run_batch("benchmark", b) for b in batches(runs, 100)])
    path = write_results(table, tmp_path / "results.parquet", {"plan": p.describe(), "command": "test"})
    report = write_report(path, tmp_path).read_text()
    for name in ("nrpe_3sigma_distribution", "nrpe_3sigma_per_variation", "worst_pes_spectra"):
        assert (tmp_path / "figures" / f"{name}.png").stat().st_size > 10_000
    assert "scores equal to the row's: baseline (PID + notches) yes, PD yes" in report
    assert "example1/evperf.m lines 100, 111" in report
    # The benchmark's statistic by hand: seed by seed, mean and worst over the v1 variations.
    ctrl = np.array(table.column("controller").to_pylist())
    ps, seed = table.column("parameter_set").to_numpy(), table.column("seed").to_numpy()
    nrpe = table.column("nrpe_3sigma_pct").to_numpy()
    per_seed = [nrpe[(ctrl == "pd") & (ps == 1) & (seed == s)] for s in (1, 2)]
    stat = over_variations(table, "pd", 1, "nrpe_3sigma_pct")
    assert stat["mean"] == pytest.approx(np.mean([v.mean() for v in per_seed]), rel=1e-12)
    assert stat["worst"] == max(v.max() for v in per_seed) and (stat["variations"], stat["seeds"]) == (3, 2)
    assert f"{stat['mean']:.3f}" in report
