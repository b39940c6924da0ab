"""The loop as real ROS 2 nodes: separate plant, controller and recorder processes, compared with the
in-process simulator on the same RunConfig."""
from __future__ import annotations

import numpy as np
import pytest
from hdd_tools.bag import read_series
from hdd_tools.rostools.graph_runner import run_graph
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate

N = 400


@pytest.mark.parametrize("controller", ["rise_nn", "pd"])
def test_graph_equals_in_process_and_every_sample_answered_once(ros_domain, tmp_path, controller):
    cfg = build_run_config("step", controller, overrides=[f"num_samples:={N}"])
    result = run_graph(cfg, tmp_path / "run", record=True, timeout=120)
    series = read_series(result.bag)
    meas, cmd = series["/hdd/measurement"], series["/hdd/command"]
    state, ctrl = series["/hdd/plant_state"], series["/hdd/controller_state"]
    # Exactly one measurement, one command and one controller state per sample, in order.
    for topic in (meas, cmd, state, ctrl):
        assert np.array_equal(topic["sample"], np.arange(N))
    assert len(series["/clock"]["clock.sec"]) == N
    sim = simulate(*cfg.physics())
    # The same kernels on the same values: equal to the last bit.
    np.testing.assert_array_equal(meas["y"], sim.y)
    np.testing.assert_array_equal(state["q"], sim.q)
    np.testing.assert_array_equal(cmd["u"], sim.u)
    np.testing.assert_array_equal(ctrl["e2"], sim.e2)
    # Stamps carry simulated time t_k = k * 50 us.
    t = meas["stamp.sec"] + meas["stamp.nanosec"] * 1e-9
    np.testing.assert_allclose(t, np.arange(N) * 5e-5, atol=1e-12)
    assert float(np.max(np.abs(cmd["u"]))) <= 3.0
