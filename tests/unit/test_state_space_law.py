"""controller_type state_space: its file validated on load, the law against scipy.signal.dlsim, the engine's batch
rows (zero-padded matrices) equal to the runs alone and to the node's objects bit for bit, the benchmark baseline's
matrices as a file equal to benchmark_baseline, and the bumpless switch."""
from __future__ import annotations

import numpy as np
import pytest
import scipy.signal
from hdd_common.lti import StateSpace
from hdd_controller_pkg.benchmark_baseline import error_to_command
from hdd_controller_pkg.controllers import make_controller, retuned
from hdd_controller_pkg.state_space import load_law, save_law
from hdd_plant_pkg.benchmark import SAMPLE_TIME, TRACK_PITCH
from hdd_plant_pkg.factory import make_plant
from hdd_tools.engine.batch_simulator import simulate_batch
from hdd_tools.engine.simulator import simulate

N = 220 * 3
PLANT = {"plant_model": "hdd_benchmark", "sample_time": SAMPLE_TIME, "num_samples": N}
TRACK_FOLLOWING = {"sample_time": SAMPLE_TIME, "reference.type": "step", "reference.target": 0.0}
BASELINE = {**TRACK_FOLLOWING, "controller_type": "benchmark_baseline"}
PD = {**TRACK_FOLLOWING, "controller_type": "pd", "pd.kp": 5.0e3, "pd.kd": 4.0, "derivative_cutoff_hz": 3000.0}


def _small_law() -> StateSpace:
    """A hand-made 3-state law with two commands per sample (lead-lag-ish, stable, gain like the baseline's)."""
    A = np.array([[0.9, 0.05, 0.0], [0.0, 0.5, 0.1], [0.0, 0.0, 0.2]])
    B = np.array([[1.0], [0.5], [1.0]])
    C = 1e-3 * np.array([[0.1, -0.3, 0.2], [0.12, -0.25, 0.1]])
    D = 1e-3 * np.array([[1.2], [1.1]])
    return StateSpace(A, B, C, D, SAMPLE_TIME)


@pytest.fixture()
def files(tmp_path):
    base = str(tmp_path / "baseline.npz")
    small = str(tmp_path / "small.npz")
    save_law(base, error_to_command(SAMPLE_TIME), TRACK_PITCH, "the benchmark's PID + notches")
    save_law(small, _small_law(), TRACK_PITCH, "hand-made")
    return base, small


def _ss(path: str) -> dict:
    return {**TRACK_FOLLOWING, "controller_type": "state_space", "state_space.file": path}


def test_law_equals_scipy_dlsim(files):
    """The node's object stepped on a measured sequence equals dlsim of the file's (A, B, C, D) on e = -y/unit."""
    _, small = files
    rng = np.random.default_rng(3)
    y = rng.standard_normal(500) * 0.05 * TRACK_PITCH
    ctrl = make_controller(_ss(small))
    commands = np.array([ctrl.update(k, float(v)).u_inputs for k, v in enumerate(y)])
    m = _small_law()
    _, expected, _ = scipy.signal.dlsim((m.A, m.B, m.C, m.D, m.dt), -y / TRACK_PITCH)
    np.testing.assert_allclose(commands, expected, rtol=1e-12, atol=1e-18)
    assert ctrl.last_output.u == commands[-1, 0]


def test_baseline_file_equals_benchmark_baseline(files):
    base, _ = files
    ours, theirs = simulate({**PLANT, "benchmark.variation": 7}, _ss(base)), simulate(
        {**PLANT, "benchmark.variation": 7}, BASELINE)
    for name in ("y", "u", "commands"):
        assert np.array_equal(getattr(ours, name), getattr(theirs, name)), name


def test_batch_rows_equal_runs_alone_and_node_objects(files):
    base, small = files
    runs = [({**PLANT, "benchmark.variation": 3}, _ss(small)), ({**PLANT, "benchmark.variation": 11}, PD),
            ({**PLANT, "benchmark.variation": 20, "benchmark.seed": 4}, _ss(base)),
            ({**PLANT, "benchmark.variation": 0}, BASELINE)]
    bt = simulate_batch(runs, workers=2)
    for i, run in enumerate(runs):
        alone = simulate(*run)
        for name in ("y", "u", "commands"):
            assert np.array_equal(getattr(bt.row(i), name), getattr(alone, name)), f"run {i} {name}"
    pv, cv = runs[0]
    plant, ctrl = make_plant(pv), make_controller(cv)
    y, commands = np.empty(N), np.empty((N, 2))
    for k in range(N):
        y[k] = plant.measure(k)
        commands[k] = ctrl.update(k, y[k]).u_inputs
        plant.advance_commands(tuple(commands[k]))
    assert np.array_equal(y, bt.row(0).y) and np.array_equal(commands, bt.row(0).commands)


def test_switch_to_state_space_is_bumpless(files):
    _, small = files
    pv = {**PLANT, "benchmark.variation": 0}
    plant, ctrl = make_plant(pv), make_controller(PD)
    for k in range(100):
        out = ctrl.update(k, plant.measure(k))
        plant.advance(out.u)
    last = out.u
    ctrl = retuned(ctrl, _ss(small))
    first = ctrl.update(100, plant.measure(100))
    assert first.u_inputs == pytest.approx((last, last), rel=1e-12, abs=1e-18)
    plant.advance_commands(first.u_inputs)
    # and back: PD takes the state-space law's last command
    ctrl = retuned(ctrl, PD)
    assert ctrl.update(101, plant.measure(101)).u == pytest.approx(first.u_inputs[0], rel=1e-12)


def _write(path, **arrays):
    with open(path, "wb") as f:
        np.savez(f, **arrays)
    return str(path)


def test_bad_files_are_refused_with_a_reason(tmp_path, files):
    good = dict(A=np.eye(2) * 0.5, B=np.ones((2, 1)), C=np.ones((2, 2)), D=np.zeros((2, 1)), dt=SAMPLE_TIME,
                input_unit=TRACK_PITCH)
    cases = {
        "no such file": str(tmp_path / "missing.npz"),
        "missing array": _write(tmp_path / "m.npz", **{k: v for k, v in good.items() if k != "D"}),
        "B: must be": _write(tmp_path / "b.npz", **{**good, "B": np.ones((3, 1))}),
        "non-finite": _write(tmp_path / "n.npz", **{**good, "A": np.array([[np.nan, 0], [0, 0.1]])}),
        "differs from the loop": _write(tmp_path / "t.npz", **{**good, "dt": 5e-5}),
        "input_unit: must be finite and > 0": _write(tmp_path / "u.npz", **{**good, "input_unit": 0.0}),
        "not a readable": str(tmp_path / "junk.npz"),
    }
    (tmp_path / "junk.npz").write_text("not an archive")
    for message, path in cases.items():
        with pytest.raises(ValueError, match=message):
            make_controller(_ss(path))
    with pytest.raises(ValueError, match="needs a file"):
        make_controller({**TRACK_FOLLOWING, "controller_type": "state_space"})
    one_output = _write(tmp_path / "one.npz", **{**good, "C": np.ones((1, 2)), "D": np.zeros((1, 1))})
    with pytest.raises(ValueError, match="1 commands per sample, the plant takes 2"):
        simulate(PLANT, _ss(one_output))
    with pytest.raises(ValueError, match="hdd_benchmark only"):
        simulate({"num_samples": 10, "sample_time": SAMPLE_TIME}, _ss(files[1]))


def test_unstable_law_is_reported_not_refused(tmp_path):
    path = str(tmp_path / "integrator.npz")
    law = save_law(path, StateSpace(np.array([[1.0001]]), np.ones((1, 1)), np.ones((2, 1)), np.zeros((2, 1)),
                                    SAMPLE_TIME), TRACK_PITCH)
    loaded = load_law(path, SAMPLE_TIME)
    assert not law.stable and not loaded.stable and "UNSTABLE" in loaded.summary()
    assert loaded.spectral_radius == pytest.approx(1.0001)
    assert load_law(path, SAMPLE_TIME * (1 + 1e-12)).model.dt == SAMPLE_TIME  # a rounded Ts is the same rate


def test_sweep_plan_takes_a_state_space_file_on_the_benchmark_plant(files):
    """The Dask sweep's plan: state_space on the benchmark plant with its file as an override (not a default
    controller), refused on the paper plant and without a file."""
    from hdd_tools.engine.run_config import ConfigError
    from hdd_tools.experiments.sweep.plan import SweepPlan, controller_types

    _, small = files
    plan = SweepPlan(scenario="benchmark", controllers=("benchmark_baseline", "state_space"),
                     plant_variations=("nss_v1_00",), overrides=(f"state_space.file:={small}", "num_samples:=800"))
    plan.check()
    assert "state_space" not in controller_types("benchmark")
    with pytest.raises(ConfigError, match="state_space"):
        SweepPlan(scenario="step", controllers=("state_space",)).check()
    with pytest.raises(ConfigError, match="needs a file"):
        SweepPlan(scenario="benchmark", controllers=("state_space",), plant_variations=("nss_v1_00",),
                  overrides=("num_samples:=800",)).check()
