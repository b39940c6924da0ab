"""hdd_controller_pkg.kernels: compiled == Python source bit for bit, == the numpy expressions they replace, and a
hand-worked NN update."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hdd_common import jit
from hdd_controller_pkg import kernels
from hdd_controller_pkg.nn import NnFeedforward, RbfNetwork, grid_centres

compiled_only = pytest.mark.skipif(not jit.ENABLED, reason="numba not installed or NUMBA_DISABLE_JIT=1")


def _py(fn):  # noqa: ANN001, ANN202 - numba keeps the Python function as .py_func
    return getattr(fn, "py_func", fn)


def _bits(*values: float) -> bytes:
    return np.array(values, dtype=float).tobytes()  # compares -0.0 / 0.0 and NaN payloads too


def _vector(rng: np.random.Generator, n: int) -> np.ndarray:
    """Values of mixed sign spanning 8 decades, a few exact zeros (of both signs)."""
    v = rng.normal(size=n) * 10.0 ** rng.uniform(-4.0, 4.0, size=n)
    v[rng.random(n) < 0.05] = 0.0
    v[rng.random(n) < 0.05] = -0.0
    return v


@compiled_only
def test_blas_dot_compiled_equals_python() -> None:
    rng = np.random.default_rng(11)
    for n in range(0, 32):
        for _ in range(12):
            a, b = _vector(rng, n), _vector(rng, n)
            assert _bits(kernels.blas_dot(a, b)) == _bits(_py(kernels.blas_dot)(a, b)), n
            assert _bits(kernels.blas_dot(a, a)) == _bits(_py(kernels.blas_dot)(a, a)), n


@compiled_only
def test_rbf_features_compiled_equals_python() -> None:
    rng = np.random.default_rng(12)
    for _ in range(300):
        centres = rng.uniform(-2.0, 2.0, size=(int(rng.integers(1, 30)), 3))
        width = float(rng.uniform(0.1, 2.0))
        inv = 1.0 / (2.0 * width * width)
        x = (rng.normal(size=3) * 10.0 ** rng.uniform(-3.0, 1.0, size=3)).tolist()
        out_c, out_p = np.empty(len(centres) + 1), np.empty(len(centres) + 1)
        kernels.rbf_features(centres, inv, *x, out_c)
        _py(kernels.rbf_features)(centres, inv, *x, out_p)
        assert out_c.tobytes() == out_p.tobytes()


@compiled_only
def test_nn_step_compiled_equals_python(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(13)
    cases = []
    for i in range(300):
        neurons = (1, 2, 3)[i % 3]
        centres = grid_centres(neurons, float(rng.uniform(0.5, 2.0)))
        n = len(centres) + 1
        work = kernels.work_vector(n)
        work[: kernels.W_KAPPA + 1] = [*rng.uniform(0.1, 10.0, size=3), rng.uniform(0.5, 8.0), 5e-5,
                                       10.0 ** rng.uniform(0.0, 7.0), rng.uniform(0.0, 1e-3)]
        if i % 4 == 0:  # a valid sigma cache entry for the very x of this call, or for another x
            work[kernels.W_CACHED] = 1.0
        w = _vector(rng, n) * 1e-3
        args = (*rng.normal(size=3).tolist(), float(rng.normal()) * 1e-3, float(rng.normal()))
        cases.append((centres, work, w, args))
    results = []
    for centres, work, w, args in cases:  # compiled first: its callees are bound at compile time
        wk, w_next = work.copy(), np.empty_like(w)
        results.append((kernels.nn_step(centres, wk, w, w_next, *args), w_next, wk))
    # The Python source with Python callees (what NUMBA_DISABLE_JIT=1 runs).
    monkeypatch.setattr(kernels, "rbf_features", _py(kernels.rbf_features))
    monkeypatch.setattr(kernels, "blas_dot", _py(kernels.blas_dot))
    for (centres, work, w, args), (ret_c, w_next_c, work_c) in zip(cases, results):
        wk, w_next = work.copy(), np.empty_like(w)
        ret = _py(kernels.nn_step)(centres, wk, w, w_next, *args)
        assert _bits(*ret) == _bits(*ret_c)
        assert w_next.tobytes() == w_next_c.tobytes() and wk.tobytes() == work_c.tobytes()


@pytest.mark.parametrize("n", [2, 9, 28])
def test_kernels_sum_as_numpy_does(n: int) -> None:
    # The orders of numpy's einsum (3-D rows) and OpenBLAS' ddot reproduced (kernels docstring); on a platform
    # where they differ (another BLAS kernel, an AVX-512 np.exp) the controller falls back to numpy, and
    # this test says so.
    assert kernels.matches_numpy(n), "kernels differ from numpy here: the NN runs its slower numpy path"
    rng = np.random.default_rng(n)
    for _ in range(200):
        a, b = _vector(rng, n), rng.uniform(0.0, 1.0, size=n)
        assert _bits(kernels.blas_dot(a, b)) == _bits(float(a @ b))
        assert _bits(_py(kernels.blas_dot)(a, a)) == _bits(float(a @ a))
    centres = grid_centres({2: 1, 9: 2, 28: 3}[n], 1.0)
    net = RbfNetwork(centres, 0.5)
    for _ in range(200):
        x = (rng.normal(size=3) * 1.5).tolist()
        d = centres - np.asarray(x)
        expected = np.concatenate(([1.0], np.exp(-np.einsum("ij,ij->i", d, d) * 2.0)))
        out = np.empty(n)
        _py(kernels.rbf_features)(centres, 2.0, *x, out)
        assert out.tobytes() == expected.tobytes() == net.features(tuple(x)).tobytes()


def test_blas_dot_order_is_openblas_block_order() -> None:
    # 1e16 + 1 rounds to 1e16 (ulp 2, ties to even), so each case below has a different sum left to right.
    # Block of 16: h0 = (p0 + p2) + (p4 + p6), h1 = (p1 + p3) + (p5 + p7), h2, h3 the same on p8..p15,
    # dot = (h0 + h2) + (h1 + h3); then the tail p16.. one by one.
    def dot(**values: float) -> float:
        a = np.zeros(int(values.pop("n", 20)))
        for name, v in values.items():
            a[int(name[1:])] = v
        return kernels.blas_dot(a, np.ones(a.shape[0]))

    assert dot(a0=1e16, a1=1.0, a8=-1e16) == 1.0  # (1e16 - 1e16) + 1; left to right: 0
    assert dot(a0=1e16, a8=1.0, a1=-1e16) == 0.0  # (1e16 + 1) - 1e16; left to right: 1
    assert dot(a0=1e16, a2=-1e16, a1=1.0) == 1.0  # lanes 0 and 2 of a register fold first; left to right: 0
    assert dot(a0=1e16, a4=1.0, a6=1.0) == 1e16 + 2.0  # p4 + p6 before p0; left to right: 1e16
    assert dot(a0=1e16, a16=1.0, a17=1.0) == 1e16  # the tail one by one onto the block's sum
    assert dot(n=3, a0=1e16, a1=1.0, a2=-1e16) == 0.0  # no block: left to right
    assert dot(n=15, a0=1e16, a14=1.0, a1=-1e16) == 1.0


def test_nn_update_two_neurons_hand_worked() -> None:
    # Two RBF neurons at c1 = (0, 0, 0) and c2 = (1, 0, 0), width 1 (1 / (2 w^2) = 0.5), plus the bias neuron.
    # x = (qd / s_q, 0, 0) = (1, 0, 0): ||x - c1||^2 = 1, ||x - c2||^2 = 0, so sigma = [1, r, 1], r = exp(-0.5).
    r = math.exp(-0.5)
    te, gain, kappa, e2 = 0.5, 0.5, 0.5, 2.0  # Te K = 0.25
    w_k, f_k = [0.5, -1.0, 2.0], 0.25
    # W_k . sigma = 0.5 - r + 2 = 2.5 - r;  F_hat_{k+1} = 0.25 + 0.5 (2.5 - r) = 1.5 - 0.5 r
    f_next = 1.5 - 0.5 * r
    # W_{k+1} = W_k + 0.25 (2 sigma - 0.5 W_k):
    #   0.5 + 0.25 (2 - 0.25) = 0.9375;  -1 + 0.25 (2 r + 0.5) = -0.875 + 0.5 r;  2 + 0.25 (2 - 1) = 2.25
    w_next = [0.9375, -0.875 + 0.5 * r, 2.25]
    norm_sq = 0.25 + 1.0 + 4.0  # |W_k|^2

    centres = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    nn = NnFeedforward(RbfNetwork(centres, 1.0), te, gain, kappa, scales=(2e-6, 1e-3, 1.0))
    nn.weights, nn.output = np.array(w_k), f_k
    held = nn.weights
    assert nn.update(2e-6, 0.0, 0.0, e2) == f_k  # F_hat_k
    assert nn.output == pytest.approx(f_next, rel=1e-15)
    assert nn.weights.tolist() == pytest.approx(w_next, rel=1e-15)
    assert nn.weights[0] == 0.9375 and nn.weights[2] == 2.25  # exact in binary
    assert nn.last_weights is held and held.tolist() == w_k  # W_k reported, untouched: a new array is W_{k+1}
    assert nn.last_weight_norm == math.sqrt(norm_sq)

    for step in {kernels.nn_step, _py(kernels.nn_step)}:
        work = kernels.work_vector(3)
        work[: kernels.W_KAPPA + 1] = [2e-6, 1e-3, 1.0, 0.5, te, gain, kappa]
        out = np.empty(3)
        f, ww = step(centres, work, np.array(w_k), out, 2e-6, 0.0, 0.0, e2, f_k)
        assert f == pytest.approx(f_next, rel=1e-15) and ww == norm_sq
        assert out.tolist() == pytest.approx(w_next, rel=1e-15)
        assert work[kernels.W_SIGMA:].tolist() == pytest.approx([1.0, r, 1.0], rel=1e-15)  # the sigma cache


def test_compiled_nn_equals_numpy_nn_over_a_run() -> None:
    rng = np.random.default_rng(14)
    for neurons in (1, 2, 3):
        nets = [RbfNetwork(grid_centres(neurons, 1.0), 0.5) for _ in range(2)]
        nets[1].compiled = False  # the numpy expressions the kernels replace
        nns = [NnFeedforward(net, 5e-5, 5e7, 1e-4, (1e-6, 1e-3, 10.0)) for net in nets]
        held = []
        for k in range(400):
            qd = 1e-6 if k % 50 < 30 else float(rng.normal()) * 1e-6  # constant stretches use the sigma cache
            args = (qd, float(rng.normal()) * 1e-3, float(rng.normal()) * 10.0, float(rng.normal()) * 1e-3)
            f = [nn.update(*args) for nn in nns]
            assert _bits(f[0]) == _bits(f[1])
            assert _bits(nns[0].output) == _bits(nns[1].output)
            assert nns[0].weights.tobytes() == nns[1].weights.tobytes()
            assert _bits(nns[0].last_weight_norm) == _bits(nns[1].last_weight_norm)
            assert nns[0].last_weights is not nns[0].weights
            held.append((nns[0].last_weights, nns[0].last_weights.copy()))
        assert all(a.tobytes() == b.tobytes() for a, b in held)  # no reported W_k was written to afterwards
        x = (0.3, -0.2, 0.7)
        assert nets[0].features(x).tobytes() == nets[1].features(x).tobytes()
