"""The sweep report: statistics per controller (mean, percentiles, worst), the CDF of the main metric, and the error
spectrum of each controller's worst run (re-simulated from its row, its metrics checked against the row).

Every metric here is "larger is worse"; NaN means the run never settled (or recovered) within its record, or
diverged: such runs are counted, and are the worst of all.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only
import matplotlib.pyplot as plt
import numpy as np
import pyarrow as pa

from hdd_common.number_format import format_number
from hdd_tools.engine.batch_simulator import simulate_batch
from hdd_tools.analysis.table2 import rows_of

from .plan import (BENCHMARK_SCENARIO, GAIN_SCALE, GAINS, INERTIA_ERROR, VARIATION_GROUPS,
                   variation_family)
from .results import read_results, row_config, row_of
from .tasks import METRICS, PES_METRICS, SCORES_RTOL, same_scores, score_row

PERCENTILES = (5, 50, 95)
LABELS = {"pd": "PD", "rise_nn": "RISE-NN"}
UNITS = {"settling_ms": "ms", "settling_5pct_ms": "ms", "settling_2pct_ms": "ms", "recovery_ms": "ms",
         "overshoot_pct": "%", "disturbance_peak_pct": "% of step", "max_abs_u": "V", "energy": "",
         "rms_error_um": "um", "peak_error_um": "um", "pes_3sigma_um": "um"}
REPORT_METRICS = ("settling_ms", "overshoot_pct", "recovery_ms", "disturbance_peak_pct", "max_abs_u",
                  "rms_error_um", "pes_3sigma_um")


def main_metric(scenario: str) -> str:
    """The scenario's first row of the paper's Table 2 (settling time, recovery time for the disturbance)."""
    return rows_of(scenario)[0].key


def stats(values: np.ndarray) -> dict[str, float]:
    """n, how many are NaN, mean, std, the percentiles and the worst (max) of the finite values."""
    finite = values[np.isfinite(values)]
    out = {"n": float(values.size), "nan": float(values.size - finite.size)}
    if finite.size:
        out.update(mean=float(np.mean(finite)), std=float(np.std(finite)), worst=float(np.max(finite)),
                   **{f"p{p}": float(np.percentile(finite, p)) for p in PERCENTILES})
    return out


def worst_row(table: pa.Table, controller: str, metric: str) -> int:
    """The row of ``controller`` with the largest ``metric`` (a NaN one first: never settled)."""
    mask = np.array(table.column("controller").to_pylist()) == controller
    rows = table.column("row").to_numpy()[mask]
    values = table.column(metric).to_numpy()[mask]
    nan = np.flatnonzero(~np.isfinite(values))
    return int(rows[nan[0]] if nan.size else rows[int(np.argmax(values))])


def stats_table(table: pa.Table, metrics: list[str]) -> str:
    controllers = sorted(set(table.column("controller").to_pylist()))
    head = ["metric", "controller", "runs", "not settled / NaN", "mean", "std",
            *(f"p{p}" for p in PERCENTILES), "worst"]
    lines = ["| " + " | ".join(head) + " |", "|---" * len(head) + "|"]
    ctrl = np.array(table.column("controller").to_pylist())
    for m in metrics:
        for c in controllers:
            s = stats(table.column(m).to_numpy()[ctrl == c])
            unit = f" [{UNITS[m]}]" if UNITS.get(m) else ""
            lines.append(f"| {m}{unit} | {LABELS.get(c, c)} | {int(s['n'])} | {int(s['nan'])} | "
                         + " | ".join(format_number(s.get(k, math.nan)) for k in ("mean", "std", *(f"p{p}" for p in
                                                                                          PERCENTILES), "worst"))
                         + " |")
    return "\n".join(lines) + "\n"


def plot_cdf(table: pa.Table, metric: str, out_png: Path) -> None:
    """Empirical CDF of ``metric`` per controller; runs that never settled are the missing part of each curve."""
    fig, ax = plt.subplots(figsize=(7, 4))
    ctrl = np.array(table.column("controller").to_pylist())
    for c in sorted(set(ctrl)):
        values = table.column(metric).to_numpy()[ctrl == c]
        finite = np.sort(values[np.isfinite(values)])
        frac = np.arange(1, finite.size + 1) / values.size
        nan = values.size - finite.size
        ax.step(finite, frac, where="post", label=f"{LABELS.get(c, c)} ({values.size} runs"
                + (f", {nan} never settled" if nan else "") + ")")
    ax.set_xlabel(f"{metric} [{UNITS.get(metric, '')}]")
    ax.set_ylabel("fraction of runs <= x")
    ax.set_ylim(0, 1.02)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(f"CDF of {metric} per controller")
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)


def plot_spectra(spectra: dict[str, tuple[np.ndarray, np.ndarray, str]], out_png: Path) -> None:
    """RMS amplitude spectrum of the tracking error e1 of each controller's worst run."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for c, (f, amp, label) in spectra.items():
        ax.loglog(f[1:], amp[1:] * 1e6, lw=1, label=f"{LABELS.get(c, c)}: {label}")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("RMS amplitude of e1 [um]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title("error spectrum of each controller's worst run (Hann window, whole record)")
    fig.tight_layout()
    fig.savefig(out_png, dpi=120)
    plt.close(fig)


def worst_runs(table: pa.Table, metric: str) -> dict[str, dict[str, Any]]:
    """Each controller's worst row, re-simulated: the row, its error spectrum, and whether its metrics match."""
    from scipy.signal import periodogram

    out = {}
    for c in sorted(set(table.column("controller").to_pylist())):
        record = row_of(table, worst_row(table, c, metric))
        cfg = row_config(record)
        bt = simulate_batch([cfg.physics()])
        again = score_row(cfg, bt, 0)
        same = same_scores(again, record)  # the row may come from the online scores
        f, power = periodogram(bt.e1[0], fs=1.0 / bt.sample_time, window="hann", scaling="spectrum")
        out[c] = {"record": record, "same": same, "f": f, "amplitude": np.sqrt(power)}
    return out


def _axes_of(table: pa.Table) -> list[str]:
    fixed = {"row", "plant_variation", "controller", "scenario", "seed", "num_samples", "overrides",
             "diverged_at", "parameter_set", "variation", *METRICS, *PES_METRICS}
    return [n for n in table.column_names if n not in fixed]


def write_report(results: Path, out_dir: Path, metric: str | None = None) -> Path:
    """Write ``out_dir/report.md`` and its figures under ``out_dir/figures``; returns the report's path."""
    table, info = read_results(results)
    plan = info.get("plan", {})
    scenario = table.column("scenario")[0].as_py()
    if scenario == BENCHMARK_SCENARIO:
        return write_benchmark_report(table, info, results, Path(out_dir), metric)
    metric = metric or main_metric(scenario)
    if metric not in METRICS:
        from hdd_tools.engine.run_config import ConfigError

        raise ConfigError(f"unknown metric {metric!r}, must be one of {', '.join(METRICS)}")
    figures = Path(out_dir) / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    plot_cdf(table, metric, figures / f"cdf_{metric}.png")
    worst = worst_runs(table, metric)
    plot_spectra({c: (w["f"], w["amplitude"], f"row {w['record']['row']}, {metric} {format_number(w['record'][metric])}")
                  for c, w in worst.items()}, figures / "worst_error_spectrum.png")
    shown = [metric, *(m for m in REPORT_METRICS if m != metric and np.isfinite(table.column(m).to_numpy()).any())]
    axes = _axes_of(table)
    lines = [
        *header(table, info, axes),
        f"## Statistics per controller (main metric: {metric})", "",
        "Percentiles and worst over the runs that settled; \"not settled / NaN\" counts the others.", "",
        stats_table(table, shown),
        f"## {metric}", "", f"![CDF of {metric}](figures/cdf_{metric}.png)", "",
        "## Worst runs", "",
        "Each controller's worst run by " + metric + ", re-simulated from its row (metrics equal to the row's: "
        + ", ".join(f"{LABELS.get(c, c)} {'yes' if w['same'] else 'NO'}" for c, w in worst.items())
        + f"; energy, RMS and PES 3σ to {SCORES_RTOL:g} relative, as the sweep's online scores give them).", "",
        "| controller | row | seed | " + " | ".join(axes) + f" | {metric} | re-run through the node graph |",
        "|---" * (4 + len(axes)) + "|---|",
    ]
    for c, w in worst.items():
        r = w["record"]
        lines.append(f"| {LABELS.get(c, c)} | {r['row']} | {r['seed']} | "
                     + " | ".join(format_number(r[a]) for a in axes) + f" | {format_number(r[metric])} | "
                     f"`python bringup_scripts/run_sweep.py --rerun {results} --row {r['row']}` |")
    resolution = float(next(iter(worst.values()))["f"][1])  # 1 / record length
    lines += ["", "![error spectrum of the worst runs](figures/worst_error_spectrum.png)", "",
              f"Spectrum: RMS amplitude per bin of the tracking error e1 over the whole record (Hann window, "
              f"scipy.signal.periodogram), {resolution:.3g} Hz bins.", ""]
    if INERTIA_ERROR in axes and not plan.get("random"):
        lines += [f"## {metric} by inertia error (mean / worst over the other axes and seeds)", "",
                  by_axis_table(table, INERTIA_ERROR, metric), ""]
    path = Path(out_dir) / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def write_benchmark_report(table: pa.Table, info: dict[str, Any], results: Path, out_dir: Path,
                           metric: str | None) -> Path:
    """The report of a sweep on the HDD benchmark plant (pes_report); its main metric is NRPE 3 sigma."""
    from .pes_report import benchmark_sections

    if metric not in (None, "nrpe_3sigma_pct"):
        from hdd_tools.engine.run_config import ConfigError

        raise ConfigError(f"--metric {metric!r}: a benchmark sweep's report is on nrpe_3sigma_pct")
    figures = out_dir / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    lines = [*header(table, info, _axes_of(table)), *benchmark_sections(table, results, figures)]
    path = out_dir / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


def variations_text(names: list[str]) -> str:
    """The variations by name, or by family with a count when there are many (nss_v1: 30 of 30)."""
    if len(names) <= 6:
        return ", ".join(names)
    families: dict[str, int] = {}
    for name in names:
        families[variation_family(name)] = families.get(variation_family(name), 0) + 1
    return ", ".join(f"{f}: {n}" + (f" of {len(VARIATION_GROUPS[f])}" if f in VARIATION_GROUPS else "")
                     for f, n in families.items())


def header(table: pa.Table, info: dict[str, Any], axes: list[str]) -> list[str]:
    """Title, command, what was swept and how fast it ran (from the results file's metadata)."""
    plan = info.get("plan", {})
    variations = plan.get("plant_variations", [])
    points = (f"{plan['random']} random points (seed {plan['random_seed']})" if plan.get("random")
              else f"{math.prod(len(v) for v in plan.get('axes', {}).values())} grid point(s)")
    diverged = int(np.sum(table.column("diverged_at").to_numpy() >= 0))
    ranges = [f"{a} in [{min(v):g}, {max(v):g}]" + ("" if plan.get("random") else f" ({len(v)} values)")
              for a, v in plan.get("axes", {}).items()]
    gains = "; ".join("/".join(g) for g in GAINS.values())
    where = "the embedded LocalCluster" if info.get("scheduler") == "embedded" else info.get("scheduler", "?")
    return [
        f"# Monte-Carlo sweep: {table.column('scenario')[0].as_py()}", "",
        f"Command: `{info.get('command', '?')}` (project {info.get('project_version', '?')}, "
        f"{info.get('created', '?')}).", "",
        f"{table.num_rows} runs = {len(variations)} plant variation(s) ({variations_text(variations)}) x {points} x "
        f"{len(plan.get('controllers', []))} controllers x {len(plan.get('seeds', []))} seed(s); "
        f"{int(table.column('num_samples')[0].as_py())} samples each; {diverged} diverged.", "",
        "Axes: " + (", ".join(ranges) or "none")
        + (f"; `gain_scale` multiplies {gains}." if GAIN_SCALE in axes else ".")
        + (f" Every run also has: `{' '.join(plan['overrides'])}`." if plan.get("overrides") else ""), "",
        f"Ran on {where} with {info.get('workers', '?')} worker(s), {info.get('tasks', '?')} tasks: "
        f"{info.get('wall_time_s', math.nan):.2f} s, {info.get('samples_per_second', math.nan):,.0f} samples/s.", "",
    ]


def by_axis_table(table: pa.Table, axis: str, metric: str) -> str:
    ctrl = np.array(table.column("controller").to_pylist())
    values = table.column(axis).to_numpy()
    m = table.column(metric).to_numpy()
    controllers = sorted(set(ctrl))
    lines = [f"| {axis} | " + " | ".join(f"{LABELS.get(c, c)} mean | {LABELS.get(c, c)} worst" for c in controllers)
             + " |", "|---" * (1 + 2 * len(controllers)) + "|"]
    for v in sorted(set(values.tolist())):
        cells = []
        for c in controllers:
            s = stats(m[(values == v) & (ctrl == c)])
            worst = "never settled" if s["nan"] else format_number(s.get("worst", math.nan))
            cells += [format_number(s.get("mean", math.nan)), worst]
        lines.append(f"| {v:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"

