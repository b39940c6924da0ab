"""hdd_plant_pkg: LuGre, RK4, disturbances, the VCM plant and its parameters."""

import math

import numpy as np
import pytest

from scipy.integrate import solve_ivp

from hdd_plant_pkg.disturbances import InputDisturbance, MeasurementNoise, OutputPulse, noise_draws, noise_generator
from hdd_plant_pkg.lugre import LuGre
from hdd_plant_pkg.parameters import (
    NOISE_STD_POWER_READING,
    NOISE_STD_VARIANCE_READING,
    defaults,
    validate_values,
)
from hdd_plant_pkg.plant import VcmPlant
from hdd_plant_pkg.factory import make_plant


def test_lugre_steady_friction_at_constant_velocity() -> None:
    lg = LuGre()
    v = 2e-3
    # Integrate z' at constant v for 100 ms (time constant g/(s0 v) ~ 6 ms) from z = 0 (scipy, tight tolerances).
    sol = solve_ivp(lambda t, x: [lg.z_dot(v, x[0])], (0.0, 0.1), [0.0], method="DOP853", rtol=1e-12, atol=1e-20)
    z = float(sol.y[0, -1])
    expected = lg.g(v) + lg.sigma2 * v  # g(v) sign(v) + s2 v
    assert z == pytest.approx(lg.g(v) / lg.sigma0, rel=1e-9)
    assert lg.force(v, z) == pytest.approx(expected, rel=1e-9)
    assert lg.steady_force(-v) == pytest.approx(-expected, rel=1e-12)


def test_lugre_presliding_is_a_spring() -> None:
    # A constant 0.01 N (far below fc = 1 N) from rest: the head creeps into the bristles and
    # settles where s0 z = u, with z ~ q (a pure spring, q = u/s0 = 0.1 um). The nonlinear term
    # s0|v|z/g shifts z from q by ~ s0 q / g ~ 0.7 % at this amplitude (3 % at 0.05 N).
    plant = VcmPlant()
    for k in range(2000):
        plant.measure(k)
        plant.advance(0.01)
    q, v, z = plant.state
    assert q == pytest.approx(0.01 / 1e5, rel=1e-2)
    assert z == pytest.approx(q, rel=1e-2)
    assert 1e5 * z == pytest.approx(0.01, rel=1e-6)  # at rest F = s0 z balances u exactly
    assert abs(v) < 1e-9
    plant.measure(2000)
    assert plant.last_sample.friction == pytest.approx(0.01, rel=1e-6)


def _plant_vs_solve_ivp(w_in: InputDisturbance, substeps: int) -> np.ndarray:
    """Largest |plant - scipy| of (q, q', z) over a run of held commands that leaves presliding and comes back."""
    lg, mass, te = LuGre(), 1.8, 5e-5
    plant = VcmPlant(mass=mass, input_disturbance=w_in, substeps=substeps)
    x, worst, fastest = np.zeros(3), np.zeros(3), 0.0
    for k, u in enumerate([2.5] * 40 + [-2.5] * 40):
        def rhs(t: float, s: np.ndarray, u: float = u) -> list[float]:
            z_dot, force = lg.rates(float(s[1]), float(s[2]))
            return [s[1], (u + w_in(t) - force) / mass, z_dot]

        sol = solve_ivp(rhs, (k * te, (k + 1) * te), x, method="DOP853", rtol=1e-13, atol=[1e-20, 1e-17, 1e-20])
        x = sol.y[:, -1]
        plant.measure(k)
        plant.advance(u)
        worst = np.maximum(worst, np.abs(np.array(plant.state) - x))
        fastest = max(fastest, abs(float(x[1])))
    assert fastest > lg.vs  # the head did slide through the Stribeck velocity and back: all of g(v) exercised
    return worst


@pytest.mark.parametrize("w_in", [InputDisturbance(), InputDisturbance("sine", 0.2, 1e-3, 800.0)])
def test_plant_against_solve_ivp(w_in: InputDisturbance) -> None:
    # An independent oracle: the same ODE (M q'' = u + w_in(t) - F(q', z), LuGre z') integrated by scipy's DOP853
    # at tight tolerances, interval by interval with the plant's held command (q ~ 4 um, q' ~ 1 mm/s here).
    worst = _plant_vs_solve_ivp(w_in, 4)
    assert worst[0] < 1e-12 and worst[1] < 2e-9 and worst[2] < 1e-11, worst
    # and it converges: 4x finer sub-steps cut the error at least 3x (RK4's h^4 is capped here by the kink of |v|
    # in z' at each reversal)
    assert (_plant_vs_solve_ivp(w_in, 16) < worst / 3).all()


def test_noise_stream_does_not_depend_on_block_sizes() -> None:
    whole = noise_draws(noise_generator(11), 2e-8, 10_000)
    rng = noise_generator(11)
    parts = np.concatenate([noise_draws(rng, 2e-8, m) for m in (1, 7, 4096, 3000, 2896)])
    assert np.array_equal(whole, parts)


def test_input_disturbances() -> None:
    assert InputDisturbance()(0.3) == 0.0
    assert InputDisturbance("constant", -3e-3)(0.0) == -3e-3
    step = InputDisturbance("step", 0.5, 1e-3)
    assert step(0.999e-3) == 0.0 and step(1e-3) == 0.5
    sine = InputDisturbance("sine", 2.0, 1e-3, 250.0)
    assert sine(0.5e-3) == 0.0
    assert sine(2e-3) == pytest.approx(2.0 * math.sin(2 * math.pi * 250.0 * 1e-3))
    with pytest.raises(ValueError):
        InputDisturbance("ramp")


def test_output_pulse() -> None:
    pulse = OutputPulse(0.3e-6, 40e-3, 0.25e-3)
    assert pulse(39.99e-3) == 0.0
    assert pulse(40e-3) == 0.3e-6 and pulse(40.2e-3) == 0.3e-6
    assert pulse(40.25e-3) == 0.0


def test_noise_reproducible_and_seed_dependent() -> None:
    a = MeasurementNoise(1e-8, 3)
    b = MeasurementNoise(1e-8, 3)
    c = MeasurementNoise(1e-8, 4)
    first = [a(k) for k in range(10)]
    assert first == [b(k) for k in range(10)]
    assert first != [c(k) for k in range(10)]
    expected = np.random.Generator(np.random.PCG64(3)).standard_normal(4096)[:10] * 1e-8
    assert first == expected.tolist()
    # Random access (forward across blocks, then back) gives the same values.
    late = b(5000)
    assert a(5000) == late and a(3) == first[3]
    assert MeasurementNoise(0.0, 3)(7) == 0.0


def test_plant_protocol_and_actuator_limit() -> None:
    plant = make_plant({"noise.std": 0.0})
    y0 = plant.measure(0)
    s0 = plant.last_sample
    assert plant.measure(0) == y0 and plant.last_sample is s0  # a repeated measure does not redraw
    with pytest.raises(ValueError, match="out of order"):
        plant.measure(1)
    plant.advance(10.0)
    with pytest.raises(ValueError, match="not measured"):
        plant.last_sample  # noqa: B018 - sample 1's record before its measure(1)
    plant.measure(1)
    s1 = plant.last_sample
    assert s1.u_applied == 3.0 and s1.t == 5e-5
    # From rest q'' ~ 3/M, so q(Te) ~ 3 Te^2 / 2; the micro-damping s1 q' (<= 0.05 N) costs ~1 %.
    assert s1.q == pytest.approx(3.0 * 5e-5**2 / 2, rel=3e-2)
    with pytest.raises(ValueError):
        plant.advance(math.nan)


def test_plant_inertia_error_and_parameters() -> None:
    assert make_plant({"inertia_error": 0.8}).mass == pytest.approx(1.8)
    assert NOISE_STD_VARIANCE_READING == pytest.approx(9.487e-11, rel=1e-3)
    assert NOISE_STD_POWER_READING == pytest.approx(1.342e-8, rel=1e-3)
    assert defaults()["noise.std"] == NOISE_STD_VARIANCE_READING
    assert any(r.startswith("lugre.fs") for r in validate_values({"lugre.fs": 0.5}))
    assert any("input_disturbance.frequency" in r
               for r in validate_values({"input_disturbance.kind": "sine"}))
    with pytest.raises(ValueError, match="u_max"):
        make_plant({"u_max": -1.0})


@pytest.mark.parametrize("model", ["vcm", "hdd_benchmark"])
def test_last_sample_is_the_measured_row_from_one_kernel_call(model: str) -> None:
    """The node sends measure(k)'s y and builds last_sample only for a recorded state: the same y, the noise drawn
    once whether or not the record is built, and the out-of-order refusal."""
    values = {"noise.std": 1e-8, "noise.seed": 5, "num_samples": 50}
    if model == "hdd_benchmark":
        from hdd_plant_pkg.benchmark import SAMPLE_TIME

        values = {"plant_model": "hdd_benchmark", "sample_time": SAMPLE_TIME, "num_samples": 50}
    a, b = make_plant(values), make_plant(values)
    for k in range(40):
        y = b.measure(k)
        if k % 3 == 0:
            assert b.last_sample.y == y
        assert a.measure(k) == y
        s = a.last_sample
        assert s.y == y and s.sample == k and b.measure(k) == y
        assert b.last_sample == s
        with pytest.raises(ValueError, match="out of order"):
            b.measure(k + 1)
        u = 0.1 * math.sin(0.3 * k)
        a.advance(u), b.advance(u)
    assert np.array_equal(a.state_vector, b.state_vector)
