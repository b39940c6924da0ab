"""Robust LQG variants at more control effort, and the closed-form study of how far each gets over the v1 plants.

Two ways to make the LQG of lqg.py tolerate the 30 v1 plants with a lower command penalty r_u (more current):

* ``rate_penalised_lqg``: the cost also has r_rate |u_k - u_k-1|^2 (the command's change from the previous
  sample's, per half-sample input), a frequency-weighted command penalty rising ~w^2 with frequency: cheap
  current at low frequency, expensive near the resonances, where the plants differ. The controller's state is the
  estimator's plus the previous command (2 states).
* ``resonance_uncertainty_model``: a design model whose resonances (every mode but the rigid body) are also driven
  by a fictitious white input noise of std ``sigma`` [A] per half-sample: the estimator distrusts the resonance
  model (the plants' resonances are +-15 % off the nominal) instead of inverting it.

Assumptions: the design plant is the nominal v1 plant (exact discrete model); the disturbances are v1's true
stochastic ones (force, flutter, sensor); the RRO is ignored; no saturation; scored in closed form on the 30 v1
plants (analysis.closed_loop: steady-state covariances).

    python -m hdd_tools.design.robust_lqg --out docs/results/workbench/robust_lqg.json

writes the study (``study``): the plain LQG of the nominal plant and of v1 variation 19 (one of the worst) at
decreasing r_u, on their own plant and over the 30; the rate-penalised and the uncertainty-model LQG over a grid.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence

import numpy as np
import scipy.linalg

from hdd_common.lti import StateSpace
from hdd_plant_pkg.benchmark.model import Mode, variation
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME
from hdd_tools.analysis.closed_loop import LoopScore, score
from hdd_tools.design.lqg import LqgWeights, kalman_predictor, lqg_controller
from hdd_tools.design.models import (AugmentedModel, DisturbanceModel, PlantModel, augmented, disturbance_model,
                                     plant_model, plant_of_modes)


def rate_penalised_lqg(model: AugmentedModel, weights: LqgWeights, r_rate: float) -> StateSpace:
    """The LQG (current estimator, as lqg.lqg_controller) of the cost q_s z_s^2 + q_mid z_m^2 + r_u |u|^2 +
    r_rate |u - u_prev|^2; PES [track] -> (u_0, u_1) [A]; state (x^_k|k-1, u_k-1)."""
    A, B, C = model.A, model.B, model.C
    n, m = A.shape[0], B.shape[1]
    Aa = np.zeros((n + m, n + m))
    Aa[:n, :n] = A
    Ba = np.vstack([B, np.eye(m)])
    Cz = np.vstack([math.sqrt(weights.q_sampled) * np.hstack([C, np.zeros((1, m))]),
                    math.sqrt(weights.q_mid) * np.hstack([model.mid_C, np.zeros((1, m))]),
                    np.zeros((m, n + m)),
                    math.sqrt(r_rate) * np.hstack([np.zeros((m, n)), -np.eye(m)])])
    Dz = np.vstack([np.zeros((1, m)), math.sqrt(weights.q_mid) * model.mid_D,
                    math.sqrt(weights.r_u) * np.eye(m), math.sqrt(r_rate) * np.eye(m)])
    Q, R, S = Cz.T @ Cz, Dz.T @ Dz, Cz.T @ Dz
    P = scipy.linalg.solve_discrete_are(Aa, Ba, Q, R, s=S)
    K = np.linalg.solve(R + Ba.T @ P @ Ba, Ba.T @ P @ Aa + S.T)  # u = -K (x^_k|k, u_k-1)
    Kx, Ku = K[:, :n], K[:, n:]
    _, L = kalman_predictor(model)
    update = np.eye(n) - L @ C
    Cc = np.hstack([-Kx @ update, -Ku])
    Dc = -Kx @ L
    Ac = np.vstack([np.hstack([A @ update, np.zeros((n, m))]) + B @ Cc, Cc])
    Bc = np.vstack([A @ L + B @ Dc, Dc])
    return StateSpace(Ac, Bc, Cc, Dc, SAMPLE_TIME)


def resonance_uncertainty_model(param_set: int, modes: tuple[Mode, ...], sigma: float, dist: DisturbanceModel
                                ) -> AugmentedModel:
    """The design model of ``modes`` as rigid body + resonances in parallel, the resonances' input also driven by a
    white noise of std ``sigma`` [A] per half-sample (as well as the true force noise)."""
    rigid, resonances = plant_of_modes(param_set, modes[:1]), plant_of_modes(param_set, modes[1:]).lifted
    base = augmented(rigid, dist)
    n1, n2, m, q = base.A.shape[0], resonances.num_states, base.B.shape[1], base.G.shape[1]
    A = scipy.linalg.block_diag(base.A, resonances.A)
    B = np.vstack([base.B, resonances.B])
    G = np.zeros((n1 + n2, q + m))
    G[:n1, :q], G[n1:, :m], G[n1:, q:] = base.G, resonances.B, resonances.B
    W = scipy.linalg.block_diag(base.W, sigma ** 2 * np.eye(m))
    C = np.hstack([base.C, resonances.C])
    res_plant = plant_of_modes(param_set, modes[1:])
    mid_C = np.hstack([base.mid_C, res_plant.mid_C])
    return AugmentedModel(A, B, G, W, C, base.V, mid_C, base.mid_D + res_plant.mid_D, base.num_plant_states)


def summary(controller: StateSpace, plants: Sequence[PlantModel], dist: DisturbanceModel) -> dict[str, object]:
    """Stability count and (when stable on all) worst / mean NRPE 3 sigma, worst mid-sample 3 sigma, worst u_0 rms."""
    s: list[LoopScore] = [score(p, dist, controller) for p in plants]
    out: dict[str, object] = {"unstable": sum(not x.stable for x in s), "plants": len(s)}
    if out["unstable"] == 0:
        out.update(nrpe_worst=max(x.nrpe_3sigma for x in s), nrpe_mean=float(np.mean([x.nrpe_3sigma for x in s])),
                   mid_worst=max(x.mid_3sigma for x in s), u_rms_ma=1e3 * max(x.u_rms for x in s))
    return out


def study() -> dict[str, list[dict[str, object]]]:
    dist = disturbance_model(1)
    v1 = [plant_model(1, i) for i in range(30)]
    nominal = augmented(v1[0], dist)
    plain = []
    for own in (0, 19):
        for r_u in (1e3, 100.0, 10.0, 1.0, 0.1):
            c = lqg_controller(augmented(v1[own], dist), LqgWeights(1.0, 1.0, r_u))
            s = score(v1[own], dist, c)
            plain.append({"design_plant": own, "r_u": r_u, "own_nrpe": s.nrpe_3sigma, "own_mid": s.mid_3sigma,
                          "own_u_rms_ma": 1e3 * s.u_rms, **summary(c, v1, dist)})
    rate = [{"r_u": r_u, "r_rate": r_rate,
             **summary(rate_penalised_lqg(nominal, LqgWeights(1.0, 1.0, r_u), r_rate), v1, dist)}
            for r_u in (1e3, 100.0, 10.0) for r_rate in (0.0, 300.0, 1e3, 1e4)]
    modes = variation(1, 0).modes
    uncertain = [{"sigma": sigma, "r_u": r_u,
                  **summary(lqg_controller(resonance_uncertainty_model(1, modes, sigma, dist),
                                           LqgWeights(1.0, 1.0, r_u)), v1, dist)}
                 for sigma in (1e-4, 1e-3, 1e-2) for r_u in (1e3, 100.0, 10.0)]
    return {"plain": plain, "rate_penalised": rate, "resonance_uncertainty": uncertain}


def _cells(row: dict[str, object]) -> str:
    if row["unstable"]:
        return f"unstable on {row['unstable']} | - | - | - | -"
    return (f"stable | {row['nrpe_worst']:.3f} | {row['nrpe_mean']:.3f} | {row['mid_worst']:.3f} | "
            f"{row['u_rms_ma']:.2f}")


def markdown(result: dict[str, list[dict[str, object]]]) -> str:
    """The study as markdown tables (closed form, 30 v1 plants)."""
    head = "| v1 plants | NRPE 3σ worst | mean | mid-sample 3σ worst | u_0 rms worst [mA] |"
    lines = ["Plain LQG (q_sampled = q_mid = 1) of one plant: on its own plant, and over the 30 v1 plants.", "",
             "| design plant | r_u | own NRPE 3σ | own mid-sample 3σ | own u_0 rms [mA] " + head,
             "|---" * 10 + "|"]
    lines += [f"| v1 {r['design_plant']} | {r['r_u']:g} | {r['own_nrpe']:.3f} | {r['own_mid']:.3f} | "
              f"{r['own_u_rms_ma']:.2f} | {_cells(r)} |" for r in result["plain"]]
    lines += ["", "Rate-penalised LQG of the nominal plant (`rate_penalised_lqg`), over the 30 v1 plants.", "",
              "| r_u | r_rate " + head, "|---" * 7 + "|"]
    lines += [f"| {r['r_u']:g} | {r['r_rate']:g} | {_cells(r)} |" for r in result["rate_penalised"]]
    lines += ["", "LQG of the nominal plant with uncertain resonances (`resonance_uncertainty_model`), r_rate 0.", "",
              "| sigma [A] | r_u " + head, "|---" * 7 + "|"]
    lines += [f"| {r['sigma']:g} | {r['r_u']:g} | {_cells(r)} |" for r in result["resonance_uncertainty"]]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="JSON file; the markdown goes beside it (.md)")
    args = parser.parse_args(argv)
    result = study()
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(result, f, indent=1)
    text = markdown(result)
    with open(args.out.rsplit(".", 1)[0] + ".md", "w", encoding="utf-8") as f:
        f.write("<!-- generated by python -m hdd_tools.design.robust_lqg; do not edit -->\n" + text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
