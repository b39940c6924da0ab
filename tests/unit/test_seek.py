"""The seek law (seek.py) and the servo cycle seek -> settle -> follow (seek_servo.py) on the paper's LuGre plant."""
from __future__ import annotations

import math

import pytest
from hdd_controller_pkg import parameters
from hdd_controller_pkg import seek as S
from hdd_controller_pkg.controllers import make_controller
from hdd_controller_pkg.seek_servo import SeekServo, goal_reason
from hdd_plant_pkg.plant import make_plant

PITCH = 254e-9
BUMPLESS_BOUND = 1e-12  # V: |first follower command - last seek command|; measured <= 4e-16 (rounding)


def seek_run(tracks: int, law: str, n: int = 4000, start: int = 20):
    """A loop that holds track 0, then seeks at sample `start`; returns the servo, commands and modes."""
    values = {**parameters.defaults(), "controller_type": law, "reference.target": 0.0}
    plant = make_plant({"num_samples": n})
    ctrl = make_controller(values)
    servo, u, modes, ys = None, [], [], []
    for k in range(n):
        y = plant.measure(k).y
        ys.append(y)
        if k == start:
            servo = SeekServo(values, tracks * PITCH, ctrl.state, ctrl.last_output)
        out = (servo or ctrl).update(k, y)
        u.append(out.u)
        modes.append(out.controller_type)
        plant.advance(out.u)
        if servo is not None and (servo.settled or servo.timed_out):
            break
    return servo, u, modes, ys


def test_profile_and_its_slope_are_continuous_at_the_switching_distance():
    k1, k2 = S.ptos_gains(3.0, 1.0, 508e-9, 0.8)
    y_l, decel2 = 508e-9, 2 * 0.8 * 1.0 * 3.0
    f = lambda e: S.ptos_velocity(e, k1, k2, y_l, 3.0, decel2, 1.0)  # noqa: E731
    h = 1e-10
    assert f(y_l + h) == pytest.approx(f(y_l - h), rel=1e-3)
    slope_in = (f(y_l - h) - f(y_l - 2 * h)) / h
    slope_out = (f(y_l + 2 * h) - f(y_l + h)) / h
    assert slope_out == pytest.approx(slope_in, rel=1e-2)
    assert f(-2e-6) == -f(2e-6) and f(1.0) == 1.0  # odd, clipped to the velocity limit
    # Far out the demand is the discounted braking curve: v^2 = 2 alpha b u_max |e| (offset u_max / k2).
    e = 1e-4
    assert (f(e) + 3.0 / k2) ** 2 == pytest.approx(decel2 * e, rel=1e-12)


@pytest.mark.parametrize("law", ["rise_nn", "pid"])
@pytest.mark.parametrize("tracks", [1, 100])
def test_a_seek_settles_on_its_track_and_the_switch_is_bumpless(law, tracks):
    servo, u, modes, _ = seek_run(tracks, law)
    report = servo.report()
    assert report.settled, report
    k = report.switch_sample
    assert k >= report.start_sample  # one track is inside the settle window: the follower takes it at once
    assert modes[k] == law and modes[k - 1] in ("seek", "settle", law)
    assert abs(u[k] - u[k - 1]) <= BUMPLESS_BOUND
    assert abs(servo.track_error) <= 0.1  # inside the write band at the end
    assert report.overshoot_tracks < 0.5  # the benchmark's limit (example2)
    if tracks == 100:
        assert "seek" in modes and "settle" in modes
        assert report.peak_command == pytest.approx(3.0)  # the seek saturates far from the target


@pytest.mark.parametrize("law", ["rise_nn", "pd", "pid"])
def test_the_switch_is_bumpless_and_without_the_compensation_the_follower_would_jump(law):
    """PD (no integral) cannot remove the friction offset inside 10 % of a track, but its switch is bumpless too.
    The oracle for the bound: a fresh follower given the same measurement at the switch commands > 50 mV away."""
    servo, u, modes, ys = seek_run(100, law, n=600)
    k = servo.report().switch_sample
    assert modes[k - 1] == "settle" and modes[k] == law
    assert abs(u[k] - u[k - 1]) <= BUMPLESS_BOUND
    fresh = make_controller({**parameters.defaults(), "controller_type": law, "reference.target": 100 * PITCH})
    assert abs(fresh.update(k, ys[k]).u - u[k - 1]) > 0.05


def test_a_new_target_preempts_the_seek():
    values = {**parameters.defaults(), "reference.target": 0.0}
    plant = make_plant({"num_samples": 4000})
    ctrl = make_controller(values)
    servo = SeekServo(values, 1000 * PITCH, ctrl.state, ctrl.last_output)
    for k in range(4000):
        if k == 100:
            assert servo.mode == S.MODE_SEEK
            servo.retarget(10 * PITCH)
        plant.advance(servo.update(k, plant.measure(k).y).u)
        if k > 100 and servo.settled:
            break
    assert servo.settled and servo.target == 10 * PITCH
    assert abs(plant.measure(plant.k).y - 10 * PITCH) < 0.1 * PITCH


def test_goals_beyond_the_stroke_or_not_finite_are_refused_with_a_reason():
    values = parameters.defaults()
    assert goal_reason(values, 100 * PITCH) is None
    assert "beyond the stroke" in goal_reason(values, 20000 * PITCH)
    assert "not finite" in goal_reason(values, math.nan)


def test_mode_parameters_are_validated():
    assert parameters.validate_values({"seek.discount_factor": 1.5})[0].startswith("seek.discount_factor")
    assert parameters.validate_values({"seek.discount_factor": 0.0})
    assert parameters.validate_values({"seek.switching_distance": -1e-6})
    assert parameters.validate_values({"seek.velocity_limit": 0.0})
    assert "seek.settle_window" in parameters.validate_values({"seek.settle_window": 1e-6})[0]
