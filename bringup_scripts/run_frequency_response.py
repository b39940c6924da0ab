#!/usr/bin/env python3
"""Frequency responses measured through the node graph, as a servo analyser measures them: each loop runs as
plant, controller and recorder nodes with a multisine excitation (the controller's excitation.* parameters),
the bag is read back (excitation, commands, error, measurement), P, C, L, S and T are estimated by H1 with their
coherence and compared with the analytic curves of the linearised model (python-control).

    python bringup_scripts/run_frequency_response.py                      # docs/results/frequency_response/
    python bringup_scripts/run_frequency_response.py --separate-processes --periods 8 --out /tmp/fr
    python bringup_scripts/run_frequency_response.py --from-bags          # re-read the bags of the last run

Loops: the LuGre VCM with the tuned PD, with RISE's linear part (tuned gains, beta1 = 0, NN off) and with the
full tuned RISE-NN (not linear: measured to show by how much), and the HDD benchmark plant with its baseline
PID + notches (two runs: the excitation at the error, then at the input). Composed mode (the same node objects,
one process, one executor) by default: the multi-process loop runs at a few hundred samples/s on a loaded machine
and a run needs 30-70 thousand samples. Writes results.json, summary.md and the figures into --out, the bags
under --work. Exit codes: 0 done (deviations are reported, not judged), 1 a run or a bag failed, 2 bad arguments.
"""
from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from hdd_common.drive_geometry import TRACK_PITCH
from hdd_plant_pkg.benchmark.parameter_sets import SECTORS_PER_REVOLUTION
from hdd_tools.analysis.frequency_response import Response, from_input_excitation, from_two_excitations
from hdd_tools.analysis.frequency_response_bag import LoopRecording, RecordingError, read_loop
from hdd_tools.analysis.frequency_response_models import (COHERENCE_THRESHOLD, AnalyticLoop, benchmark_loop,
                                                          benchmark_fast_plant, compared_bins, deviation, law_model,
                                                          sensitivity_figures, settling_samples,
                                                          vcm_loop)
from hdd_tools.analysis.frequency_response_pes import BagPesSpectrum, bag_pes_spectrum, spectra_figure
from hdd_tools.analysis.frequency_response_lifting import images, polyphase_inputs
from hdd_tools.analysis.frequency_response_plots import (Curve, bode_figure, lifting_figure, overlay_figure,
                                                         sensitivity_figure)
from hdd_tools.analysis.frequency_response_report import summary
from hdd_tools.analysis.pes import transient_samples
from hdd_tools.engine.run_config import ConfigError, RunConfig, build_run_config
from hdd_tools.experiments.benchmark_study import GAINS
from hdd_tools.rostools.graph_runner import RunFailed, RunResult, run_graph
from hdd_tools.rostools.ros_domain import user_domain

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "hdd_tools" / "config"
DESIGNS = ROOT / "docs" / "results" / "workbench" / "controllers"  # the workbench's designed laws
NOT_A_DESIGN = ("baseline_held_output",)  # a measurement aid of the workbench, not a controller of its table
PES_BANDS_HZ = (0.0, 200.0, 1000.0, 3000.0, 6000.0, math.inf)
SETTLE_PERIODS = 2  # periods dropped before the estimate: the loop's transient from rest
DEFAULT_PERIOD = 1024  # multisine period [samples]


@dataclass(frozen=True)
class Case:
    name: str
    title: str
    scenario: str
    params_files: tuple[str, ...]
    overrides: tuple[str, ...]
    points: tuple[str, ...]  # one run per excitation point, in this order
    amplitudes: tuple[float, ...]  # rms, in the unit of each point
    f_min: float
    f_max: float
    linearised: bool  # the analytic loop is the run's loop (False: a nonlinear law, its linear part drawn)
    note: str
    settle_samples: int = 0  # the loop's transient from rest [samples] (0: SETTLE_PERIODS periods are enough)

    def settle_periods(self, period: int) -> int:
        """Whole periods dropped before the estimate."""
        return max(SETTLE_PERIODS, math.ceil(self.settle_samples / period))


def benchmark_settling(overrides: tuple[str, ...]) -> int:
    """The transient from rest of the HDD benchmark loop with these controller overrides [samples]: its slowest
    closed-loop mode (the analytic lifted loop) falls by 1e3 (a design's RRO peaks take 60 periods)."""
    cfg = build_run_config("benchmark", None, [], list(overrides))
    return settling_samples(cfg.plant, law_model(cfg.controller))


CASES = (
    Case("vcm_pd", "LuGre VCM, tuned PD", "step", ("tuned_pd.yaml",), ("reference.target:=0.0",), ("input",),
         (1.2,), 20.0, 9000.0, True, "PD: linear; the plant linearised in presliding about q = 0, z = 0"),
    Case("vcm_rise_linear", "LuGre VCM, RISE's linear part (tuned gains, beta1 = 0, NN off)", "step",
         ("tuned_rise_nn.yaml",), ("reference.target:=0.0", "rise.beta1:=0.0", "nn.enabled:=false"), ("input",),
         (1.2,), 20.0, 9000.0, True, "RISE without its sign term and NN: (ks + 1)(D + alpha1)(1 + alpha2 / s)"),
    Case("vcm_rise_nn", "LuGre VCM, full tuned RISE-NN (beta1 = 20.4, NN on) against its linear part", "step",
         ("tuned_rise_nn.yaml",), ("reference.target:=0.0",), ("input",), (1.2,), 20.0, 9000.0, False,
         "not linearisable: beta1 sign(e2) is a relay (its describing-function gain grows without bound as "
         "e2 -> 0) and the NN adapts while the loop runs; measured against the linear part to show the gap"),
    Case("vcm_rise_nn_small", "LuGre VCM, full tuned RISE-NN at a twelfth of the excitation (0.1 V rms)", "step",
         ("tuned_rise_nn.yaml",), ("reference.target:=0.0",), ("input",), (0.1,), 20.0, 9000.0, False,
         "as vcm_rise_nn with the excitation 12 x smaller: the relay's share of the command grows"),
    Case("benchmark_baseline", "HDD benchmark plant (v1 nominal, every disturbance), baseline PID + notches",
         "benchmark", (), ("controller_type:=benchmark_baseline",), ("error", "input"),
         (1.0 * TRACK_PITCH, 2e-2), 50.0, 12000.0, True,
         "two commands per sample: S, T, L and C_j from the error run, P (held input) = (y/r of the input run) / S",
         benchmark_settling(("controller_type:=benchmark_baseline",))),
)


def design_cases() -> tuple[Case, ...]:
    """The workbench's multirate state-space designs (two half-sample commands per PES sample) on the same plant,
    with the baseline's two runs: their loops are LTI at the PES rate (docs/frequency-response.md)."""
    base = CASES[-1]
    out = []
    for path in sorted(DESIGNS.glob("*.npz")):
        if path.stem in NOT_A_DESIGN:
            continue
        overrides = ("controller_type:=state_space", f"state_space.file:={path}")
        try:
            settle = benchmark_settling(overrides)
        except ValueError as exc:  # an unstable loop (or a bad file) has no frequency response to measure
            print(f"run_frequency_response: {path.name} left out: {exc}", file=sys.stderr)
            continue
        out.append(Case(f"benchmark_{path.stem}", f"HDD benchmark plant (v1 nominal, every disturbance), "
                        f"multirate design {path.stem}", "benchmark", (),
                        overrides, base.points, base.amplitudes,
                        base.f_min, base.f_max, True,
                        f"state-space law {path.relative_to(ROOT)} (two commands per sample); the loop at the PES "
                        f"rate: S, T, L, C_j from the error run, P (held input) = (y/r of the input run) / S; "
                        f"the slowest closed-loop mode falls by 1e3 in {settle} samples",
                        settle))
    return tuple(out)


ALL_CASES = CASES + design_cases()


def run_dirs(work: Path, case: Case) -> list[Path]:
    return [work / f"{case.name}_{point}" for point in case.points]


def run_case(case: Case, work: Path, period: int, periods: int, separate: bool, timeout: float) -> None:
    """Run the case's loops through the node graph, one recorded run per excitation point."""
    n = period * (case.settle_periods(period) + periods)
    for run_dir, point, amplitude in zip(run_dirs(work, case), case.points, case.amplitudes):
        cfg = build_run_config(case.scenario, None, [str(CONFIG / p) for p in case.params_files], [
            *case.overrides, f"num_samples:={n}", "excitation.kind:=multisine", f"excitation.point:={point}",
            f"excitation.amplitude:={amplitude!r}", f"excitation.f_min:={case.f_min!r}",
            f"excitation.f_max:={case.f_max!r}", f"excitation.period:={period}",
            f"excitation.duration:={(n + 1) * float(cfg_te(case))!r}"])
        result = run_one(cfg, run_dir, separate, timeout)
        print(f"  {case.name} {point}: {n} samples at {result.samples_per_second:.0f} samples/s "
              f"({result.wall_time:.0f} s)", flush=True)


def run_one(cfg: RunConfig, run_dir: Path, separate: bool, timeout: float) -> RunResult:
    """One recorded run through the node graph into ``run_dir`` (emptied first)."""
    if run_dir.exists():
        shutil.rmtree(run_dir)
    if separate:
        return run_graph(cfg, run_dir, record=True, timeout=timeout)
    from hdd_tools.rostools.composed import run_composed

    return run_composed(cfg, run_dir, record=True, timeout=timeout, quiet=True)


def cfg_te(case: Case) -> float:
    return float(build_run_config(case.scenario, None, [str(CONFIG / p) for p in case.params_files],
                                  list(case.overrides)).plant["sample_time"])  # type: ignore[arg-type]


def fine_grid(rec: LoopRecording) -> np.ndarray:
    nyquist = 0.5 / rec.sample_time
    return np.logspace(math.log10(rec.excitation.f_min / 2), math.log10(0.999 * nyquist), 1200)


def estimate(case: Case, work: Path, period: int) -> tuple[dict[str, Response], AnalyticLoop, AnalyticLoop,
                                                            np.ndarray, list[LoopRecording]]:
    """The measured responses (by name), the analytic loop on the measured bins and on a fine grid, the mask of
    the excited bins, and the recordings."""
    skip = case.settle_periods(period) * period
    recs = [read_loop(d / "bag", skip) for d in run_dirs(work, case)]
    rec = recs[0]
    te = rec.sample_time
    if case.scenario == "benchmark":
        err, inp = recs
        m = from_two_excitations(err.r / TRACK_PITCH, err.e / TRACK_PITCH, err.u, err.y / TRACK_PITCH, inp.r,
                                 inp.y / TRACK_PITCH, te, period)
        measured = {"P": m.P, **{f"C_{j}": c for j, c in enumerate(m.C)}, "L": m.L, "S": m.S, "T": m.T}
        law = law_model(rec.controller)
        on_bins = benchmark_loop(rec.plant, law, m.S.frequency)
        fine = benchmark_loop(rec.plant, law, fine_grid(rec))
    else:
        s = from_input_excitation(rec.r, rec.u[:, 0], rec.y, te, period)
        measured = {"P": s.P, "C": s.C, "L": s.L, "S": s.S, "T": s.T}
        on_bins = vcm_loop(rec.plant, rec.controller, s.S.frequency)
        fine = vcm_loop(rec.plant, rec.controller, fine_grid(rec))
    return measured, on_bins, fine, compared_bins(rec.excitation, str(rec.plant["plant_model"]), len(measured["S"].frequency)), recs


def analytic_of(loop: AnalyticLoop, name: str) -> np.ndarray:
    if name.startswith("C_"):
        return loop.C[int(name[2:])]
    return loop.C[0] if name == "C" else getattr(loop, name)


def units(case: Case) -> dict[str, str]:
    if case.scenario == "benchmark":
        return {"P": "track/A", "C": "A/track", "L": "", "S": "", "T": ""}
    return {"P": "m/V", "C": "V/m", "L": "", "S": "", "T": ""}


def analyse(case: Case, work: Path, period: int, out: Path, multirate: dict[str, tuple[Curve, Curve, dict]]) -> dict:
    """Compare, draw and summarise one case; a benchmark case's S and P curves and plant go into ``multirate``."""
    measured, on_bins, fine, excited, recs = estimate(case, work, period)
    curves = {name: asdict(deviation(resp, analytic_of(on_bins, name), excited)) for name, resp in measured.items()}
    S, L = measured["S"], measured["L"]
    good = excited & (S.coherence > COHERENCE_THRESHOLD) & (L.coherence > COHERENCE_THRESHOLD)
    meas_fig = sensitivity_figures(S.frequency[good], S.value[good], L.value[good])
    ana_fig = sensitivity_figures(fine.frequency, fine.S, fine.L)
    ana_bins_fig = sensitivity_figures(S.frequency[good], on_bins.S[good], on_bins.L[good])
    unit = units(case)

    def curve(name: str, label: str) -> Curve:
        return Curve(label, measured[name], excited, fine.frequency, analytic_of(fine, name))

    c_names = [n for n in measured if n.startswith("C")]
    panels = [(f"P [{unit['P']}]", [curve("P", "P")]),
              (f"C [{unit['C']}]", [curve(n, n) for n in c_names]),
              ("L", [curve("L", "L")])]
    worst = {n: (c["worst_db"], c["worst_deg"]) for n, c in curves.items()}
    text = "; ".join(f"{n} {db:.2f} dB / {deg:.2f} deg" for n, (db, deg) in worst.items())
    bode_figure(str(out / f"{case.name}_bode.png"),
                f"{case.title}: measured through the node graph (bag) vs linearised model\n"
                f"worst where coherence > {COHERENCE_THRESHOLD:g}: {text}", panels)
    sensitivity_figure(str(out / f"{case.name}_sensitivity.png"), f"{case.title}: error rejection",
                       curve("S", "S"), curve("T", "T"), ana_fig, meas_fig)
    rec = recs[0]
    if case.scenario == "benchmark":
        multirate[case.name] = (curve("S", case.name.removeprefix("benchmark_")), curve("P", "P measured"),
                                rec.plant)
    return {"name": case.name, "title": case.title, "linearised": case.linearised, "note": case.note,
            "controller_type": str(rec.controller["controller_type"]),
            "plant_model": str(rec.plant["plant_model"]), "sample_time": rec.sample_time,
            "excitation": {"kind": rec.excitation.kind, "points": list(case.points),
                           "amplitudes_rms": list(case.amplitudes), "f_min": rec.excitation.f_min,
                           "f_max": rec.excitation.f_max, "period": period,
                           "bins": int(excited.sum()), "settle_periods": case.settle_periods(period), "bin_width_hz": 1.0 / (period * rec.sample_time)},
            "reconstruction_error": max(r.reconstruction_error for r in recs),
            "runs": [{"point": p, "bag": str(d / "bag")} for p, d in zip(case.points, run_dirs(work, case))],
            "samples_averaged": int(len(rec.r)), "curves": curves,
            "sensitivity": {"analytic": asdict(ana_fig), "analytic_on_bins": asdict(ana_bins_fig),
                            "measured": asdict(meas_fig)}}


def multirate_figures(multirate: dict[str, tuple[Curve, Curve, dict]], out: Path) -> None:
    """The benchmark loops (two commands per sample): every loop's error rejection on one figure, and the plant at
    the two rates (the held-input P measured against the lifted model and the fast-rate G it is not)."""
    if not multirate:
        return
    overlay_figure(str(out / "benchmark_error_rejection.png"),
                   "HDD benchmark plant (v1 nominal), every multirate law: the sensitivity S from an error "
                   "injection at the PES sample to the PES\n(LTI at the PES rate; lines: the lifted loop, "
                   f"dots: measured through the node graph where coherence > {COHERENCE_THRESHOLD:g})",
                   [s for s, _, _ in multirate.values()])
    _, held, plant = next(iter(multirate.values()))
    f = held.analytic_frequency
    fast = benchmark_fast_plant(plant)
    lifting_figure(str(out / "benchmark_multirate_plant.png"),
                   "HDD benchmark plant (v1 nominal) at the two rates [track/A]: a command held over the PES "
                   "sample sees the lifted plant's P_0 + P_1\n(G at f and at its image 1/Ts - f), not the "
                   f"input-rate plant G; measured in the {next(iter(multirate))} runs",
                   f, images(fast, f, 2), polyphase_inputs(fast, f, 2), held)


def _override(name: str, value: object) -> str:
    text = ("true" if value else "false") if isinstance(value, bool) else repr(value)
    return f"{name}:={text}"


def pes_controllers() -> dict[str, list[str]]:
    """The benchmark table's controllers (benchmark_study.GAINS) and the workbench's designed laws, as overrides."""
    out = {name: [f"controller_type:={name}", *(_override(k, v) for k, v in gains.items())]
           for name, gains in GAINS.items()}
    for path in sorted(DESIGNS.glob("*.npz")):
        if path.stem not in NOT_A_DESIGN:
            out[path.stem] = ["controller_type:=state_space", f"state_space.file:={path}"]
    return out


def pes_stage(work: Path, out: Path, revolutions: int, separate: bool, timeout: float, run: bool) -> list[dict]:
    """Every controller on the nominal v1 plant with every disturbance, no excitation: the PES spectra."""
    spectra: dict[str, BagPesSpectrum] = {}
    rows = []
    for name, overrides in pes_controllers().items():
        run_dir = work / f"pes_{name}"
        if run:
            te = cfg_te(CASES[-1])
            n = revolutions * SECTORS_PER_REVOLUTION + transient_samples(te)
            cfg = build_run_config("benchmark", None, [], [*overrides, f"num_samples:={n}"])
            result = run_one(cfg, run_dir, separate, timeout)
            print(f"  PES {name}: {n} samples at {result.samples_per_second:.0f} samples/s "
                  f"({result.wall_time:.0f} s)", flush=True)
        s = spectra[name] = bag_pes_spectrum(run_dir / "bag")
        sp = s.spectrum
        total = sp.nrpe_cumulative_3sigma[-1] ** 2
        shares = []
        for lo, hi in zip(PES_BANDS_HZ[:-1], PES_BANDS_HZ[1:]):
            band = (sp.nrpe_frequency >= lo) & (sp.nrpe_frequency < hi)
            shares.append(float(np.sum(sp.nrpe_psd[band]) * (sp.nrpe_frequency[1] - sp.nrpe_frequency[0])
                                * 9.0 / total))
        rows.append({"name": name, "revolutions": s.revolutions,
                     "nrpe_cumulative_3sigma": float(sp.nrpe_cumulative_3sigma[-1]), "nrpe_3sigma": s.nrpe_3sigma,
                     "rpe_cumulative_3sigma": float(sp.rpe_cumulative_3sigma[-1]), "rpe_3sigma": sp.rpe_3sigma,
                     "rpe_pp": s.rpe_pp, "nrpe_variance_share_by_band": shares})
    spectra_figure(str(out / "pes_spectra_v1_nominal.png"),
                   f"PES spectra from node-graph bags: nominal v1 plant, every disturbance, {revolutions} revolutions, "
                   "seed 1 (% of track pitch)", spectra, PES_BANDS_HZ)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="docs/results/frequency_response", help="results, figures (%(default)s)")
    parser.add_argument("--work", default="output/frequency_response", help="run directories, bags (%(default)s)")
    parser.add_argument("--period", type=int, default=DEFAULT_PERIOD, help="multisine period [samples] (%(default)s)")
    parser.add_argument("--periods", type=int, default=64, help="periods averaged per run (%(default)s)")
    parser.add_argument("--case", action="append", choices=[c.name for c in ALL_CASES], help="only these (repeatable)")
    parser.add_argument("--separate-processes", action="store_true",
                        help="plant, controller and recorder as separate processes (default: composed)")
    parser.add_argument("--from-bags", action="store_true", help="do not run: read the bags under --work")
    parser.add_argument("--pes-revolutions", type=int, default=200,
                        help="PES spectra: revolutions per controller, 0: none (%(default)s)")
    parser.add_argument("--timeout", type=float, default=900.0, help="wall-time limit of each run [s]")
    args = parser.parse_args(argv)
    if args.period < 16 or args.periods < 2 or args.pes_revolutions < 0 or args.pes_revolutions == 1:
        parser.error("--period must be >= 16, --periods >= 2 and --pes-revolutions 0 or >= 2")
    start = time.monotonic()
    out, work = Path(args.out), Path(args.work)
    out.mkdir(parents=True, exist_ok=True)
    cases = [c for c in ALL_CASES if not args.case or c.name in args.case]
    mode = "separate processes" if args.separate_processes else "composed: one process, one executor"
    print(f"frequency responses on ROS_DOMAIN_ID={user_domain()} ({mode})", flush=True)
    results: list[dict] = []
    pes: list[dict] = []
    multirate: dict[str, tuple[Curve, Curve, dict]] = {}
    try:
        for case in cases:
            if not args.from_bags:
                run_case(case, work, args.period, args.periods, args.separate_processes, args.timeout)
            result = analyse(case, work, args.period, out, multirate)
            results.append(result)
            print(f"  {case.name}: " + "; ".join(f"{n} {c['worst_db']:.2f} dB / {c['worst_deg']:.2f} deg "
                                                 f"({100 * c['coherent_fraction']:.0f} %)"
                                                 for n, c in result["curves"].items()), flush=True)
        multirate_figures(multirate, out)
        if args.pes_revolutions:
            pes = pes_stage(work, out, args.pes_revolutions, args.separate_processes, args.timeout,
                            not args.from_bags)
    except ConfigError as exc:
        print(f"run_frequency_response: {exc}", file=sys.stderr)
        return 2
    except (RunFailed, RecordingError, OSError) as exc:
        print(f"run_frequency_response: FAILED: {exc}", file=sys.stderr)
        return 1
    flags = [f"--{k.replace('_', '-')} {v}" for k, v in (("period", args.period), ("periods", args.periods),
                                                          ("pes_revolutions", args.pes_revolutions))
             if v != parser.get_default(k)]
    flags += ["--separate-processes"] * args.separate_processes
    command = " ".join(["python bringup_scripts/run_frequency_response.py", *flags])
    doc = {"command": command, "mode": mode, "wall_time_s": time.monotonic() - start, "from_bags": args.from_bags,
           "coherence_threshold": COHERENCE_THRESHOLD, "cases": results, "pes_revolutions": args.pes_revolutions,
           "pes_bands_hz": [b if math.isfinite(b) else None for b in PES_BANDS_HZ], "pes_spectra": pes}
    with open(out / "results.json", "w") as f:
        json.dump(doc, f, indent=1, allow_nan=True)
        f.write("\n")
    (out / "summary.md").write_text(summary(doc))
    figures = 2 * len(results) + 2 * bool(multirate) + bool(pes)
    print(f"wrote {out / 'summary.md'}, results.json and {figures} figures", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
