"""hdd_plant_pkg: LuGre, RK4, disturbances, the VCM plant and its parameters."""

import math

import numpy as np
import pytest

from hdd_plant_pkg.disturbances import InputDisturbance, MeasurementNoise, OutputPulse
from hdd_plant_pkg.integrator import rk4_integrate
from hdd_plant_pkg.lugre import LuGre
from hdd_plant_pkg.parameters import (
    NOISE_STD_POWER_READING,
    NOISE_STD_VARIANCE_READING,
    defaults,
    validate_values,
)
from hdd_plant_pkg.plant import VcmPlant, make_plant, vcm_integrate


def test_lugre_steady_friction_at_constant_velocity() -> None:
    lg = LuGre()
    v = 2e-3
    # Integrate z' at constant v for 100 ms (time constant g/(s0 v) ~ 6 ms) from z = 0.
    (z,) = rk4_integrate(lambda t, x: (lg.z_dot(v, x[0]),), 0.0, (0.0,), 0.1, 10_000)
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
    assert plant.measure(2000).friction == pytest.approx(0.01, rel=1e-6)


def test_rk4_matches_damped_spring() -> None:
    k, c = 100.0, 2.0
    (x, xd) = rk4_integrate(lambda t, s: (s[1], -k * s[0] - c * s[1]), 0.0, (1.0, 0.0), 1.0, 1000)
    wd = math.sqrt(k - c * c / 4.0)
    exact = math.exp(-1.0) * (math.cos(wd) + math.sin(wd) / wd)
    assert abs(x - exact) < 1e-9  # RK4 global error ~ h^4 = 1e-12 times a modest constant


@pytest.mark.parametrize("w_in", [InputDisturbance(), InputDisturbance("constant", -3e-3),
                                  InputDisturbance("step", 0.5, 2e-5), InputDisturbance("sine", 0.2, 1e-5, 3e3)])
def test_plant_kernel_is_bit_identical_to_generic_rk4(w_in: InputDisturbance) -> None:
    # vcm_integrate (the plant's unrolled, compiled RK4) against the generic RK4 on the same right-hand side
    # built from LuGre.rates and InputDisturbance: same float operations, so equal to the last bit.
    lg, mass, u = LuGre(), 1.8, 0.7

    def f(t: float, s: tuple[float, ...]) -> tuple[float, float, float]:
        z_dot, force = lg.rates(s[1], s[2])
        return (s[1], (u + w_in(t) - force) * (1.0 / mass), z_dot)

    p = (lg.sigma0, lg.sigma1, lg.sigma2, lg.fc, lg.fs - lg.fc, 1.0 / lg.vs, 1.0 / mass,
         w_in.amplitude, w_in.start_time, w_in.frequency)
    x = (1e-7, 2e-4, 3e-8)
    for t0 in (0.0, 1e-5, 5e-5):  # the step (2e-5) falls inside, before and after the interval
        generic = rk4_integrate(f, t0, x, 5e-5, 4)
        assert vcm_integrate(*x, u, t0, 5e-5, 4, p, w_in.code) == generic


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
    s0 = plant.measure(0)
    assert plant.measure(0) is s0  # a repeated measure does not redraw
    with pytest.raises(ValueError, match="out of order"):
        plant.measure(1)
    plant.advance(10.0)
    s1 = plant.measure(1)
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
