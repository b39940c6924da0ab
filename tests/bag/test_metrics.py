"""Metrics against analytic and hand-made signals."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hdd_tools.analysis import metrics


def step_response(t: np.ndarray, wn: float, zeta: float) -> np.ndarray:
    """Unit step response of wn^2 / (s^2 + 2 zeta wn s + wn^2)."""
    wd = wn * math.sqrt(1 - zeta**2)
    return 1 - np.exp(-zeta * wn * t) / math.sqrt(1 - zeta**2) * np.sin(wd * t + math.acos(zeta))


@pytest.mark.parametrize("zeta", [0.2, 0.5, 0.7])
def test_overshoot_second_order(zeta: float) -> None:
    wn = 2000.0
    t = np.linspace(0, 0.02, 200_001)
    y = 2.0 * step_response(t, wn, zeta)
    expected = 100 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert metrics.max_overshoot(y, 0.0, 2.0) == pytest.approx(expected, abs=0.1)


def test_overshoot_negative_step_and_none() -> None:
    assert metrics.max_overshoot(np.array([0, -1.2, -1.0]), 0.0, -1.0) == pytest.approx(20)
    assert metrics.max_overshoot(np.array([0, 0.5, 0.9]), 0.0, 1.0) == 0.0


def test_settling_hand_made() -> None:
    t = np.arange(10) * 0.001
    # target 1 from 0, band 5 %: sample 6 (0.94) is the last one outside
    y = np.array([0, 0.5, 1.2, 0.97, 1.03, 1.0, 0.94, 0.99, 1.01, 1.0])
    assert metrics.settling_time(t, y, 1.0, 0.05) == pytest.approx(0.007)
    assert metrics.settling_time(t, y, 1.0, 0.10) == pytest.approx(0.003)
    # relative to t0: the step happens at 2 ms, from y0 = 0 given explicitly
    assert metrics.settling_time(t, y, 1.0, 0.05, t0=0.002, y_initial=0.0) == pytest.approx(0.005)


def test_settling_never_and_zero_step() -> None:
    t = np.arange(5.0)
    assert math.isnan(metrics.settling_time(t, np.array([0, 1, 1, 1, 2.0]), 1.0))
    assert metrics.settling_time(t, np.array([0, 1, 1, 1, 1.0]), 1.0, t0=1.0, y_initial=0) == 0
    assert math.isnan(metrics.settling_time(t, np.ones(5), 1.0))


def test_energy_and_max_abs() -> None:
    u = np.array([1.0, -2.0, 3.0, -0.5])
    t = np.array([0.0, 1.0, 2.0, 3.0])
    assert metrics.energy(u) == 6.5
    assert metrics.energy(u, (1.0, 2.0), t) == 5.0
    assert metrics.max_abs(u) == 3.0
    with pytest.raises(ValueError):
        metrics.energy(u, (0, 1))


def test_recovery_constructed() -> None:
    t = np.arange(20) * 1e-3
    y = np.ones(20)
    y[10:14] = [1.5, 1.2, 1.06, 1.04]  # disturbance at 10 ms, back inside (5 %) from 13 ms
    y[15] = 0.9  # one more excursion: last outside at 15 ms -> recovered at 16 ms
    assert metrics.recovery_time(t, y, 1.0, 0.010, 0.05, 1.0) == pytest.approx(0.006)
    assert metrics.recovery_time(t, np.ones(20), 1.0, 0.010) == 0.0
    y[-1] = 2.0
    assert math.isnan(metrics.recovery_time(t, y, 1.0, 0.010))


def test_rms_peak_pes() -> None:
    e = np.array([3.0, -4.0, 0.0, 0.0])
    assert metrics.rms(e) == pytest.approx(2.5)
    assert metrics.peak_error(e) == 4.0
    t = np.arange(4.0)
    e2 = np.array([10.0, 1.0, -1.0, 1.0])
    assert metrics.pes_3sigma(e2, t, (1.0, 3.0)) == pytest.approx(3 * np.std([1, -1, 1]))
