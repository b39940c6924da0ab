"""Step metrics against python-control's step_info on the same series (an independent implementation)."""
from __future__ import annotations

import control
import numpy as np
import pytest

from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate
from hdd_tools.analysis import metrics


@pytest.mark.parametrize("controller", ["pd", "rise_nn", "pid"])
@pytest.mark.parametrize("band", [0.05, 0.02])
def test_settling_and_overshoot_equal_step_info(controller: str, band: float) -> None:
    tr = simulate(*build_run_config("step", controller, overrides=["num_samples:=600", "noise.std:=0.0"]).physics())
    y, t = tr.q + tr.w_out, tr.t
    assert y[0] == 0.0  # from rest: the step size is the target, as step_info assumes
    info = control.step_info(y, T=t, yfinal=1e-6, SettlingTimeThreshold=band)
    settle = metrics.settling_time(t, y, 1e-6, band)
    assert np.isfinite(settle) and settle > 0.0
    assert settle == pytest.approx(info["SettlingTime"], rel=0, abs=1e-12)
    assert metrics.max_overshoot(y, 0.0, 1e-6) == pytest.approx(info["Overshoot"], rel=1e-9, abs=1e-9)
    assert metrics.max_abs(y) == pytest.approx(info["Peak"], rel=1e-12)


def test_settling_of_a_first_order_lag_is_the_closed_form() -> None:
    # y = 1 - exp(-t / tau): |y - 1| < beta from t = tau ln(1 / beta) on (hand-worked), sampled at 1 us.
    tau, t = 1e-3, np.arange(0.0, 0.02, 1e-6)
    y = 1.0 - np.exp(-t / tau)
    for band in (0.05, 0.02):
        exact = tau * np.log(1.0 / band)
        assert metrics.settling_time(t, y, 1.0, band) == pytest.approx(exact, abs=1.5e-6)
        assert control.step_info(y, T=t, yfinal=1.0, SettlingTimeThreshold=band)["SettlingTime"] == \
            pytest.approx(exact, abs=1.5e-6)
    assert metrics.max_overshoot(y, 0.0, 1.0) == 0.0
