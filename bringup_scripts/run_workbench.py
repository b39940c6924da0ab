#!/usr/bin/env python3
"""The servo engineer's workbench on the HDD benchmark: writes the designed controllers, scores them beside the
benchmark's baseline through the engine on every v1 and v2 plant (the benchmark study's runs and scores, plus the
mid-sample true position error), the per-variation H2 limit, the PES spectra and the loop shapes; then the
frequency responses measured through the node graph (run_frequency_response.py, docs/results/frequency_response/).

    python bringup_scripts/run_workbench.py                       # docs/results/workbench/, 1000 revolutions
    python bringup_scripts/run_workbench.py --revolutions 100 --out /tmp/wb --no-frequency-response
"""
from __future__ import annotations

import argparse
import math
import os

# The closed-form scores solve many small (~100-state) systems: BLAS threads only contend for the cores
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from hdd_common.lti import StateSpace
from hdd_controller_pkg.benchmark_baseline import baseline_controller, error_to_command
from hdd_controller_pkg.controllers import make_controller
from hdd_controller_pkg.state_space import load_law, save_law, to_pes_controller
from hdd_plant_pkg.benchmark import (SAMPLE_TIME, SECTORS_PER_REVOLUTION, TRACK_PITCH,
                                     benchmark_run, num_variations)
from hdd_plant_pkg.benchmark.disturbances import rro_revolution
from hdd_plant_pkg.benchmark.parameter_sets import DISTURBANCE_SETS
from hdd_plant_pkg.factory import make_plant
from hdd_tools.analysis.closed_loop import closed_loop, score, sensitivity
from hdd_tools.analysis.frequency_response import from_input_excitation
from hdd_tools.analysis.mid_sample import mid_sample_error
from hdd_tools.analysis.pes_spectrum import pes_spectrum
from hdd_tools.design.designs import DESCRIPTIONS, write_designs
from hdd_tools.design.lqg import h2_limit_percent
from hdd_tools.design.models import augmented, disturbance_model, plant_model
from hdd_tools.engine.benchmark_runs import run_benchmark_series
from hdd_tools.experiments.benchmark_study import UNSTABLE_PES_TRACKS, controller_values, plant_values
from hdd_tools.analysis.pes import position_error_tracks, score_pes, transient_samples
from hdd_tools.analysis.scorer import score_bag
from hdd_tools.bag import read_series
from hdd_tools.engine.run_config import build_run_config
from hdd_tools.rostools.graph_runner import run_graph

BASELINE = "benchmark_baseline"
BATCH = 10


def controllers(paths: dict[str, str]) -> dict[str, tuple[dict[str, object], object]]:
    """name -> (controller parameter values, the controller PES -> u as a StateSpace)."""
    out = {BASELINE: (controller_values(BASELINE), baseline_controller(SAMPLE_TIME))}
    for name, path in paths.items():
        out[name] = ({**controller_values(BASELINE), "controller_type": "state_space", "state_space.file": path},
                     to_pes_controller(load_law(path, SAMPLE_TIME).model))
    return out


def score_set(param_set: int, ctrl: dict, revolutions: int, seed: int, workers: int, keep: int = 0) -> dict:
    """Per controller: per-variation engine scores (None: unstable), mid-sample 3 sigma, the kept PES."""
    n = revolutions * SECTORS_PER_REVOLUTION
    skip = transient_samples(SAMPLE_TIME)
    variations = list(range(num_variations(param_set)))
    results = {}
    for name, (cv, model) in ctrl.items():
        rows, kept, worst_replay = [], None, 0.0
        for lo in range(0, len(variations), BATCH):
            chunk = variations[lo:lo + BATCH]
            runs = [(plant_values("all", v, param_set, seed, n), cv) for v in chunk]
            bt = run_benchmark_series(runs, workers=workers)
            for i, v in enumerate(chunk):
                pes = position_error_tracks(bt.y[i], bt.qd[i], TRACK_PITCH)
                if bt.diverged_at[i] >= 0 or not np.all(np.isfinite(pes)) or np.max(np.abs(pes)) >= UNSTABLE_PES_TRACKS:
                    rows.append(None)
                    continue
                s = score_pes(pes, SECTORS_PER_REVOLUTION, skip)
                bench = {k: x for k, x in runs[i][0].items() if k.startswith("benchmark.")}
                mid = mid_sample_error(benchmark_run(bench, n=n), pes, model)
                worst_replay = max(worst_replay, mid.replay_error)
                m = score_pes(mid.error, SECTORS_PER_REVOLUTION, skip)
                rows.append((s.nrpe_3sigma, s.rpe_pp, m.nrpe_3sigma))
                if v == keep:
                    kept = pes
        results[name] = {"rows": rows, "pes": kept, "replay": worst_replay}
        print(f"  v{param_set} {name}: done (replay of the recorded PES within {worst_replay:.2e} track)",
              flush=True)
    return results


def through_nodes(path: str, variation: int, revolutions: int, seed: int, run_dir: str) -> dict:
    """One design's state-space file through the node graph (plant, controller, recorder as processes) on v1
    ``variation``, the bag scored as ``scorer --pes`` does, against the engine's run of the same values."""
    n = revolutions * SECTORS_PER_REVOLUTION
    values = {**plant_values("all", variation, 1, seed, n), "controller_type": "state_space",
              "state_space.file": path}
    overrides = [f"{k}:={str(v).lower() if isinstance(v, bool) else v}" for k, v in values.items()
                 if k != "controller_type"]
    cfg = build_run_config("benchmark", "state_space", overrides=overrides)
    start = time.monotonic()
    result = run_graph(cfg, Path(run_dir), record=True, timeout=max(600.0, n / 50.0))
    seconds = time.monotonic() - start
    nodes = score_bag(result.bag, pes=True)["pes"]
    y_bag = read_series(result.bag, ["/hdd/measurement"])["/hdd/measurement"]["y"]
    engine = run_benchmark_series([cfg.physics()], workers=1)
    skip = transient_samples(SAMPLE_TIME)
    eng = score_pes(position_error_tracks(engine.y[0], engine.qd[0], TRACK_PITCH), SECTORS_PER_REVOLUTION, skip)
    return {"nrpe": float(nodes["nrpe_3sigma_percent_track"]), "rpe": float(nodes["rpe_pp_percent_track"]), "engine_nrpe": eng.nrpe_3sigma,
            "engine_rpe": eng.rpe_pp, "equal": bool(np.array_equal(y_bag, engine.y[0])),
            "max_diff": float(np.max(np.abs(y_bag - engine.y[0]))) / TRACK_PITCH, "seconds": seconds}


def fmt(x: float) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.3f}"


def summary_table(res1: dict, res2: dict, closed: dict, h2: dict) -> str:
    head = ("| controller | set | stable | NRPE 3σ mean | NRPE 3σ worst | RPE p-p mean | RPE p-p worst | "
            "mid-sample 3σ mean | mid-sample 3σ worst | closed-form NRPE 3σ worst | u_0 rms [mA] (nominal) |")
    lines = [head, "|" + "---|" * 11]
    for ps, res in ((1, res1), (2, res2)):
        for name, r in res.items():
            ok = [x for x in r["rows"] if x is not None]
            stable = f"{len(ok)}/{len(r['rows'])}"
            cf = closed[(ps, name)]
            cf_worst = max(s.nrpe_3sigma for s in cf)
            if len(ok) < len(r["rows"]):
                lines.append(f"| {name} | v{ps} | {stable} | unstable on "
                             f"{[i for i, x in enumerate(r['rows']) if x is None]} | - | - | - | - | - | "
                             f"{fmt(cf_worst)} | {fmt(1e3 * cf[0].u_rms)} |")
                continue
            a = np.array(ok)
            lines.append(f"| {name} | v{ps} | {stable} | {fmt(a[:, 0].mean())} | {fmt(a[:, 0].max())} | "
                         f"{fmt(a[:, 1].mean())} | {fmt(a[:, 1].max())} | {fmt(a[:, 2].mean())} | "
                         f"{fmt(a[:, 2].max())} | {fmt(cf_worst)} | {fmt(1e3 * cf[0].u_rms)} |")
        lim = np.array(h2[ps])
        lines.append(f"| H2 limit (design.lqg.h2_limit_percent) | v{ps} | - | {fmt(lim.mean())} | {fmt(lim.max())} "
                     "| - | - | - | - | - | - |")
    return "\n".join(lines) + "\n"


def per_variation_table(res1: dict, h2: list[float]) -> str:
    names = list(res1)
    lines = ["| variation | H2 limit | " + " | ".join(f"{n} NRPE / RPE / mid" for n in names) + " |",
             "|" + "---|" * (2 + len(names))]
    for v in range(len(h2)):
        cells = []
        for n in names:
            x = res1[n]["rows"][v]
            cells.append("unstable" if x is None else f"{x[0]:.2f} / {x[1]:.2f} / {x[2]:.2f}")
        lines.append(f"| {v} | {h2[v]:.2f} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def finish_grid(fig: plt.Figure, axes: np.ndarray, path: str) -> None:
    """A 2 x 2 figure of frequency plots: grid and legend on each, frequency labels on the bottom row, saved."""
    for ax in axes.ravel():
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    for ax in axes[1]:
        ax.set_xlabel("frequency [Hz]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def spectra_figure(res1: dict, path: str) -> None:
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), sharex="col")
    skip = transient_samples(SAMPLE_TIME)
    for name, r in res1.items():
        if r["pes"] is None:
            continue
        sp = pes_spectrum(100.0 * r["pes"], SAMPLE_TIME, SECTORS_PER_REVOLUTION, skip)
        axes[0, 0].semilogy(sp.nrpe_frequency, sp.nrpe_psd, lw=0.8, label=name)
        axes[1, 0].plot(sp.nrpe_frequency, sp.nrpe_cumulative_3sigma, lw=1.2,
                        label=f"{name} ({sp.nrpe_cumulative_3sigma[-1]:.2f})")
        axes[0, 1].semilogy(sp.rpe_frequency[1:], sp.rpe_power[1:], ".", ms=3, label=name)
        axes[1, 1].plot(sp.rpe_frequency, sp.rpe_cumulative_3sigma, lw=1.2,
                        label=f"{name} ({sp.rpe_cumulative_3sigma[-1]:.2f})")
    axes[0, 0].set_title("NRPE power spectral density, nominal v1 plant")
    axes[0, 0].set_ylabel("[(%TP)² / Hz]")
    axes[1, 0].set_title("NRPE cumulative 3σ")
    axes[1, 0].set_ylabel("[%TP]")
    axes[0, 1].set_title("RPE power per spindle harmonic")
    axes[0, 1].set_ylabel("[(%TP)²]")
    axes[1, 1].set_title("RPE cumulative 3σ")
    axes[1, 1].set_ylabel("[%TP]")
    finish_grid(fig, axes, path)


def loop_figure(ctrl: dict, path: str) -> None:
    """Closed-form loop shapes on the nominal v1 plant: |C| (u_0 from the PES), the equivalent open loop
    L = 1/S - 1 at Ts, |S| with its peak and the 0 dB crossing of |S| (bandwidth)."""
    f = np.logspace(1, math.log10(0.5 / SAMPLE_TIME) - 0.001, 800)
    d, p = disturbance_model(1), plant_model(1, 0)
    z = np.exp(2j * math.pi * f * SAMPLE_TIME)
    fig, axes = plt.subplots(2, 2, figsize=(12, 8), sharex=True)
    for name, (_, c) in ctrl.items():
        S = sensitivity(closed_loop(p, d, c), f, SAMPLE_TIME)
        L = 1.0 / S - 1.0
        Cf = np.array([(c.C[0] @ np.linalg.solve(zi * np.eye(c.num_states) - c.A, c.B[:, 0]) + c.D[0, 0])
                       for zi in z])
        peak = int(np.argmax(np.abs(S)))
        above = np.flatnonzero(np.abs(S) >= 1.0)
        bw = f[above[0]] if above.size else math.nan
        axes[0, 0].loglog(f, np.abs(Cf), lw=1, label=name)
        axes[0, 1].semilogx(f, 20 * np.log10(np.abs(L)), lw=1, label=name)
        axes[1, 1].semilogx(f, np.degrees(np.angle(L)), lw=0.8, label=name)
        axes[1, 0].semilogx(f, 20 * np.log10(np.abs(S)), lw=1,
                            label=f"{name}: peak {20 * np.log10(abs(S[peak])):.1f} dB at {f[peak]:.0f} Hz, "
                                  f"|S| = 0 dB at {bw:.0f} Hz")
    axes[0, 0].set_title("|C|: PES [track] -> u_0 [A]")
    axes[0, 1].set_title("|L| = |1/S - 1| [dB] (equivalent single-rate loop)")
    axes[1, 1].set_title("phase of L [deg]")
    axes[1, 0].set_title("|S| = error rejection [dB], nominal v1 plant")
    finish_grid(fig, axes, path)


def variation_figure(res1: dict, h2: list[float], path: str) -> None:
    fig, ax = plt.subplots(figsize=(11, 4.5))
    v = np.arange(len(h2))
    for name, r in res1.items():
        ax.plot(v, [math.nan if x is None else x[0] for x in r["rows"]], "o-", ms=3, lw=1, label=name)
    ax.plot(v, h2, "k--", lw=1, label="H2 limit (per variation)")
    ax.axhline(7.0, color="r", lw=0.8, ls=":", label="goal: worst <= 7.0")
    ax.set_xlabel("v1 variation (evperf.m order)")
    ax.set_ylabel("NRPE 3σ [%TP]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def measured_response_figure(out_dir: str, path: str, periods: int = 48, period: int = 1024) -> str:
    """Measured through the loop (the node's objects: make_plant / make_controller, a multisine added to the
    command by the law) against the analytic curves, on the nominal v1 plant with the baseline's PID + notches
    holding its first half-sample command (a single-rate law, so P, C, L, S, T are SISO responses)."""
    m = error_to_command(SAMPLE_TIME)
    law = StateSpace(m.A, m.B, np.vstack([m.C[0], m.C[0]]), np.vstack([m.D[0], m.D[0]]), SAMPLE_TIME)
    law_path = os.path.join(out_dir, "controllers", "baseline_held_output.npz")
    save_law(law_path, law, TRACK_PITCH, "the baseline's first half-sample command on both inputs")
    n = period * (periods + 1)
    plant = make_plant({"plant_model": "hdd_benchmark", "sample_time": SAMPLE_TIME, "num_samples": n})
    ctrl = make_controller({**controller_values(BASELINE), "controller_type": "state_space",
                            "state_space.file": law_path, "excitation.kind": "multisine",
                            "excitation.amplitude": 2e-3, "excitation.f_min": 50.0, "excitation.f_max": 12000.0,
                            "excitation.period": period, "excitation.duration": n * SAMPLE_TIME})
    y, u, r = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        y[k] = plant.measure(k)
        o = ctrl.update(k, y[k])
        u[k], r[k] = o.u_inputs[0], ctrl.excitation_at(k)
        plant.advance_commands(o.u_inputs)
    est = from_input_excitation(r[period:], u[period:], y[period:] / TRACK_PITCH, SAMPLE_TIME, period)
    f = est.P.frequency[1:]
    z = np.exp(2j * math.pi * f * SAMPLE_TIME)
    lifted = plant_model(1, 0).lifted

    def resp(sys: StateSpace, col: np.ndarray) -> np.ndarray:
        return np.array([sys.C[0] @ np.linalg.solve(zi * np.eye(sys.num_states) - sys.A, sys.B @ col)
                         + sys.D[0] @ col for zi in z])

    P, C = resp(lifted, np.array([1.0, 1.0])), resp(law, np.array([1.0]))
    L, S = P * C, 1.0 / (1.0 + P * C)
    fig, axes = plt.subplots(3, 2, figsize=(12, 10), sharex=True)
    worst_db, worst_deg = 0.0, 0.0
    for col, (name, e, a) in enumerate((("P [track/A]", est.P, P), ("C [A/track]", est.C, C),
                                         ("L", est.L, L))):
        good = e.coherence[1:] > 0.9
        ax_m, ax_p = (axes[col, 0], axes[col, 1])
        ax_m.semilogx(f, 20 * np.log10(np.abs(a)), "k-", lw=1, label=f"analytic {name}")
        ax_m.semilogx(f[good], 20 * np.log10(np.abs(e.value[1:][good])), ".", ms=3, label="measured (coh > 0.9)")
        ax_p.semilogx(f, np.degrees(np.angle(a)), "k-", lw=1)
        ax_p.semilogx(f[good], np.degrees(np.angle(e.value[1:][good])), ".", ms=3)
        ax_m.set_ylabel(f"|{name.split()[0]}| [dB]")
        ax_p.set_ylabel("phase [deg]")
        ax_m.legend(fontsize=7)
        err = e.value[1:][good] / a[good]
        if err.size:
            worst_db = max(worst_db, float(np.max(np.abs(20 * np.log10(np.abs(err))))))
            worst_deg = max(worst_deg, float(np.max(np.abs(np.degrees(np.angle(err))))))
    for ax in axes.ravel():
        ax.grid(True, which="both", alpha=0.3)
    axes[2, 0].set_xlabel("frequency [Hz]")
    axes[2, 1].set_xlabel("frequency [Hz]")
    fig.suptitle(f"Measured through the loop vs analytic (nominal v1 plant, all disturbances): worst "
                 f"{worst_db:.2f} dB / {worst_deg:.2f} deg where coherence > 0.9")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    peak = int(np.argmax(np.abs(S)))
    above = np.flatnonzero(np.abs(S) >= 1.0)
    bw = f[above[0]] if above.size else math.nan
    good = est.S.coherence[1:] > 0.9
    axes[0].semilogx(f, 20 * np.log10(np.abs(S)), "k-", lw=1,
                     label=f"analytic |S|: peak {20 * np.log10(abs(S[peak])):.2f} dB at {f[peak]:.0f} Hz, "
                           f"0 dB crossing {bw:.0f} Hz")
    axes[0].semilogx(f[good], 20 * np.log10(np.abs(est.S.value[1:][good])), ".", ms=3, label="measured |S|")
    axes[0].semilogx(f, 20 * np.log10(np.abs(1 - S)), "b-", lw=0.8, label="analytic |T|")
    axes[0].set_ylabel("[dB]")
    axes[0].legend(fontsize=8)
    axes[0].set_title("error rejection |S| and |T| (measured through the loop)")
    axes[1].semilogx(f, est.S.coherence[1:], lw=0.8, label="coherence of S")
    axes[1].semilogx(f, est.P.coherence[1:], lw=0.8, label="coherence of P")
    axes[1].axhline(0.9, color="r", ls=":", lw=0.8)
    axes[1].set_xlabel("frequency [Hz]")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path.replace("bode", "sensitivity"), dpi=110)
    plt.close(fig)
    return f"worst {worst_db:.2f} dB / {worst_deg:.2f} deg (P, C, L where coherence > 0.9)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="docs/results/workbench")
    parser.add_argument("-r", "--revolutions", type=int, default=1000)
    parser.add_argument("-s", "--seed", type=int, default=1)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--nodes", default="h2_robust_peaks", help="design run through the node graph (%(default)s)")
    parser.add_argument("--nodes-variation", type=int, default=14, help="its v1 variation (%(default)s: the "
                        "baseline's worst)")
    parser.add_argument("--frequency-response", action=argparse.BooleanOptionalAction, default=True,
                        help="also run run_frequency_response.py into its default folder (%(default)s)")
    args = parser.parse_args(argv)
    start = time.monotonic()
    os.makedirs(args.out, exist_ok=True)
    paths = write_designs(os.path.join(args.out, "controllers"))
    print("designs written:", ", ".join(paths), flush=True)
    ctrl = controllers(paths)
    d = disturbance_model(1)
    rro = rro_revolution(DISTURBANCE_SETS[1], args.seed)
    h2 = {ps: [h2_limit_percent(augmented(plant_model(ps, i), d)) for i in range(num_variations(ps))]
          for ps in (1, 2)}
    closed = {(ps, n): [score(plant_model(ps, i), d, c, rro) for i in range(num_variations(ps))]
              for ps in (1, 2) for n, (_, c) in ctrl.items()}
    fr = measured_response_figure(args.out, os.path.join(args.out, "measured_bode_v1_nominal.png"))
    print("measured responses:", fr, flush=True)
    res1 = score_set(1, ctrl, args.revolutions, args.seed, args.workers)
    res2 = score_set(2, ctrl, args.revolutions, args.seed, args.workers)
    node_dir = tempfile.mkdtemp(prefix="workbench_nodes_")
    nodes = through_nodes(paths[args.nodes], args.nodes_variation, args.revolutions, args.seed,
                          os.path.join(node_dir, "run"))
    shutil.rmtree(node_dir, ignore_errors=True)
    print("through the nodes:", nodes, flush=True)
    table_row = res1[args.nodes]["rows"][args.nodes_variation]
    spectra_figure(res1, os.path.join(args.out, "pes_spectra_v1_nominal.png"))
    loop_figure(ctrl, os.path.join(args.out, "loop_shapes_v1_nominal.png"))
    variation_figure(res1, h2[1], os.path.join(args.out, "nrpe_per_variation_v1.png"))
    command = "python bringup_scripts/run_workbench.py" + (f" --revolutions {args.revolutions}"
                                                            if args.revolutions != 1000 else "")
    doc = "\n".join([
        "# Workbench: designed controllers against the benchmark's baseline", "",
        f"Command: `{command}` (generated; {time.monotonic() - start:.0f} s here). {args.revolutions} revolutions, "
        f"seed {args.seed}, every disturbance, every variation of both parameter sets, through the engine "
        "(run_benchmark_series, the benchmark study's runs and score_pes). Scores in % of the track pitch. "
        "Mid-sample 3σ: the NRPE 3σ of the true position error at k Ts + Ts/2 (analysis/mid_sample.py). "
        "Closed-form: analysis/closed_loop.py (steady-state covariances, no simulation). The H2 limit row: "
        "3σ of the PES's one-step prediction error per variation (no controller can go below it). The "
        "disturbance models of v2 are v1's.", "",
        "Controllers: " + "; ".join(f"`{n}`: {DESCRIPTIONS[n]}" for n in paths) + ".", "",
        summary_table(res1, res2, closed, h2), "",
        f"Measured frequency responses (measured_bode_v1_nominal.png, measured_sensitivity_v1_nominal.png): {fr}.",
        "",
        "## Through the node graph", "",
        f"`{args.nodes}` on v1 variation {args.nodes_variation}, {args.revolutions} revolutions, seed {args.seed}: "
        "the plant, controller and recorder nodes as processes (graph_runner.run_graph), the bag scored as "
        "`scorer --pes` scores it, against the engine's run of the same values (run_benchmark_series).", "",
        "| run | NRPE 3σ | RPE p-p | y of every sample |",
        "|---|---|---|---|",
        f"| node graph (bag) | {nodes['nrpe']:.4f} | {nodes['rpe']:.4f} | "
        + ("equal to the engine's bit for bit" if nodes["equal"] else
           f"differs from the engine's by up to {nodes['max_diff']:.2e} track") + " |",
        f"| engine, same values | {nodes['engine_nrpe']:.4f} | {nodes['engine_rpe']:.4f} | - |",
        "| engine, this table's row | " + ("unstable | - | - |" if table_row is None else
                                          f"{table_row[0]:.4f} | {table_row[1]:.4f} | - |"), "",
        f"The node graph took {nodes['seconds']:.0f} s.", "",
        "## Every v1 variation (NRPE 3σ / RPE p-p / mid-sample 3σ)", "",
        per_variation_table(res1, h2[1]), ""])
    with open(os.path.join(args.out, "table.md"), "w") as f:
        f.write(doc)
    print(doc)
    if args.frequency_response:
        script = Path(__file__).with_name("run_frequency_response.py")
        return subprocess.call([sys.executable, str(script)])
    return 0


if __name__ == "__main__":
    sys.exit(main())
