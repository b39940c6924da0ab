"""The workbench's design tools: the H2 limit against an independent analysis, the closed-form scores against the
engine's time simulation, every design's closed loop stable on every variation it is claimed for, the PES
spectrum's cumulative 3 sigma against score_pes, and the mid-sample replay against the recorded PES."""
from __future__ import annotations

import numpy as np
import pytest
from hdd_controller_pkg.benchmark_baseline import baseline_controller
from hdd_plant_pkg.benchmark import SAMPLE_TIME, TRACK_PITCH, benchmark_run
from hdd_tools.analysis.closed_loop import closed_loop, score, sensitivity
from hdd_tools.analysis.mid_sample import mid_sample_error
from hdd_tools.analysis.pes_spectrum import pes_spectrum
from hdd_tools.design.designs import DESIGNS
from hdd_tools.design.lqg import LqgWeights, h2_limit_percent, lqg_controller
from hdd_tools.design.models import augmented, disturbance_model, plant_model
from hdd_tools.design.robust_lqg import rate_penalised_lqg
from hdd_tools.engine.simulator import simulate
from hdd_tools.analysis.benchmark_reference import simulate_loop
from hdd_tools.analysis.pes import score_pes, transient_samples

DIST = disturbance_model(1)


def test_h2_limit_agrees_with_the_independent_analysis():
    """An independent analysis of the v1 plant (steady-state covariances, checked by time simulation) gives 5.57
    %TP on the nominal plant and 5.52-5.64 over the 30 variations."""
    assert h2_limit_percent(augmented(plant_model(1, 0), DIST)) == pytest.approx(5.57, abs=0.01)
    limits = [h2_limit_percent(augmented(plant_model(1, i), DIST)) for i in range(30)]
    assert min(limits) == pytest.approx(5.52, abs=0.01) and max(limits) == pytest.approx(5.64, abs=0.01)
    assert all(limit > 300.0 * DIST.sensor_std for limit in limits)  # above the sensor-noise floor (4.50)


def test_closed_form_baseline_matches_time_simulation():
    """The baseline's closed-form NRPE 3 sigma against the reference loop's time simulation (100 revolutions,
    three seeds: the seed scatter is ~1.5 %), and the independent analysis's 8.10 on the nominal plant."""
    closed = score(plant_model(1, 0), DIST, baseline_controller(SAMPLE_TIME))
    assert closed.nrpe_3sigma == pytest.approx(8.10, abs=0.02)
    n = 220 * 100
    values = {"benchmark.rro.enabled": False}
    simulated = []
    for seed in (1, 2, 3):
        run = benchmark_run(values, 0, seed, n)
        pes, _ = simulate_loop(run.plant, baseline_controller(SAMPLE_TIME), run.disturbances.force,
                               run.disturbances.output)
        simulated.append(score_pes(pes, 220, transient_samples(SAMPLE_TIME)).nrpe_3sigma)
    assert np.mean(simulated) == pytest.approx(closed.nrpe_3sigma, rel=0.04)


def test_closed_form_rpe_matches_the_periodic_steady_state():
    """RPE p-p from S at the spindle harmonics against a long time simulation with only the RRO on."""
    n = 220 * 60
    run = benchmark_run({"benchmark.force_noise.enabled": False, "benchmark.sensor_noise.enabled": False,
                         "benchmark.flutter.enabled": False}, 0, 1, n)
    pes, _ = simulate_loop(run.plant, baseline_controller(SAMPLE_TIME), run.disturbances.force,
                           run.disturbances.output)
    closed = score(plant_model(1, 0), DIST, baseline_controller(SAMPLE_TIME), run.disturbances.rro[:220])
    assert 100.0 * np.ptp(pes[-220:]) == pytest.approx(closed.rpe_pp, rel=1e-3)


@pytest.mark.parametrize("name", sorted(DESIGNS))
def test_designs_are_stable_on_every_v1_and_v2_variation(name):
    controller = DESIGNS[name]()
    for param_set, count in ((1, 30), (2, 54)):
        for i in range(count):
            s = score(plant_model(param_set, i), DIST, controller)
            assert s.stable, f"{name} unstable on v{param_set} variation {i} (radius {s.spectral_radius})"


def test_sensitivity_is_one_at_the_controllers_zero_and_small_at_low_frequency():
    loop = closed_loop(plant_model(1, 0), DIST, baseline_controller(SAMPLE_TIME))
    s = sensitivity(loop, np.array([10.0, 13000.0]), SAMPLE_TIME)
    assert abs(s[0]) < 0.05  # the PID's integral: strong rejection at 10 Hz
    assert 0.5 < abs(s[1]) < 2.0  # near Nyquist the loop has almost no gain


def test_pes_spectrum_cumulative_ends_at_the_scores():
    rng = np.random.default_rng(1)
    k = np.arange(220 * 200)
    pes = 0.02 * rng.standard_normal(len(k)) + 0.01 * np.sin(2 * np.pi * k / 220 * 3)
    sp = pes_spectrum(pes, SAMPLE_TIME, 220)
    assert sp.nrpe_cumulative_3sigma[-1] == pytest.approx(sp.nrpe_3sigma, rel=0.03)
    assert sp.rpe_cumulative_3sigma[-1] == pytest.approx(sp.rpe_3sigma, rel=1e-9)
    peak = int(np.argmax(sp.rpe_power[1:])) + 1
    assert sp.rpe_frequency[peak] == pytest.approx(3 / (220 * SAMPLE_TIME))


def test_mid_sample_replay_reproduces_the_recorded_pes():
    n = 220 * 4
    plant = {"plant_model": "hdd_benchmark", "sample_time": SAMPLE_TIME, "num_samples": n,
             "benchmark.variation": 14}
    run = simulate(plant, {"sample_time": SAMPLE_TIME, "reference.type": "step", "reference.target": 0.0,
                           "controller_type": "benchmark_baseline"})
    pes = run.y / TRACK_PITCH
    mid = mid_sample_error(benchmark_run({"benchmark.variation": 14}, n=n), pes, baseline_controller(SAMPLE_TIME))
    assert mid.replay_error < 1e-12
    assert np.std(mid.error) < 0.2 and np.all(np.isfinite(mid.error))


def test_rate_penalty_stabilises_the_lower_command_penalty_lqg():
    """At r_u = 100 the plain LQG of the nominal plant is unstable on 20 of the 30 v1 plants (loop poles at the
    shifted resonances); the change penalty r_rate = 300 makes it stable on all 30, its mean NRPE below lqg_mid's
    but its worst case above 7.0 (robust_lqg.study: the goal is not reached this way)."""
    nominal = augmented(plant_model(1, 0), DIST)
    plants = [plant_model(1, i) for i in range(30)]
    plain = lqg_controller(nominal, LqgWeights(1.0, 1.0, 100.0))
    assert sum(not score(p, DIST, plain).stable for p in plants) == 20
    rate = [score(p, DIST, rate_penalised_lqg(nominal, LqgWeights(1.0, 1.0, 100.0), 300.0)) for p in plants]
    reference = [score(p, DIST, DESIGNS["lqg_mid"]()) for p in plants]
    assert all(s.stable for s in rate)
    assert np.mean([s.nrpe_3sigma for s in rate]) < np.mean([s.nrpe_3sigma for s in reference])
    assert max(s.nrpe_3sigma for s in rate) > 7.0


def test_rate_penalised_lqg_without_rate_penalty_is_the_plain_lqg():
    """r_rate = 0: the extra (previous command) states are unobservable in the cost, so the law's response from
    the PES to the commands equals lqg_controller's (an oracle of the same cost built without those states)."""
    nominal = augmented(plant_model(1, 0), DIST)
    weights = LqgWeights(1.0, 1.0, 1e3)
    a, b = rate_penalised_lqg(nominal, weights, 0.0), lqg_controller(nominal, weights)
    def response(c, z):
        return c.C @ np.linalg.solve(z * np.eye(c.num_states) - c.A, c.B) + c.D

    for f in (10.0, 1e3, 4.1e3, 12e3):
        z = np.exp(2j * np.pi * f * SAMPLE_TIME)
        np.testing.assert_allclose(response(a, z), response(b, z), rtol=1e-6)
