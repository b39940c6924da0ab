"""Compile (or load from numba's cache) every per-sample kernel once: ``python -m hdd_tools.engine.jit_warmup``.

env.sh runs it after set-up whenever the kernels' sources change, so that the first node of a fresh clone does not
spend seconds compiling inside its start-up (each node also loads the cached kernels before its first sample).
"""
from __future__ import annotations

import sys
import time


def main() -> int:
    from hdd_common import jit
    from hdd_tools.engine.run_config import build_run_config
    from hdd_tools.engine.simulator import simulate

    if not jit.ENABLED:
        print("[hdd-setup] numba not available: kernels run interpreted", file=sys.stderr)
        return 0
    t0 = time.perf_counter()
    from hdd_controller_pkg.controllers import make_controller
    from hdd_plant_pkg.factory import make_plant

    for scenario in ("step", "sine", "disturbance"):  # every input-disturbance and reference path
        for controller in ("pd", "rise_nn", "pid"):
            plant_values, controller_values = build_run_config(scenario, controller,
                                                               overrides=["num_samples:=20"]).physics()
            simulate(plant_values, controller_values)  # the engine's loop
            plant, law = make_plant(plant_values), make_controller(controller_values)  # the nodes' batches of one
            plant.advance(law.update(0, plant.measure(0)).u)
    print(f"[hdd-setup] kernels compiled/loaded in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
