"""The batch simulator (numpy over runs) equals single runs of the in-process simulator, to the last bit."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hdd_plant_pkg.disturbances import MeasurementNoise
from hdd_tools.engine import batch_simulator
from hdd_tools.engine.batch_simulator import pcg64_states, simulate_batch
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate

SERIES = ("y", "q", "q_dot", "z", "friction", "w_in", "w_out", "noise", "u", "u_raw", "qd", "e1", "e2", "mu",
          "nn_output", "weight_norm", "saturated")
N = 300
# np.exp is libm's exp unless numpy has a SIMD exp for this CPU (AVX-512): then last bits may differ and only the
# 1e-9 relative contract holds. On this machine they agree, and the batch equals single runs bit for bit.
_PROBE = np.linspace(-40.0, 0.0, 4001)
EXP_IS_LIBM = all(float(a) == math.exp(float(x)) for a, x in zip(np.exp(_PROBE), _PROBE))


def _runs(scenario: str, controller: str, extra: list[list[str]]) -> list:
    return [build_run_config(scenario, controller, overrides=[f"num_samples:={N}", *o]).physics() for o in extra]


def _assert_rows_equal_single_runs(runs: list, keep_weights: bool = True) -> None:
    bt = simulate_batch(runs, keep_weights=keep_weights)
    assert bt.y.shape == (len(runs), N)
    for i, run in enumerate(runs):
        sim = simulate(*run)
        for name in SERIES:
            np.testing.assert_allclose(getattr(bt, name)[i], getattr(sim, name), rtol=1e-9, atol=0,
                                       err_msg=f"run {i} {name}")
            if EXP_IS_LIBM:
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
        ["noise.seed:=9", "nn.enabled:=false"], ["noise.seed:=11", "noise.std:=0.0"]]))


def test_mixed_batch_with_per_run_parameters():
    runs = [build_run_config(s, c, overrides=[f"num_samples:={N}", f"noise.seed:={i}", *o]).physics()
            for i, (s, c, o) in enumerate([
                ("step", "pd", []), ("sine", "rise_nn", []), ("disturbance", "rise_nn", ["lugre.fs:=2.0"]),
                ("inertia", "pd", ["u_max:=2.0"]), ("step", "rise_nn", ["reference.target:=2e-6"]),
                ("step", "rise_nn", ["input_disturbance.kind:=sine", "input_disturbance.amplitude:=0.01",
                                     "input_disturbance.frequency:=300.0", "input_disturbance.start_time:=0.002"]),
            ])]
    _assert_rows_equal_single_runs(runs)
    bt = simulate_batch(runs)
    assert bt.final_weights.shape == (len(runs), 28)
    assert np.all(bt.final_weights[0] == 0.0)  # PD runs carry no weights


def test_noise_of_each_run_is_its_own_seed_stream_across_blocks():
    # Longer than one MeasurementNoise block (4096): the second block must follow the first, per run.
    runs = [build_run_config("step", "pd", overrides=["num_samples:=4200", f"noise.seed:={s}"]).physics()
            for s in (3, 4)]
    bt = simulate_batch(runs)
    for i, run in enumerate(runs):
        assert np.array_equal(bt.noise[i], simulate(*run).noise)


def test_noise_drawn_in_blocks_of_runs_and_samples_is_each_runs_stream(monkeypatch):
    # Blocks of 2 runs x 7 samples (instead of 256 x 8192): each run's generator state carries over between
    # sample blocks, and runs without noise (std 0) in between draw nothing.
    monkeypatch.setattr(batch_simulator, "_NOISE_RUNS", 2)
    monkeypatch.setattr(batch_simulator, "_NOISE_SAMPLES", 7)
    extra = [["noise.seed:=3"], ["noise.seed:=4", "noise.std:=0.0"], ["noise.seed:=5", "noise.std:=2e-9"],
             ["noise.seed:=6"], ["noise.seed:=2"]]
    runs = [build_run_config("step", "pd", overrides=["num_samples:=30", *o]).physics() for o in extra]
    bt = simulate_batch(runs)
    for i, (plant, _) in enumerate(runs):
        noise = MeasurementNoise(float(plant["noise.std"]), int(plant["noise.seed"]))
        assert np.array_equal(bt.noise[i], [noise(k) for k in range(30)])


def test_workers_split_gives_the_same_rows(monkeypatch):
    monkeypatch.setattr(batch_simulator, "MIN_RUNS_PER_WORKER", 1)  # fork even for 6 runs
    runs = _runs("step", "rise_nn", [[f"noise.seed:={s}"] for s in range(6)])
    one, two = simulate_batch(runs), simulate_batch(runs, workers=2)
    for name in ("y", "u", "e2", "final_weights"):
        assert np.array_equal(getattr(one, name), getattr(two, name))


def test_chunks_and_workers_give_the_rows_of_one_chunk(monkeypatch):
    # Interleaved kinds (PD, RISE-NN, RISE with the NN off) with per-run references and disturbances: simulated
    # sorted by kind in chunks, possibly in two processes, and put back in the callers' order.
    monkeypatch.setattr(batch_simulator, "MIN_RUNS_PER_WORKER", 1)
    kinds = [("pd", []), ("rise_nn", []), ("rise_nn", ["nn.enabled:=false"]), ("rise_nn", ["rise.ks:=900.0"]),
             ("pd", ["pd.kp:=1.5e7"])]
    runs = [build_run_config(("step", "sine", "disturbance")[i % 3], ctl,
                             overrides=[f"num_samples:={N}", f"noise.seed:={i}", *extra]).physics()
            for i, (ctl, extra) in enumerate(kinds * 3)]
    one = simulate_batch(runs, keep_weights=True)
    for kw in ({"chunk": 2}, {"chunk": 3, "workers": 2}, {"chunk": 1, "workers": 3}):
        other = simulate_batch(runs, keep_weights=True, **kw)
        for name in (*SERIES, "final_weights", "weights", "diverged_at"):
            assert np.array_equal(getattr(one, name), getattr(other, name)), (kw, name)
        assert other.controller_type == one.controller_type


def test_vectorised_seeding_equals_numpy_pcg64():
    seeds = [*range(300), 2**31 - 1, 2**31, 2**32 - 1, 2**32, 2**63 + 5, 123456789]
    assert pcg64_states(seeds) == [np.random.PCG64(s).state for s in seeds]


def test_a_failing_worker_is_reported(monkeypatch):
    monkeypatch.setattr(batch_simulator, "MIN_RUNS_PER_WORKER", 1)
    real = batch_simulator._simulate_chunk

    def fail_in_child(P, R, a, b, keep_weights):
        if a > 0:
            raise FloatingPointError("boom")
        real(P, R, a, b, keep_weights)

    monkeypatch.setattr(batch_simulator, "_simulate_chunk", fail_in_child)
    runs = _runs("step", "pd", [[f"noise.seed:={s}"] for s in range(4)])
    with pytest.raises(RuntimeError, match="FloatingPointError: boom"):
        simulate_batch(runs, workers=2)


def test_batch_refuses_mixed_sample_times():
    runs = [build_run_config("step", "pd").physics(),
            build_run_config("step", "pd", overrides=["sample_time:=5e-6"]).physics()]
    with pytest.raises(ValueError, match="sample_time"):
        simulate_batch(runs, num_samples=10)
