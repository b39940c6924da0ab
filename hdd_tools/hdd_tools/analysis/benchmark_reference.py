"""Reference closed loop of the HDD benchmark: its example controller on every plant variation with the
disturbances, scored as the benchmark does (NRPE 3 sigma, RPE p-p in % of track).

A pure numpy/numba loop, independent of the engine and the nodes (it is the yardstick the engine's benchmark runs
are compared with). One sample, in the order of example1/SimTrackFollowing.mdl:
    pes = C_p x_p + d_out[k];  u = controller(pes);  x_p <- A_p x_p + B_p (u + force[k])

    python -m hdd_tools.analysis.benchmark_reference --parameter-set 1 --revolutions 1000 --seed 1
"""
from __future__ import annotations

import argparse
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hdd_common.jit import jit
from hdd_common.lti import StateSpace, lti_output, lti_state_update, lti_step, series
from hdd_controller_pkg.benchmark_baseline import baseline_controller, error_to_command
from hdd_plant_pkg.benchmark import benchmark_run, discrete_plant, num_variations
from hdd_plant_pkg.benchmark.parameter_sets import SAMPLE_TIME
from hdd_tools.analysis.pes import PesScore, PesSummary, score_pes, summarise, transient_samples

FloatArray = NDArray[np.float64]

DISTURBANCES = ("force_noise", "sensor_noise", "flutter", "rro")
EVPERF_RANGES: dict[str, tuple[float, float]] = {"nrpe_3sigma": (7.0, 10.0), "rpe_pp": (10.0, 14.0)}
"""What the benchmark publishes of its example controller's scores [% track]: the axis ranges of example1/evperf.m's
summary plots over the 30 v1 variations (line 100: NRPE 3 sigma, set(gca, 'YLim', [7 10]); line 111: RPE p-p,
[10 14]). The repository has no table of results; these ranges are the only numbers it gives."""


@jit
def closed_loop_into(Ap: FloatArray, Bp: FloatArray, Cp: FloatArray, Dp: FloatArray, Ac: FloatArray,
                     Bc: FloatArray, Cc: FloatArray, Dc: FloatArray, force: FloatArray, d_out: FloatArray,
                     pes: FloatArray, command: FloatArray) -> None:
    """Run the loop from rest for d_out.shape[0] samples; writes pes[k] and command[k] (controller outputs)."""
    n_p = Ap.shape[0]
    n_c = Ac.shape[0]
    m = Bp.shape[1]
    xp = np.zeros(n_p)
    xp_next = np.zeros(n_p)
    xc = np.zeros(n_c)
    xc_next = np.zeros(n_c)
    zero_u = np.zeros(m)
    y = np.zeros(1)
    e = np.zeros(1)
    uc = np.zeros(m)
    up = np.zeros(m)
    for k in range(d_out.shape[0]):
        lti_output(Cp, Dp, xp, zero_u, y)  # D_p = 0 (checked by the caller): no algebraic loop
        pes[k] = y[0] + d_out[k]
        e[0] = pes[k]
        lti_step(Ac, Bc, Cc, Dc, xc, e, xc_next, uc)
        for j in range(m):
            command[k, j] = uc[j]
            up[j] = uc[j] + force[k, j]
        lti_state_update(Ap, Bp, xp, up, xp_next)
        for i in range(n_p):
            xp[i] = xp_next[i]
        for i in range(n_c):
            xc[i] = xc_next[i]


def simulate_loop(plant: StateSpace, controller: StateSpace, force: FloatArray, d_out: FloatArray
                  ) -> tuple[FloatArray, FloatArray]:
    """(pes, command) of the loop; the plant must have D = 0 and as many inputs as the controller has outputs."""
    if np.any(plant.D != 0.0):
        raise ValueError("the plant has a direct feed-through (D != 0): the loop would be algebraic")
    if plant.num_inputs != controller.num_outputs or controller.num_inputs != 1 or plant.num_outputs != 1:
        raise ValueError(f"plant {plant.num_inputs} inputs / controller {controller.num_outputs} outputs mismatch")
    n = d_out.shape[0]
    force = np.ascontiguousarray(force, dtype=np.float64).reshape(n, plant.num_inputs)
    pes = np.empty(n)
    command = np.empty((n, plant.num_inputs))
    closed_loop_into(plant.A, plant.B, plant.C, plant.D, controller.A, controller.B, controller.C, controller.D,
                     force, np.ascontiguousarray(d_out, dtype=np.float64), pes, command)
    return pes, command


def closed_loop_state_space(plant: StateSpace, controller: StateSpace) -> StateSpace:
    """The same loop as one LTI (for an independent oracle, e.g. scipy.signal.dlsim): inputs (force_0..m-1,
    d_out), output PES, states (x_p, x_c)."""
    Cp, Dc = plant.C, controller.D
    A = np.block([[plant.A + plant.B @ Dc @ Cp, plant.B @ controller.C],
                  [controller.B @ Cp, controller.A]])
    B = np.block([[plant.B, plant.B @ Dc], [np.zeros((controller.num_states, plant.num_inputs)), controller.B]])
    C = np.hstack([Cp, np.zeros((1, controller.num_states))])
    D = np.hstack([np.zeros((1, plant.num_inputs)), np.ones((1, 1))])
    return StateSpace(A, B, C, D, plant.dt)


def loop_transfer(plant: StateSpace, sample_time: float = SAMPLE_TIME) -> StateSpace:
    """Open loop error -> position, L = P C (SISO at Ts: the controller's two half-sample commands feed the
    plant's two inputs), for margins with the negative-feedback convention."""
    return series(error_to_command(sample_time), plant)


def main_crossover(plant: StateSpace, sample_time: float = SAMPLE_TIME, above_hz: float = 300.0
                   ) -> tuple[float, float, float, float]:
    """(gain-crossover frequency [Hz], phase margin [deg], first phase-crossover frequency [Hz], its gain margin
    [dB]) of L = P C, from python-control's stability_margins; the gain crossing is the first above ``above_hz``
    (below it the 90 Hz pivot mode makes the loop gain graze 1)."""
    import control

    L = loop_transfer(plant, sample_time)
    gm, pm, _, w_pc, w_gc, _ = control.stability_margins(control.ss(L.A, L.B, L.C, L.D, sample_time),
                                                          returnall=True)
    f_gc, f_pc = np.asarray(w_gc) / (2 * np.pi), np.asarray(w_pc) / (2 * np.pi)
    i = int(np.flatnonzero(f_gc > above_hz)[0])
    j = int(np.flatnonzero(f_pc > above_hz)[0])
    return float(f_gc[i]), float(np.asarray(pm)[i]), float(f_pc[j]), float(20 * np.log10(np.asarray(gm)[j]))


@dataclass(frozen=True)
class VariationResult:
    variation: int
    model: int
    loop_gain: float
    score: PesScore


def run_reference(values: Mapping[str, object] | None = None, revolutions: int = 1000, seed: int = 1,
                  variations: Sequence[int] | None = None) -> list[VariationResult]:
    """The baseline controller on each variation (all of the parameter set by default), same seed for all."""
    base = dict(values or {})
    param_set = int(base.get("benchmark.parameter_set", 1))
    indices = list(range(num_variations(param_set))) if variations is None else list(variations)
    controller = baseline_controller(SAMPLE_TIME)
    skip = transient_samples(SAMPLE_TIME)
    n = revolutions * 220
    results = []
    for index in indices:
        run = benchmark_run(base, index, seed, n)
        pes, _ = simulate_loop(run.plant, controller, run.disturbances.force, run.disturbances.output)
        score = score_pes(pes, run.sectors_per_revolution, skip)
        results.append(VariationResult(index, run.variation.model, run.variation.loop_gain, score))
    return results


def format_results(results: Sequence[VariationResult]) -> str:
    lines = ["variation  model  loop_gain  NRPE_3sigma_%TP  RPE_pp_%TP  total_3sigma_%TP"]
    for r in results:
        lines.append(f"{r.variation:9d}  {r.model + 1:5d}  {r.loop_gain:9.2f}  {r.score.nrpe_3sigma:15.3f}  "
                     f"{r.score.rpe_pp:10.3f}  {r.score.total_3sigma:16.3f}")
    s: PesSummary = summarise([r.score for r in results])
    lines.append(f"mean over {s.count}: NRPE 3sigma {s.nrpe_3sigma_mean:.3f}, RPE p-p {s.rpe_pp_mean:.3f}, "
                 f"total 3sigma {s.total_3sigma_mean:.3f} %TP")
    lines.append(f"worst of {s.count}: NRPE 3sigma {s.nrpe_3sigma_worst:.3f}, RPE p-p {s.rpe_pp_worst:.3f}, "
                 f"total 3sigma {s.total_3sigma_worst:.3f} %TP")
    return "\n".join(lines)


def plot_summary(results: Sequence[VariationResult], path: str, title: str) -> None:
    """evperf.m's two summary plots (lines 94-114): NRPE 3 sigma and RPE p-p per model, one line per loop gain."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    gains = sorted({r.loop_gain for r in results}, key=lambda g: (g != 1.0, -g))
    for gain, style in zip(gains, ("r*-", "go-", "bs-")):
        rows = [r for r in results if r.loop_gain == gain]
        models = [r.model + 1 for r in rows]
        label = "nominal loop gain" if gain == 1.0 else f"loop gain {100 * (gain - 1):+.0f} %"
        axes[0].plot(models, [r.score.nrpe_3sigma for r in rows], style, label=label)
        axes[1].plot(models, [r.score.rpe_pp for r in rows], style, label=label)
    for ax, name in zip(axes, ("NRPE 3 sigma [% track]", "RPE p-p [% track]")):
        ax.set_xlabel("model number")
        ax.set_ylabel(name)
        ax.grid(True)
        ax.legend()
    axes[0].set_ylim(*EVPERF_RANGES["nrpe_3sigma"])  # evperf.m's axis ranges (lines 100, 111)
    axes[1].set_ylim(*EVPERF_RANGES["rpe_pp"])
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("-p", "--parameter-set", type=int, choices=(1, 2), default=1)
    parser.add_argument("-r", "--revolutions", type=int, default=1000, help="run length in revolutions (>= 4)")
    parser.add_argument("-s", "--seed", type=int, default=1)
    parser.add_argument("--only", choices=DISTURBANCES, default=None, help="keep only this disturbance")
    parser.add_argument("--variations", type=int, nargs="*", default=None, help="indices (default: all)")
    parser.add_argument("--figure", default=None, help="write evperf.m's summary plots to this PNG")
    parser.add_argument("--margins", action="store_true", help="also print the loop's crossover and margins")
    args = parser.parse_args(argv)
    if args.revolutions < 4:
        parser.error(f"--revolutions must be >= 4, got {args.revolutions}")
    values: dict[str, object] = {"benchmark.parameter_set": args.parameter_set}
    if args.only is not None:
        for name in DISTURBANCES:
            values[f"benchmark.{name}.enabled"] = name == args.only
    try:
        results = run_reference(values, args.revolutions, args.seed, args.variations)
    except ValueError as exc:
        print(f"benchmark_reference: {exc}", file=sys.stderr)
        return 2
    print(format_results(results))
    if args.margins:
        for r in results:
            f_gc, pm, f_pc, gm = main_crossover(discrete_plant(args.parameter_set, r.variation))
            print(f"variation {r.variation}: crossover {f_gc:.1f} Hz, phase margin {pm:.1f} deg; "
                  f"phase crossover {f_pc:.1f} Hz, gain margin {gm:.2f} dB")
    if args.figure:
        plot_summary(results, args.figure, f"HDD benchmark v{args.parameter_set}, example PID + notch controller, "
                                           f"{args.revolutions} revolutions, seed {args.seed}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
