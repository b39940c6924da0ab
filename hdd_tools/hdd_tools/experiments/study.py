"""The paper's study through the node graph: the paper's four scenarios and the ones beyond it x {PD, RISE-NN} x
{Te = 50 us, quasi-continuous Te/10} x the configurations (the paper's; RISE with anti-windup once the controller
has an anti-windup parameter; the NN off on the scenarios beyond the paper), one bag per run, scored from the bags,
plotted, and written up beside every one of the paper's 32 Table 2 cells, with the stability margins of each
scenario's linearised loop (no rclpy here).

Energy E = sum |u_k| depends on how many samples a run has; runs at Te/10 report E * Te/50us so that every
E in the table is on the paper's 50 us sample grid (see docs/paper-readings.md).
"""
from __future__ import annotations

import functools
import json
import math
import shutil
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hdd_common.number_format import format_number
from hdd_controller_pkg.parameters import PARAMETERS as CONTROLLER_PARAMETERS
from hdd_tools.bag import read_series
from hdd_tools.engine.run_config import RunConfig, project_version, run_info
from hdd_tools.analysis import table2
from hdd_tools.analysis.scorer import score_bag
from hdd_tools.engine.study_scenarios import EXTRA_SCENARIOS, PAPER_SCENARIOS, STUDY_SCENARIOS, study_config
from hdd_tools.rostools.graph_runner import RunResult, check_bag, run_graph

PAPER_TE = 5e-5
SAMPLE_TIMES = {"sampled": 5e-5, "quasi_continuous": 5e-6}
SAMPLING_NAMES = {"sampled": "50 us", "quasi_continuous": "5 us"}
CONTROLLERS = table2.CONTROLLERS
# The anti-windup parameter of the controller, under either name it was planned with; None before it exists.
ANTI_WINDUP_PARAMETER = next((name for name in ("anti_windup.strategy", "rise.anti_windup")
                              if any(spec.name == name for spec in CONTROLLER_PARAMETERS)), None)
ANTI_WINDUP_STRATEGY = "conditional_integration"  # the strategy the study's anti-windup columns use


@dataclass(frozen=True)
class Configuration:
    """A set of overrides the study runs on top of each scenario file."""

    name: str  # 'paper', 'anti_windup', 'nn_off'
    title: str
    suffix: str  # appended to the run name
    overrides: tuple[str, ...] = ()
    controllers: tuple[str, ...] = CONTROLLERS
    scenarios: tuple[str, ...] = STUDY_SCENARIOS


def has_anti_windup() -> bool:
    """True when the controller declares an anti-windup parameter (after the engine's anti-windup is merged)."""
    return ANTI_WINDUP_PARAMETER is not None


def configurations() -> list[Configuration]:
    """The study's configurations; the anti-windup one only when the controller has the parameter (PD has no
    integral: it runs in the paper's configuration only)."""
    configs = [Configuration("paper", "as in the paper (no anti-windup)", "")]
    if has_anti_windup():
        configs.append(Configuration("anti_windup", f"RISE with anti-windup ({ANTI_WINDUP_STRATEGY})", "_aw",
                                     (f"{ANTI_WINDUP_PARAMETER}:={ANTI_WINDUP_STRATEGY}",), ("rise_nn",)))
    configs.append(Configuration("nn_off", "RISE with the NN off", "_nn_off", ("nn.enabled:=false",),
                                 ("rise_nn",), tuple(EXTRA_SCENARIOS)))
    return configs


@dataclass(frozen=True)
class StudyRun:
    sampling: str
    configuration: Configuration
    cfg: RunConfig

    @property
    def name(self) -> str:
        return self.cfg.name() + self.configuration.suffix


def study_configs(overrides: list[str] | None = None) -> list[StudyRun]:
    """Every run of the study."""
    runs = []
    for configuration in configurations():
        for label, te in SAMPLE_TIMES.items():
            for scenario in configuration.scenarios:
                base = study_config(scenario, "pd", overrides)
                samples = round(base.num_samples * PAPER_TE / te)  # same simulated duration at every Te
                for controller in configuration.controllers:
                    cfg = study_config(scenario, controller, [
                        *(overrides or []), *configuration.overrides, f"sample_time:={te!r}",
                        f"num_samples:={samples}"])
                    runs.append(StudyRun(label, configuration, cfg))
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
              progress: Callable[[str], None] = print, composed: bool = False,
              runs: Sequence[StudyRun] | None = None, nodes_once: bool = False,
              figures: bool = False, lanes: int = 1) -> list[dict[str, Any]]:
    """``composed``: each run's nodes in one process (hdd_tools.rostools.composed), else separate processes.
    ``nodes_once``: separate processes started once (per set of read-only values) and driven through their lifecycle
    transitions run by run (hdd_tools.rostools.managed_graph); the same bags. ``figures``: the report's margins
    are computed, and each of its figures drawn as soon as its runs are scored, beside the next runs (write_report
    then takes them as they are). ``lanes`` (nodes_once): that many managed graphs side by side, each on a ROS
    domain of its own (hdd_tools.rostools.managed_lanes); the same bags."""
    runs = list(runs) if runs is not None else study_configs(overrides)
    if nodes_once and not composed:
        from hdd_tools.rostools.managed_lanes import managed_lanes

        # Grouped by sample time (read only on a running node: one node pair per group), scores in the study's order;
        # with lanes, the longest runs of a group first, so that the lanes end their groups at about the same time.
        order = sorted(range(len(runs)), key=lambda i: (float(runs[i].cfg.plant["sample_time"]),
                                                        -runs[i].cfg.num_samples if lanes > 1 else 0))
        with managed_lanes(out / "nodes", lanes, timeout=600) as graphs:
            done = _run_all(out, [runs[i] for i in order], force, progress, composed, graphs,
                            tuple(overrides or ()) if figures else None)
        scores: list[dict[str, Any]] = [{}] * len(runs)
        for score, i in zip(done, order):
            scores[i] = score
        return scores
    return _run_all(out, runs, force, progress, composed, [], tuple(overrides or ()) if figures else None)


def _run_all(out: Path, runs: Sequence[StudyRun], force: bool, progress: Callable[[str], None], composed: bool,
             graphs: Sequence[Any], report: tuple[str, ...] | None) -> list[dict[str, Any]]:
    """Each run, then its scoring (and the figure it completes) in a thread beside the next run: the loop runs in
    the node processes (``graphs``: managed graphs, each taking the next run; none: fresh nodes per run).
    ``report``: the overrides the report's margins are computed with there too (else None: neither figures nor
    margins)."""
    mode = "composed" if composed else "node_graph"
    figure_runs: dict[tuple[str, str], set[str]] = {}
    for run in runs:
        figure_runs.setdefault((run.cfg.scenario, run.sampling), set()).add(run.name)
    scored: dict[str, dict[str, Any]] = {}

    def score(run: StudyRun, run_dir: Path, check: bool) -> dict[str, Any]:
        if check:  # what graph.run leaves to its caller: one message per sample on every loop topic
            check_bag(run_dir / "bag", run.cfg.num_samples)
        scored[run.name] = result = _score(run, run_dir)
        names = figure_runs[(run.cfg.scenario, run.sampling)]
        if report is not None and names <= scored.keys():
            draw_figure(out / "figures", run.cfg.scenario, run.sampling, [scored[n] for n in names])
        return result

    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="study-scoring") as scoring:
        if report is not None:
            scoring.submit(_all_margins, sorted({r.cfg.scenario for r in runs}), report)
        pending: list[Future[dict[str, Any]] | None] = [None] * len(runs)

        def run_one(i: int, run: StudyRun, graph: Any) -> None:
            for done in (f for f in pending if f is not None and f.done()):
                done.result()  # a scoring that failed stops the study now
            cfg = run.cfg
            run_dir = out / "runs" / run.name
            prefix = (f"[{i + 1:2d}/{len(runs)}] {cfg.scenario:<11} {cfg.controller_type:<7} "
                      f"Te={float(cfg.plant['sample_time']) * 1e6:g} us {run.configuration.name}")
            check = False
            if not force and _reusable(run_dir, cfg, mode):
                progress(f"{prefix}: unchanged, reusing {run_dir / 'bag'}")
            else:
                if run_dir.exists():
                    shutil.rmtree(run_dir)
                t0 = time.monotonic()
                if composed:
                    from hdd_tools.rostools.composed import run_composed

                    result: RunResult = run_composed(cfg, run_dir, record=True, timeout=600, quiet=True)
                elif graph is not None:
                    result = graph.run(cfg, run_dir, check=False)
                    check = True
                else:
                    result = run_graph(cfg, run_dir, record=True, timeout=600)
                progress(f"{prefix}: {cfg.num_samples} samples in {time.monotonic() - t0:.1f} s "
                         f"({result.samples_per_second:.0f} samples/s lock-step)")
            pending[i] = scoring.submit(score, run, run_dir, check)

        if len(graphs) > 1:
            from hdd_tools.rostools.managed_lanes import run_lanes

            run_lanes(list(enumerate(runs)), graphs, lambda job, graph: run_one(*job, graph))
        else:
            for i, run in enumerate(runs):
                run_one(i, run, graphs[0] if graphs else None)
        return [f.result() for f in pending if f is not None]


def _score(run: StudyRun, run_dir: Path) -> dict[str, Any]:
    score = score_bag(run_dir / "bag")
    te = float(run.cfg.plant["sample_time"])
    score["energy_50us"] = score["energy"] * te / PAPER_TE
    score["sampling"] = run.sampling
    score["sample_time_us"] = te * 1e6
    score["configuration"] = run.configuration.name
    score["run"] = run.name
    return score


# ---------------------------------------------------------------------------------------------------------------
# The report


def _cell(value: Any) -> str:
    return format_number(value, 3, plain_from=1000)


def _versus(value: float | None, paper: float) -> str:
    """'7.5 (+35 %)'; bold when more than 10 % away from the paper."""
    if value is None:
        return "-"
    if not math.isfinite(value):
        return "**never**"
    d = table2.relative_difference(value, paper)
    text = f"{_cell(value)} ({100 * d:+.0f} %)"
    return f"**{text}**" if table2.differs(value, paper) else text


def _index(scores: list[dict[str, Any]]) -> dict[tuple[str, str, str, str], dict[str, Any]]:
    return {(s["scenario"], s["controller"], s["sampling"], s.get("configuration", "paper")): s for s in scores}


def _columns(scores: list[dict[str, Any]]) -> list[tuple[str, str, str]]:
    """(sampling, configuration, header) of our columns: the paper's configuration, then anti-windup if run."""
    configs = ["paper"] + (["anti_windup"] if any(s.get("configuration") == "anti_windup" for s in scores) else [])
    return [(sampling, c, SAMPLING_NAMES[sampling] + (" anti-windup" if c == "anti_windup" else ""))
            for c in configs for sampling in SAMPLE_TIMES]


def _lookup(by: dict[tuple[str, str, str, str], dict[str, Any]], scenario: str, controller: str, sampling: str,
            configuration: str) -> dict[str, Any]:
    # PD has no integral: its anti-windup column is its paper run.
    got = by.get((scenario, controller, sampling, configuration))
    return got if got is not None else by.get((scenario, controller, sampling, "paper"), {})


def table2_markdown(scores: list[dict[str, Any]]) -> str:
    """The 32 Table 2 cells, one row each: the paper's value, ours per sampling (and anti-windup), the difference in
    % (bold beyond 10 %) and a one-line reason for every cell that differs."""
    by, columns = _index(scores), _columns(scores)
    lines = ["| scenario | metric | controller | paper | " + " | ".join(h for _s, _c, h in columns)
             + " | why it differs (> 10 %) |", "|---" * (5 + len(columns)) + "|"]
    for cell in table2.cells():
        values = [cell.row.ours(_lookup(by, cell.scenario, cell.controller, s, c)) for s, c, _h in columns]
        why = table2.reason(cell) if any(table2.differs(v, cell.paper) for v in values) else ""
        lines.append(f"| {cell.scenario} | {cell.row.label} | {table2.CONTROLLER_NAMES[cell.controller]} | "
                     f"{cell.paper:g} | " + " | ".join(_versus(v, cell.paper) for v in values) + f" | {why} |")
    return "\n".join(lines) + "\n"


def agreement_summary(scores: list[dict[str, Any]]) -> list[str]:
    """How many of the 32 cells are within 10 % of the paper, per column."""
    by, lines = _index(scores), []
    for sampling, configuration, header in _columns(scores):
        close = [c for c in table2.cells()
                 if not table2.differs(c.row.ours(_lookup(by, c.scenario, c.controller, sampling, configuration)),
                                       c.paper)]
        lines.append(f"- {header}: {len(close)} of 32 cells within 10 % of the paper ("
                     + ", ".join(f"{table2.CONTROLLER_NAMES[k]} {sum(c.controller == k for c in close)}/16"
                                 for k in CONTROLLERS) + ").")
    return lines


TABLE2_BEGIN = "<!-- table2:begin (generated from the study report by bringup_scripts/update_readme_table.py) -->"
TABLE2_END = "<!-- table2:end -->"


def nn_markdown(scores: list[dict[str, Any]], scenario: str) -> list[str]:
    """NN on vs off on a scenario beyond the paper, and a plain verdict."""
    by = _index(scores)
    keys = (("settling_ms", "settling [ms]"), ("overshoot_pct", "peak abs e1 after 1 period [% of A]"),
            ("rms_error_um", "RMS error [um]"), ("peak_error_um", "peak error [um]"), ("max_abs_u", "max abs u [V]"),
            ("energy_50us", "E (50 us grid)"))
    lines = ["| sampling | metric | PD | RISE, NN on | RISE, NN off | NN on vs off |", "|---|---|---|---|---|---|"]
    verdicts, reductions = [], []
    for sampling in SAMPLE_TIMES:
        pd = by.get((scenario, "pd", sampling, "paper"), {})
        on = by.get((scenario, "rise_nn", sampling, "paper"), {})
        off = by.get((scenario, "rise_nn", sampling, "nn_off"), {})
        for key, label in keys:
            a, b = on.get(key), off.get(key)
            rel = (f"{100 * (a - b) / b:+.2f} %" if isinstance(a, float) and isinstance(b, float) and b
                   and math.isfinite(a) and math.isfinite(b) else "-")
            lines.append(f"| {SAMPLING_NAMES[sampling]} | {label} | {_cell(pd.get(key))} | {_cell(a)} | "
                         f"{_cell(b)} | {rel} |")
        a, b = on.get("rms_error_um"), off.get("rms_error_um")
        if isinstance(a, float) and isinstance(b, float) and b > 0:
            reductions.append(100 * (b - a) / b)
            verdicts.append(f"at {SAMPLING_NAMES[sampling]} the NN changes the RMS tracking error by "
                            f"{-reductions[-1]:+.2f} % ({_cell(b)} um off -> {_cell(a)} um on)")
    helps = any(r > NN_BENEFIT_PCT for r in reductions)
    verdict = (("The NN helps here: " if helps else
                f"The NN brings no benefit here (no RMS error reduction above {NN_BENEFIT_PCT:g} %): ")
               + "; ".join(verdicts) + ".") if verdicts else "NN on/off runs missing."
    return [*lines, "", verdict]


NN_BENEFIT_PCT = 5.0  # an RMS error reduction smaller than this is not called a benefit


def _u_max(score: dict[str, Any]) -> float | None:
    """The run's actuator limit, from the run information stored beside its bag."""
    try:
        info = json.loads((Path(score["bag"]).parent / "run_info.json").read_text())
        return float(info["plant.u_max"])
    except (OSError, KeyError, ValueError):
        return None


@functools.cache
def scenario_margins(scenario: str, controller: str, overrides: tuple[str, ...]) -> list[Any]:
    """margins.scenario_margins, computed once (run_study computes them beside the runs for write_report)."""
    from hdd_tools.analysis import margins  # python-control and scipy: seconds to import, needed by the report only

    return margins.scenario_margins(scenario, controller, overrides)


def _all_margins(scenarios: Sequence[str], overrides: tuple[str, ...]) -> None:
    for scenario in scenarios:
        for controller in CONTROLLERS:
            scenario_margins(scenario, controller, overrides)


_DRAWN: dict[Path, tuple] = {}  # figure -> the bags it shows, as they were when drawn (kept by draw_figure)


def _bags_key(runs: Sequence[dict[str, Any]]) -> tuple:
    return tuple((s["run"], s["bag"], (Path(s["bag"]) / "metadata.yaml").stat().st_mtime_ns) for s in runs)


def draw_figure(figures: Path, scenario: str, sampling: str, runs: Sequence[dict[str, Any]]) -> Path:
    """The PNG of one scenario at one sampling, from its runs' scores and bags; not drawn again while it shows the
    same bags unchanged."""
    runs = sorted(runs, key=lambda s: (s["controller"], s.get("configuration", "paper")))
    png = figures / f"{scenario}_{sampling}.png"
    key = _bags_key(runs)
    if _DRAWN.get(png) == key and png.exists():
        return png
    from hdd_tools.analysis.plots import Trace, plot_scenario

    figures.mkdir(parents=True, exist_ok=True)
    traces = [Trace(s["controller"], s.get("configuration", "paper"), read_series(Path(s["bag"])), s) for s in runs]
    plot_scenario(traces, png, f"{scenario}, Te = {SAMPLE_TIMES[sampling] * 1e6:g} us",
                  step=runs[0].get("reference") == "step", u_max=_u_max(runs[0]))
    _DRAWN[png] = key
    return png


def write_report(out: Path, scores: list[dict[str, Any]], command: str,
                 margin_overrides: Sequence[str] = ()) -> Path:
    """output/study/report.md with figures: the 32 cells, then each scenario with its margins and figures."""
    from hdd_tools.analysis import margins

    figures = out / "figures"
    figures.mkdir(parents=True, exist_ok=True)
    (out / "scores.json").write_text(json.dumps(scores, indent=1, default=str))
    report = out / "report.md"
    aw = "anti-windup" if any(s.get("configuration") == "anti_windup" for s in scores) else None
    version = project_version()
    stale = ([f"**Not a committed state: `{version}` has uncommitted changes (or is no git checkout); "
              "regenerate at a clean HEAD before committing this report.**", ""]
             if version.endswith("-dirty") or version == "unknown" else [])
    lines = [
        "# The paper's study through the node graph", "",
        f"Made by `{command}` at project version `{version}`. Every number below is read back from "
        "the run's MCAP bag (`runs/<run>/bag`) by the scorer; '5 us' runs plant and controller at Te/10 "
        "(quasi-continuous). Energy E is on the paper's 50 us grid (sum |u_k| x Te/50us) over the whole run. "
        "Readings of the paper behind each choice: docs/paper-readings.md; the margins: docs/margins.md.", "",
        *stale, "## All 32 Table 2 cells", "",
        "Ours beside the paper's, with (ours - paper) / paper; **bold** = more than 10 % away. "
        + (f"The '{aw}' columns run RISE with `{ANTI_WINDUP_PARAMETER}:={ANTI_WINDUP_STRATEGY}` (PD has no integral: "
           "its anti-windup columns are its paper runs). " if aw else
           "No anti-windup columns: this controller has no anti-windup parameter. ")
        + "Every metric is lower-is-better.", "",
        TABLE2_BEGIN, "", table2_markdown(scores), *agreement_summary(scores), "", TABLE2_END, "",
    ]
    for scenario in STUDY_SCENARIOS:
        present = [s for s in scores if s["scenario"] == scenario]
        if not present:
            continue
        lines += [f"## {scenario}", ""]
        if scenario in EXTRA_SCENARIOS:
            lines += [f"Beyond the paper: {EXTRA_SCENARIOS[scenario]}.", "", *nn_markdown(scores, scenario), ""]
        sliding = (" The head slides in this scenario: these presliding margins hold only near its velocity "
                   "reversals." if scenario in EXTRA_SCENARIOS else "")
        lines += ["Stability margins of the linearised presliding loop (`python -m hdd_tools.analysis.margins "
                  f"--scenario {scenario}`; {margins.NOT_LINEARISED}).{sliding}", "", margins.MARGINS_HEADER]
        for controller in CONTROLLERS:
            lines += margins.margins_rows(scenario, controller,
                                          scenario_margins(scenario, controller, tuple(margin_overrides)))
        lines.append("")
        for sampling in SAMPLE_TIMES:
            runs = [s for s in present if s["sampling"] == sampling]
            if runs:
                png = draw_figure(figures, scenario, sampling, runs)
                lines.append(f"![{scenario} {sampling}](figures/{png.name})")
        lines.append("")
    lines += ["## Runs", "", "| run | samples | settling 5% [ms] | settling 2% [ms] | RMS error [um] "
              "| PES 3 sigma [um] |", "|---|---|---|---|---|---|"]
    for s in scores:
        lines.append(f"| {s['run']} | {s['samples']} | {_cell(s.get('settling_5pct_ms'))} | "
                     f"{_cell(s.get('settling_2pct_ms'))} | {_cell(s.get('rms_error_um'))} | "
                     f"{_cell(s.get('pes_3sigma_um'))} |")
    report.write_text("\n".join(lines) + "\n")
    return report


__all__ = ["PAPER_SCENARIOS", "STUDY_SCENARIOS", "Configuration", "StudyRun", "configurations", "study_configs",
           "run_study", "table2_markdown", "write_report"]
