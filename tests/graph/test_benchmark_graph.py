"""The HDD benchmark plant as real ROS 2 nodes (plant node with plant_model:=hdd_benchmark, the existing
controller node with PD, and with the benchmark's own 2x multirate baseline), recorded, compared with the
in-process engine, and scored from the bag as the benchmark does (--pes)."""
from __future__ import annotations

import numpy as np
import pytest
from hdd_plant_pkg.benchmark import SAMPLE_TIME, TRACK_PITCH
from hdd_tools.bag import read_series
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.engine.simulator import simulate
from hdd_tools.analysis.pes import score_pes, transient_samples
from hdd_tools.analysis.scorer import score_bag
from hdd_tools.rostools.composed import run_composed
from hdd_tools.rostools.graph_runner import run_graph

N = 220 * 4


def run_and_read(run, cfg, tmp_path, n: int):  # run_graph or run_composed
    """Run ``cfg`` recording; return (result, measurement, command, plant state) series, each holding samples 0..n-1."""
    result = run(cfg, tmp_path / "run", record=True, timeout=180)
    series = read_series(result.bag)
    loop = series["/hdd/measurement"], series["/hdd/command"], series["/hdd/plant_state"]
    for topic in loop:
        assert np.array_equal(topic["sample"], np.arange(n))
    return (result, *loop)


def test_benchmark_graph_equals_in_process_and_scores_pes_from_the_bag(ros_domain, tmp_path):
    cfg = build_run_config("benchmark", "pd", overrides=[f"num_samples:={N}"])
    result, meas, cmd, state = run_and_read(run_graph, cfg, tmp_path, N)
    sim = simulate(*cfg.physics())
    np.testing.assert_array_equal(meas["y"], sim.y)
    np.testing.assert_array_equal(state["q"], sim.q)
    np.testing.assert_array_equal(cmd["u"], sim.u)
    t = meas["stamp.sec"] + meas["stamp.nanosec"] * 1e-9
    np.testing.assert_allclose(t, np.arange(N) * SAMPLE_TIME, atol=1e-9)
    # PES scoring from the bag equals scoring the in-process PES (an independent path: pes.score_pes on arrays).
    pes = score_bag(result.bag, pes=True)["pes"]
    expected = score_pes(sim.y / TRACK_PITCH, 220, transient_samples(SAMPLE_TIME))
    assert pes["nrpe_3sigma_percent_track"] == pytest.approx(expected.nrpe_3sigma, rel=1e-12)
    assert pes["rpe_pp_percent_track"] == pytest.approx(expected.rpe_pp, rel=1e-12)
    assert pes["revolutions"] == expected.revolutions == 2


@pytest.mark.parametrize("composed", [True, False], ids=["composed", "processes"])
def test_benchmark_baseline_graph_equals_the_engine_bit_for_bit(ros_domain, tmp_path, composed):
    """benchmark_baseline's two half-sample commands per sample travel in VcmCommand.u_inputs; the plant node
    applies them as run_benchmark_loop does: y, u and both commands of every sample equal the engine's exactly."""
    n = 220 * 2
    cfg = build_run_config("benchmark", "benchmark_baseline", overrides=[f"num_samples:={n}"])
    _, meas, cmd, state = run_and_read(run_composed if composed else run_graph, cfg, tmp_path, n)
    sim = simulate(*cfg.physics())
    assert sim.commands.shape == (n, 2) and not np.array_equal(sim.commands[:, 0], sim.commands[:, 1])
    assert np.array_equal(meas["y"], sim.y)
    assert np.array_equal(state["q"], sim.q)
    assert np.array_equal(cmd["u"], sim.u)
    assert np.array_equal(cmd["u_inputs"], sim.commands)
    assert np.array_equal(cmd["u"], sim.commands[:, 0])  # u: the first command of the sample
    assert float(np.max(np.abs(sim.y))) > 0.0  # a run that moved (disturbances on), not zeros equal to zeros
