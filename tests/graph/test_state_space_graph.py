"""A designed controller (controller_type state_space, the workbench's LQG as a file) through the node graph on a
v1 plant: the plant node and the controller node as processes, recorded; y, u and both half-sample commands of
every sample equal the engine's bit for bit."""
from __future__ import annotations

import numpy as np
from hdd_controller_pkg.state_space import from_pes_controller, save_law
from hdd_plant_pkg.benchmark import TRACK_PITCH
from hdd_tools.bag import read_series
from hdd_tools.design.designs import DESIGNS
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate
from hdd_tools.rostools.graph_runner import run_graph


def test_designed_controller_through_the_nodes_equals_the_engine(ros_domain, tmp_path):
    path = str(tmp_path / "lqg_mid.npz")
    save_law(path, from_pes_controller(DESIGNS["lqg_mid"]()), TRACK_PITCH, "workbench lqg_mid")
    n = 220 * 2
    cfg = build_run_config("benchmark", "state_space", overrides=[f"num_samples:={n}", "benchmark.variation:=14",
                                                                  f"state_space.file:={path}"])
    result = run_graph(cfg, tmp_path / "run", record=True, timeout=180)
    series = read_series(result.bag)
    meas, cmd = series["/hdd/measurement"], series["/hdd/command"]
    assert np.array_equal(meas["sample"], np.arange(n)) and np.array_equal(cmd["sample"], np.arange(n))
    sim = simulate(*cfg.physics())
    assert np.array_equal(meas["y"], sim.y)
    assert np.array_equal(cmd["u"], sim.u)
    assert np.array_equal(cmd["u_inputs"], sim.commands)
    assert not np.array_equal(sim.commands[:, 0], sim.commands[:, 1])  # two different half-sample commands
    assert float(np.max(np.abs(sim.y))) > 0.0
