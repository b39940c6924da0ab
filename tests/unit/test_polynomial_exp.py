"""hdd_common.polynomial_exp: e^x to 1 ulp, the same bits in a vector lane as alone, its range limits."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hdd_common.jit import jit
from hdd_common.polynomial_exp import X_MAX, X_MIN, polynomial_exp


@jit
def exp_of_each(x, out):  # type: ignore[no-untyped-def]
    """polynomial_exp over an array in a loop LLVM vectorises (unsigned indices, no call once inlined)."""
    for i in range(np.uint64(0), np.uint64(x.shape[0])):
        out[i] = polynomial_exp(x[i])


def ulp_errors(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """|y - e^x| in units of the last place of e^x, e^x in x86-64's 64-bit-mantissa long double (the oracle)."""
    exact = np.exp(x.astype(np.longdouble))
    ulp = np.spacing(exact.astype(float)).astype(np.longdouble)
    return np.abs((y.astype(np.longdouble) - exact) / ulp).astype(float)


@pytest.mark.skipif(np.finfo(np.longdouble).nmant < 63, reason="needs x86's extended long double as the oracle")
@pytest.mark.parametrize("lo, hi", [(-1.0, 1.0), (-30.0, 0.0), (X_MIN, X_MAX), (-1e-6, 1e-6)])
def test_within_one_ulp_of_the_exact_value(lo: float, hi: float) -> None:
    x = np.random.default_rng(7).uniform(lo, hi, 400_000)
    y = np.empty_like(x)
    exp_of_each(x, y)
    errors = ulp_errors(x, y)
    # Measured: max 0.95-0.99 ulp, mean 0.27 (libm's exp: 0.51 max). A wrong coefficient or a lost LN2_LO term
    # costs thousands of ulps.
    assert errors.max() <= 1.0, f"max error {errors.max():.3f} ulp at x = {x[errors.argmax()]!r}"
    assert errors.mean() < 0.3


def test_vector_lanes_equal_the_scalar_call_bit_for_bit() -> None:
    # The loop's lanes (4 per AVX2 instruction, the rest of the array by the scalar remainder) and a call from
    # Python on one float: the same operations, hence the same bits; 1003 is not a multiple of any vector width.
    x = np.concatenate([np.random.default_rng(3).uniform(-50.0, 50.0, 1000), [0.0, -708.0, 709.0]])
    y = np.empty_like(x)
    exp_of_each(x, y)
    alone = np.array([polynomial_exp(float(v)) for v in x])
    assert np.array_equal(y.view(np.int64), alone.view(np.int64))


@pytest.mark.parametrize("x, expected", [
    (0.0, 1.0), (-0.0, 1.0), (1.0, math.e), (-1.0, 1 / math.e),
    (X_MIN + 1e-9, math.exp(X_MIN + 1e-9)),  # the smallest normal results stay normal
    (-708.4, 0.0), (-745.2, 0.0), (-1e300, 0.0), (-math.inf, 0.0),  # below 2^-1022: flushed to 0, never negative
    (709.0, math.exp(709.0)), (709.1, math.inf), (1e300, math.inf), (math.inf, math.inf),
])
def test_range_limits(x: float, expected: float) -> None:
    y = polynomial_exp(x)
    if expected in (0.0, 1.0, math.inf):
        assert y == expected and not math.copysign(1.0, y) < 0
    else:
        assert y == pytest.approx(expected, rel=2.3e-16)


def test_nan_stays_nan() -> None:
    assert math.isnan(polynomial_exp(math.nan))
    y = np.empty(5)
    exp_of_each(np.array([1.0, math.nan, -2.0, math.nan, 0.5]), y)
    assert np.isnan(y[[1, 3]]).all() and np.isfinite(y[[0, 2, 4]]).all()
