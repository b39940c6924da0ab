"""The compiled kernels compute exactly what their Python source computes (one implementation, two speeds)."""
from __future__ import annotations

import math
import random

import pytest

from hdd_common import jit
from hdd_plant_pkg.disturbances import input_disturbance_at
from hdd_plant_pkg.lugre import lugre_rates
from hdd_plant_pkg.plant import vcm_integrate

pytestmark = pytest.mark.skipif(not jit.ENABLED, reason="numba not installed or NUMBA_DISABLE_JIT=1")


def _py(fn):  # noqa: ANN001, ANN202 - numba keeps the Python function as .py_func
    return fn.py_func


def test_lugre_rates_compiled_equals_python() -> None:
    rng = random.Random(3)
    args = (1e5, math.sqrt(1e5), 0.4, 1.0, 0.5, 1e3)
    for _ in range(500):
        v, z = rng.uniform(-0.05, 0.05) * rng.choice((1e-6, 1e-3, 1.0)), rng.uniform(-2e-5, 2e-5)
        assert lugre_rates(v, z, *args) == _py(lugre_rates)(v, z, *args)


def test_input_disturbance_compiled_equals_python() -> None:
    rng = random.Random(4)
    for _ in range(500):
        kind, t = rng.randrange(4), rng.uniform(0.0, 0.1)
        assert input_disturbance_at(kind, -3e-3, 0.02, 250.0, t) == _py(input_disturbance_at)(kind, -3e-3, 0.02,
                                                                                               250.0, t)


def test_plant_kernel_compiled_equals_python() -> None:
    # The Python source calls the compiled lugre_rates / input_disturbance_at; with NUMBA_DISABLE_JIT those
    # are Python too (tests/unit/test_plant.py then checks it against the generic RK4 as well).
    rng = random.Random(5)
    p = (1e5, math.sqrt(1e5), 0.4, 1.0, 0.5, 1e3, 1.0 / 1.8, -3e-3, 1e-3, 500.0)
    for _ in range(300):
        x = (rng.uniform(-1e-6, 1e-6), rng.uniform(-1e-2, 1e-2), rng.uniform(-1e-5, 1e-5))
        u, t0, kind = rng.uniform(-3.0, 3.0), rng.uniform(0.0, 2e-3), rng.randrange(4)
        for substeps in (1, 4):
            assert vcm_integrate(*x, u, t0, 5e-5, substeps, p, kind) == _py(vcm_integrate)(*x, u, t0, 5e-5,
                                                                                             substeps, p, kind)
