"""Sweep plan, tasks, results file and report, in process (no Dask cluster: tests/unit/test_sweep_cluster.py)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from scripts import load_script
from hdd_tools.engine.run_config import ConfigError, build_run_config, run_description
from hdd_tools.engine.simulator import simulate
from hdd_tools.analysis.scorer import score_signals
from hdd_tools.experiments.sweep.plan import GAINS, SweepPlan, parse_axis, parse_seeds
from hdd_tools.experiments.sweep.results import (ResultsError, read_results, row_config, row_of, same_results,
                                                write_results)
from hdd_tools.experiments.sweep.runner import batches, results_table
from hdd_tools.experiments.sweep.tasks import METRICS, run_batch, run_configs

REPO = Path(__file__).resolve().parents[2]
SAMPLES = 300


def small_plan(**kw) -> SweepPlan:
    base = dict(seeds=(1, 2), axes=(parse_axis("inertia_error", "0,0.8"), parse_axis("gain_scale", "0.9,1.1")),
                overrides=(f"num_samples:={SAMPLES}",))
    return SweepPlan(**(base | kw))


def test_axis_and_seed_syntax():
    assert parse_axis("inertia_error", "-0.5:0.8:5").values == (-0.5, -0.175, 0.15, 0.475, 0.8)
    assert parse_axis("gain_scale", "0.9,1.1").values == (0.9, 1.1)
    assert parse_axis("lugre.fs", "1.2").values == (1.2,) and parse_axis("lugre.fs", "1.8:1.2").bounds == (1.2, 1.8)
    assert parse_seeds("3") == (1, 2, 3) and parse_seeds("4:6") == (4, 5, 6) and parse_seeds("7,9") == (7, 9)
    for bad in ("a:b:c", "1:2:3:4", "1:2:0", "nan", "x", ""):
        with pytest.raises(ConfigError, match="inertia_error"):
            parse_axis("inertia_error", bad)
    for bad in ("0", "-1,2", "x", "1,1"):
        with pytest.raises(ConfigError, match="seeds"):
            parse_seeds(bad)


def test_plan_is_the_product_and_each_run_rebuilds_from_its_overrides():
    plan = small_plan()
    runs = plan.runs()
    assert len(runs) == 1 * 4 * 2 * 2  # variations x points x controllers x seeds
    assert [r.row for r in runs] == list(range(len(runs)))
    assert {(r.controller, r.seed, r.point) for r in runs}.__len__() == len(runs)
    nominal = {c: build_run_config("step", c).controller for c in GAINS}
    for r in runs:
        cfg = build_run_config("step", r.controller, overrides=list(r.overrides))
        point = dict(r.point)
        assert cfg.plant["inertia_error"] == point["inertia_error"]
        assert cfg.plant["noise.seed"] == r.seed and cfg.num_samples == SAMPLES
        for gain in GAINS[r.controller]:  # the factor multiplies the scenario's gain, exactly
            assert cfg.controller[gain] == nominal[r.controller][gain] * point["gain_scale"]
    # The config built in a task (one build per seedless override set) is the full build's, field for field.
    for cfg, r in zip(run_configs("step", runs), runs):
        full = build_run_config("step", r.controller, overrides=list(r.overrides))
        assert (cfg.plant, cfg.controller) == (full.plant, full.controller)


def test_random_points_are_seeded_and_inside_the_bounds():
    axes = (parse_axis("lugre.fs", "1.2:1.8:2"), parse_axis("inertia_error", "-0.5:0.8:2"))
    a = SweepPlan(axes=axes, random=50, random_seed=3).points()
    b = SweepPlan(axes=axes[::-1], random=50, random_seed=3).points()  # option order does not matter
    c = SweepPlan(axes=axes, random=50, random_seed=4).points()
    assert a == b and a != c and len(a) == 50
    fs = np.array([p["lugre.fs"] for p in a])
    assert fs.min() >= 1.2 and fs.max() <= 1.8 and np.unique(fs).size == 50


@pytest.mark.parametrize("kw, message", [
    (dict(controllers=("pid",)), "unknown controller"),
    (dict(plant_variations=("nss",)), "unknown plant variation"),
    (dict(axes=(parse_axis("inertia_error", "-1.5,0"),)), "inertia_error"),  # outside the parameter's range
    (dict(axes=(parse_axis("lugre.fs", "-1,1"),)), "lugre.fs"),
    (dict(axes=(parse_axis("gain_scale", "-1,1"),)), "gain_scale"),
    (dict(overrides=("noise.seed:=3",)), "axis of the sweep"),
    (dict(overrides=("inertia_error:=0.2",), axes=(parse_axis("inertia_error", "0,1"),)), "axis of the sweep"),
    (dict(overrides=("no_such:=1",)), "no node has a parameter"),
    (dict(random=5), "needs an axis"),
])
def test_bad_plans_are_refused_with_the_reason(kw, message):
    with pytest.raises(ConfigError, match=message):
        SweepPlan(**kw)


def test_batch_rows_equal_single_runs_scored_the_same_way():
    """Oracle: engine.simulator.simulate of each run alone, scored by the scorer's score_signals."""
    plan = small_plan(seeds=(5,))
    runs = plan.runs()
    columns = run_batch("step", runs)
    for i in (0, 3, 5, 6):
        cfg = build_run_config("step", runs[i].controller, overrides=list(runs[i].overrides))
        tr = simulate(*cfg.physics())
        score = score_signals(tr.t, tr.e1, tr.u, tr.y, tr.qd, run_description(cfg), tr.q, tr.w_out)
        for m in METRICS:
            expected = float(score.get(m, math.nan))
            assert columns[m][i] == expected or (math.isnan(expected) and math.isnan(columns[m][i])), (i, m)
    # RISE-NN at +80 % inertia with 0.9 x its gains does not settle within 15 ms: NaN, like its bag would score.
    assert np.isfinite(columns["settling_ms"]).sum() == 7 and (columns["diverged_at"] == -1).all()
    # PD at +80 % inertia overshoots more than at 0 (the axes reach the plant and controller).
    pd = [r.row for r in runs if r.controller == "pd" and dict(r.point)["gain_scale"] == 0.9]
    assert columns["overshoot_pct"][pd[1]] > columns["overshoot_pct"][pd[0]]


def test_table_does_not_depend_on_batching(tmp_path):
    plan = small_plan()
    runs = plan.runs()
    whole = results_table(plan, runs, [run_batch("step", runs)])
    parts = [run_batch("step", b) for b in batches(runs, 3)][::-1]  # any order of completion
    assert same_results(results_table(plan, runs, parts), whole)
    path = write_results(whole, tmp_path / "r.parquet", {"plan": plan.describe()})
    table, info = read_results(path)
    assert same_results(table, whole) and info["plan"]["seeds"] == [1, 2]
    record = row_of(table, 5)
    cfg = row_config(record)
    assert cfg.controller_type == record["controller"] and cfg.plant["noise.seed"] == record["seed"]
    assert set(table.column_names) >= {"plant_variation", "seed", "inertia_error", "gain_scale", *METRICS}
    changed = whole.set_column(whole.column_names.index("energy"), "energy",
                               pa.array(whole.column("energy").to_numpy() * (1 + 1e-16 * 4)))
    assert not same_results(changed, whole)  # one ulp on some rows is a difference
    with pytest.raises(ResultsError, match="no row 99"):
        row_of(table, 99)


def test_results_file_errors(tmp_path):
    with pytest.raises(ResultsError, match="no such file"):
        read_results(tmp_path / "missing.parquet")
    (tmp_path / "junk.parquet").write_text("not parquet")
    with pytest.raises(ResultsError, match="not a Parquet file"):
        read_results(tmp_path / "junk.parquet")


def test_report_statistics_and_figures(tmp_path):
    from hdd_tools.experiments.sweep.report import stats, write_report

    plan = small_plan()
    runs = plan.runs()
    table = results_table(plan, runs, [run_batch("step", runs)])
    path = write_results(table, tmp_path / "results.parquet", {"plan": plan.describe(), "command": "test"})
    report = write_report(path, tmp_path).read_text()
    assert (tmp_path / "figures" / "cdf_settling_ms.png").stat().st_size > 10_000
    assert (tmp_path / "figures" / "worst_error_spectrum.png").stat().st_size > 10_000
    assert "metrics equal to the row's: PD yes, RISE-NN yes" in report
    s = stats(np.array([1.0, 2.0, 3.0, 4.0, np.nan]))
    assert (s["n"], s["nan"], s["mean"], s["worst"], s["p50"]) == (5, 1, 2.5, 4.0, 2.5)
    pd = np.array([c == "pd" for c in table.column("controller").to_pylist()])
    worst_pd = float(np.nanmax(table.column("settling_ms").to_numpy()[pd]))
    assert "| settling_ms [ms] | PD | 8 | 0 |" in report and f"{worst_pd:.4g} |" in report


def load_cli():
    return load_script("bringup_scripts/run_sweep.py")


def test_cli_refuses_bad_input_in_one_line(tmp_path, capsys):
    cli = load_cli()

    def run(*args: str) -> tuple[int, str]:
        capsys.readouterr()
        try:
            code = cli.main([*args, "--out", str(tmp_path)])
        except SystemExit as exc:  # argparse's errors
            code = exc.code
        return code, capsys.readouterr().err

    cases = [
        (["--inertia-error", "-2:0:3"], "inertia_error"),
        (["--lugre", "mu=1:2:2"], "--lugre 'mu=1:2:2'"),
        (["--seeds", "0"], "seeds"),
        (["--controllers", "pd,lqr"], "unknown controller 'lqr'"),
        (["--metric", "nrpe"], "--metric 'nrpe'"),
        (["-p", "noise.seed:=4"], "noise.seed is an axis of the sweep"),
        (["--plant-variations", "paper,nss_v3"], "unknown plant variation 'nss_v3'"),
        (["--plant-variations", "paper,nss"], "is not a plant of scenario step"),
        (["--rerun", str(tmp_path / "none.parquet"), "--row", "1"], "no such file"),
        (["--rerun", "x.parquet"], "--rerun and --row go together"),
        (["--random", "-3"], "--random must be >= 0"),
        (["--scenario", "ramp"], "invalid choice: 'ramp'"),
    ]
    for args, message in cases:
        code, err = run(*args)
        lines = err.strip().splitlines()
        assert code == 1, (args, err)
        assert len(lines) == 1 and lines[0].startswith("run_sweep: error:") and message in lines[0], (args, err)
    assert not (tmp_path / "results.parquet").exists()
    # A negative SPEC after its option is its value, not an option.
    assert cli.joined_negative_specs(["--inertia-error", "-0.5:0.8:5", "--seeds", "2"]) == [
        "--inertia-error=-0.5:0.8:5", "--seeds", "2"]


def test_a_rerun_writes_where_it_is_told(tmp_path):
    cli = load_cli()
    results = tmp_path / "sweep_random" / "results.parquet"
    assert cli.rerun_directory(results, 17, None) == tmp_path / "sweep_random" / "reruns" / "row17"
    assert cli.rerun_directory(results, 17, tmp_path / "mine") == tmp_path / "mine"
    args = cli.parse_args(["--rerun", str(results), "--row", "17", "--out", str(tmp_path / "mine")])
    assert args.out == tmp_path / "mine"
    assert cli.parse_args(["--rerun", str(results), "--row", "17"]).out is None  # then beside the results
    assert cli.parse_args(["--seeds", "2"]).out == cli.DEFAULT_OUT  # a sweep's default is unchanged
