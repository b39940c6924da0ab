"""Composed mode (plant, controller, recorder in one process on one EventsExecutor) records the same bag
contents as the multi-process node graph for the same RunConfig."""
from __future__ import annotations

import numpy as np
from hdd_tools.bag import read_series
from hdd_tools.rostools.composed import run_composed
from hdd_tools.rostools.graph_runner import run_graph
from hdd_tools.engine.run_config import build_run_config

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


def test_composed_loop_takes_parameter_changes_while_running(ros_domain, tmp_path):
    """The intra-process pump gives the executor its turn: `ros2 param` from another process reaches the nodes
    of a running composed loop; the change acts once, from one sample on, and a refused value leaves it alone."""
    import subprocess
    import threading
    import time

    from hdd_tools.engine.simulator import simulate

    def ros2_param(*args: str) -> subprocess.CompletedProcess:
        for _ in range(3):  # a service answer can time out while the 2 cores are busy: ask again (idempotent)
            answer = subprocess.run(["ros2", "param", *args], capture_output=True, text=True, timeout=60)
            if answer.returncode == 0 and (answer.stdout.strip() or "Setting parameter failed" in answer.stderr):
                return answer
        return answer

    cfg = build_run_config("step", "pd", overrides=["num_samples:=2000000"])
    result: dict = {}
    thread = threading.Thread(target=lambda: result.update(run=run_composed(cfg, tmp_path / "run", timeout=120)))
    thread.start()
    try:
        deadline = time.monotonic() + 60
        while ros2_param("get", "/hdd_plant", "num_samples").returncode != 0:
            assert time.monotonic() < deadline, "composed nodes never answered"
        time.sleep(0.5)  # running by now (the plant starts as soon as the recorder is subscribed)
        refused = ros2_param("set", "/hdd_controller", "pd.kp", "-1.0")
        accepted = ros2_param("set", "/hdd_controller", "pd.kp", "1.0e+07")
        ended = ros2_param("set", "/hdd_plant", "num_samples", "1")  # ends the run at the next sample
    finally:
        thread.join(120)
    assert "run" in result, "the composed run did not finish"
    assert "Setting parameter failed: Parameter pd.kp out of range" in refused.stderr, refused.stdout + refused.stderr
    assert accepted.stdout.strip() == "Set parameter successful", accepted.stdout + accepted.stderr
    assert ended.stdout.strip() == "Set parameter successful", ended.stdout + ended.stderr
    s = read_series(result["run"].bag)
    u = s["/hdd/command"]["u"]
    n = len(u)
    assert 1000 < n < 2000000  # ended early by the change, after running a while
    assert np.array_equal(s["/hdd/command"]["sample"], np.arange(n))
    plant, ctrl = cfg.physics()
    before = simulate(plant, ctrl, n).u
    k = int(np.argmax(u != before))
    assert 0 < k and u[k] != before[k]  # the change acted from sample k (found from the commands)
    after = simulate(plant, ctrl, n, changes={k: ({}, {"pd.kp": 1.0e7})}).u
    assert np.array_equal(u, after)  # ... exactly once; everything else as simulated, to the last bit
    # The scorer's segment opened by the change starts at that sample, not one pump slice (~100 samples) later.
    from hdd_tools.bag import open_bag
    from hdd_tools.analysis.segments import segment_scores

    opened = [seg for seg in segment_scores(open_bag(result["run"].bag))
              if any("pd.kp=10000000.0" in change for change in seg["changes"])]
    t = s["/hdd/controller_state"]["t"]
    # The boundary comes from wall-clock stamps (analysis/segments.py), which place it at the applying sample or
    # its neighbour; one pump slice late would be ~100 samples. The tolerance is half a sample past either.
    te = float(t[1] - t[0])
    assert len(opened) == 1 and abs(opened[0]["start_ms"] - t[k] * 1e3) < 1.5 * te * 1e3, (opened, k)
