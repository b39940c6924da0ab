"""The workbench's designed controllers, written as controller_type state_space files.

    python -m hdd_tools.design.designs --out docs/results/workbench/controllers          # write the files
    python -m hdd_tools.design.designs --out /tmp/c --search                             # re-run the search

Designs (assumptions in docs/workbench.md):
* ``lqg_mid``: LQG of the nominal v1 plant (lqg.py), sampled and mid-sample error weighted alike, command
  penalty 1e3 /A^2; the estimator assumes the true noise levels.
* ``multimodel``: the same structure with the knobs of multimodel.search, tuned for the worst closed-form NRPE
  3 sigma over the 30 v1 plants with the mid-sample 3 sigma kept below the baseline's worst (MULTIMODEL_KNOBS).
* ``h2_robust``: every matrix of lqg_mid tuned by h2_multimodel.design for the p-norm (p = 8) of the H2 costs
  (PES variance + H2_Q_MID x mid-sample variance, no command penalty) over the even v1 variations (the odd ones
  differ only in the sign of the 0.01 and 0.03 modes) and the 54 v2 variations (weight H2_V2_WEIGHT: their
  stability is what matters). Its matrices are data (h2_robust_matrices.py): the search takes minutes to tens of
  minutes; ``--h2-search`` re-runs it and rewrites them.
* ``h2_robust_peaks``: h2_robust with add-on peak filters at the RRO's spindle harmonics (rro_peaks.choose_peaks
  over every v1 and v2 plant, PEAK_SETTINGS).
"""
from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable, Sequence

from hdd_common.lti import StateSpace
from hdd_controller_pkg.benchmark_baseline import baseline_controller
from hdd_controller_pkg.state_space import from_pes_controller, save_law
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME, SECTORS_PER_REVOLUTION, TRACK_PITCH
from hdd_tools.analysis.closed_loop import score
from hdd_tools.design import h2_robust_matrices
from hdd_tools.design.h2_multimodel import design as h2_design
from hdd_tools.design.models import PlantModel, disturbance_model, plant_model
from hdd_tools.design.multimodel import DesignKnobs, design, search
from hdd_tools.design.rro_peaks import PeakSettings, choose_peaks

LQG_KNOBS = DesignKnobs()
MULTIMODEL_KNOBS = DesignKnobs(r_u=593.8958, q_mid=1.569323, damping_factor=2.596727, sensor_factor=1.369602,
                               force_factor=1.056886)
"""multimodel.search from LQG_KNOBS, maxiter 50, mid_limit = the baseline's worst closed-form mid-sample 3 sigma
over the v1 plants (``--search`` reproduces it: cost 7.206)."""
H2_Q_MID = 0.3
H2_V2_WEIGHT = 0.85
H2_MAXITER = 150
PEAK_SETTINGS = PeakSettings(harmonics=tuple(range(1, 61)), revolutions_to_converge=20.0, max_phase_spread_deg=75.0)
"""Harmonics 1-60 (120 Hz - 7.2 kHz) offered; those whose phase of G spreads more than 75 deg either side over the
84 plants get no peak (36 kept on lqg_mid); 20 revolutions to converge on the median plant."""


def every_plant() -> list[PlantModel]:
    """The 30 v1 and the 54 v2 variations."""
    return [plant_model(1, i) for i in range(30)] + [plant_model(2, i) for i in range(54)]


def h2_robust_search() -> StateSpace:
    """Re-run h2_robust's search from lqg_mid (~7 min of one core)."""
    d = disturbance_model(1)
    plants = [plant_model(1, i) for i in range(0, 30, 2)] + [plant_model(2, i) for i in range(54)]
    return h2_design(design(LQG_KNOBS, d), plants, d, q_mid=H2_Q_MID, maxiter=H2_MAXITER,
                     plant_weights=[1.0] * 15 + [H2_V2_WEIGHT] * 54)[0]


def with_peaks(base: StateSpace) -> StateSpace:
    return choose_peaks(base, every_plant(), disturbance_model(1), PEAK_SETTINGS, SECTORS_PER_REVOLUTION)[0]


DESIGNS: dict[str, Callable[[], StateSpace]] = {
    "lqg_mid": lambda: design(LQG_KNOBS, disturbance_model(1)),
    "multimodel": lambda: design(MULTIMODEL_KNOBS, disturbance_model(1)),
    "h2_robust": lambda: h2_robust_matrices.controller(SAMPLE_TIME),
    "h2_robust_peaks": lambda: with_peaks(h2_robust_matrices.controller(SAMPLE_TIME)),
}
DESCRIPTIONS = {
    "lqg_mid": "LQG, nominal v1 plant, q_sampled = q_mid = 1, r_u = 1e3 (hdd_tools.design.designs)",
    "multimodel": "multi-model LQG over the 30 v1 plants (hdd_tools.design.designs.MULTIMODEL_KNOBS)",
    "h2_robust": "lqg_mid's matrices tuned for the worst H2 cost (PES + 0.3 x mid-sample) over v1 and v2 plants "
                 "(hdd_tools.design.designs.h2_robust_search)",
    "h2_robust_peaks": "h2_robust + add-on peak filters at the RRO's spindle harmonics (hdd_tools.design.rro_peaks)",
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
    parser.add_argument("--h2-search", action="store_true",
                        help="re-run h2_robust's search and rewrite h2_robust_matrices.py")
    args = parser.parse_args(argv)
    if args.search:
        d = disturbance_model(1)
        knobs, cost = search(LQG_KNOBS, [plant_model(1, i) for i in range(30)], d, baseline_mid_limit(), 50)
        print(f"multimodel knobs {knobs} cost {cost:.4f}")
    if args.h2_search:
        h2_robust_matrices.write(h2_robust_search())
    for name, path in write_designs(args.out).items():
        print(f"{name}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
