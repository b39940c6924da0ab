"""The HDD benchmark plant (hdd_plant_pkg.benchmark) and the LTI kernels it runs on (hdd_common.lti).

Oracles: scipy.signal (cont2discrete, dlsim, freqresp), scipy.signal.dimpulse, python-control
frequency responses, and the benchmark files' own numbers."""
from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.signal as sig

from hdd_common import jit
from hdd_common.lti import (
    StateSpace,
    discretize_zoh,
    lift_held_input,
    lift_inputs,
    lti_step,
    series,
    simulate,
)
from hdd_plant_pkg.benchmark import benchmark_run, continuous_plant, discrete_plant, num_variations, variation
from hdd_plant_pkg.benchmark.disturbances import flutter, flutter_mode_filter, force_noise, rro_revolution
from hdd_plant_pkg.benchmark.disturbances import sensor_noise, white_noise, stream
from hdd_plant_pkg.benchmark.model import resonance_models
from hdd_plant_pkg.benchmark.parameter_sets import (
    DISTURBANCE_V1,
    INPUT_DELAY,
    PLANT_V1,
    SAMPLE_TIME,
    TRACK_PITCH,
)
from hdd_plant_pkg.benchmark.parameters import validated
from hdd_plant_pkg.benchmark.rro_sequence import RRO_SEQUENCE

TS = SAMPLE_TIME


def _freqresp(s: StateSpace, w: np.ndarray) -> np.ndarray:
    """python-control's frequency response of a state space (scipy's freqresp goes through a badly conditioned
    transfer function for these 15-state plants)."""
    import control

    return control.ss(s.A, s.B, s.C, s.D, s.dt).frequency_response(np.asarray(w, dtype=float)).complex.ravel()


def _random_system(rng: np.random.Generator, n: int, m: int, p: int, dt: float) -> StateSpace:
    A = rng.standard_normal((n, n))
    A = 0.9 * A / max(abs(np.linalg.eigvals(A)))  # stable
    return StateSpace(A, rng.standard_normal((n, m)), rng.standard_normal((p, n)), rng.standard_normal((p, m)), dt)


# --- benchmark constants and variations --------------------------------------------------------------------------

def test_timing_and_geometry_constants() -> None:
    assert TS == pytest.approx(1.0 / 26400.0, rel=1e-15)
    assert INPUT_DELAY == 10e-6 and TRACK_PITCH == 254e-9


def test_variation_sets_follow_the_files() -> None:
    assert num_variations(1) == 30 and num_variations(2) == 54
    nominal = variation(1, 0)
    assert [m.frequency_hz for m in nominal.modes] == [90, 4100, 8200, 12300, 16400, 3000, 5000]
    assert nominal.loop_gain == 1.0
    # v1 pert_idx row 2 = DeltaFn row 1, DeltaGain row 2: the 3 kHz and 5 kHz modes change sign.
    v = variation(1, 1)
    assert [m.gain for m in v.modes] == pytest.approx([1.0, -1.0, 1.0, -1.0, 1.0, -0.01, -0.03])
    # v1 row 7 (index 6) = DeltaFn row 4: +15, -15, -10, +10, +5, +5 %.
    assert [m.frequency_hz for m in variation(1, 6).modes] == pytest.approx(
        [90, 4100 * 1.15, 8200 * 0.85, 12300 * 0.9, 16400 * 1.1, 3000 * 1.05, 5000 * 1.05])
    # evperf.m order: loop gain outer (1, 1.1, 0.9), model inner.
    assert (variation(1, 10).model, variation(1, 10).loop_gain) == (0, pytest.approx(1.1))
    assert (variation(1, 29).model, variation(1, 29).loop_gain) == (9, pytest.approx(0.9))
    # v2 row 18 = (3, 3, 2): -2/-5 % frequencies, damping +100 % on the last three modes, gains -200/+20 %.
    last = resonance_models(2)[17]
    assert last[2].frequency_hz == pytest.approx(4100 * 0.95)
    assert last[6].damping == pytest.approx(0.01) and last[4].damping == pytest.approx(0.02)
    assert last[1].gain == pytest.approx(0.01) and last[2].gain == pytest.approx(-1.2)


def test_seek_mode_rigid_body_is_a_double_integrator() -> None:
    m = resonance_models(1, seek=True)[0][0]
    assert (m.frequency_hz, m.damping, m.gain) == (0.0, 0.0, 1.0)


def test_continuous_plant_frequency_response_is_the_sum_of_modes() -> None:
    modes = variation(1, 0).modes
    plant = continuous_plant(1, modes)
    f = np.array([50.0, 1000.0, 4100.0, 9000.0])
    s = 2j * math.pi * f
    expected = sum(md.gain / (s * s + 2 * md.damping * 2 * math.pi * md.frequency_hz * s
                              + (2 * math.pi * md.frequency_hz) ** 2) for md in modes) * PLANT_V1.input_gain / 254e-9
    assert _freqresp(plant, 2 * math.pi * f) == pytest.approx(expected, rel=1e-9)


# --- discretisation, lifting and the kernel ----------------------------------------------------------------------

def test_zoh_without_delay_equals_scipy_cont2discrete() -> None:
    cont = continuous_plant(1, variation(1, 3).modes)
    mine = discretize_zoh(cont, TS / 2)
    Ad, Bd, Cd, Dd, _ = sig.cont2discrete((cont.A, cont.B, cont.C, cont.D), TS / 2, method="zoh")
    assert mine.A == pytest.approx(Ad, rel=1e-9, abs=1e-12)
    assert mine.B == pytest.approx(Bd, rel=1e-9, abs=1e-9 * abs(Bd).max())
    assert np.array_equal(mine.C, Cd) and np.array_equal(mine.D, Dd)


@pytest.mark.parametrize("delay_fine_steps", [1, 3, 4, 6])
def test_zoh_with_delay_equals_a_fine_grid_with_the_input_shifted(delay_fine_steps: int) -> None:
    # Oracle: scipy's ZOH at h = T/4, input held 4 fine steps and delayed by an integer number of fine steps
    # (fractional, whole and whole+fractional multiples of T).
    h, fine_per_coarse = 5e-6, 4
    cont = continuous_plant(2, variation(2, 5).modes)
    coarse = discretize_zoh(cont, h * fine_per_coarse, delay_fine_steps * h)
    rng = np.random.default_rng(7)
    u = rng.standard_normal(200)
    y_coarse = simulate(coarse, u)[:, 0]
    Af, Bf, Cf, Df, _ = sig.cont2discrete((cont.A, cont.B, cont.C, cont.D), h, method="zoh")
    u_fine = np.concatenate([np.zeros(delay_fine_steps), np.repeat(u, fine_per_coarse)])[:200 * fine_per_coarse]
    _, y_fine, _ = sig.dlsim((Af, Bf, Cf, Df, h), u_fine)
    assert y_coarse == pytest.approx(y_fine[::fine_per_coarse, 0], rel=1e-7, abs=1e-9 * abs(y_fine).max())


def test_discrete_plant_keeps_the_dc_gain_and_the_low_frequency_delay() -> None:
    var = variation(1, 0)
    cont = continuous_plant(1, var.modes)
    plant = discrete_plant(1, 0, input_rate_factor=1)
    dc_cont = (cont.D - cont.C @ np.linalg.solve(cont.A, cont.B))[0, 0]
    dc_disc = (plant.D + plant.C @ np.linalg.solve(np.eye(plant.num_states) - plant.A, plant.B))[0, 0]
    assert dc_disc == pytest.approx(dc_cont, rel=1e-9)
    # At 200 Hz (w Ts = 0.05) the ZOH plant is P(jw) e^{-jw(Td + Ts/2)} to O((w Ts)^2).
    w = 2 * math.pi * 200.0
    p_cont, p_disc = _freqresp(cont, [w]), _freqresp(plant, [w])
    assert p_disc[0] == pytest.approx(p_cont[0] * np.exp(-1j * w * (INPUT_DELAY + TS / 2)), rel=2e-3)


def test_lifted_plant_with_equal_inputs_is_the_single_rate_plant() -> None:
    two = discrete_plant(1, 4, input_rate_factor=2)
    one = discrete_plant(1, 4, input_rate_factor=1)
    assert two.num_inputs == 2 and one.num_inputs == 1
    u = np.random.default_rng(2).standard_normal(300)
    y_two = simulate(two, np.column_stack([u, u]))
    y_one = simulate(one, u)
    assert y_two == pytest.approx(y_one, rel=1e-8, abs=1e-10 * abs(y_one).max())


def test_lift_inputs_equals_the_fast_system_sampled_every_frame() -> None:
    fast = _random_system(np.random.default_rng(3), 4, 1, 1, 0.1)
    fast = StateSpace(fast.A, fast.B, fast.C, np.zeros((1, 1)), 0.1)
    u = np.random.default_rng(4).standard_normal(3 * 50)
    _, y_fast, _ = sig.dlsim((fast.A, fast.B, fast.C, fast.D, 0.1), u)
    y_lift = simulate(lift_inputs(fast, 3), u.reshape(50, 3))
    assert y_lift[:, 0] == pytest.approx(y_fast[::3, 0], rel=1e-10, abs=1e-12)


def test_lift_held_input_equals_the_fast_system_with_repeated_input() -> None:
    fast = _random_system(np.random.default_rng(5), 3, 1, 1, 0.1)
    u = np.random.default_rng(6).standard_normal(40)
    _, y_fast, _ = sig.dlsim((fast.A, fast.B, fast.C, fast.D, 0.1), np.repeat(u, 2))
    y_lift = simulate(lift_held_input(fast, 2), u)
    assert y_lift.ravel() == pytest.approx(y_fast[:, 0], rel=1e-10, abs=1e-12)


def test_series_is_the_product_of_frequency_responses() -> None:
    rng = np.random.default_rng(8)
    a, b = _random_system(rng, 2, 1, 1, 0.01), _random_system(rng, 3, 1, 1, 0.01)
    w = np.array([1.0, 30.0, 200.0])
    assert _freqresp(series(a, b), w) == pytest.approx(_freqresp(a, w) * _freqresp(b, w), rel=1e-10)


def test_lti_step_simulation_equals_scipy_dlsim() -> None:
    sys = _random_system(np.random.default_rng(9), 5, 2, 2, 1e-3)
    u = np.random.default_rng(10).standard_normal((100, 2))
    x0 = np.random.default_rng(11).standard_normal(5)
    _, y_ref, _ = sig.dlsim((sys.A, sys.B, sys.C, sys.D, 1e-3), u, x0=x0)
    assert simulate(sys, u, x0) == pytest.approx(y_ref, rel=1e-12, abs=1e-12)


@pytest.mark.skipif(not jit.ENABLED, reason="numba not installed or NUMBA_DISABLE_JIT=1")
def test_lti_step_compiled_equals_python() -> None:
    rng = np.random.default_rng(12)
    for _ in range(20):
        sys = _random_system(rng, 15, 2, 1, TS)
        x, u = rng.standard_normal(15), rng.standard_normal(2)
        xn1, xn2, y1, y2 = np.empty(15), np.empty(15), np.empty(1), np.empty(1)
        r1 = lti_step(sys.A, sys.B, sys.C, sys.D, x, u, xn1, y1)
        r2 = lti_step.py_func(sys.A, sys.B, sys.C, sys.D, x, u, xn2, y2)
        assert r1 == r2 and np.array_equal(xn1, xn2) and np.array_equal(y1, y2)


def test_bad_models_are_refused() -> None:
    with pytest.raises(ValueError, match="inconsistent"):
        StateSpace(np.eye(2), np.ones((3, 1)), np.ones((1, 2)), np.zeros((1, 1)), 0.1)
    cont = continuous_plant(1, variation(1, 0).modes)
    with pytest.raises(ValueError, match="sample time"):
        discretize_zoh(cont, 0.0)
    with pytest.raises(ValueError, match="input delay"):
        discretize_zoh(cont, TS, float("nan"))
    with pytest.raises(ValueError, match="continuous"):
        discretize_zoh(discretize_zoh(cont, TS), TS)
    with pytest.raises(ValueError, match="factor"):
        lift_inputs(discretize_zoh(cont, TS), 0)
    with pytest.raises(ValueError, match="variation"):
        variation(1, 30)
    with pytest.raises(ValueError, match="parameter set"):
        variation(3, 0)
    with pytest.raises(ValueError, match="input rate factor"):
        discrete_plant(1, 0, input_rate_factor=0)


# --- disturbances ------------------------------------------------------------------------------------------------

def test_white_noise_has_unit_one_sided_psd() -> None:
    x = white_noise(stream(0, 9), 200_000, TS)
    assert np.var(x) * 2 * TS == pytest.approx(1.0, rel=0.01)


def test_random_disturbance_power_does_not_depend_on_the_input_rate() -> None:
    n = 110_000
    assert np.std(sensor_noise(DISTURBANCE_V1, n, 3)) == pytest.approx(1.5e-2, rel=0.01)
    one, two = force_noise(DISTURBANCE_V1, n, 3, 1), force_noise(DISTURBANCE_V1, n, 3, 2)
    assert one.shape == (n, 1) and two.shape == (n, 2)
    assert np.std(one) == pytest.approx(1e-4, rel=0.01)
    assert np.std(two) == pytest.approx(1e-4 * math.sqrt(2), rel=0.01)  # same PSD at half the sample time
    assert np.var(one) * 2 * TS == pytest.approx(np.var(two) * 2 * TS / 2, rel=0.02)


def test_flutter_is_each_mode_filter_on_its_own_unit_psd_noise() -> None:
    n, seed = 4000, 5
    expected = np.zeros(n)
    for i, (f, z, a) in enumerate(zip(DISTURBANCE_V1.flutter_frequency_hz, DISTURBANCE_V1.flutter_damping,
                                      DISTURBANCE_V1.flutter_amplitude)):
        c = flutter_mode_filter(f, z, a * math.sqrt(2 * TS))
        Ad, Bd, Cd, Dd, _ = sig.cont2discrete((c.A, c.B, c.C, c.D), TS, method="zoh")
        w = np.random.Generator(np.random.PCG64(np.random.SeedSequence((seed, 3, i)))).standard_normal(n)
        expected += sig.dlsim((Ad, Bd, Cd, Dd, TS), w / math.sqrt(2 * TS))[1][:, 0]
    assert flutter(DISTURBANCE_V1, n, seed) == pytest.approx(expected, rel=1e-7, abs=1e-12)
    # Peak of |H| = the file's amplitude * scl (SetFlutterDist.m line 33).
    c = flutter_mode_filter(900.0, 0.01, 0.2)
    assert abs(_freqresp(c, [2 * math.pi * 900.0])[0]) == pytest.approx(0.2, rel=1e-12)


def test_flutter_variance_matches_the_impulse_response_energy() -> None:
    # Stationary variance of each ZOH mode driven by white noise of variance 1/(2 Ts) is that variance times the
    # energy of its impulse response (scipy.signal.dimpulse); the modes are independent, so variances add.
    expected = 0.0
    for f, z, a in zip(DISTURBANCE_V1.flutter_frequency_hz, DISTURBANCE_V1.flutter_damping,
                       DISTURBANCE_V1.flutter_amplitude):
        d = discretize_zoh(flutter_mode_filter(f, z, a * math.sqrt(2 * TS)), TS)
        _, (h,) = sig.dimpulse((d.A, d.B, d.C, d.D, TS), n=40_000)  # decays by e^-50 or more
        expected += float(np.sum(h[:, 0] ** 2)) / (2 * TS)
    x = flutter(DISTURBANCE_V1, 220_000, 1)[2640:]  # after 100 ms of build-up
    assert np.var(x) == pytest.approx(expected, rel=0.15)
    assert math.sqrt(expected) == pytest.approx(0.0170, rel=0.05)  # about 1.7 % of a track, 1 sigma


def test_rro_is_the_spindle_harmonics_plus_the_written_in_sequence() -> None:
    with_seq = rro_revolution(DISTURBANCE_V1, 4)
    harmonics = rro_revolution(DISTURBANCE_V1, 4, written_in=False)
    assert with_seq - harmonics == pytest.approx(np.array(RRO_SEQUENCE), abs=1e-15)
    spectrum = np.abs(np.fft.rfft(harmonics)) * 2 / 220
    assert spectrum[1:4] == pytest.approx([0.15, 0.03, 0.006], rel=1e-9)
    assert spectrum[4:].max() < 1e-12 and abs(spectrum[0]) < 1e-12
    run = benchmark_run({}, 0, 4, 3 * 220 + 17)
    assert np.array_equal(run.disturbances.rro[:220], with_seq)
    assert np.array_equal(run.disturbances.rro[440:660], with_seq)


def test_a_run_depends_only_on_its_seed() -> None:
    a = benchmark_run({}, 0, 11, 2000).disturbances
    b = benchmark_run({}, 5, 11, 5000).disturbances  # another variation, longer run
    c = benchmark_run({}, 0, 12, 2000).disturbances
    for name in ("force", "sensor", "flutter", "rro"):
        assert np.array_equal(getattr(a, name), getattr(b, name)[:2000]), name
    assert not np.array_equal(a.sensor, c.sensor) and not np.array_equal(a.force, c.force)
    only_sensor = benchmark_run({"benchmark.force_noise.enabled": False, "benchmark.flutter.enabled": False,
                                 "benchmark.rro.enabled": False}, 0, 11, 2000).disturbances
    assert np.array_equal(only_sensor.sensor, a.sensor)
    assert not only_sensor.force.any() and not only_sensor.flutter.any() and not only_sensor.rro.any()
    assert np.array_equal(only_sensor.output, a.sensor)


def test_run_api_gives_the_plant_and_sequences_of_the_variation() -> None:
    run = benchmark_run({"benchmark.parameter_set": 2}, 53, 1, 440)
    assert run.variation.index == 53 and run.variation.loop_gain == pytest.approx(0.9)
    assert run.plant.dt == TS and run.plant.num_inputs == 2 and not run.plant.D.any()
    assert run.disturbances.force.shape == (440, 2) and run.disturbances.output.shape == (440,)
    default = benchmark_run({"benchmark.revolutions": 2})
    assert default.disturbances.sensor.shape == (440,)


def test_bad_parameter_values_are_refused_with_a_reason() -> None:
    cases = {
        "benchmark.parameter_set": (3, "out of range"),
        "benchmark.input_rate_factor": (0, "out of range"),
        "benchmark.sensor_noise.sigma": (-1.0, "out of range"),
        "benchmark.input_delay": (float("nan"), "not finite"),
        "benchmark.seed": (-1, "out of range"),
        "benchmark.flutter.enabled": (1, "expected a bool"),
        "benchmark.nonsense": (1.0, "unknown parameter"),
    }
    for name, (value, reason) in cases.items():
        with pytest.raises(ValueError, match=reason):
            validated({name: value})
    with pytest.raises(ValueError, match="has 30 variations"):
        validated({"benchmark.variation": 30})
    assert validated({"benchmark.parameter_set": 2, "benchmark.variation": 53})["benchmark.variation"] == 53
    with pytest.raises(ValueError, match="number of samples"):
        benchmark_run({}, 0, 1, -5)


@pytest.mark.skipif("HDD_BENCHMARK_MAT" not in __import__("os").environ,
                    reason="set HDD_BENCHMARK_MAT to the benchmark's mainPlantData.mat (macs-lab/NSS-HDD-Benchmark)")
def test_tables_equal_the_benchmarks_own_mainplantdata_mat() -> None:
    # mainPlantData.mat in the benchmark repository is HDDBench.m's output for parameter set 2 (following + seek).
    import os

    import scipy.io

    mat = scipy.io.loadmat(os.environ["HDD_BENCHMARK_MAT"], squeeze_me=True, struct_as_record=False)
    for key, seek in (("PlantData", False), ("PlantDataSeek", True)):
        data = mat[key]
        models = resonance_models(2, seek)
        for field, attr in (("MechFn", "frequency_hz"), ("MechZeta", "damping"), ("MechGain", "gain")):
            ours = np.array([[getattr(mode, attr) for mode in row] for row in models])
            assert np.array_equal(ours, getattr(data, field)), (key, field)
        assert (data.Ts, data.Tu, data.Td, data.Tp, data.Kf) == (TS, TS / 2, INPUT_DELAY, TRACK_PITCH, 1.0)


def test_levels_and_gains_scale_their_own_disturbance_only() -> None:
    base = benchmark_run({}, 0, 21, 1000).disturbances
    scaled = benchmark_run({"benchmark.sensor_noise.sigma": 3.0e-2, "benchmark.force_noise.sigma": 0.5e-4,
                            "benchmark.flutter.gain": 2.0, "benchmark.rro.gain": 0.0}, 0, 21, 1000).disturbances
    assert scaled.sensor == pytest.approx(2.0 * base.sensor, rel=1e-14)
    assert scaled.force == pytest.approx(0.5 * base.force, rel=1e-14)
    assert scaled.flutter == pytest.approx(2.0 * base.flutter, rel=1e-12)
    assert not scaled.rro.any()
    no_written_in = benchmark_run({"benchmark.rro.written_in": False}, 0, 21, 1000).disturbances
    assert base.rro - no_written_in.rro == pytest.approx(np.resize(np.array(RRO_SEQUENCE), 1000), abs=1e-15)
