"""The HDD benchmark plant in the engine: a batch row equals the run alone bit for bit; the benchmark baseline
through the engine equals the independent reference loop (hdd_tools.analysis.benchmark_reference) within
rounding; the plant node's object (BenchmarkPlant) and the controller node's (the baseline too) equal the engine;
bad inputs are refused with a reason."""
from __future__ import annotations

import numpy as np
import pytest
from hdd_controller_pkg.benchmark_baseline import baseline_controller
from hdd_controller_pkg.controllers import make_controller
from hdd_plant_pkg.benchmark import SAMPLE_TIME, TRACK_PITCH, benchmark_run
from hdd_plant_pkg.factory import make_plant
from hdd_tools.engine.batch_simulator import simulate_batch
from hdd_tools.engine.simulator import simulate
from hdd_tools.analysis.benchmark_reference import simulate_loop
from hdd_tools.analysis.pes import score_pes, transient_samples

N = 220 * 6
PLANT = {"plant_model": "hdd_benchmark", "sample_time": SAMPLE_TIME, "num_samples": N}
TRACK_FOLLOWING = {"sample_time": SAMPLE_TIME, "reference.type": "step", "reference.target": 0.0}
BASELINE = {**TRACK_FOLLOWING, "controller_type": "benchmark_baseline"}
PD = {**TRACK_FOLLOWING, "controller_type": "pd", "pd.kp": 5.0e3, "pd.kd": 4.0, "derivative_cutoff_hz": 3000.0}
SERIES = ("y", "q", "q_dot", "w_in", "w_out", "noise", "u", "u_raw", "qd", "e1", "mu", "commands")


def _runs() -> list:
    return [({**PLANT, "benchmark.variation": 0}, BASELINE),
            ({**PLANT, "benchmark.variation": 17, "benchmark.seed": 5}, PD),
            ({**PLANT, "benchmark.variation": 29, "benchmark.seed": 2, "benchmark.rro.enabled": False}, BASELINE),
            ({**PLANT, "benchmark.variation": 3, "benchmark.flutter.gain": 2.0}, PD)]


@pytest.mark.parametrize("workers", [1, 2])
def test_benchmark_batch_rows_equal_runs_alone(workers):
    runs = _runs()
    bt = simulate_batch(runs, workers=workers)
    reversed_bt = simulate_batch(runs[::-1], workers=workers)
    for i, run in enumerate(runs):
        alone = simulate(*run)
        for name in SERIES:
            assert np.array_equal(getattr(bt.row(i), name), getattr(alone, name)), f"run {i} {name}"
            assert np.array_equal(getattr(reversed_bt.row(len(runs) - 1 - i), name), getattr(alone, name))
    assert np.all(bt.diverged_at == -1)
    # A single-rate law repeats its command into both half-sample inputs.
    assert np.array_equal(bt.commands[1, :, 0], bt.commands[1, :, 1])
    assert np.array_equal(bt.commands[1, :, 0], bt.u[1])


@pytest.mark.parametrize("variation", [0, 14, 25])
def test_engine_baseline_equals_reference_loop(variation):
    """Same kernels (hdd_common.lti) and order; the only difference is the unit round trip of the PES (the engine
    measures metres, the baseline divides by the track pitch): agreement to rounding, stated as 1e-12 track."""
    n = 220 * 12
    alone = simulate({**PLANT, "num_samples": n, "benchmark.variation": variation}, BASELINE)
    run = benchmark_run({}, variation, 1, n)
    pes, command = simulate_loop(run.plant, baseline_controller(SAMPLE_TIME), run.disturbances.force,
                                 run.disturbances.output)
    np.testing.assert_allclose(alone.y / TRACK_PITCH, pes, rtol=0, atol=1e-12)
    np.testing.assert_allclose(alone.commands, command, rtol=0, atol=1e-15)
    skip = transient_samples(SAMPLE_TIME)
    ours, theirs = score_pes(alone.y / TRACK_PITCH, 220, skip), score_pes(pes, 220, skip)
    assert ours.nrpe_3sigma == pytest.approx(theirs.nrpe_3sigma, rel=1e-9)
    assert ours.rpe_pp == pytest.approx(theirs.rpe_pp, rel=1e-9)
    assert 5.0 < ours.nrpe_3sigma < 12.0  # the example controller's range (docs/hdd-benchmark.md section 5)


def test_node_plant_object_equals_engine():
    """BenchmarkPlant (what the plant node steps, a batch of one) driven by PD's node controller gives the
    engine's run bit for bit."""
    pv, cv = _runs()[1]
    plant, ctrl = make_plant(pv), make_controller(cv)
    y, u = np.empty(N), np.empty(N)
    for k in range(N):
        y[k] = plant.measure(k)
        u[k] = ctrl.update(k, y[k]).u
        plant.advance(u[k])
    sim = simulate(pv, cv)
    assert np.array_equal(y, sim.y) and np.array_equal(u, sim.u)
    with pytest.raises(ValueError, match="disturbances end"):
        plant.measure(N)


def test_node_objects_run_the_baseline_as_the_engine():
    """The node controller's benchmark_baseline (kernels.baseline_update, a batch of one) gives the two half-sample
    commands of each sample; BenchmarkPlant.advance_commands applies them: the engine's run bit for bit."""
    pv, cv = _runs()[2]
    plant, ctrl = make_plant(pv), make_controller(cv)
    y, u, commands = np.empty(N), np.empty(N), np.empty((N, 2))
    for k in range(N):
        y[k] = plant.measure(k)
        out = ctrl.update(k, y[k])
        u[k], commands[k] = out.u, out.u_inputs
        plant.advance_commands(out.u_inputs)
    sim = simulate(pv, cv)
    assert np.array_equal(y, sim.y) and np.array_equal(u, sim.u) and np.array_equal(commands, sim.commands)
    assert ctrl.update(N - 1, y[-1]).u_inputs == tuple(commands[-1])  # a repeated sample: the same answer


@pytest.mark.parametrize(("plant", "ctrl", "message"), [
    ({"plant_model": "hdd_benchmark"}, BASELINE, "benchmark's Ts"),
    ({**PLANT, "benchmark.variation": 30}, BASELINE, "out of range"),
    ({**PLANT, "benchmark.parameter_set": 3}, BASELINE, "benchmark.parameter_set"),
    ({**PLANT, "benchmark.sensor_noise.sigma": -1.0}, BASELINE, "sensor_noise.sigma"),
    ({**PLANT, "benchmark.input_rate_factor": 1}, BASELINE, "input_rate_factor = 2"),
    ({**PLANT, "plant_model": "rigid"}, BASELINE, "plant_model"),
    (PLANT, {**BASELINE, "sample_time": 5e-5}, "sample_time mismatch"),
])
def test_bad_benchmark_runs_are_refused(plant, ctrl, message):
    with pytest.raises(ValueError, match=message):
        simulate(plant, ctrl)


def test_mixed_plant_models_and_changes_are_refused():
    with pytest.raises(ValueError, match="cannot mix"):
        simulate_batch([(PLANT, BASELINE), ({}, {})])
    with pytest.raises(ValueError, match="run-time changes"):
        simulate(PLANT, PD, changes={10: ({}, {"pd.kp": 2e4})})
