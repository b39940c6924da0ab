"""Online scores (analysis.online_scores: no trajectory kept) against run_metrics over the recorded run (an
independent reduction of the same samples: numpy's masks, pairwise sums and two-pass std), on the step, inertia,
disturbance and sine scenarios, both controllers, several seeds and window widths, a diverging run, and the tuner's
cost on both paths."""
from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from hdd_tools.analysis.online_scores import ONLINE_RTOL, simulate_scores
from hdd_tools.analysis.run_metrics import RunSetting, run_metrics
from hdd_tools.engine.batch_simulator import simulate_batch
from hdd_tools.engine.run_config import build_run_config

# Sums added sample by sample (compensated / Welford's) where numpy adds pairwise: equal to a rounding.
ROUNDED = {"energy", "rms_error_um", "pes_3sigma_um"}


def _agree(key: str, online: object, recorded: object) -> bool:
    if isinstance(recorded, float) and math.isnan(recorded):
        return isinstance(online, float) and math.isnan(online)
    if key in ROUNDED:
        return abs(float(online) - float(recorded)) <= ONLINE_RTOL * abs(float(recorded))  # type: ignore[arg-type]
    return online == recorded


def _configs(scenario: str, controller: str, extra: tuple[str, ...] = ()) -> list:
    return [build_run_config(scenario, controller, overrides=[f"noise.seed:={seed}", *extra]) for seed in (1, 2, 3)]


def _compare(cfgs: list, window: int | None) -> list:
    runs = [c.physics() for c in cfgs]
    settings = [RunSetting.of(c.controller, c.plant) for c in cfgs]
    with np.errstate(all="ignore"):
        online = simulate_scores(runs, settings, window=window)
        bt = simulate_batch(runs)
    for i, s in enumerate(settings):
        with warnings.catch_warnings():  # a diverged run's all-NaN maxima
            warnings.simplefilter("ignore", RuntimeWarning)
            recorded = run_metrics(s, bt.t, bt.e1[i], bt.u[i], bt.q[i] + bt.w_out[i], bt.q[i])
        assert list(online[i].metrics) == list(recorded)
        bad = {k: (online[i].metrics[k], v) for k, v in recorded.items() if not _agree(k, online[i].metrics[k], v)}
        assert bad == {}, bad
        assert online[i].diverged_at == bt.diverged_at[i]
        if bt.diverged_at[i] < 0:
            assert online[i].finite
            assert online[i].saturated_fraction == float(np.mean(bt.saturated[i]))
            assert online[i].late_error == float(np.max(np.abs(bt.e1[i][3 * bt.t.size // 4:])))
            assert online[i].max_weight_norm == float(np.max(bt.weight_norm[i]))
            mean_abs_u = float(np.mean(np.abs(bt.u[i])))
            assert abs(online[i].mean_abs_u - mean_abs_u) <= ONLINE_RTOL * mean_abs_u
    return online


@pytest.mark.parametrize("controller", ["pd", "rise_nn"])
@pytest.mark.parametrize("scenario", ["step", "inertia", "disturbance", "sine"])
def test_online_scores_equal_those_of_the_records(scenario: str, controller: str) -> None:
    for window in (None, 37):  # one window for the whole run, and windows that split every score's range
        online = _compare(_configs(scenario, controller), window)
    m = online[0].metrics
    assert math.isfinite(m["energy"]) and m["energy"] > 0
    if scenario == "disturbance":
        assert m["recovery_ms"] > 0 and m["disturbance_peak_pct"] > 0
    else:
        assert "settling_ms" in m and m["overshoot_pct"] > 0


def test_online_scores_of_a_track_following_step_and_a_late_step() -> None:
    # Target where the head starts: no settling nor overshoot; a step after the run's end: the last sample stands.
    _compare(_configs("step", "pd", ("reference.target:=0.0",)), 50)
    _compare(_configs("step", "pd", ("reference.step_time:=1.0",)), 50)


def test_a_diverging_run_scores_as_its_nan_records() -> None:
    cfgs = [*_configs("step", "pd", ("pd.kp:=1e12", "u_max:=1e300"))[:2], _configs("step", "pd")[0]]
    for window in (29, None):
        online = _compare(cfgs, window)
        assert [r.diverged_at >= 0 and not r.finite for r in online] == [True, True, False]


def test_the_tuner_cost_is_the_same_on_both_paths() -> None:
    from hdd_tools.experiments import tuner

    population = [tuner.TABLE1["rise_nn"], {**tuner.TABLE1["rise_nn"], "rise.ks": 900.0},
                  {**tuner.TABLE1["rise_nn"], "nn.K": 1e12}]
    scenarios = ("step", "disturbance", "sine")
    online = tuner.evaluate_population("rise_nn", population, scenarios)
    recorded = tuner.evaluate_population("rise_nn", population, scenarios, online=False)
    for a, b in zip(online, recorded):
        assert a.get("error") == b.get("error") and a["scenarios"].keys() == b["scenarios"].keys()
        assert abs(a["cost"] - b["cost"]) <= ONLINE_RTOL * abs(b["cost"])
        for label, terms in b["scenarios"].items():
            for key, value in terms.items():
                assert _agree(key.removeprefix("m.") if key != "effort" and key != "total" else "energy",
                              a["scenarios"][label][key], value), (label, key)


@pytest.mark.parametrize("scenario", ["step", "disturbance", "sine"])
def test_a_lugre_sweep_batch_online_equals_its_records_path(scenario: str) -> None:
    from hdd_tools.experiments.sweep.plan import SweepPlan, parse_axis
    from hdd_tools.experiments.sweep.tasks import METRICS, run_batch, same_scores

    plan = SweepPlan(scenario=scenario, seeds=(1, 2), axes=(parse_axis("gain_scale", "0.9,1.1"),))
    runs = plan.runs()
    online, recorded = run_batch(scenario, runs, online=True), run_batch(scenario, runs, online=False)
    assert {k: online[k].tolist() for k in ("row", "num_samples", "diverged_at")} == \
        {k: recorded[k].tolist() for k in ("row", "num_samples", "diverged_at")}
    for i in range(len(runs)):
        row = {m: float(online[m][i]) for m in METRICS}
        assert same_scores(row, {m: float(recorded[m][i]) for m in METRICS})
    assert np.array_equal(online["settling_ms"], recorded["settling_ms"], equal_nan=True)


CHILD = """
import json, sys
from hdd_tools.analysis.online_scores import simulate_scores
from hdd_tools.analysis.run_metrics import RunSetting
from hdd_tools.engine.run_config import build_run_config
cfgs = [build_run_config(s, c, overrides=["num_samples:=120"]) for s in ("step", "sine") for c in ("pd", "rise_nn")]
scored = simulate_scores([c.physics() for c in cfgs], [RunSetting.of(c.controller, c.plant) for c in cfgs], window=50)
print(json.dumps([[repr(v) for v in r.metrics.values()] + [repr(r.mean_abs_u)] for r in scored]))
"""


def test_the_compiled_accumulators_equal_their_python_source() -> None:
    import json
    import os
    import subprocess
    import sys

    from hdd_common import jit

    if not jit.ENABLED:
        pytest.skip("numba not installed or NUMBA_DISABLE_JIT=1")
    runs = {}
    for disabled in ("0", "1"):
        out = subprocess.run([sys.executable, "-c", CHILD], env={**os.environ, "NUMBA_DISABLE_JIT": disabled},
                             capture_output=True, text=True, check=True, timeout=600).stdout
        runs[disabled] = json.loads(out)
    assert runs["0"] == runs["1"] and len(runs["0"]) == 4


def test_a_batch_mixing_scenarios_scores_each_run_by_its_own_windows() -> None:
    extra = ("num_samples:=1000",)  # the impulse (40 ms) inside the run
    cfgs = [build_run_config(s, c, overrides=list(extra)) for s in ("sine", "step", "disturbance", "inertia")
            for c in ("rise_nn", "pd")]
    _compare(cfgs, 64)


def test_online_scores_refuse_what_they_cannot_score() -> None:
    cfg = build_run_config("step", "pd")
    setting = RunSetting.of(cfg.controller, cfg.plant)
    with pytest.raises(ValueError, match="2 settings for 1 runs"):
        simulate_scores([cfg.physics()], [setting, setting])
    early = RunSetting("step", 0.01, 1e-6, 2e-6, 0.0, 1e-6, 0.005)  # the impulse before the step
    with pytest.raises(ValueError, match="disturbance before the step"):
        simulate_scores([cfg.physics()], [early])
    bench = build_run_config("benchmark", "benchmark_baseline", overrides=["num_samples:=600"])
    with pytest.raises(ValueError, match="LuGre plant only"):
        simulate_scores([bench.physics()], [setting])
