"""Rows of a sweep re-run through the node graph from their parameters alone score the same numbers from the bag."""
from __future__ import annotations

import math

import numpy as np
from hdd_tools.experiments.sweep.plan import SweepPlan, parse_axis
from hdd_tools.experiments.sweep.rerun import RTOL, Comparison, rerun_row
from hdd_tools.experiments.sweep.results import write_results
from hdd_tools.experiments.sweep.runner import results_table
from hdd_tools.experiments.sweep.tasks import run_batch


def test_rows_rerun_through_the_node_graph_give_the_rows_metrics(ros_domain, tmp_path):
    plan = SweepPlan(seeds=(3, 4), axes=(parse_axis("inertia_error", "-0.5,0.8"), parse_axis("lugre.fs", "1.2,1.8"),
                                         parse_axis("gain_scale", "0.8,1.2")), overrides=("num_samples:=300",))
    runs = plan.runs()
    path = write_results(results_table(plan, runs, [run_batch("step", runs)]), tmp_path / "results.parquet",
                         {"plan": plan.describe()})
    # A PD and a RISE-NN row with every axis away from the nominal, composed; one more as separate processes.
    picks = [(r.row, composed) for r, composed in zip(
        [next(r for r in runs if r.controller == "pd" and dict(r.point) == {"inertia_error": -0.5, "lugre.fs": 1.2,
                                                                           "gain_scale": 0.8}),
         next(r for r in runs if r.controller == "rise_nn" and r.seed == 4 and dict(r.point)["gain_scale"] == 1.2),
         runs[-1]], (True, True, False))]
    settled = 0
    for row, composed in picks:
        record, comparisons = rerun_row(path, row, tmp_path / f"row{row}", composed=composed, timeout=180)
        assert record["row"] == row
        assert len(comparisons) == 11 and math.isfinite(record["rms_error_um"]) and record["rms_error_um"] > 0
        settled += math.isfinite(record["settling_ms"])
        bad = [(c.metric, c.sweep, c.rerun) for c in comparisons if not c.equal]
        assert not bad, (row, composed, bad)
    assert settled >= 2  # settling times compared, not only NaN == NaN
    assert (tmp_path / f"row{picks[-1][0]}" / "logs" / "plant.log").exists()  # that one ran as processes


def test_comparison_tolerance():
    assert Comparison("m", 1.0, 1.0 + 0.5 * RTOL).equal and not Comparison("m", 1.0, 1.0 + 2 * RTOL).equal
    assert Comparison("m", math.nan, math.nan).equal and not Comparison("m", math.nan, 1.0).equal
    assert not Comparison("m", 1.0, math.nan).equal and Comparison("m", 0.0, 0.0).equal
    assert np.isclose(Comparison("m", 2.0, 3.0).relative_difference, 1 / 3)


def test_benchmark_rows_rerun_through_the_node_graph_give_the_rows_pes(ros_domain, tmp_path):
    """Three rows of a sweep on the HDD benchmark plant (PD on a v1 plant and the benchmark's 2x multirate
    baseline on a v2 plant, composed; RISE-NN on a v2 plant, as processes), 4 revolutions: the bag's PES scores
    (scorer --pes) equal the row's."""
    from hdd_tools.experiments.sweep.tasks import PES_METRICS

    plan = SweepPlan(scenario="benchmark", controllers=("benchmark_baseline", "pd", "rise_nn"), seeds=(3,),
                     plant_variations=("nss_v1_14", "nss_v2_05"), overrides=("num_samples:=880",))
    runs = plan.runs()
    path = write_results(results_table(plan, runs, [run_batch("benchmark", runs)]), tmp_path / "results.parquet",
                         {"plan": plan.describe()})
    pick = {(r.plant_variation, r.controller): r.row for r in runs}
    for row, composed in ((pick["nss_v1_14", "pd"], True), (pick["nss_v2_05", "benchmark_baseline"], True),
                          (pick["nss_v2_05", "rise_nn"], False)):
        record, comparisons = rerun_row(path, row, tmp_path / f"row{row}", composed=composed, timeout=180)
        assert [c.metric for c in comparisons] == list(PES_METRICS)
        assert 1.0 < record["nrpe_3sigma_pct"] < 50.0
        bad = [(c.metric, c.sweep, c.rerun) for c in comparisons if not c.equal]
        assert not bad, (row, composed, bad)
