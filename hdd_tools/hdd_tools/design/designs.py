"""The workbench's designed controllers, written as controller_type state_space files.

    python -m hdd_tools.design.designs --out docs/results/workbench/controllers          # write the files
    python -m hdd_tools.design.designs --out /tmp/c --search                             # re-run the search

Designs (assumptions in docs/workbench.md):
* ``lqg_mid``: LQG of the nominal v1 plant (lqg.py), sampled and mid-sample error weighted alike, command
  penalty 1e3 /A^2; the estimator assumes the true noise levels.
* ``multimodel``: the same structure with the knobs of multimodel.search, tuned for the worst closed-form NRPE
  3 sigma over the 30 v1 plants with the mid-sample 3 sigma kept below the baseline's worst (MULTIMODEL_KNOBS).
* ``multimodel_peaks``: multimodel with the RRO's three spindle harmonics in the design model (peak filters).
* ``multimodel_h2``: every matrix of the LQG (r_u = 500) tuned by h2_multimodel.design for the p-norm (p = 8) of
  the H2 costs (PES + mid-sample error) over the 30 v1 plants (250 L-BFGS iterations, ~5 min on one core).
"""
from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections.abc import Callable, Sequence

from hdd_common.lti import StateSpace
from hdd_controller_pkg.benchmark_baseline import baseline_controller
from hdd_controller_pkg.state_space import from_pes_controller, save_law
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME, TRACK_PITCH
from hdd_tools.analysis.closed_loop import score
from hdd_tools.design.h2_multimodel import design as h2_design
from hdd_tools.design.models import disturbance_model, plant_model
from hdd_tools.design.multimodel import DesignKnobs, design, search

LQG_KNOBS = DesignKnobs()
MULTIMODEL_KNOBS = DesignKnobs(r_u=593.8958, q_mid=1.569323, damping_factor=2.596727, sensor_factor=1.369602,
                               force_factor=1.056886)
"""multimodel.search from LQG_KNOBS, maxiter 50, mid_limit = the baseline's worst closed-form mid-sample 3 sigma
over the v1 plants (``--search`` reproduces it: cost 7.206)."""
PEAKS_KNOBS = dataclasses.replace(MULTIMODEL_KNOBS, rro_std=1e-3)
H2_START_KNOBS = DesignKnobs(r_u=500.0)

DESIGNS: dict[str, Callable[[], StateSpace]] = {
    "lqg_mid": lambda: design(LQG_KNOBS, disturbance_model(1)),
    "multimodel": lambda: design(MULTIMODEL_KNOBS, disturbance_model(1)),
    "multimodel_peaks": lambda: design(PEAKS_KNOBS, disturbance_model(1)),
    "multimodel_h2": lambda: h2_design(design(H2_START_KNOBS, disturbance_model(1)),
                                       [plant_model(1, i) for i in range(30)], disturbance_model(1), q_mid=1.0,
                                       maxiter=250)[0],
}
DESCRIPTIONS = {
    "lqg_mid": "LQG, nominal v1 plant, q_sampled = q_mid = 1, r_u = 1e3 (hdd_tools.design.designs)",
    "multimodel": "multi-model LQG over the 30 v1 plants (hdd_tools.design.designs.MULTIMODEL_KNOBS)",
    "multimodel_peaks": "multimodel + RRO peaks at 120/240/360 Hz (hdd_tools.design.designs.PEAKS_KNOBS)",
    "multimodel_h2": "every matrix tuned for the worst H2 cost over the 30 v1 plants (hdd_tools.design.h2_multimodel)",
}


def write_designs(out_dir: str, names: Sequence[str] = tuple(DESIGNS)) -> dict[str, str]:
    """Write each design as <out_dir>/<name>.npz (error [track] -> u_0, u_1 [A]); returns name -> path."""
    paths = {}
    for name in names:
        path = os.path.join(out_dir, f"{name}.npz")
        save_law(path, from_pes_controller(DESIGNS[name]()), TRACK_PITCH, DESCRIPTIONS[name])
        paths[name] = path
    return paths


def baseline_mid_limit() -> float:
    """The baseline's worst closed-form mid-sample 3 sigma over the v1 plants [% track]."""
    d = disturbance_model(1)
    return max(score(plant_model(1, i), d, baseline_controller(SAMPLE_TIME)).mid_3sigma for i in range(30))


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="directory for the .npz files")
    parser.add_argument("--search", action="store_true", help="re-run the multi-model search and print its knobs")
    args = parser.parse_args(argv)
    if args.search:
        d = disturbance_model(1)
        knobs, cost = search(LQG_KNOBS, [plant_model(1, i) for i in range(30)], d, baseline_mid_limit(), 50)
        print(f"multimodel knobs {knobs} cost {cost:.4f}")
    for name, path in write_designs(args.out).items():
        print(f"{name}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
