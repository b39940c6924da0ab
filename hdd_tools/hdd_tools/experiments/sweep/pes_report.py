"""The sweep report on the HDD benchmark plant: PES scores (% of the track pitch) per controller (mean, percentiles,
worst over every run), the benchmark's own statistic (mean and worst over the plant variations of a parameter set,
per seed, then over the seeds), the CDF and histogram of NRPE 3 sigma per controller, NRPE 3 sigma per variation,
and the PES power spectrum of each controller's worst run (re-simulated from its row, its scores checked against
the row). Written by report.write_report for a ``benchmark`` sweep.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only
import matplotlib.pyplot as plt
import numpy as np
import pyarrow as pa

from hdd_common.number_format import NOT_A_NUMBER, format_number
from hdd_plant_pkg.benchmark import SAMPLE_TIME, TRACK_PITCH
from hdd_tools.analysis.benchmark_reference import EVPERF_RANGES
from hdd_tools.analysis.pes import PERCENT_PER_TRACK, pes_psd, position_error_tracks, transient_samples

from .plan import RunSpec
from .results import row_of
from .tasks import ONLINE_RTOL, PES_METRICS, pes_row, same_pes_scores, simulate_benchmark_runs

LABELS = {"benchmark_baseline": "baseline (PID + notches)", "pd": "PD", "rise_nn": "RISE-NN"}
NAMES = {"nrpe_3sigma_pct": "NRPE 3σ", "rpe_pp_pct": "RPE p-p", "total_3sigma_pct": "total 3σ",
         "tpe_pp_pct": "TPE p-p"}
PERCENTILES = (5, 50, 95)
SPECTRUM_NFFT = 4096  # 6.4 Hz bins (PES_FFT.m's 16384 on 200 revolutions would average only 4 segments)
UNSTABLE_PCT = 1000.0  # TPE p-p above 10 tracks: the loop is unstable (benchmark_study counts it so too)


def _fmt(value: float) -> str:
    return format_number(value, 3, fixed=True)


def _controllers(table: pa.Table) -> list[str]:
    present = set(table.column("controller").to_pylist())
    return [c for c in LABELS if c in present] + sorted(present - set(LABELS))


def _column(table: pa.Table, name: str) -> np.ndarray:
    return np.asarray(table.column(name).to_pylist() if name in ("controller", "plant_variation")
                      else table.column(name).to_numpy())


def unstable(table: pa.Table) -> np.ndarray:
    """Runs that diverged or whose PES left +-5 tracks (NaN or TPE p-p > 1000 %)."""
    tpe = _column(table, "tpe_pp_pct")
    return ~np.isfinite(tpe) | (tpe > UNSTABLE_PCT)


def stats_table(table: pa.Table) -> str:
    """Every PES score per controller over all runs: n, unstable, mean, std, percentiles, worst (largest)."""
    head = ["score [% track]", "controller", "runs", "unstable", "mean", "std", *(f"p{p}" for p in PERCENTILES),
            "worst"]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    ctrl, bad = _column(table, "controller"), unstable(table)
    for m in PES_METRICS:
        values = _column(table, m)
        for c in _controllers(table):
            mine = (ctrl == c)
            ok = values[mine & ~bad]
            cells = [_fmt(float(np.mean(ok))), _fmt(float(np.std(ok))),
                     *(_fmt(float(np.percentile(ok, p))) for p in PERCENTILES), _fmt(float(np.max(ok)))] \
                if ok.size else [NOT_A_NUMBER] * (3 + len(PERCENTILES))
            lines.append(f"| {NAMES[m]} | {LABELS.get(c, c)} | {int(mine.sum())} | {int((mine & bad).sum())} | "
                         + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def over_variations(table: pa.Table, controller: str, parameter_set: int, metric: str) -> dict[str, float]:
    """The benchmark's statistic for one seed (mean and worst over the variations), then over the seeds: the mean
    of the per-seed means, the mean and the largest of the per-seed worsts. NaN when a run is unstable."""
    mask = (_column(table, "controller") == controller) & (_column(table, "parameter_set") == parameter_set)
    seeds, values, bad = _column(table, "seed")[mask], _column(table, metric)[mask], unstable(table)[mask]
    means, worsts = [], []
    for s in sorted(set(seeds.tolist())):
        v = values[seeds == s]
        if bad[seeds == s].any():
            means.append(math.nan)
            worsts.append(math.nan)
        else:
            means.append(float(np.mean(v)))
            worsts.append(float(np.max(v)))
    return {"variations": float(len(set(_column(table, "variation")[mask].tolist()))), "seeds": float(len(means)),
            "mean": float(np.mean(means)), "mean_worst": float(np.mean(worsts)), "worst": float(np.max(worsts)),
            "unstable": float(bad.sum())}


def variations_table(table: pa.Table) -> str:
    """Mean and worst over the variations per parameter set and controller, with the benchmark's reference for its
    own example controller (example1/evperf.m's plot ranges, parameter set 1)."""
    lines = ["| parameter set | controller | variations x seeds | unstable runs | NRPE 3σ mean | NRPE 3σ worst "
             "(mean over seeds) | NRPE 3σ worst | RPE p-p mean | RPE p-p worst (mean over seeds) | RPE p-p worst | "
             "benchmark's reference |", "|---" * 11 + "|"]
    for ps in sorted(set(_column(table, "parameter_set").tolist())):
        for c in _controllers(table):
            nrpe = over_variations(table, c, ps, "nrpe_3sigma_pct")
            rpe = over_variations(table, c, ps, "rpe_pp_pct")
            if not nrpe["seeds"]:
                continue
            reference = ""
            if c == "benchmark_baseline" and ps == 1:
                (n_lo, n_hi), (r_lo, r_hi) = EVPERF_RANGES["nrpe_3sigma"], EVPERF_RANGES["rpe_pp"]
                reference = (f"every variation: NRPE 3σ in [{n_lo:g}, {n_hi:g}], RPE p-p in [{r_lo:g}, {r_hi:g}] "
                             "(example1/evperf.m lines 100, 111)")
            lines.append(f"| v{ps} | {LABELS.get(c, c)} | {int(nrpe['variations'])} x {int(nrpe['seeds'])} | "
                         f"{int(nrpe['unstable'])} | {_fmt(nrpe['mean'])} | {_fmt(nrpe['mean_worst'])} | "
                         f"{_fmt(nrpe['worst'])} | {_fmt(rpe['mean'])} | {_fmt(rpe['mean_worst'])} | "
                         f"{_fmt(rpe['worst'])} | {reference} |")
    return "\n".join(lines) + "\n"


def unstable_text(table: pa.Table) -> str:
    """Which variations each controller is unstable on, and on how many of their seeds."""
    bad, ctrl, var = unstable(table), _column(table, "controller"), _column(table, "plant_variation")
    seeds = _column(table, "seed")
    lines = []
    for c in _controllers(table):
        names = sorted(set(var[bad & (ctrl == c)].tolist()))
        if not names:
            continue
        counts = [f"{n} ({int(np.sum(bad & (ctrl == c) & (var == n)))}/{int(np.sum((ctrl == c) & (var == n)))})"
                  for n in names]
        lines.append(f"- {LABELS.get(c, c)} is unstable on {len(names)} variations (unstable seeds / seeds): "
                     + ", ".join(counts) + ".")
    if not lines:
        return f"Every controller is stable on every variation and seed ({len(set(seeds.tolist()))} seeds).\n"
    return "\n".join(lines) + "\n"


def plot_distribution(table: pa.Table, out_png: Path) -> None:
    """CDF (left) and histogram (right) of NRPE 3 sigma per controller (stable runs)."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    ctrl, bad, nrpe = _column(table, "controller"), unstable(table), _column(table, "nrpe_3sigma_pct")
    finite = nrpe[~bad]
    # The histogram shows the bulk (up to 1.5 x the median); a loop unstable on a plant grows far beyond it.
    top = float(min(np.max(finite), 1.5 * np.median(finite))) if finite.size else 1.0
    bins = np.linspace(float(np.min(finite)), top, 41) if finite.size else 10
    for c in _controllers(table):
        mine = ctrl == c
        values = np.sort(nrpe[mine & ~bad])
        label = f"{LABELS.get(c, c)} ({int(mine.sum())} runs" + (f", {int((mine & bad).sum())} unstable"
                                                                  if (mine & bad).any() else "") + ")"
        left.step(values, np.arange(1, values.size + 1) / max(1, int(mine.sum())), where="post", label=label)
        beyond = int(np.sum(values > top))
        right.hist(values[values <= top], bins=bins, histtype="step", lw=1.5,
                   label=LABELS.get(c, c) + (f" ({beyond} runs > {top:.1f} %)" if beyond else ""))
    if finite.size and np.max(finite) > 3.0 * np.min(finite):
        left.set_xscale("log")
    left.set_xlabel("NRPE 3σ [% track]")
    left.set_ylabel("fraction of runs <= x")
    left.set_ylim(0, 1.02)
    left.legend(loc="lower right", fontsize=8)
    left.set_title("CDF of NRPE 3σ per controller")
    right.set_xlabel("NRPE 3σ [% track]")
    right.set_ylabel("runs per bin")
    right.legend(loc="upper right", fontsize=8)
    right.set_title("histogram of NRPE 3σ")
    for ax in (left, right):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def plot_per_variation(table: pa.Table, out_png: Path) -> None:
    """NRPE 3 sigma per variation (mean over seeds, bars from the smallest to the largest seed), per parameter set."""
    sets = sorted(set(_column(table, "parameter_set").tolist()))
    fig, axes = plt.subplots(1, len(sets), figsize=(6 * len(sets), 4), squeeze=False)
    ctrl, var, ps_col = _column(table, "controller"), _column(table, "variation"), _column(table, "parameter_set")
    nrpe, bad = _column(table, "nrpe_3sigma_pct"), unstable(table)
    for ax, ps in zip(axes[0], sets):
        for j, c in enumerate(_controllers(table)):
            xs, mean, lo, hi = [], [], [], []
            for v in sorted(set(var[ps_col == ps].tolist())):
                sel = (ctrl == c) & (ps_col == ps) & (var == v) & ~bad
                if sel.any():
                    xs.append(v + 0.2 * (j - 1))
                    mean.append(np.mean(nrpe[sel]))
                    lo.append(np.min(nrpe[sel]))
                    hi.append(np.max(nrpe[sel]))
            if xs:
                mean_a = np.array(mean)
                ax.errorbar(xs, mean_a, yerr=[mean_a - np.array(lo), np.array(hi) - mean_a], fmt="o", ms=3,
                            capsize=2, lw=1, label=LABELS.get(c, c), color=f"C{j}")
        bottom = ax.get_ylim()[0]
        for j, c in enumerate(_controllers(table)):  # variations where a controller is unstable on every seed
            gone = [v + 0.2 * (j - 1) for v in sorted(set(var[ps_col == ps].tolist()))
                    if not np.any((ctrl == c) & (ps_col == ps) & (var == v) & ~bad)
                    and np.any((ctrl == c) & (ps_col == ps) & (var == v))]
            if gone:
                ax.plot(gone, [bottom] * len(gone), "x", color=f"C{j}", ms=7, clip_on=False,
                        label=f"{LABELS.get(c, c)}: unstable")
        ax.set_xlabel("variation (loop-gain index x models + resonance model)")
        ax.set_ylabel("NRPE 3σ [% track]")
        ax.set_title(f"parameter set {ps}: mean over seeds, bar = seed range")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def worst_runs(table: pa.Table) -> dict[str, dict[str, Any]]:
    """Each controller's worst stable run by NRPE 3 sigma, re-simulated from its row alone: the row, whether its
    scores match the row's bit for bit, and its PES power spectrum (PES_FFT.m's 'psd', after the transient)."""
    out = {}
    ctrl, bad, rows = _column(table, "controller"), unstable(table), _column(table, "row")
    nrpe = _column(table, "nrpe_3sigma_pct")
    for c in _controllers(table):
        sel = np.flatnonzero((ctrl == c) & ~bad)
        if not sel.size:
            continue
        record = row_of(table, int(rows[sel[np.argmax(nrpe[sel])]]))
        spec = RunSpec(record["row"], record["plant_variation"], record["controller"], record["seed"], (),
                       tuple(json.loads(record["overrides"])))
        _, series = simulate_benchmark_runs([spec])
        again = pes_row(series, 0)
        same = same_pes_scores(again, record)  # the row may come from the online sums
        skip = transient_samples(SAMPLE_TIME)
        pes = position_error_tracks(series.y[0], series.qd[0], TRACK_PITCH)[skip:] * PERCENT_PER_TRACK
        f, psd = pes_psd(pes, SAMPLE_TIME, nfft=min(SPECTRUM_NFFT, 2 * (pes.size // 4)))
        out[c] = {"record": record, "same": same, "f": f, "psd": psd}
    return out


def plot_spectra(worst: dict[str, dict[str, Any]], out_png: Path) -> None:
    """One panel per controller (same axes): the PES PSD of its worst run."""
    fig, axes = plt.subplots(len(worst), 1, figsize=(8, 2.4 * len(worst) + 0.6), sharex=True, sharey=True,
                             squeeze=False)
    for j, (ax, (c, w)) in enumerate(zip(axes[:, 0], worst.items())):
        r = w["record"]
        ax.loglog(w["f"][1:], w["psd"][1:], lw=0.7, color=f"C{j}", label=f"{LABELS.get(c, c)}: "
                  f"{r['plant_variation']}, seed {r['seed']} (NRPE 3σ {r['nrpe_3sigma_pct']:.2f} %)")
        ax.set_ylabel("PSD [(% track)²/Hz]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="lower left", fontsize=8)
    axes[-1, 0].set_xlabel("frequency [Hz]")
    axes[0, 0].set_title("PES spectrum of each controller's worst run (PES_FFT.m's psd: Hann, 50 % overlap)")
    fig.tight_layout()
    fig.savefig(out_png, dpi=110)
    plt.close(fig)


def benchmark_sections(table: pa.Table, results: Path, figures: Path) -> list[str]:
    """The report's body for a benchmark sweep (after report.header)."""
    plot_distribution(table, figures / "nrpe_3sigma_distribution.png")
    plot_per_variation(table, figures / "nrpe_3sigma_per_variation.png")
    worst = worst_runs(table)
    plot_spectra(worst, figures / "worst_pes_spectra.png")
    lines = [
        "Scores as the benchmark computes them (example1/evperf.m, PES_PlotTD.m): the first 10 ms skipped, the "
        "complete revolutions reshaped to revolutions x 220 sectors, RPE the per-sector mean, NRPE the rest; in % "
        "of the 254 nm track pitch. A run is unstable when it diverged or its PES left +-5 tracks "
        "(TPE p-p > 1000 %); its scores are left out.", "",
        "## Mean and worst over the plant variations", "",
        "The benchmark's statistic (example1/00Readme.txt: every variation, mean and worst value), for each seed "
        "(one disturbance realisation for every variation), then over the seeds.", "",
        variations_table(table), unstable_text(table),
        "## Every run, per controller", "", stats_table(table),
        "## Distribution of NRPE 3σ", "", "![CDF and histogram of NRPE 3 sigma](figures/nrpe_3sigma_distribution.png)",
        "", "![NRPE 3 sigma per variation](figures/nrpe_3sigma_per_variation.png)", "",
        "## Worst runs and their PES spectra", "",
        "Each controller's worst stable run by NRPE 3σ, re-simulated from its row (scores equal to the row's: "
        + ", ".join(f"{LABELS.get(c, c)} {'yes' if w['same'] else 'NO'}" for c, w in worst.items()) + "; "
        f"NRPE and total 3σ to {ONLINE_RTOL:g} relative, as the sweep's online sums give them).", "",
        "| controller | row | variation | seed | NRPE 3σ | RPE p-p | total 3σ | re-run through the node graph |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for c, w in worst.items():
        r = w["record"]
        rerun = f"`python bringup_scripts/run_sweep.py --rerun {results} --row {r['row']}`"
        lines.append(f"| {LABELS.get(c, c)} | {r['row']} | {r['plant_variation']} | {r['seed']} | "
                     f"{_fmt(r['nrpe_3sigma_pct'])} | {_fmt(r['rpe_pp_pct'])} | {_fmt(r['total_3sigma_pct'])} | "
                     f"{rerun} |")
    lines += ["", "![PES spectra of the worst runs](figures/worst_pes_spectra.png)", "",
              "Spectrum: evaluation.pes.pes_psd (PES_FFT.m's 'psd' option: MATLAB's hanning window, 50 % overlap, "
              f"segments averaged; {SPECTRUM_NFFT}-point segments) of the PES after the transient; the RRO shows as "
              "lines at the 120 Hz spindle harmonics.", ""]
    return lines
