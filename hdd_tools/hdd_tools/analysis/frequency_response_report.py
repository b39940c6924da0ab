"""The generated summary of run_frequency_response.py (bringup_scripts), rendered from its results.json
document: the worst deviation of every measured curve from its analytic one with the share of the band compared,
the error-rejection figures analytic beside measured, the runs, and the PES spectra's cumulative 3 sigma."""
from __future__ import annotations

import math

from hdd_tools.analysis.frequency_response_models import COHERENCE_THRESHOLD


def _f(x: float, digits: int = 2) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _hz(x: float) -> str:
    return "-" if x is None or not math.isfinite(x) else f"{x:.0f}"


def summary(results: dict) -> str:
    lines = ["# Frequency responses measured through the node graph", "",
             f"Command: `{results['command']}` (generated; "
             + ("rendered from the bags of an earlier run of it" if results["from_bags"]
                else f"{results['wall_time_s']:.0f} s here") + "). Each loop runs as "
             f"plant, controller and recorder nodes ({results['mode']}) with a multisine added by the controller "
             "(`excitation.*`); the excitation, commands, error and measurement are read back from the bag "
             "(hdd_tools/hdd_tools/analysis/frequency_response_bag.py: the excitation rebuilt from the recorded "
             "parameters and checked against the recorded fields), P, C, L, S and T estimated by H1 over "
             "whole periods (boxcar window, one period per segment) and compared with the linearised model "
             "(hdd_tools/hdd_tools/analysis/frequency_response_models.py, python-control). The check: within "
             f"1 dB and 5 deg on every excited bin whose coherence is above {COHERENCE_THRESHOLD:g}. "
             "Guide: [docs/frequency-response.md](../../frequency-response.md).", "",
             "| loop | curve | worst dB | worst deg | bins with coherence > 0.9 | within 1 dB / 5 deg |",
             "|---|---|---|---|---|---|"]
    for case in results["cases"]:
        for name, c in case["curves"].items():
            ok = c["compared"] > 0 and c["worst_db"] <= 1.0 and c["worst_deg"] <= 5.0
            verdict = ("met" if ok else "**not met**") if case["linearised"] else ("yes" if ok else "no") + \
                " (nonlinear law: not expected)"
            lines.append(f"| {case['name']} | {name} | {_f(c['worst_db'])} | {_f(c['worst_deg'])} | "
                         f"{100 * c['coherent_fraction']:.0f} % ({c['compared']} of {case['excitation']['bins']}) "
                         f"| {verdict} |")
    lines += ["", "Error rejection, three values a cell: analytic on a fine grid / analytic on the measured (coherent) "
              "bins / measured; the bins are a bin width apart (last column), so a peak narrower than that is seen "
              "lower on them. Bandwidth: the first frequency where |S| rises through -3 dB and 0 dB; crossover: "
              "where |L| falls through 0 dB.", "",
              "| loop | peak of abs S [dB] | at [Hz] | -3 dB bandwidth [Hz] | 0 dB crossing of S [Hz] | "
              "gain crossover of L [Hz] | bin width [Hz] |", "|---|---|---|---|---|---|---|"]
    for case in results["cases"]:
        figs = [case["sensitivity"][k] for k in ("analytic", "analytic_on_bins", "measured")]
        cells = [" / ".join((_f if key == "peak_db" else _hz)(f[key]) for f in figs)
                 for key in ("peak_db", "peak_hz", "minus_3db_hz", "zero_db_hz", "crossover_hz")]
        lines.append(f"| {case['name']} | {' | '.join(cells)} | {case['excitation']['bin_width_hz']:.1f} |")
    lines += ["", "| loop | law | excitation (rms) | band [Hz] | samples averaged | runs (excitation point) | "
              "max abs(rebuilt - recorded excitation) | note |", "|---|---|---|---|---|---|---|---|"]
    for case in results["cases"]:
        e = case["excitation"]
        amps = ", ".join(f"{p}: {a:.3g}" for p, a in zip(e["points"], e["amplitudes_rms"]))
        runs = ", ".join(f"{r['point']}" for r in case["runs"])
        lines.append(f"| {case['name']} | {case['controller_type']} | {amps} | {e['f_min']:g}-{e['f_max']:g} | "
                     f"{case['samples_averaged']} | {runs} | {case['reconstruction_error']:.2g} | {case['note']} |")
    multirate = [c for c in results["cases"] if c["plant_model"] == "hdd_benchmark"]
    if multirate:
        lines += multirate_summary(multirate)
    if results["pes_spectra"]:
        lines += pes_summary(results)
    lines += ["", "Figures: " + ", ".join(f"[{c['name']}_bode.png]({c['name']}_bode.png), "
                                         f"[{c['name']}_sensitivity.png]({c['name']}_sensitivity.png)"
                                         for c in results["cases"])
              + (", [benchmark_error_rejection.png](benchmark_error_rejection.png), "
                 "[benchmark_multirate_plant.png](benchmark_multirate_plant.png)" if multirate else "")
              + (", [pes_spectra_v1_nominal.png](pes_spectra_v1_nominal.png)" if results["pes_spectra"] else "")
              + ".", ""]
    return "\n".join(lines)


def pes_summary(results: dict) -> list[str]:
    bands = results["pes_bands_hz"]
    names = [f"{lo:g}-{hi:g} Hz" if hi is not None else f"> {lo:g} Hz" for lo, hi in zip(bands[:-1], bands[1:])]
    lines = ["", "## PES spectra", "",
             f"Every controller of the benchmark table (benchmark_study.GAINS) and every design of the workbench "
             f"(docs/results/workbench/controllers/) through the node graph on the nominal v1 plant, every "
             f"disturbance, seed 1, {results['pes_revolutions']} revolutions, the first 10 ms skipped; the PES read "
             "from the bag (hdd_tools/hdd_tools/analysis/frequency_response_pes.py, spectra by "
             "hdd_tools/hdd_tools/analysis/pes_spectrum.py). Cumulative 3σ at the Nyquist frequency beside "
             "score_pes's of the same window (the cumulative is of one Welch average, score_pes's of the per-sector "
             "variances); the share of the NRPE variance each band carries. In % of the track pitch.", "",
             "| controller | NRPE 3σ cumulative / score_pes | RPE 3σ cumulative / 3 std(RPE) | RPE p-p | "
             + " | ".join(f"NRPE share {n}" for n in names) + " |", "|---" * (4 + len(names)) + "|"]
    for row in results["pes_spectra"]:
        shares = " | ".join(f"{100 * x:.0f} %" for x in row["nrpe_variance_share_by_band"])
        lines.append(f"| {row['name']} | {row['nrpe_cumulative_3sigma']:.3f} / {row['nrpe_3sigma']:.3f} | "
                     f"{row['rpe_cumulative_3sigma']:.3f} / {row['rpe_3sigma']:.3f} | {row['rpe_pp']:.3f} | "
                     f"{shares} |")
    return lines


def multirate_summary(cases: list[dict]) -> list[str]:
    """What is LTI at which rate in the HDD benchmark loops (two commands per PES sample), what was compared, and
    each law's verdict on the curves at the PES rate."""
    lines = ["", "## Multirate loops: what is compared at which rate", "",
             "Every HDD benchmark law sends two commands per PES sample (u_0, u_1, each held for Ts/2): the loop is "
             "periodically time-varying at the input rate 2/Ts and has no transfer function there. Seen at the PES "
             "rate it is linear and time-invariant (the lifted plant: two inputs, the position at k Ts), so every "
             "curve here is a PES-rate response, compared with the lifted loop on the PES-rate bins: S = e/r and "
             "T = y/r from an error injection at the PES sample, C_j = (u_j/r)/S, L = P_0 C_0 + P_1 C_1 (the loop "
             "broken at the error), and P = P_0 + P_1, the plant seen by a command held over the sample (the input "
             "run adds r to both commands). Not measured: P_0 and P_1 apart (one held excitation cannot separate "
             "them), and the plant at the input rate G(f), which no PES-rate signal shows: a command varying within "
             "the sample reaches the PES with its alias at 1/Ts - f (benchmark_multirate_plant.png; "
             "hdd_tools/hdd_tools/analysis/frequency_response_lifting.py). Settling: the periods dropped before the "
             "estimate cover the analytic loop's slowest mode falling by 1e3.", "",
             "| loop | settling periods dropped | worst dB (curve) | worst deg (curve) | fewest bins with coherence "
             f"> {COHERENCE_THRESHOLD:g} (curve) | every curve within 1 dB / 5 deg |", "|---|---|---|---|---|---|"]
    for case in cases:
        curves = case["curves"]
        db = max(curves, key=lambda n: curves[n]["worst_db"])
        deg = max(curves, key=lambda n: curves[n]["worst_deg"])
        few = min(curves, key=lambda n: curves[n]["compared"])
        ok = all(c["compared"] > 0 and c["worst_db"] <= 1.0 and c["worst_deg"] <= 5.0 for c in curves.values())
        lines.append(f"| {case['name']} | {case['excitation'].get('settle_periods', '-')} | "
                     f"{_f(curves[db]['worst_db'])} ({db}) | {_f(curves[deg]['worst_deg'])} ({deg}) | "
                     f"{100 * curves[few]['coherent_fraction']:.0f} % ({few}) | {'met' if ok else '**not met**'} |")
    return lines
