"""The seek law (seek.py) and the servo cycle seek -> settle -> follow (seek_servo.py) on the paper's LuGre plant."""
from __future__ import annotations

import math

import pytest
from hdd_controller_pkg import parameters
from hdd_controller_pkg import seek as S
from hdd_controller_pkg.controllers import make_controller
from hdd_controller_pkg.seek_servo import SeekServo, goal_reason
from hdd_plant_pkg.factory import make_plant

PITCH = 254e-9
BUMPLESS_BOUND = 1e-12  # V: |first follower command - last seek command|; measured <= 4e-16 (rounding)


def seek_run(tracks: int, law: str, n: int = 4000, start: int = 20):
    """A loop that holds track 0, then seeks at sample `start`; returns the servo, commands and modes."""
    values = {**parameters.defaults(), "controller_type": law, "reference.target": 0.0}
    plant = make_plant({"num_samples": n})
    ctrl = make_controller(values)
    servo, u, modes, ys = None, [], [], []
    for k in range(n):
        y = plant.measure(k)
        ys.append(y)
        if k == start:
            servo = SeekServo(values, tracks * PITCH, ctrl.state, ctrl.last_output)
        law = servo or ctrl
        law.update(k, y)
        out = law.last_output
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
        plant.advance(servo.update(k, plant.measure(k)).u)
        if k > 100 and servo.settled:
            break
    assert servo.settled and servo.target == 10 * PITCH
    assert abs(plant.measure(plant.k) - 10 * PITCH) < 0.1 * PITCH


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


# The benchmark baseline (PID + notches, two commands per sample) as the follower, on the benchmark plant with the
# seek study's PTOS settings (evaluation.seek_study.benchmark_seek_settings).
BASELINE_BUMPLESS_BOUND = 1e-12  # A: |each of the first two baseline commands - the last seek command|; measured
# <= 3e-18 A (rounding) on variations 0, 17, 53 for 1-1000 tracks


def baseline_seek_run(tracks: int, variation: int = 0):
    """Hold track 0 with the baseline, seek at sample START; returns the servo, commands per sample, modes, y."""
    from hdd_controller_pkg.seek_servo import make_follower
    from hdd_tools.experiments import seek_study as study

    values = study.benchmark_values("benchmark_baseline")
    n = study.samples_needed(values, [(tracks * study.BENCHMARK_PITCH, 0.0)])
    pv = study.benchmark_plant_values("all", variation, study.BENCHMARK_SET, 1, n)
    pv.update({f"benchmark.{name}.enabled": False for name in study.DISTURBANCES})
    pv["benchmark.seek_mode"] = True
    plant = make_plant(pv)
    hold = make_follower({**values, "reference.target": 0.0})
    servo, commands, modes, ys = None, [], [], []
    for k in range(n):
        y = plant.measure(k)
        ys.append(y)
        if k == study.START:
            servo = SeekServo(values, tracks * study.BENCHMARK_PITCH, hold.state, hold.last_output)
        law = servo or hold
        law.update(k, y)
        out = law.last_output
        modes.append(out.controller_type)
        commands.append(law.commands or (out.u,) * plant.num_inputs)  # the seek: one command on both inputs
        plant.advance_commands(commands[-1])
        if servo is not None and (servo.settled or servo.timed_out):
            break
    return servo, commands, modes, ys, values


def test_the_baseline_bumpless_state_gives_the_command_on_both_half_samples():
    """Oracle: the baseline's own output equation u = C x + D e for the state the compensation picks."""
    from hdd_controller_pkg.benchmark_baseline import bumpless_state, error_to_command

    te = 1.0 / 26400.0
    model = error_to_command(te)
    for error, previous, command in ((0.2, 0.25, 4e-3), (-0.29, -0.1, -0.02), (0.0, 0.0, 1e-3)):
        x = bumpless_state(te, error, previous, command)
        assert x[0] == 0.0 and x[1] == previous  # the PID: no integral, its previous error kept
        u = model.C @ x + model.D[:, 0] * error
        assert u == pytest.approx([command, command], rel=1e-12, abs=1e-18)


@pytest.mark.parametrize(("tracks", "variation"), [(1, 0), (10, 53), (1000, 0)])
def test_the_baseline_takes_over_a_seek_bumpless_and_settles(tracks, variation):
    """Both half-sample commands of the baseline's first sample equal the seek's last; without the compensation
    (a fresh baseline given the same measurement) they would jump by more than 1 mA (5-11 mA measured)."""
    from hdd_controller_pkg.seek_baseline import BaselineFollower
    from hdd_controller_pkg.seek_servo import follower_values

    servo, commands, modes, ys, values = baseline_seek_run(tracks, variation)
    report = servo.report()
    assert report.settled and abs(servo.track_error) <= 0.1, report
    k = report.switch_sample
    assert modes[k - 1] == "settle" and modes[k] == "benchmark_baseline"
    last = commands[k - 1][0]
    assert len(commands[k]) == 2 and max(abs(c - last) for c in commands[k]) <= BASELINE_BUMPLESS_BOUND
    assert report.overshoot_tracks < 0.5  # the benchmark's limit (example2)
    fresh = BaselineFollower(follower_values(values, servo.target))
    fresh.update(k, ys[k])
    assert max(abs(c - last) for c in fresh.commands) > 1e-3


def test_the_baseline_refuses_samples_out_of_order_and_a_measurement_not_finite():
    from hdd_controller_pkg.seek_baseline import BaselineFollower
    from hdd_tools.experiments import seek_study as study

    law = BaselineFollower({**study.benchmark_values("benchmark_baseline"), "reference.target": 0.0})
    first = law.update(0, 1e-8)
    assert law.update(0, 5e-8) is first  # a repeated sample: the same output, the state untouched
    with pytest.raises(ValueError, match="out of order"):
        law.update(2, 0.0)
    with pytest.raises(ValueError, match="finite"):
        law.update(1, math.nan)
    assert law.update(1, 0.0).controller_type == "benchmark_baseline"
