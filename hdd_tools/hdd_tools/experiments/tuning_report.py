"""Verification of tuned gains through the node graph, and the tuning report (docs/tuning.md). No rclpy here.

For each paper scenario (plus inertia -80 %) the tuned params file is run through the nodes, recorded, and scored
from the bag (score_bag); the same config is simulated in process and scored by tuner.score_trajectory; the two must
agree to 1e-9 (they run the same code on the same numbers). The scenarios of ``graph_scenarios`` run as the full
node graph (run_graph: one process per node, the params file read by rcl); the others in composed mode with the loop
topics through the middleware (run_composed(intra_process=False): the same nodes, parameters and messages in one
process). The graph's ~5-8 s of process start-up per run was most of run_tuning.sh's time; composed mode shows
the same agreement at ~1 s per run, and one full graph run per params file shows the file works there.
"""
from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hdd_common.number_format import format_number
from hdd_plant_pkg.factory import make_plant
from hdd_tools.engine.run_config import build_run_config, project_version
from hdd_tools.analysis import table2
from hdd_tools.analysis.scorer import score_bag
from hdd_tools.engine.simulator import simulate
from hdd_tools.experiments.tuner import (DEFAULT_SCENARIOS, SAMPLE_TIME, SCENARIO_SET, TABLE1, UNSETTLED_MS, W_NORM_MAX, W_OS,
                             W_SAT, W_U, TuneResult, score_trajectory)

VERIFY_SCENARIOS = ("sine", "step", "disturbance", "inertia", "inertia_minus")
COMPARED = ("settling_ms", "overshoot_pct", "recovery_ms", "disturbance_peak_pct", "max_abs_u", "energy")
AGREEMENT_TOL = 1e-9
TITLES = {"sine": "sine (2 um, 100 Hz)", "step": "step (1 um)", "disturbance": "disturbance (w_in, impulse at 40 ms)",
          "inertia": "inertia +80 %", "inertia_minus": "inertia -80 % (not in the paper)",
          "step_u1.07": "step (1 um) with u_max = 1.07 V (the paper's RISE-NN max abs u)"}


class AgreementError(AssertionError):
    """In-process and node-graph scores differ."""


def _config(label: str, controller: str, params_files: Sequence[str] = (), overrides: Sequence[str] = ()):
    ts = SCENARIO_SET[label]
    return build_run_config(ts.scenario, controller, list(params_files),
                            [*ts.overrides, f"sample_time:={SAMPLE_TIME!r}", *overrides])


def in_process_scores(label: str, controller: str, params_files: Sequence[str] = (),
                      overrides: Sequence[str] = ()) -> dict[str, float]:
    cfg = _config(label, controller, params_files, overrides)
    with np.errstate(all="ignore"):
        tr = simulate(*cfg.physics())
    return score_trajectory(cfg, tr)


GRAPH = "node graph"
COMPOSED = "composed (DDS)"


def verify(controller: str, params_file: Path, run_root: Path, overrides: Sequence[str] = (), tag: str = "",
           scenarios: Sequence[str] = VERIFY_SCENARIOS, progress: Callable[[str], None] = print,
           timeout: float = 30.0, graph_scenarios: Sequence[str] | None = None) -> dict[str, Any]:
    """Node runs of the tuned params file; {label: {'graph': score, 'in_process': score, 'max_diff': d, 'mode':
    GRAPH or COMPOSED}}. ``graph_scenarios`` (default: all) run through the node graph, the others composed with
    the loop topics through the middleware. Raises AgreementError if a compared metric differs by more than 1e-9
    (NaN must match NaN). ``timeout`` bounds each run's wall time (a run here takes ~2 s), including the wait for
    the recorder to finish by itself."""
    import shutil

    from hdd_tools.rostools.composed import run_composed
    from hdd_tools.rostools.graph_runner import RunFailed, run_graph

    in_graph = set(scenarios if graph_scenarios is None else graph_scenarios)
    out: dict[str, Any] = {}
    for label in scenarios:
        cfg = _config(label, controller, [str(params_file)], overrides)
        run_dir = Path(run_root) / f"{label}_{controller}{tag}"
        mode = GRAPH if label in in_graph else COMPOSED
        t0 = time.monotonic()
        for attempt in (1, 2):  # one retry: a failed run (process died, bag short) says nothing about the gains
            if run_dir.exists():
                shutil.rmtree(run_dir)
            try:
                if mode == GRAPH:
                    result = run_graph(cfg, run_dir, record=True, timeout=timeout)
                else:
                    result = run_composed(cfg, run_dir, record=True, timeout=timeout, intra_process=False,
                                          quiet=True)
                break
            except RunFailed as exc:
                if attempt == 2:
                    raise
                progress(f"  verify {label} {controller}{tag}: run failed ({exc}); retrying once")
        graph = score_bag(result.bag)
        local = in_process_scores(label, controller, [str(params_file)], overrides)
        diffs = []
        for key in COMPARED:
            if key not in local:
                continue
            a, b = float(local[key]), float(graph[key])
            if math.isnan(a) and math.isnan(b):
                diffs.append(0.0)
                continue
            scale = max(1.0, abs(a)) if key == "energy" else 1.0
            diffs.append(abs(a - b) / scale)
            if not abs(a - b) <= AGREEMENT_TOL * scale:
                raise AgreementError(f"{label} {controller}{tag}: {key} in process {a!r} vs node graph {b!r}")
        out[label] = {"graph": graph, "in_process": local, "max_diff": max(diffs), "bag": str(result.bag),
                      "mode": mode}
        progress(f"  verify {label:<13} {controller}{tag}: {mode} {cfg.num_samples} samples in "
                 f"{time.monotonic() - t0:.1f} s, settling {graph['settling_ms']:.4g} ms, overshoot "
                 f"{graph['overshoot_pct']:.4g} %, |in-process - graph| <= {max(diffs):.1e}")
    return out


# ---------------------------------------------------------------------------------------------------------------
# The physical limit


def min_move_time(inertia_error: float = 0.0, target: float = 1e-6, band: float = 0.05,
                  levels: int = 61, u_max: float | None = None) -> dict[str, float]:
    """Lower bounds on the 5 % settling time of a rest-to-rest move with |u| <= u_max, on the sampled LuGre plant
    (commands held over each 50 us sample, no noise):

    * 'reach_ms': full command from t = 0, first sample with q >= (1 - band) target (no gains can enter the band
      earlier);
    * 'rest_to_rest_ms': +u_max for n1 samples, one sample at an intermediate level, then -u_max until the head
      stops: the earliest stop inside the band (min over n1 and the level); plus the frictionless formula
      2 sqrt(M d / u_max)."""

    overrides = [f"inertia_error:={inertia_error!r}", "noise.std:=0.0"]
    if u_max is not None:
        overrides.append(f"u_max:={u_max!r}")
    cfg = build_run_config("step", "pd", overrides=overrides)
    plant_values = cfg.physics()[0]
    u_max = float(plant_values["u_max"])
    te = float(plant_values["sample_time"])
    lo, hi = (1 - band) * target, (1 + band) * target

    p = make_plant(plant_values)
    reach = float("nan")
    for k in range(400):
        p.measure(k)
        if p.last_sample.q >= lo:
            reach = k * te
            break
        p.advance(u_max)
    best = float("nan")
    for n1 in range(1, 60):
        for a in np.linspace(-u_max, u_max, levels):
            p = make_plant(plant_values)
            cmds = [u_max] * n1 + [float(a)]
            k = 0
            for u in cmds:
                p.measure(k)
                p.advance(u)
                k += 1
            while p.state[1] > 0 and k < 400:
                p.measure(k)
                p.advance(-u_max)
                k += 1
            q = p.state[0]
            if lo < q < hi and (math.isnan(best) or k * te < best):
                best = k * te
    mass = float(plant_values["inertia"]) * (1 + inertia_error)
    return {"reach_ms": reach * 1e3, "rest_to_rest_ms": best * 1e3,
            "frictionless_ms": 2e3 * math.sqrt(mass * (1 - band) * target / u_max), "mass": mass, "u_max": u_max}


# ---------------------------------------------------------------------------------------------------------------
# The report


def _fmt(v: Any) -> str:
    return format_number(v, 3, plain_from=1000)


def _verdict(value: float | None, paper: float | None) -> str:
    """'met' when value <= paper (every Table 2 metric is lower-is-better); else 'missed by +x (+y %)'."""
    if paper is None or value is None:
        return "-"
    if not math.isfinite(value):
        return "missed (never settles)"
    if table2.met(value, paper):
        return "met"
    return f"missed by +{_fmt(value - paper)} (+{100 * (value - paper) / paper:.0f} %)"


def _cell(label: str, controller: str, row: table2.Row) -> table2.Cell | None:
    """The Table 2 cell of a verification scenario (None for one beyond the paper)."""
    scenario = SCENARIO_SET[label].scenario if label != "inertia_minus" else None
    paper = table2.paper_value(scenario, controller, row) if scenario else None
    return table2.Cell(scenario, controller, row, paper) if scenario and paper is not None else None


def _rows(label: str) -> tuple[table2.Row, ...]:
    return table2.rows_of(SCENARIO_SET[label].scenario if label != "inertia_minus" else "inertia_minus")


def summary_lines(table1: dict[str, dict[str, Any]], verified: dict[str, dict[str, Any]]) -> list[str]:
    lines = []
    for c, name in (("rise_nn", "RISE-NN"), ("pd", "PD")):
        counts = {"t1": 0, "tu": 0, "n": 0}
        missed, left_out = [], []
        for label in VERIFY_SCENARIOS:
            for row in _rows(label):
                cell = _cell(label, c, row)
                if cell is None:
                    continue
                if not cell.can_fail:
                    left_out.append(f"{label} {row.label.split(' [')[0]}")
                    continue
                counts["n"] += 1
                counts["t1"] += table2.met(row.ours(table1[c][label]), cell.paper)
                v = row.ours(verified[c][label]["graph"])
                if table2.met(v, cell.paper):
                    counts["tu"] += 1
                else:
                    missed.append(f"{label} {row.label.split(' [')[0]} ({_fmt(v)} vs {_fmt(cell.paper)})")
        lines.append(f"- {name}: of the {counts['n']} Table 2 cells it could fail, met with the Table 1 gains "
                     f"{counts['t1']}/{counts['n']}, with the tuned gains {counts['tu']}/{counts['n']}; still missed: "
                     + ("; ".join(missed) or "none") + ". Left out: " + (", ".join(left_out) or "none")
                     + (f" (the paper's value is u_max = {table2.PAPER_U_MAX:g} V, which every run meets)"
                        if left_out else "") + ".")
    return lines


def _gain_table(results: dict[str, TuneResult]) -> list[str]:
    lines = ["| controller | gain | Table 1 (+ NN defaults) | tuned |", "|---|---|---|---|"]
    for c, r in results.items():
        for name, v in r.gains.items():
            lines.append(f"| {c} | `{name}` | {TABLE1[c][name]:.4g} | {v:.4g} |")
        lines.append(f"| {c} | cost J | {r.baseline_cost:.4g} | {r.cost:.4g} |")
    return lines


def write_report(path: Path, command: str, results: dict[str, TuneResult], table1: dict[str, dict[str, Any]],
                 verified: dict[str, dict[str, Any]], nn_off: dict[str, Any], bounds: dict[str, dict[str, float]],
                 minima: dict[str, dict[str, Any]], method_note: str, wall_time: float,
                 breakdown: dict[str, dict[str, Any]], extra_note: str = "", version: str | None = None) -> Path:
    """docs/tuning.md: cost, method, gains, the three-way tables with met/missed, NN contribution, limits.
    ``version``: the project version the run started from (default: now; run_tuning takes it before it writes the
    tuned files, which would make the tree dirty)."""
    L: list[str] = []
    L += ["# Automatic gain tuning", "",
          f"Made by `{command}` at project version `{version or project_version()}`: tuning and node verification in "
          f"{wall_time:.0f} s on this 2-core machine. All runs at Te = 50 us (controller sampled, the realistic "
          "case); the tuned gains are in `hdd_tools/config/tuned_pd.yaml` and `hdd_tools/config/tuned_rise_nn.yaml`"
          " (use: `python bringup_scripts/run_scenario.py --scenario step --params-file "
          "hdd_tools/config/tuned_rise_nn.yaml`).", "",
          "## Summary", "", *summary_lines(table1, verified), "",
          "## Cost", "",
          "In-process simulator (`hdd_tools/hdd_tools/experiments/tuner.py`), search in log10 of each gain, cost summed over the "
          f"scenarios {', '.join(DEFAULT_SCENARIOS)} (windows "
          + ", ".join(f"{s} {SCENARIO_SET[s].tune_samples * SAMPLE_TIME * 1e3:g} ms" for s in DEFAULT_SCENARIOS)
          + "), each term in ms:", "",
          "    J = sum_s [ T_s + W_OS OS_s + W_SAT f_sat,s + W_U mean|u|_s ] + P_weights", "",
          "- T_s: 5 % settling time (step, inertia +-80 %), recovery time after the impulse (disturbance), time after "
          "which |e1| < 5 % of A (sine): the scorer's definitions, computed from the trajectory "
          "(`tuner.score_trajectory`, checked against `score_bag` below).",
          f"- OS_s: overshoot in % (disturbance: peak head deviation after the impulse; sine: peak |e1| after the "
          f"first period, % of A), W_OS = {W_OS} ms/%.",
          f"- f_sat: fraction of samples at |u| = 3 V (the saturation is in the loop), W_SAT = {W_SAT} ms; "
          f"W_U = {W_U} ms/V of mean |u| (energy weight).",
          f"- Stability: a run not settled by the end of its window, or not finite, costs {UNSETTLED_MS:g} ms + "
          "10 ms x log10(1 + late peak error / band) in place of T_s.",
          f"- Bounded NN weights: 100 ms x (max|W| / {W_NORM_MAX:g} - 1) above max|W| = {W_NORM_MAX:g}; gains the "
          "controller rejects (Te K kappa >= 1) cost 1e4.", "",
          "## Method", "", method_note, "",
          "## Gains", "", *_gain_table(results), ""]
    for r in results.values():
        L.append(f"- {r.controller}: {r.method}, seed {r.seed}, DE maxiter {r.maxiter}, {r.iterations} progress lines "
                 f"(DE generations + Nelder-Mead iterations), {r.nfev} evaluations, "
                 f"{r.wall_time:.0f} s.")
    L += ["", "Cost terms per scenario, tuned gains (tuning windows):", "",
          "| controller | " + " | ".join(DEFAULT_SCENARIOS) + " |", "|---" * (len(DEFAULT_SCENARIOS) + 1) + "|"]
    for c, per in breakdown.items():
        L.append(f"| {c} | " + " | ".join(f"{per[s]['total']:.3g}" for s in DEFAULT_SCENARIOS) + " |")
    L += ["", "## Paper vs Table 1 gains vs tuned (Table 2 cells)", "",
          "'Table 1' = the study's configuration (scenario files: Table 1 step gains, sine gains on the sine run); "
          "'tuned' = the tuned params file on every scenario, run by the nodes (see 'In-process vs node graph' "
          "for which runs were the full graph) and scored from the bag. "
          "'met' means <= the paper's value (every Table 2 metric is lower-is-better); a max abs u cell whose paper "
          "value is the actuator limit u_max cannot be missed and is not counted. E is sum |u_k| over our "
          "whole run (30-60 ms, see docs/paper-readings.md), so its comparison with the paper's unknown window "
          "is indicative only. Our sine overshoot is the tracking error after the first period (the paper does "
          "not define it).", ""]
    for c, name in (("rise_nn", "RISE-NN"), ("pd", "PD")):
        L += [f"### {name}", ""]
        head = "| scenario | metric | paper | Table 1 | Table 1 vs paper | tuned | tuned vs paper |"
        sep = "|---|---|---|---|---|---|---|"
        if c == "rise_nn":
            head += " tuned, NN off |"
            sep += "---|"
        L += [head, sep]
        for label in VERIFY_SCENARIOS:
            for row in _rows(label):
                cell = _cell(label, c, row)
                paper = cell.paper if cell else None
                t1, tu = row.ours(table1[c][label]), row.ours(verified[c][label]["graph"])
                v1, vu = _verdict(t1, paper), _verdict(tu, paper)
                if cell is not None and not cell.can_fail:
                    v1 = vu = "(cannot fail: paper = u_max)"
                cells = [TITLES[label], row.label, _fmt(paper), _fmt(t1), v1, _fmt(tu), vu]
                if c == "rise_nn":
                    cells.append(_fmt(row.ours(nn_off[label]["graph"])))
                L.append("| " + " | ".join(cells) + " |")
        L.append("")
    L += ["## In-process vs node graph", "",
          "Every tuned run above was also simulated in process and scored by `tuner.score_trajectory`; the "
          "largest difference over settling, overshoot, recovery, peak, max|u| and E (relative for E) was (in "
          f"brackets how the nodes ran: [g] {GRAPH}, one process per node reading the params file; [c] "
          f"{COMPOSED}, the same nodes in one process, loop topics through the middleware):", "",
          "| run | " + " | ".join(VERIFY_SCENARIOS) + " |", "|---" * (len(VERIFY_SCENARIOS) + 1) + "|"]
    for tag, per in (("PD tuned", verified["pd"]), ("RISE-NN tuned", verified["rise_nn"]),
                     ("RISE tuned, NN off", nn_off)):
        L.append(f"| {tag} | " + " | ".join(
            f"{per[s]['max_diff']:.1e} [{'g' if per[s].get('mode', GRAPH) == GRAPH else 'c'}]"
            for s in VERIFY_SCENARIOS) + " |")
    L += ["", f"(asserted <= {AGREEMENT_TOL:g}: the nodes and the simulator run the same modules on the same "
          "numbers.)", ""]
    L += ["## Claims the tuned gains miss: can any gains meet them?", "",
          "For each settling/recovery claim the all-scenario tuned gains miss, the tuner was run again on that "
          "scenario alone (same cost, same method and seed, `--maxiter-minima` generations): 'minimum found' is "
          "the best it reached, scored over the full run in process, with the price paid in the other cells.", "",
          "| controller | scenario | claim | paper | tuned (all scenarios) | minimum found (this scenario only) | "
          "verdict | gains of that minimum |", "|---|---|---|---|---|---|---|---|"]
    for m in minima.values():
        verdict = ("met by gains tuned for this scenario alone" if math.isfinite(m["minimum"])
                   and float(f"{m['minimum']:.3g}") <= m["paper"] else
                   f"no gains found: minimum {_fmt(m['minimum'])} ms")
        L.append(f"| {m['controller']} | {TITLES[m['label']]} | {m['metric']} | {_fmt(m['paper'])} | "
                 f"{_fmt(m['tuned'])} | {_fmt(m['minimum'])} (overshoot {_fmt(m['overshoot'])} %, max abs u "
                 f"{_fmt(m['max_abs_u'])} V) | {verdict} | " + ", ".join(
                     f"{k.split('.')[-1]}={v:.3g}" for k, v in m["gains"].items()) + " |")
    if not minima:
        L.append("| - | - | - | - | - | - | - | - |")
    L += ["", "Physical limits (sampled LuGre plant, |u| <= u_max, commands held over each 50 us sample, computed by "
          "`tuning_report.min_move_time`):", "",
          "| plant | M | u_max | frictionless 2 sqrt(M d/u_max), d = 0.95 um | first entry into the 5 % band at full "
          "command | fastest rest-to-rest stop inside the band (bang-bang, one intermediate sample) |",
          "|---|---|---|---|---|---|"]
    for label, b in bounds.items():
        L.append(f"| {TITLES[label]} | {b['mass']:g} | {b['u_max']:g} V | {b['frictionless_ms']:.3g} ms | "
                 f"{b['reach_ms']:.3g} ms | "
                 f"{b['rest_to_rest_ms']:.3g} ms |")
    L += ["", LIMITS_NOTE, ""]
    if extra_note:
        L += [extra_note, ""]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(L) + "\n", encoding="utf-8")
    return path


LIMITS_NOTE = (
    "What limits the settling times. (1) The actuator: with |u| <= 3 V no gains can bring the head into the 5 % "
    "band before the 'first entry' column, nor stop it there before the 'rest-to-rest' column (1.15 ms at "
    "M = 1, 1.55 ms at M = 1.8): the paper's 2.33 ms and 5.6 ms are not excluded by saturation alone. (2) The "
    "LuGre presliding spring: s0 = 1e5 N/m and fs/s0 = 15 um of bristle deflection, so the whole 1 um move "
    "happens in presliding, where friction acts as a spring (s0 z = 0.1 N at 1 um, the holding command the "
    "controller must build, RISE through its integral) and a damper (s1 = 316 N s/m, M/s1 = 3.2 ms). (3) The "
    "50 us sampling: gains large enough to build the holding force fast leave the sampled loop's stability "
    "margin (e.g. ks = a1 = 3e4 diverges on the step, `tests/unit/test_tuner.py`), and the sine gains of "
    "Table 1 are already past it. (4) One gain set for every scenario: the cost sums five scenarios, so the "
    "tuned set trades the step against the inertia +-80 %, disturbance and sine runs (the table above says "
    "what a gain set tuned for the step alone reaches). (5) The command level: the tuned sets touch 3 V for a few "
    "samples (J weighs saturation lightly, 10 ms per unit fraction of saturated samples), which is why their "
    "max abs u cells miss the paper's 1.07-1.5 V; the 'u_max = 1.07 V' rows show what is reachable at the paper's "
    "command level, where the frictionless bound alone is 1.88 ms.")
