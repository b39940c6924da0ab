"""The batch engine: every row equals the same run alone, bit for bit, whatever the batch, order or threads."""
from __future__ import annotations

import numpy as np
import pytest
from hdd_plant_pkg.disturbances import MeasurementNoise
from hdd_tools.engine.batch_simulator import simulate_batch
from hdd_tools.engine.loop import RUN_BLOCK
from hdd_tools.engine.records import RECORD_POOL
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate

SERIES = ("y", "q", "q_dot", "z", "friction", "w_in", "w_out", "noise", "u", "u_raw", "qd", "e1", "e2", "mu",
          "nn_output", "weight_norm", "saturated")
N = 300


def _runs(scenario: str, controller: str, extra: list[list[str]]) -> list:
    return [build_run_config(scenario, controller, overrides=[f"num_samples:={N}", *o]).physics() for o in extra]


def _assert_rows_equal_single_runs(runs: list, keep_weights: bool = True, workers: int = 1) -> None:
    bt = simulate_batch(runs, keep_weights=keep_weights, workers=workers)
    assert bt.y.shape == (len(runs), N)
    for i, run in enumerate(runs):
        sim = simulate(*run)
        for name in SERIES:
            assert np.array_equal(getattr(bt, name)[i], getattr(sim, name)), f"run {i} {name} not bit-identical"
        if sim.weights.shape[1] and keep_weights:
            assert np.array_equal(bt.weights[i], sim.weights)
    assert np.all(bt.diverged_at == -1)


@pytest.mark.parametrize("scenario", ["step", "sine", "disturbance", "inertia"])
def test_pd_batch_equals_single_runs(scenario):
    _assert_rows_equal_single_runs(_runs(scenario, "pd", [["noise.seed:=1"], ["noise.seed:=2"],
                                                           ["noise.seed:=3", "pd.kp:=1.5e7"],
                                                           ["noise.seed:=4", "inertia_error:=0.3"]]))


@pytest.mark.parametrize("scenario", ["step", "sine", "disturbance", "inertia"])
def test_rise_nn_batch_equals_single_runs(scenario):
    _assert_rows_equal_single_runs(_runs(scenario, "rise_nn", [
        ["noise.seed:=1"], ["noise.seed:=5", "rise.ks:=1000.0"], ["noise.seed:=6", "nn.K:=1e6"],
        ["noise.seed:=9", "nn.enabled:=false"], ["noise.seed:=11", "noise.std:=0.0"],
        ["noise.seed:=12", "anti_windup.strategy:=conditional_integration"]]))


def test_pid_batch_equals_single_runs():
    _assert_rows_equal_single_runs(_runs("disturbance", "pid", [
        ["noise.seed:=1"], ["anti_windup.strategy:=back_calculation"], ["anti_windup.strategy:=clamp"]]))


def test_mixed_batch_with_per_run_parameters_any_order_and_threads():
    runs = [build_run_config(s, c, overrides=[f"num_samples:={N}", f"noise.seed:={i}", *o]).physics()
            for i, (s, c, o) in enumerate([
                ("step", "pd", []), ("sine", "rise_nn", []), ("disturbance", "rise_nn", ["lugre.fs:=2.0"]),
                ("inertia", "pd", ["u_max:=2.0"]), ("step", "rise_nn", ["reference.target:=2e-6"]),
                ("step", "pid", [])])]
    _assert_rows_equal_single_runs(runs, workers=2)
    forward, backward = simulate_batch(runs), simulate_batch(runs[::-1], workers=2)
    for name in SERIES:
        assert np.array_equal(getattr(forward, name), getattr(backward, name)[::-1]), name
    one = simulate_batch(runs[3:4])
    assert np.array_equal(one.y[0], forward.y[3])


def test_rows_equal_single_runs_across_blocks_vector_lanes_and_threads():
    # 150 runs: blocks of RUN_BLOCK (64, 64, 22), each run in a vector lane or in a loop's scalar remainder
    # depending on its place; varied plants (friction, inertia, disturbances) so that no two lanes agree by chance.
    assert RUN_BLOCK < 150 < 3 * RUN_BLOCK
    sine_disturbance = ["input_disturbance.kind:=sine", "input_disturbance.frequency:=300.0"]
    variants = [("step", "pd", []), ("sine", "rise_nn", []), ("disturbance", "pid", sine_disturbance),
                ("inertia", "rise_nn", ["lugre.fs:=2.0"]), ("step", "rise_nn", ["noise.std:=1e-8"])]
    runs = [build_run_config(s, c, overrides=["num_samples:=120", f"noise.seed:={i}", f"lugre.vs:={1e-3 + i * 1e-6}",
                                              *o]).physics()
            for i, (s, c, o) in enumerate(variants[i % len(variants)] for i in range(150))]
    bt = simulate_batch(runs, workers=2)
    for i in (0, 3, 4, 63, 64, 65, 66, 127, 128, 129, 148, 149):
        sim = simulate(*runs[i])
        for name in ("y", "q", "z", "friction", "u"):
            assert np.array_equal(getattr(bt, name)[i], getattr(sim, name)), f"run {i} {name}"
    shuffled = np.random.default_rng(0).permutation(150)
    again = simulate_batch([runs[j] for j in shuffled])
    assert np.array_equal(again.y, bt.y[shuffled]) and np.array_equal(again.u, bt.u[shuffled])


def test_noise_of_each_run_is_its_own_seed_stream_across_blocks():
    # Longer than one MeasurementNoise block (4096): the node's block-wise draws and the batch's one draw agree.
    runs = [build_run_config("step", "pd", overrides=["num_samples:=9000", f"noise.seed:={s}",
                                                      "noise.std:=1e-8"]).physics() for s in (3, 4)]
    bt = simulate_batch(runs)
    for i, seed in enumerate((3, 4)):
        noise = MeasurementNoise(1e-8, seed)
        assert np.array_equal(bt.noise[i], [noise(k) for k in range(9000)])


def test_diverging_run_stops_alone_and_single_run_raises():
    runs = _runs("step", "pd", [["noise.seed:=1"], ["pd.kp:=1e12", "u_max:=1e300"], ["noise.seed:=2"]])
    bt = simulate_batch(runs)
    assert bt.diverged_at[0] == -1 and bt.diverged_at[2] == -1
    k = int(bt.diverged_at[1])
    assert 0 < k < N and np.isnan(bt.u[1, k:]).all() and np.isfinite(bt.u[1, :k]).all()
    with pytest.raises(ValueError, match=f"update\\({k}\\): measurement must be finite"):
        simulate(*runs[1])
    assert np.array_equal(bt.y[2], simulate(*runs[2]).y)


def test_batch_refuses_mixed_sample_times_and_bad_runs():
    runs = [build_run_config("step", "pd").physics(),
            build_run_config("step", "pd", overrides=["sample_time:=5e-6"]).physics()]
    with pytest.raises(ValueError, match="sample_time"):
        simulate_batch(runs, num_samples=10)
    bad = build_run_config("step", "pd").physics()
    with pytest.raises(ValueError, match="run 1: .*noise.seed"):
        simulate_batch([bad, ({**bad[0], "noise.seed": -1}, bad[1])], num_samples=10)
    with pytest.raises(ValueError, match="workers"):
        simulate_batch([bad], num_samples=10, workers=0)


def test_pooled_records_are_reused_only_once_no_result_holds_them():
    # 400 runs x 400 samples: records above the pool's minimum size. A held result keeps its buffers; a dropped
    # one's are handed to the next call, whose values are its own (every record is rewritten).
    RECORD_POOL.release()  # only this test's buffers in the pool
    base = build_run_config("step", "pd", overrides=["num_samples:=400", "noise.std:=1e-8"]).physics()
    runs = [({**base[0], "noise.seed": s}, base[1]) for s in range(400)]
    first = simulate_batch(runs)
    y_first = first.y.copy()
    other = simulate_batch([({**p, "noise.seed": 1000 + i}, c) for i, (p, c) in enumerate(runs)])
    assert not np.shares_memory(first.y, other.y) and np.array_equal(first.y, y_first)
    buffers_of_other = [id(other.y.base), id(other.u.base)]
    del other
    again = simulate_batch(runs)
    assert id(again.y.base) in buffers_of_other  # one of the dropped result's buffers, rewritten
    assert np.array_equal(again.y, y_first) and np.array_equal(again.noise, first.noise)
