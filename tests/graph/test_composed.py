"""Composed mode (plant, controller, recorder in one process on one EventsExecutor) records the same bag
contents as the multi-process node graph for the same RunConfig."""
from __future__ import annotations

import numpy as np
from hdd_tools.bag import read_series
from hdd_tools.composed import run_composed
from hdd_tools.graph_runner import run_graph
from hdd_tools.run_config import build_run_config

N = 400


def test_composed_bag_equals_multi_process_bag(ros_domain, tmp_path):
    cfg = build_run_config("disturbance", "rise_nn", overrides=[f"num_samples:={N}", "noise.seed:=7"])
    composed = run_composed(cfg, tmp_path / "composed", record=True, timeout=120)
    graph = run_graph(cfg, tmp_path / "graph", record=True, timeout=120)
    a, b = read_series(composed.bag), read_series(graph.bag)
    for topic in ("/hdd/measurement", "/hdd/command", "/hdd/plant_state", "/hdd/controller_state"):
        assert np.array_equal(a[topic]["sample"], np.arange(N)), topic
        assert np.array_equal(b[topic]["sample"], np.arange(N)), topic
    # Same values to the last bit, sample by sample (same code, same order of operations).
    assert np.array_equal(a["/hdd/measurement"]["y"], b["/hdd/measurement"]["y"])
    assert np.array_equal(a["/hdd/command"]["u"], b["/hdd/command"]["u"])
    assert np.array_equal(a["/hdd/plant_state"]["q"], b["/hdd/plant_state"]["q"])
    assert np.array_equal(a["/hdd/controller_state"]["e2"], b["/hdd/controller_state"]["e2"])
    assert np.array_equal(a["/hdd/measurement"]["stamp.nanosec"], b["/hdd/measurement"]["stamp.nanosec"])
    assert len(a["/clock"]["clock.sec"]) == len(b["/clock"]["clock.sec"]) == N
    assert composed.exit_codes == {"composed": 0}


def test_composed_without_recording_runs_every_sample(ros_domain, tmp_path):
    cfg = build_run_config("step", "pd", overrides=["num_samples:=200"])
    result = run_composed(cfg, tmp_path / "run", record=False, timeout=60)
    assert result.bag is None and result.samples_per_second > 0
