"""A multi-model LQG design: the LQG of lqg.py on a design model whose knobs (command penalty, mid-sample weight,
the resonances' damping, the noise levels the estimator assumes) are tuned by Nelder-Mead for the worst NRPE
3 sigma over a set of plants (the 30 v1 variations), scored in closed form (analysis.closed_loop).

Assumptions (docs/workbench.md): the plant set is the benchmark's variations (the controller has seen every plant
it is scored on: a check on the 54 v2 plants is the held-out one); the cost is the worst closed-form NRPE 3 sigma,
with an unstable plant counted as infinite and a mid-sample 3 sigma above ``mid_limit`` as a penalty.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.optimize

from hdd_common.lti import StateSpace
from hdd_plant_pkg.benchmark.model import variation
from hdd_tools.analysis.closed_loop import LoopScore, score
from hdd_tools.design.lqg import LqgWeights, lqg_controller
from hdd_tools.design.models import (DisturbanceModel, PlantModel, augmented, damped_modes, plant_of_modes,
                                     rro_oscillators, spread_modes, with_output_disturbance)


@dataclass(frozen=True)
class DesignKnobs:
    """What the multi-model search tunes (all > 0)."""

    r_u: float = 1e3  # command penalty [1/A^2]
    q_mid: float = 1.0  # mid-sample weight (the sampled one is 1)
    damping_factor: float = 1.0  # resonance damping of the design plant / the true one
    sensor_factor: float = 1.0  # sensor-noise std the estimator assumes / the true one
    force_factor: float = 1.0  # force-noise std the estimator assumes / the true one
    spread: float = 0.0  # the design plant's resonances at f (1 - spread), f, f (1 + spread) (spread_modes)
    rro_std: float = 0.0  # RRO peaks: noise driving the harmonics' oscillators [track] (0: no peaks)
    rro_radius: float = 0.9999

    def as_vector(self) -> np.ndarray:
        return np.log([self.r_u, self.q_mid, self.damping_factor, self.sensor_factor, self.force_factor])

    def with_vector(self, v: Sequence[float]) -> DesignKnobs:
        r, q, d, s, f = np.exp(np.asarray(v, float))
        return DesignKnobs(float(r), float(q), float(d), float(s), float(f), self.spread, self.rro_std,
                           self.rro_radius)


RRO_HARMONICS_HZ = (120.0, 240.0, 360.0)  # 1, 2, 3 x 7200 rpm / 60 (disturbances.rro_revolution)


def design(knobs: DesignKnobs, dist: DisturbanceModel, param_set: int = 1) -> StateSpace:
    """The LQG controller (PES -> u_0, u_1) of the nominal plant with the knobs applied to the design model."""
    modes = damped_modes(variation(param_set, 0).modes, knobs.damping_factor)
    if knobs.spread > 0.0:
        modes = spread_modes(modes, (-knobs.spread, 0.0, knobs.spread), drop_gain_below=0.1)
    model_dist = DisturbanceModel(dist.flutter, dist.force_std * knobs.force_factor,
                                  dist.sensor_std * knobs.sensor_factor)
    if knobs.rro_std > 0.0:
        model_dist = with_output_disturbance(model_dist, rro_oscillators(RRO_HARMONICS_HZ, knobs.rro_radius,
                                                                         knobs.rro_std))
    model = augmented(plant_of_modes(param_set, modes), model_dist)
    return lqg_controller(model, LqgWeights(1.0, knobs.q_mid, knobs.r_u))


def scores(controller: StateSpace, plants: Sequence[PlantModel], dist: DisturbanceModel,
           rro: np.ndarray | None = None) -> list[LoopScore]:
    return [score(p, dist, controller, rro) for p in plants]


def worst_cost(knobs: DesignKnobs, plants: Sequence[PlantModel], dist: DisturbanceModel, mid_limit: float
               ) -> float:
    """The search's cost: worst NRPE 3 sigma, + 10 per % of mid-sample 3 sigma above mid_limit; inf if unstable."""
    try:
        controller = design(knobs, dist)
    except (np.linalg.LinAlgError, ValueError):
        return math.inf
    s = scores(controller, plants, dist)
    if not all(x.stable for x in s):
        return math.inf
    worst = max(x.nrpe_3sigma for x in s)
    mid = max(x.mid_3sigma for x in s)
    return worst + 10.0 * max(0.0, mid - mid_limit)


def search(start: DesignKnobs, plants: Sequence[PlantModel], dist: DisturbanceModel, mid_limit: float,
           maxiter: int = 60) -> tuple[DesignKnobs, float]:
    """Nelder-Mead over the log knobs from ``start`` (which must be stable on every plant)."""
    result = scipy.optimize.minimize(lambda v: worst_cost(start.with_vector(v), plants, dist, mid_limit),
                                     start.as_vector(), method="Nelder-Mead",
                                     options={"maxiter": maxiter, "xatol": 0.02, "fatol": 0.002,
                                              "initial_simplex": start.as_vector() + np.vstack(
                                                  [np.zeros(5), 0.5 * np.eye(5)])})
    return start.with_vector(result.x), float(result.fun)
