"""The benchmark plant's lane kernels against the dense sums they stand for: the terms of structural zeros left
out change no bit of a finite state; runs of one disturbance set share its sequences."""
from __future__ import annotations

import numpy as np

from hdd_controller_pkg.kernels import shared_affine_lanes
from hdd_plant_pkg.benchmark.kernels import benchmark_advance_batch, sparse_entries
from hdd_plant_pkg.benchmark.plant import BenchmarkBatch
from hdd_tools.engine.run_config import build_run_config


def _dense(M: np.ndarray, N: np.ndarray, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """M x + N u summed left to right from +0.0, state terms then input terms, every entry (zeros too)."""
    out = np.empty(M.shape[0])
    for r in range(M.shape[0]):
        acc = 0.0
        for j in range(M.shape[1]):
            acc += float(M[r, j]) * float(x[j])
        for j in range(N.shape[1]):
            acc += float(N[r, j]) * float(u[j])
        out[r] = acc
    return out


def _batch(seeds: list[int], n: int = 50) -> BenchmarkBatch:
    p, _ = build_run_config("benchmark", "benchmark_baseline", overrides=[f"num_samples:={n}"]).physics()
    return BenchmarkBatch.from_values([{**p, "benchmark.variation": 3 * i, "benchmark.seed": s}
                                       for i, s in enumerate(seeds)], n)


def test_the_sparse_plant_step_is_the_dense_sum_bit_for_bit() -> None:
    batch = _batch([1, 2, 2])
    rng = np.random.default_rng(5)
    N, nx = batch.x.shape
    m = batch.num_inputs
    batch.x[:] = rng.standard_normal((N, nx)) * 10.0 ** rng.integers(-6, 6, (N, nx))
    x0 = batch.x.copy()
    u = rng.standard_normal((N, m))
    (A, B, x, x_next), (dist, plant_input, held) = batch.advance_arguments()
    assert A[0].shape[0] < batch.A[0].size  # the structural zeros are left out
    k = 7
    benchmark_advance_batch(A, B, x, x_next, u, dist, plant_input, held, k, 0, N)
    for i in range(N):
        pin = u[i] + batch.force[batch.source[i], k]
        expected = _dense(batch.A[i], batch.B[i], x0[i], pin)
        assert expected.tobytes() == batch.x[i].tobytes()
        assert held[i] == u[i, 0]


def test_the_shared_lanes_skip_zero_entries_without_changing_a_bit() -> None:
    rng = np.random.default_rng(6)
    M = rng.standard_normal((6, 5)) * (rng.random((6, 5)) < 0.5)
    N = rng.standard_normal((6, 1)) * (rng.random((6, 1)) < 0.5)
    x, u, out = rng.standard_normal((5, 9)), rng.standard_normal((1, 9)), np.full((6, 9), np.nan)
    shared_affine_lanes(M, N, x, u, out, 0, 9)
    for i in range(9):
        assert _dense(M, N, x[:, i], u[:, i]).tobytes() == out[:, i].tobytes()


def test_runs_of_one_disturbance_set_share_its_sequences() -> None:
    batch = _batch([4, 4, 9, 4])
    assert batch.output.shape[0] == 2 and batch.force.shape[0] == 2
    assert batch.source.tolist() == [0, 0, 1, 0]
    alone = _batch([9])
    assert np.array_equal(alone.output[0], batch.output[1]) and np.array_equal(alone.force[0], batch.force[1])
    assert not np.array_equal(batch.output[0], batch.output[1])


def test_sparse_entries_are_the_union_of_the_runs_nonzeros_in_row_order() -> None:
    M = np.zeros((2, 3, 3))
    M[0, 0, 2] = 1.0
    M[1, 2, 0] = 2.0
    M[1, 0, 1] = 3.0
    rows, cols, values = sparse_entries(M)
    assert rows.tolist() == [0, 0, 2] and cols.tolist() == [1, 2, 0]
    assert values.tolist() == [[0.0, 3.0], [1.0, 0.0], [0.0, 2.0]]
