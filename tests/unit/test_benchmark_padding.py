"""The benchmark loop's padded blocks (engine.benchmark_loop.padded_blocks): a batch padded with copies of its last
run to blocks of a multiple of LANE_MULTIPLE lanes gives its runs' y and qd bit for bit as the unpadded batch."""
from __future__ import annotations

import numpy as np
import pytest
from hdd_tools.engine.batch_simulator import simulate_batch
from hdd_tools.engine.benchmark_loop import LANE_MULTIPLE, MAX_LANES, lanes_for, padded_blocks
from hdd_tools.engine.benchmark_runs import pack_benchmark_runs, run_benchmark_series, run_packed_benchmark_series
from hdd_tools.experiments.benchmark_study import controller_values, plant_values


@pytest.mark.parametrize(("runs", "threads", "expected"), [
    (1, 2, (1, 1)), (15, 2, (15, 8)),  # fewer than LANE_MULTIPLE: not padded
    (16, 2, (16, 16)), (17, 2, (32, 16)), (30, 1, (32, 32)), (30, 2, (32, 16)), (54, 2, (64, 32)),
    (300, 1, (320, 64)), (300, 2, (320, 64))])
def test_padded_blocks(runs, threads, expected):
    padded, lanes = padded_blocks(runs, threads)
    assert (padded, lanes) == expected
    assert padded >= runs and lanes <= MAX_LANES
    assert runs < LANE_MULTIPLE or (lanes % LANE_MULTIPLE == 0 and padded % lanes == 0)


def test_padding_changes_no_bit():
    runs = [(plant_values("all", v, 1, 1 + v % 2, 900), controller_values("benchmark_baseline")) for v in range(17)]
    plain = run_packed_benchmark_series(pack_benchmark_runs(runs, None), 1, 440)
    whole = simulate_batch(runs)  # every sample recorded, no padding
    assert np.array_equal(plain.y, whole.y) and np.array_equal(plain.qd, whole.qd)
    assert lanes_for(17, 1) == 17  # the unpadded batch: one block of 17 lanes
    for threads in (1, 2):
        padded = run_benchmark_series(runs, workers=threads)
        assert padded.y.shape == plain.y.shape == (17, 900)
        assert np.array_equal(padded.y, plain.y) and np.array_equal(padded.qd, plain.qd), threads
        assert np.array_equal(padded.diverged_at, plain.diverged_at)
        assert padded.controller_types == plain.controller_types
