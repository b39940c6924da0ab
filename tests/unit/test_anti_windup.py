"""Anti-windup strategies (hand-worked) and the PID law, alone and in closed loop."""
from __future__ import annotations

import numpy as np
import pytest
from hdd_controller_pkg.anti_windup import (AW_BACK_CALCULATION, AW_CLAMP, AW_CONDITIONAL_INTEGRATION, AW_NONE,
                                            integral_next)
from hdd_controller_pkg.controllers import make_controller, retuned
from hdd_controller_pkg.parameters import validate_values
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate


def test_integral_next_hand_worked() -> None:
    te = 1e-3
    # Unsaturated: every strategy is the plain integral I + Te r = 0.5 + 1e-3 * 100 = 0.6.
    for strategy in (AW_NONE, AW_CONDITIONAL_INTEGRATION, AW_BACK_CALCULATION, AW_CLAMP):
        assert integral_next(0.5, te, 100.0, 1.0, 1.0, strategy, 1e-2, -1.0, 1.0) == pytest.approx(0.6)
    # Saturated (u_raw = 4 > u_sat = 3), r pushing further (r u_raw > 0):
    assert integral_next(0.5, te, 100.0, 4.0, 3.0, AW_NONE, 1e-2, -1.0, 1.0) == pytest.approx(0.6)
    assert integral_next(0.5, te, 100.0, 4.0, 3.0, AW_CONDITIONAL_INTEGRATION, 1e-2, -1.0, 1.0) == 0.5
    # back-calculation: 0.5 + 1e-3 (100 + (3 - 4) / 1e-2) = 0.5 + 1e-3 * 0 = 0.5
    assert integral_next(0.5, te, 100.0, 4.0, 3.0, AW_BACK_CALCULATION, 1e-2, -1.0, 1.0) == pytest.approx(0.5)
    # Saturated but r pulling back (r u_raw < 0): conditional integration integrates.
    assert integral_next(0.5, te, -100.0, 4.0, 3.0, AW_CONDITIONAL_INTEGRATION, 1e-2, -1.0, 1.0) == \
        pytest.approx(0.4)
    # clamp: limits whatever the saturation
    assert integral_next(0.95, te, 100.0, 0.0, 0.0, AW_CLAMP, 1e-2, -1.0, 1.0) == 1.0
    assert integral_next(-0.95, te, -100.0, 0.0, 0.0, AW_CLAMP, 1e-2, -1.0, 1.0) == -1.0


def test_pid_first_samples_hand_worked() -> None:
    ctrl = make_controller({"controller_type": "pid", "pid.kp": 1e6, "pid.ki": 1e8, "pid.kd": 10.0})
    ctrl.update(0, 0.0)
    out0 = ctrl.last_output  # e1 = 1 um, e1' = 0: u0 = Kp e1 + I0 = 1.0; I1 = Te Ki e1 = 5e-5 * 100 = 5e-3
    assert out0.u == pytest.approx(1.0) and out0.weights == () and out0.e2 == 0.0
    out1 = ctrl.update(1, 0.5e-6)  # e1 = 0.5 um, v = 0.5e-6/5e-5 = 0.01 m/s: 0.5 - 0.1 + 5e-3
    assert out1.u == pytest.approx(0.5 - 0.1 + 5e-3)


def test_pid_removes_a_constant_disturbance_offset_pd_keeps() -> None:
    over = ["num_samples:=4000", "input_disturbance.kind:=constant", "input_disturbance.amplitude:=0.5"]
    pd = simulate(*build_run_config("step", "pd", overrides=over).physics())
    pid = simulate(*build_run_config("step", "pid", overrides=over).physics())
    # PD: a static error ~ (w_in - friction) / Kp = 22 nm here; the PID's integral drives its mean to zero (what is
    # left is the measurement noise, std 0.1 nm).
    assert abs(pd.e1[-500:].mean()) > 1e-8
    assert abs(pid.e1[-500:].mean()) < 0.01 * abs(pd.e1[-500:].mean())


def test_conditional_integration_keeps_the_sampled_sine_bounded() -> None:
    base = build_run_config("sine", "rise_nn", overrides=["num_samples:=1200"])
    tr = simulate(*base.physics())  # the paper's law at Te = 50 us: windup, the error grows
    assert np.abs(tr.e1[-200:]).max() > 10 * 2e-6
    fixed = build_run_config("sine", "rise_nn", overrides=["num_samples:=1200",
                                                            "anti_windup.strategy:=conditional_integration"])
    tr = simulate(*fixed.physics())
    assert np.abs(tr.e1[-200:]).max() < 0.2 * 2e-6  # tracks within 20 % of the amplitude after 50 ms


def test_strategy_switch_at_run_time_is_bumpless_and_validated() -> None:
    ctrl = make_controller({"reference.type": "sine"})
    for k in range(50):
        ctrl.update(k, 1e-7 * k)
    last = ctrl.last_output
    new = retuned(ctrl, {"reference.type": "sine", "anti_windup.strategy": "back_calculation"})
    new.update(49, 0.0)
    assert new.last_output is last  # same run: the repeated sample is answered from the handed-over state
    out = new.update(50, 1e-7 * 50)
    assert np.isfinite(out.u)
    assert any("integral_min" in r for r in validate_values({"anti_windup.integral_min": 1.0,
                                                              "anti_windup.integral_max": -1.0}))
    assert any(r.startswith("anti_windup.tracking_time_constant:")
               for r in validate_values({"anti_windup.tracking_time_constant": 0.0}))
    assert any(r.startswith("anti_windup.strategy:") for r in validate_values({"anti_windup.strategy": "magic"}))


def test_switch_between_laws_is_bumpless() -> None:
    values = {"controller_type": "pd"}
    ctrl = make_controller(values)
    y = 0.0
    for k in range(40):
        y = 1e-6 * (1 - np.exp(-k / 10))
        ctrl.update(k, y)
    for law in ("pid", "rise_nn", "pd"):
        last = ctrl.last_output.u  # type: ignore[union-attr]
        ctrl = retuned(ctrl, {"controller_type": law})
        out = ctrl.update(int(ctrl.state[0]) + 1, y)
        assert abs(out.u - last) <= 1e-9, law
