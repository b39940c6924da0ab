"""The paper's study through the node graph: 4 scenarios x {PD, RISE-NN} x {Te = 50 us, quasi-continuous},
one bag per run, scored from the bags, plotted, and written up beside the paper's Table 2 (no rclpy here).

Energy E = sum |u_k| depends on how many samples a run has; runs at Te/10 report E * Te/50us so that every
E in the table is on the paper's 50 us sample grid (see docs/paper-readings.md).
"""
from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from hdd_tools.bag import read_series
from hdd_tools.rostools.graph_runner import RunResult, run_graph
from hdd_tools.evaluation.plots import plot_scenario
from hdd_tools.engine.run_config import SCENARIOS, RunConfig, build_run_config, project_version, run_info
from hdd_tools.evaluation.scorer import PAPER_TABLE2, score_bag

PAPER_TE = 5e-5
SAMPLE_TIMES = {"sampled": 5e-5, "quasi_continuous": 5e-6}
CONTROLLERS = ("pd", "rise_nn")
# Table 2 rows per scenario: (label, our score key, paper key)
TABLE_ROWS = {
    "sine": [("settling time [ms]", "settling_ms", "settling_ms"), ("max overshoot [%]", "overshoot_pct",
             "overshoot_pct"), ("max abs u [V]", "max_abs_u", "max_abs_u"), ("energy E", "energy_50us", "energy")],
    "step": [("settling time 5% [ms]", "settling_ms", "settling_ms"), ("max overshoot [%]", "overshoot_pct",
             "overshoot_pct"), ("max abs u [V]", "max_abs_u", "max_abs_u"), ("energy E", "energy_50us", "energy")],
    "disturbance": [("recovery time [ms]", "recovery_ms", "recovery_ms"),
                    ("max overshoot after impulse [% of step]", "disturbance_peak_pct", "overshoot_pct"),
                    ("max abs u [V]", "max_abs_u", "max_abs_u"), ("energy E", "energy_50us", "energy")],
    "inertia": [("settling time 5% [ms]", "settling_ms", "settling_ms"), ("max overshoot [%]", "overshoot_pct",
                "overshoot_pct"), ("max abs u [V]", "max_abs_u", "max_abs_u"), ("energy E", "energy_50us", "energy")],
}


def study_configs(overrides: list[str] | None = None) -> list[tuple[str, RunConfig]]:
    """(sampling label, config) for every run of the study."""
    runs = []
    for label, te in SAMPLE_TIMES.items():
        for scenario in SCENARIOS:
            base = build_run_config(scenario, "pd", overrides=overrides)
            samples = round(base.num_samples * PAPER_TE / te)  # same simulated duration at every Te
            for controller in CONTROLLERS:
                cfg = build_run_config(scenario, controller, overrides=[
                    *(overrides or []), f"sample_time:={te!r}", f"num_samples:={samples}"])
                runs.append((label, cfg))
    return runs


def _reusable(run_dir: Path, cfg: RunConfig, mode: str) -> bool:
    # A clean checkout's bag made with the same parameters is the same run (deterministic): reuse it.
    info_file, bag = run_dir / "run_info.json", run_dir / "bag" / "metadata.yaml"
    if not (info_file.exists() and bag.exists()) or project_version().endswith("-dirty"):
        return False
    try:
        old = json.loads(info_file.read_text())
    except ValueError:
        return False
    new = run_info(cfg, mode=mode)
    keys = [k for k in new if k.startswith(("plant.", "controller.")) or k in ("project_version", "mode")]
    return all(old.get(k) == new[k] for k in keys)


def run_study(out: Path, overrides: list[str] | None = None, force: bool = False,
              progress: Callable[[str], None] = print, composed: bool = False) -> list[dict[str, Any]]:
    """``composed``: each run's nodes in one process (hdd_tools.rostools.composed), else separate processes."""
    runs = study_configs(overrides)
    mode = "composed" if composed else "node_graph"
    scores = []
    for i, (label, cfg) in enumerate(runs, 1):
        run_dir = out / "runs" / cfg.name()
        prefix = f"[{i:2d}/{len(runs)}] {cfg.scenario:<11} {cfg.controller_type:<7} Te={float(cfg.plant['sample_time'])*1e6:g} us"
        if not force and _reusable(run_dir, cfg, mode):
            progress(f"{prefix}: unchanged, reusing {run_dir / 'bag'}")
        else:
            if run_dir.exists():
                import shutil

                shutil.rmtree(run_dir)
            t0 = time.monotonic()
            if composed:
                from hdd_tools.rostools.composed import run_composed

                result: RunResult = run_composed(cfg, run_dir, record=True, timeout=600, quiet=True)
            else:
                result = run_graph(cfg, run_dir, record=True, timeout=600)
            progress(f"{prefix}: {cfg.num_samples} samples in {time.monotonic() - t0:.1f} s "
                     f"({result.samples_per_second:.0f} samples/s lock-step)")
        score = score_bag(run_dir / "bag")
        te = float(cfg.plant["sample_time"])
        score["energy_50us"] = score["energy"] * te / PAPER_TE
        score["sampling"] = label
        score["sample_time_us"] = te * 1e6
        score["run"] = cfg.name()
        scores.append(score)
    return scores


def _cell(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        if value != value:
            return "never"
        return f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"
    return str(value)


def table2_markdown(scores: list[dict[str, Any]]) -> str:
    by = {(s["scenario"], s["controller"], s["sampling"]): s for s in scores}
    lines = []
    for scenario in SCENARIOS:
        lines += [f"### {scenario}", "",
                  "| metric | PD Te=50us | PD quasi-cont. | PD paper | RISE-NN Te=50us | RISE-NN quasi-cont. "
                  "| RISE-NN paper |", "|---|---|---|---|---|---|---|"]
        for label, key, paper_key in TABLE_ROWS[scenario]:
            cells = []
            for controller in CONTROLLERS:
                for sampling in SAMPLE_TIMES:
                    cells.append(_cell(by.get((scenario, controller, sampling), {}).get(key)))
                cells.append(_cell(PAPER_TABLE2[scenario][controller].get(paper_key)))
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def write_report(out: Path, scores: list[dict[str, Any]], command: str) -> Path:
    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    for sampling in SAMPLE_TIMES:
        for scenario in SCENARIOS:
            series = {s["controller"]: read_series(Path(s["bag"]))
                      for s in scores if s["scenario"] == scenario and s["sampling"] == sampling}
            te = SAMPLE_TIMES[sampling] * 1e6
            plot_scenario(series, figures / f"{scenario}_{sampling}.png",
                          f"{scenario}: PD vs RISE-NN, Te = {te:g} us ({sampling.replace('_', '-')})")
    (out / "scores.json").write_text(json.dumps(scores, indent=1, default=str))
    report = out / "report.md"
    lines = [
        "# The paper's study through the node graph", "",
        f"Made by `{command}` at project version `{project_version()}`. Every number below is read back from "
        "the run's MCAP bag (`runs/<run>/bag`) by the scorer; 'quasi-cont.' runs plant and controller at "
        "Te/10 = 5 us. Energy E is on the paper's 50 us grid (sum |u_k| x Te/50us) over the whole run. "
        "Readings of the paper behind each choice: docs/paper-readings.md.", "",
        table2_markdown(scores), "## Figures", "",
    ]
    for sampling in SAMPLE_TIMES:
        for scenario in SCENARIOS:
            lines.append(f"![{scenario} {sampling}](figures/{scenario}_{sampling}.png)")
    lines += ["", "## Runs", "", "| run | samples | settling 5% [ms] | settling 2% [ms] | RMS error [um] "
              "| PES 3 sigma [um] |", "|---|---|---|---|---|---|"]
    for s in scores:
        lines.append(f"| {s['run']} | {s['samples']} | {_cell(s.get('settling_5pct_ms'))} | "
                     f"{_cell(s.get('settling_2pct_ms'))} | {_cell(s.get('rms_error_um'))} | "
                     f"{_cell(s.get('pes_3sigma_um'))} |")
    report.write_text("\n".join(lines) + "\n")
    return report
