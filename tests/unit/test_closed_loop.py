"""hdd_tools.engine.simulator: closed-loop runs in process (Te = 50 us, 20 ms unless stated)."""

import numpy as np
import pytest

from hdd_controller_pkg.parameters import table1_gains
from hdd_tools.engine.simulator import Trajectory, simulate


def step_metrics(tr: Trajectory, target: float = 1e-6) -> tuple[float, float]:
    """(overshoot [%], 5 % settling time [s]: first sample after the last one outside the band)."""
    overshoot = (tr.q.max() - target) / target * 100.0
    outside = np.nonzero(np.abs(tr.q - target) > 0.05 * target)[0]
    assert outside.size and outside[-1] + 1 < tr.q.size, "never settled"
    return overshoot, float(tr.t[outside[-1] + 1])


def test_pd_step_metrics() -> None:
    tr = simulate({}, {"controller_type": "pd"})
    overshoot, settling = step_metrics(tr)
    # Our own run with all defaults (noise 9.49e-11 m, seed 1, unfiltered derivative): 62.7 %
    # overshoot, settling 7.50 ms, |u| saturated at 3 V. The paper reports 50 % and 5.55 ms.
    assert overshoot == pytest.approx(62.7, abs=1.0)
    assert settling == pytest.approx(7.50e-3, abs=0.2e-3)
    assert np.abs(tr.u).max() == 3.0 and tr.saturated.any()
    assert tr.weights.shape == (400, 0)


def test_rise_nn_step_metrics() -> None:
    tr = simulate({}, {})
    overshoot, settling = step_metrics(tr)
    # Own run with defaults: 1.68 % overshoot (paper: 1.5 %), settling 4.15 ms (paper: 2.33 ms),
    # max|u| 1.195 V (paper: 1.07 V), never saturated; the NN holds 0.0215 V of the ~0.09 V.
    assert overshoot == pytest.approx(1.68, abs=0.5)
    assert settling == pytest.approx(4.15e-3, abs=0.2e-3)
    assert np.abs(tr.u).max() == pytest.approx(1.19, abs=0.05) and not tr.saturated.any()
    assert tr.nn_output[-1] == pytest.approx(0.021, abs=0.005)
    assert tr.weights.shape == (400, 28)


@pytest.mark.parametrize("controller_type", ["pd", "rise_nn"])
def test_sine_bounded(controller_type: str) -> None:
    tr = simulate({}, {"controller_type": controller_type, "reference.type": "sine"}, 800)
    assert np.abs(tr.q).max() < 3e-6  # 2 um reference: less than 50 % overshoot
    assert np.abs(tr.u).max() <= 3.0
    assert np.abs(tr.qd - tr.q)[400:].max() < 0.5e-6  # tracking after the first 20 ms


def test_substep_halving_changes_little() -> None:
    a = simulate({"substeps": 4}, {})
    b = simulate({"substeps": 8}, {})
    # Measured 1.3e-8 relative (RISE-NN; 2.4e-7 for PD, whose saturation switching is sharper).
    assert np.abs(a.q - b.q).max() / np.abs(b.q).max() < 1e-6


def test_deterministic_and_sample_time_mismatch() -> None:
    a = simulate({"noise.std": 1e-8, "noise.seed": 5}, {}, 200)
    b = simulate({"noise.std": 1e-8, "noise.seed": 5}, {}, 200)
    c = simulate({"noise.std": 1e-8, "noise.seed": 6}, {}, 200)
    assert np.array_equal(a.y, b.y) and np.array_equal(a.u, b.u) and np.array_equal(a.weights, b.weights)
    assert not np.array_equal(a.y, c.y)
    with pytest.raises(ValueError, match="sample_time mismatch"):
        simulate({"sample_time": 5e-5}, {"sample_time": 2.5e-5})


def test_sine_gains_are_sampled_unstable_but_fine_quasi_continuous() -> None:
    # Finding, not a requirement: the Table 1 sine row limit-cycles against the 3 V limit when
    # the controller is sampled at Te = 50 us, but tracks when run at Te = 5 us.
    gains = {**table1_gains("sine"), "reference.type": "sine"}
    sampled = simulate({}, gains, 800)
    assert np.abs(sampled.q).max() > 20e-6
    fast = simulate({"sample_time": 5e-6}, {**gains, "sample_time": 5e-6}, 8000)
    assert np.abs(fast.qd - fast.q)[4000:].max() < 0.1e-6
