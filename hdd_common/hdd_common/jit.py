"""Optional compilation of the per-sample kernels with numba.

``@jit`` compiles a plain-Python function with numba's ``njit`` (cached on disk next to the source) when numba is
importable; otherwise, or with the standard ``NUMBA_DISABLE_JIT=1``, the function runs as written. The kernels are
written in the subset both run identically (floats, ints, tuples, math, float arrays, explicit loops: no numpy
reductions, whose summation order depends on the CPU), so there is one implementation of each equation and numba
only changes its speed: with IEEE arithmetic, no fast-math and no FMA contraction the results are bit-identical
(tests/unit/test_jit.py checks that against NUMBA_DISABLE_JIT=1).

``@jit_ieee`` is ``@jit`` with numba's ``error_model="numpy"``: a float division by zero gives inf or NaN (IEEE, as
numpy does) instead of raising ZeroDivisionError. Without the raise there is no branch out of a loop, so LLVM can
vectorise a loop over runs that divides; the kernels that use it never divide by zero on validated parameters.

``@jit_parallel`` is the same with ``parallel=True``: its ``prange`` loops over independent runs are spread over
``set_threads(n)`` threads; each run's arithmetic is unchanged, so a run's result does not depend on the threads.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

F = TypeVar("F", bound=Callable)

try:
    import numba as _numba
    from numba import config as _numba_config
    from numba import njit as _njit
    from numba import prange as _prange
except ImportError:  # a plain Jazzy install without python3-numba: same code, interpreted
    _njit = None
    _prange = range

ENABLED = _njit is not None and not _numba_config.DISABLE_JIT
"""True when the kernels run compiled."""

prange = _prange
"""numba.prange when numba is there (a plain range when interpreted)."""


def numba_version() -> str:
    """The installed numba's version ("" without numba)."""
    return "" if _njit is None else str(_numba.__version__)


def jit(fn: F) -> F:
    """Compile ``fn`` with numba when available (cache=True: a process loads it in ~0.1 s after the first)."""
    if _njit is None:
        return fn
    return _njit(cache=True)(fn)  # type: ignore[return-value]


def jit_ieee(fn: F) -> F:
    """``jit`` with IEEE float division (numba's error_model="numpy"): x / 0.0 is inf or NaN, not a raise."""
    if _njit is None:
        return fn
    return _njit(cache=True, error_model="numpy")(fn)  # type: ignore[return-value]


def jit_inline(fn: F) -> F:
    """``jit_ieee`` inlined by numba into every compiled caller: for the small functions a vectorised loop calls
    (LLVM's own inliner declines a function called several times in one loop nest, and a call stops the
    vectorisation)."""
    if _njit is None:
        return fn
    return _njit(cache=True, error_model="numpy", inline="always")(fn)  # type: ignore[return-value]


def jit_parallel(fn: F) -> F:
    """Compile ``fn`` with numba's parallel=True (its prange loops run on several threads) when available."""
    if _njit is None:
        return fn
    return _njit(cache=True, parallel=True)(fn)  # type: ignore[return-value]


def set_threads(n: int) -> int:
    """Threads for the parallel kernels (clipped to numba's maximum); returns the number set (1 without numba)."""
    if not ENABLED:
        return 1
    n = max(1, min(int(n), _numba_config.NUMBA_NUM_THREADS))
    _numba.set_num_threads(n)
    return n
