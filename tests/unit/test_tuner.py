"""The gain tuner (hdd_tools.experiments.tuner): cost on hand-checkable cases, params file output, reproducibility, and that a
tiny search improves on Table 1. In process only, fast."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hdd_common.params_file import load_params_file
from hdd_tools.experiments import tuner
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate


def test_unstable_gain_set_gets_the_penalty():
    # PD without damping (kd = 0) oscillates: the 1 um step never settles in the window.
    r = tuner.evaluate("pd", {"pd.kp": 2e7, "pd.kd": 0.0}, ["step"])
    step = r["scenarios"]["step"]
    assert math.isnan(step["m.settling_ms"])
    assert step["time"] >= tuner.UNSETTLED_MS
    # RISE with gains far beyond the sampled loop's margin diverges: penalty plus the weight-norm penalty.
    r = tuner.evaluate("rise_nn", {"rise.ks": 3e4, "rise.alpha1": 3e4}, ["step"])
    step = r["scenarios"]["step"]
    assert step["time"] >= tuner.UNSETTLED_MS
    assert step["weights"] > 0.0
    assert r["cost"] > 1000.0


def test_rejected_gain_set_costs_invalid():
    # Te K kappa = 5e-5 * 1e8 * 1e-2 = 50 >= 1: the controller's parameter check rejects it.
    r = tuner.evaluate("rise_nn", {"nn.K": 1e8, "nn.kappa": 1e-2}, ["step"])
    assert r["cost"] == tuner.INVALID
    assert "kappa" in r["error"]


def test_table1_step_cost_is_finite_and_hand_checkable():
    r = tuner.evaluate("rise_nn", tuner.TABLE1["rise_nn"], ["step"])
    step = r["scenarios"]["step"]
    assert math.isfinite(r["cost"]) and r["cost"] < tuner.UNSETTLED_MS
    # The terms are the stated formula on the run's own metrics.
    assert step["time"] == step["m.settling_ms"]
    assert step["overshoot"] == pytest.approx(tuner.W_OS * step["m.overshoot_pct"])
    assert step["saturation"] == 0.0  # Table 1 RISE-NN peaks at 1.2 V
    assert step["weights"] == 0.0
    assert r["cost"] == pytest.approx(step["time"] + step["overshoot"] + step["saturation"] + step["effort"])
    # Same numbers as the study (docs/results/report.md): 4.15 ms, 1.68 %.
    assert step["m.settling_ms"] == pytest.approx(4.15)
    assert step["m.overshoot_pct"] == pytest.approx(1.68, abs=0.01)


def test_score_trajectory_matches_the_formulas():
    cfg = build_run_config("step", "pd", overrides=["num_samples:=400"])
    tr = simulate(*cfg.physics())
    s = tuner.score_trajectory(cfg, tr)
    y = tr.q + tr.w_out
    last_out = np.flatnonzero(np.abs(y - 1e-6) >= 0.05e-6)[-1]
    assert s["settling_ms"] == pytest.approx(tr.t[last_out + 1] * 1e3)
    assert s["overshoot_pct"] == pytest.approx(100 * (y.max() - 1e-6) / (1e-6 - y[0]))
    assert s["max_abs_u"] == 3.0


def _tiny(seed: int) -> tuner.TuneResult:
    return tuner.tune("pd", "de", seed=seed, maxiter=2, popsize=3, scenarios=["step"], progress=lambda _: None)


def test_same_seed_same_result_and_improves_on_table1():
    a, b = _tiny(3), _tiny(3)
    assert a.gains == b.gains and a.cost == b.cost and a.history == b.history
    assert a.cost < a.baseline_cost
    assert a.baseline_cost == pytest.approx(tuner.evaluate("pd", tuner.TABLE1["pd"], ["step"])["cost"])


def test_nelder_mead_from_table1_improves():
    r = tuner.tune("pd", "nelder-mead", maxiter=8, scenarios=["step"], progress=lambda _: None)
    assert r.cost < r.baseline_cost


def test_params_file_loads_and_is_accepted(tmp_path):
    result = _tiny(1)
    path = tuner.write_params(result, tmp_path / "tuned_pd.yaml", "test")
    tree = load_params_file(path)
    values = tree["hdd_controller"]
    assert values["controller_type"] == "pd"
    assert values["pd.kp"] == pytest.approx(result.gains["pd.kp"], rel=1e-5)
    cfg = build_run_config("step", params_files=[str(path)])
    assert cfg.controller_type == "pd"
    assert cfg.controller["pd.kd"] == pytest.approx(result.gains["pd.kd"], rel=1e-5)
    # The RISE-NN file carries nn.enabled and every tuned gain.
    rise = tuner.TuneResult("rise_nn", "de", 1, 1, dict(tuner.TABLE1["rise_nn"]), 1.0, 2.0, 1, 1, 0.0, [])
    path = tuner.write_params(rise, tmp_path / "tuned_rise_nn.yaml")
    cfg = build_run_config("inertia", params_files=[str(path)])
    assert cfg.controller_type == "rise_nn" and cfg.controller["nn.enabled"] is True
    assert {k: cfg.controller[k] for k in rise.gains} == rise.gains


def test_cli_writes_the_params_file(tmp_path, capsys):
    out = tmp_path / "t.yaml"
    assert tuner.main(["--controller", "pd", "--maxiter", "1", "--popsize", "2", "--scenarios", "step",
                       "--out", str(out)]) == 0
    assert "iter   1" in capsys.readouterr().out
    assert build_run_config("step", params_files=[str(out)]).controller_type == "pd"
