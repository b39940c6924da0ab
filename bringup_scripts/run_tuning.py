#!/usr/bin/env python3
"""Tune PD and RISE-NN gains in process (scipy differential evolution + Nelder-Mead polish, Te = 50 us), write the tuned params files
(hdd_tools/config/tuned_pd.yaml, tuned_rise_nn.yaml), verify them through the nodes on every paper scenario (the
full node graph on --graph-scenarios, composed mode with the loop topics through the middleware on the others; bags
scored by the scorer, in-process and node numbers asserted equal to 1e-9) and write docs/tuning.md.

    bash bringup_scripts/run_tuning.sh                       # default budget: < 10 min on 2 cores
    bash bringup_scripts/run_tuning.sh --seed 2 --maxiter-rise 40
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

from hdd_tools.rostools.graph_runner import RunFailed
from hdd_tools.rostools.ros_domain import ensure_own_domain
from hdd_tools.engine.run_config import ConfigError, project_version
from hdd_tools.analysis.scorer import PAPER_TABLE2
from hdd_tools.experiments.tuner import DEFAULT_SCENARIOS, METHODS, SCENARIO_SET, evaluate, gain_overrides, tune, write_params
from hdd_tools.experiments.tuning_report import (AgreementError, VERIFY_SCENARIOS, in_process_scores, min_move_time, verify,
                                     write_report)

REPO = Path(__file__).resolve().parent.parent

METHOD_NOTE = (
    "Measured on the RISE-NN cost (7 gains, in process, `python -m hdd_tools.experiments.tuner --controller rise_nn "
    "--method M ...`, seed 1, this machine):\n\n"
    "| method | evaluations | wall time | J (Table 1: 41.83) |\n|---|---|---|---|\n"
    "| Nelder-Mead from Table 1, log space (`--method nelder-mead --maxiter 450`) | 511 (converged at 287) "
    "| 152 s (1 core) | 15.17 |\n"
    "| differential evolution, popsize 6 x 7, 12 generations (`--method de --maxiter 12`) | 546 | 148 s (1 core) "
    "| 15.62 |\n"
    "| DE 12 generations, then Nelder-Mead polish (`--method de+nm --maxiter 12 --workers 2`) | 824 | 163 s "
    "(2 cores for DE) | 15.15 |\n\n"
    "Nelder-Mead converges fast but stops in the basin of its start (its simplex collapses on the plateaus of "
    "a cost made of settling times, which move in 50 us steps: 450 allowed iterations, converged after 149); "
    "DE explores the whole box (it found a different region, b1 ~ 20 instead of 0.7, of equal cost) but is "
    "slow to refine. The default is therefore `de+nm`: scipy.optimize.differential_evolution (seeded, "
    "`updating='deferred'` so a generation is evaluated on both cores and the result does not depend on the "
    "number of workers, Latin-hypercube population with Table 1 as one member, no polish) for the global "
    "search, then scipy's bounded Nelder-Mead from the DE best. That NM alone lands within 0.02 of the hybrid "
    "says the optimum of this cost is broad and near 15.15: the remaining cost is set by the plant (see the "
    "last section), not by the search.")


def nn_contribution(params_file: Path, gains: dict[str, float]) -> str:
    """How much of the command the NN supplies with the tuned gains (in process, full runs), vs the NN defaults."""
    import numpy as np

    from hdd_tools.engine.simulator import simulate
    from hdd_tools.experiments.tuning_report import _config

    rows = ["What the NN contributes with the tuned gains (in process, full runs; F_hat = NN output, u = command, "
            "at the end of the run; 'NN off' column above: same gains with `nn.enabled:=false`):", "",
            "| scenario | F_hat end [V] | u end [V] | F_hat / u | max abs F_hat [V] | max abs W |", "|---|---|---|---|---|---|"]
    for label in ("step", "inertia", "disturbance", "sine"):
        tr = simulate(*_config(label, "rise_nn", [str(params_file)]).physics())
        rows.append(f"| {label} | {tr.nn_output[-1]:.3g} | {tr.u[-1]:.3g} | "
                    f"{tr.nn_output[-1] / tr.u[-1] if tr.u[-1] else float('nan'):.2g} | "
                    f"{np.max(np.abs(tr.nn_output)):.3g} | {np.max(tr.weight_norm):.3g} |")
    rows += ["", f"(tuned nn.K = {gains['nn.K']:.3g}, nn.kappa = {gains['nn.kappa']:.3g}, nn.width = "
             f"{gains['nn.width']:.3g}.)"]
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--method", choices=METHODS, default="de+nm")
    parser.add_argument("--maxiter-pd", type=int, default=10, help="DE generations for PD (%(default)s)")
    parser.add_argument("--maxiter-rise", type=int, default=12, help="DE generations for RISE-NN (%(default)s)")
    parser.add_argument("--polish-iter", type=int, default=150, help="Nelder-Mead iterations after DE (de+nm)")
    parser.add_argument("--maxiter-minima", type=int, default=8,
                        help="generations of each single-scenario search for a missed claim (0: skip)")
    parser.add_argument("--popsize", type=int, default=6)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--config-dir", default=str(REPO / "hdd_tools" / "config"))
    parser.add_argument("--out", default=str(REPO / "output" / "tuning"), help="runs and results.json")
    parser.add_argument("--report", default=str(REPO / "docs" / "tuning.md"))
    parser.add_argument("--graph-scenarios", nargs="*", default=["disturbance"], choices=VERIFY_SCENARIOS,
                        metavar="SCENARIO", help="verified through the full node graph (the others in composed "
                        "mode, loop topics through the middleware; default: %(default)s)")
    args = parser.parse_args(argv)
    ensure_own_domain("run_tuning")
    command = "bash bringup_scripts/run_tuning.sh" + ("".join(f" {a}" for a in (argv or sys.argv[1:])))
    version = project_version()  # before the tuned files are written (which would make the tree dirty)
    t_start = time.monotonic()
    out = Path(args.out)
    try:
        results, files = {}, {}
        for controller, maxiter in (("pd", args.maxiter_pd), ("rise_nn", args.maxiter_rise)):
            r = tune(controller, args.method, args.seed, maxiter, args.popsize, DEFAULT_SCENARIOS, args.workers,
                     polish_iter=args.polish_iter)
            results[controller] = r
            files[controller] = write_params(r, Path(args.config_dir) / f"tuned_{controller}.yaml", command)
            print(f"wrote {files[controller]}")
        print("Table 1 gains, in process (scenario files):")
        table1 = {c: {s: in_process_scores(s, c) for s in VERIFY_SCENARIOS} for c in results}
        print("verification through the nodes:")
        # One full node-graph run per params file (its nodes read it through rcl), the rest composed: the same nodes
        # and the same agreement, without ~5-8 s of process start-up per run.
        graph = args.graph_scenarios
        verified = {c: verify(c, files[c], out / "runs", graph_scenarios=graph) for c in results}
        nn_off = verify("rise_nn", files["rise_nn"], out / "runs", ["nn.enabled:=false"], "_nn_off",
                        graph_scenarios=())
        breakdown = {c: evaluate(c, r.gains)["scenarios"] for c, r in results.items()}
        nn_note = nn_contribution(files["rise_nn"], results["rise_nn"].gains)
        minima = {}
        if args.maxiter_minima > 0:
            for c in results:
                for label in ("step", "inertia", "disturbance", "sine"):
                    key = "recovery_ms" if label == "disturbance" else "settling_ms"
                    paper = PAPER_TABLE2[label][c][key]
                    tuned = verified[c][label]["graph"][key]
                    if math.isfinite(tuned) and float(f"{tuned:.3g}") <= paper:
                        continue
                    print(f"{c} misses {label} {key} ({tuned:.3g} vs paper {paper:g}): searching {label} alone")
                    m = tune(c, args.method, args.seed, args.maxiter_minima, args.popsize, [label], args.workers,
                             polish_iter=min(args.polish_iter, 60))
                    s = in_process_scores(label, c, overrides=gain_overrides(m.gains))
                    minima[f"{c}/{label}"] = {
                        "controller": c, "label": label, "metric": key.replace("_ms", " [ms]"), "paper": paper,
                        "tuned": tuned, "minimum": s[key],
                        "overshoot": s["disturbance_peak_pct" if label == "disturbance" else "overshoot_pct"],
                        "max_abs_u": s["max_abs_u"], "gains": m.gains}
            # The paper's RISE-NN step also stays at |u| <= 1.07 V: both claims at once, the limit enforced by u_max.
            label = "step_u1.07"
            print("rise_nn: step with |u| <= 1.07 V (settling 2.33 ms and max |u| 1.07 V together): searching")
            m = tune("rise_nn", args.method, args.seed, args.maxiter_minima, args.popsize, [label], args.workers,
                     polish_iter=min(args.polish_iter, 60))
            s = in_process_scores(label, "rise_nn", overrides=gain_overrides(m.gains))
            minima[f"rise_nn/{label}"] = {
                "controller": "rise_nn", "label": label, "metric": "settling [ms]", "paper": 2.33,
                "tuned": verified["rise_nn"]["step"]["graph"]["settling_ms"], "minimum": s["settling_ms"],
                "overshoot": s["overshoot_pct"], "max_abs_u": s["max_abs_u"], "gains": m.gains}
        print("physical limits of the move (sampled LuGre plant):")
        bounds = {label: min_move_time(err, levels=31) for label, err in
                  (("step", 0.0), ("inertia", 0.8), ("inertia_minus", -0.8))}
        bounds["step_u1.07"] = min_move_time(0.0, u_max=1.07, levels=31)
        print("  " + json.dumps(bounds))
    except (ConfigError, RunFailed, AgreementError) as exc:
        print(f"run_tuning: FAILED: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("run_tuning: interrupted; every process stopped", file=sys.stderr)
        return 130
    wall = time.monotonic() - t_start
    report = write_report(Path(args.report), command, results, table1, verified, nn_off, bounds, minima, METHOD_NOTE,
                          wall, breakdown, nn_note, version)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps({
        "command": command, "version": version, "wall_time_s": wall,
        "tuned": {c: {"gains": r.gains, "cost": r.cost, "baseline_cost": r.baseline_cost, "nfev": r.nfev,
                      "history": r.history} for c, r in results.items()},
        "table1": table1, "verified": {c: {s: v["graph"] for s, v in per.items()} for c, per in verified.items()},
        "nn_off": {s: v["graph"] for s, v in nn_off.items()}, "minima": minima, "bounds": bounds,
        "scenarios": {s: SCENARIO_SET[s].__dict__ for s in DEFAULT_SCENARIOS},
    }, indent=1, default=str))
    print(f"tuning + verification in {wall:.0f} s; report: {report}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
