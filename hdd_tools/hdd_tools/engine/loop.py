"""The lock-step loop of many runs, compiled: the plant and controller kernels called in the nodes' order.

for each run i (in parallel): for k in [k0, k1): measure y_k; u_k = control(y_k); advance(u_k)
Every run's arithmetic is the one the nodes run per sample (the same kernel functions), so a batch row equals the
run alone, and the in-process simulator (a batch of one) equals the node graph, bit for bit.
"""
from __future__ import annotations

import math

from hdd_common.jit import jit_parallel, prange
from hdd_controller_pkg.kernels import O_U, control_update
from hdd_plant_pkg.kernels import M_Y, plant_advance, plant_measure


@jit_parallel
def run_loop(pp, ps, cp, cs, noise, k0: int, k1: int, meas, ctrl, weights, keep_weights: bool,  # type: ignore[no-untyped-def]
             diverged_at) -> None:
    """Samples [k0, k1) of every run. pp, ps, cp, cs: (runs, ...) parameter and state vectors (changed in place);
    noise: (runs, >= k1); meas (runs, n, 10), ctrl (runs, n, 13): the records, indexed by k; weights: (runs, n, L+1)
    with keep_weights, else (runs, 1, L+1) holding the latest W_k. A run whose measurement is not finite stops
    there (a single run raises at that sample): diverged_at[i] = k, its later records are left as they were."""
    for i in prange(ps.shape[0]):
        if diverged_at[i] >= 0:
            continue
        for k in range(k0, k1):
            plant_measure(pp[i], ps[i], noise[i, k], meas[i, k])
            y = meas[i, k, M_Y]
            if not math.isfinite(y):
                diverged_at[i] = k
                break
            control_update(cp[i], cs[i], float(k), y, ctrl[i, k], weights[i, k if keep_weights else 0])
            plant_advance(pp[i], ps[i], ctrl[i, k, O_U])
