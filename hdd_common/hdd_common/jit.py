"""Optional compilation of the per-sample kernels with numba.

``@jit`` compiles a plain-Python scalar function with numba's ``njit`` (cached on disk next to the source) when
numba is importable; otherwise, or with the standard ``NUMBA_DISABLE_JIT=1``, the function runs as written. The
kernels are written in the subset both run identically (floats, ints, tuples, math, 1-D float arrays), so there is
one implementation of each equation and numba only changes its speed: with IEEE arithmetic and no fast-math the
results are bit-identical (tests/unit/test_jit.py checks that against NUMBA_DISABLE_JIT=1).
"""
from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

F = TypeVar("F", bound=Callable)

try:
    from numba import config as _numba_config
    from numba import njit as _njit
except ImportError:  # a plain Jazzy install without python3-numba: same code, interpreted
    _njit = None

ENABLED = _njit is not None and not _numba_config.DISABLE_JIT
"""True when the kernels run compiled."""


def numba_version() -> str:
    """The installed numba's version ("" without numba)."""
    if _njit is None:
        return ""
    import numba

    return str(numba.__version__)


def jit(fn: F) -> F:
    """Compile ``fn`` with numba when available (cache=True: a process loads it in ~0.1 s after the first)."""
    if _njit is None:
        return fn
    return _njit(cache=True)(fn)  # type: ignore[return-value]
