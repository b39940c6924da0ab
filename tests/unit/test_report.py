"""The report that tells the whole truth: one Table 2 definition (32 cells), a reason for every differing cell, the
anti-windup columns only with the parameter, the README block generated, the tuning count of cells that can fail,
and figures that mark and clip a diverging run."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from scripts import load_script
from hdd_tools.experiments import study, tuning_report
from hdd_tools.analysis import table2
from hdd_tools.analysis.plots import Trace, is_unstable, plot_scenario, saturated_fraction
from hdd_tools.analysis.scorer import PAPER_TABLE2, to_markdown

REPO = Path(__file__).resolve().parents[2]
RECORDED = REPO / "docs" / "results" / "scores.json"


def test_one_definition_of_the_32_cells():
    cells = list(table2.cells())
    assert len(cells) == 32
    assert len({(c.scenario, c.controller, c.row.key) for c in cells}) == 32
    for c in cells:
        assert c.paper == PAPER_TABLE2[c.scenario][c.controller][c.row.paper_key]
    # Every paper value is used exactly once.
    assert sum(len(v) for s in PAPER_TABLE2.values() for v in s.values()) == 32
    cannot = [(c.scenario, c.controller) for c in cells if not c.can_fail]
    assert sorted(cannot) == sorted([("sine", "pd"), ("sine", "rise_nn"), ("step", "pd"), ("disturbance", "pd"),
                                     ("inertia", "pd")])


def test_scorer_uses_the_same_cells():
    score = {"bag": "x", "scenario": "disturbance", "controller": "rise_nn", "recovery_ms": 2.0,
             "disturbance_peak_pct": 12.0, "overshoot_pct": 1.0, "max_abs_u": 3.0}
    md = to_markdown([score], paper=True)
    assert "2 (paper 2.7)" in md and "12 (paper 15)" in md
    assert "| overshoot [%] | 1 |" in md  # the step overshoot before the impulse is no Table 2 cell


def test_differs_and_met():
    assert not table2.differs(1.1, 1.0) and table2.differs(1.11, 1.0) and table2.differs(0.89, 1.0)
    assert table2.differs(math.nan, 1.0) and table2.differs(None, 1.0)
    assert table2.met(2.334, 2.33) and not table2.met(2.34, 2.33) and not table2.met(math.nan, 1.0)


def _recorded() -> list[dict]:
    return json.loads(RECORDED.read_text())


def test_every_differing_recorded_cell_has_a_reason():
    md = study.table2_markdown(_recorded())
    rows = [line for line in md.splitlines()[2:] if line.startswith("| ")]
    assert len(rows) == 32
    assert table2.NO_REASON not in md
    for line in rows:
        cells = [c.strip() for c in line.strip("|").split("|")]
        if any(c.startswith("**") for c in cells[4:-1]):
            assert cells[-1], line  # a reason for every cell more than 10 % off
        else:
            assert not cells[-1], line
    assert "| sine | settling time (abs e1 < 5 % of A) [ms] | RISE-NN | 1.62 | **never** |" in md


def test_anti_windup_columns_follow_the_parameter(monkeypatch):
    names = [c.name for c in study.configurations()]
    assert ("anti_windup" in names) == study.has_anti_windup()
    monkeypatch.setattr(study, "ANTI_WINDUP_PARAMETER", "anti_windup.strategy")
    aw = {c.name: c for c in study.configurations()}["anti_windup"]
    assert aw.controllers == ("rise_nn",) and aw.overrides == ("anti_windup.strategy:=conditional_integration",)
    scores = [s for s in _recorded() if s.get("configuration", "paper") != "anti_windup"]
    extra = [{**s, "configuration": "anti_windup", "settling_ms": 5.0} for s in scores
             if s["controller"] == "rise_nn"]
    md = study.table2_markdown(scores + extra)
    assert "50 us anti-windup | 5 us anti-windup" in md.splitlines()[0]
    sine_rise = next(line for line in md.splitlines() if line.startswith("| sine | settling") and "RISE" in line)
    assert sine_rise.count("5 (+209 %)") == 2  # the anti-windup columns show the anti-windup runs
    assert "50 us anti-windup" not in study.table2_markdown(scores)
    monkeypatch.setattr(study, "ANTI_WINDUP_PARAMETER", None)
    assert "anti_windup" not in [c.name for c in study.configurations()]


def test_study_runs_are_named_uniquely():
    runs = study.study_configs()
    names = [r.name for r in runs]
    assert len(names) == len(set(names))
    assert {r.cfg.scenario for r in runs} == set(study.STUDY_SCENARIOS)
    nn_off = [r for r in runs if r.configuration.name == "nn_off"]
    assert nn_off and all(r.cfg.controller["nn.enabled"] is False for r in nn_off)
    assert all(r.cfg.scenario == "fast_track" for r in nn_off)


def _load_script(name: str):
    return load_script(f"bringup_scripts/{name}.py")


def test_readme_block_is_generated_from_the_report(tmp_path):
    updater = _load_script("update_readme_table")
    report = tmp_path / "report.md"
    report.write_text(f"# r\n{study.TABLE2_BEGIN}\n| new | table |\n{study.TABLE2_END}\nrest\n")
    readme = tmp_path / "README.md"
    readme.write_text(f"intro\n{study.TABLE2_BEGIN}\n| old |\n{study.TABLE2_END}\noutro\n")
    assert updater.main([str(report), "--readme", str(readme)]) == 0
    assert readme.read_text() == f"intro\n{study.TABLE2_BEGIN}\n| new | table |\n{study.TABLE2_END}\noutro\n"
    readme.write_text("no markers\n")
    assert updater.main([str(report), "--readme", str(readme)]) == 1
    assert readme.read_text() == "no markers\n"  # nothing lost
    assert updater.main([str(tmp_path / "missing.md"), "--readme", str(readme)]) == 1


def test_readme_has_the_markers():
    text = _load_script("update_readme_table").TABLE2_PAGE.read_text()
    assert text.index(study.TABLE2_BEGIN) < text.index(study.TABLE2_END)


def test_tuning_count_leaves_out_cells_that_cannot_fail():
    def scores(value: float) -> dict:
        return {label: {"settling_ms": value, "recovery_ms": value, "overshoot_pct": value,
                        "disturbance_peak_pct": value, "max_abs_u": value, "energy": value}
                for label in tuning_report.VERIFY_SCENARIOS}

    # Every value 0: every cell met; PD has 4 cells at u_max (sine, step, disturbance, inertia), RISE-NN 1 (sine).
    table1 = {c: scores(0.0) for c in ("pd", "rise_nn")}
    verified = {c: {label: {"graph": s} for label, s in scores(1e9).items()} for c in ("pd", "rise_nn")}
    rise, pd = tuning_report.summary_lines(table1, verified)
    assert "of the 15 Table 2 cells it could fail, met with the Table 1 gains 15/15, with the tuned gains 0/15" in rise
    assert "of the 12 Table 2 cells it could fail, met with the Table 1 gains 12/12" in pd
    assert pd.count("max abs u") == 4 and "u_max = 3 V" in pd  # the 4 left out; none can be 'still missed'
    assert rise.count("max abs u") == 3 + 1 and "Left out: sine max abs u" in rise


def test_plot_marks_and_clips_a_diverging_run(tmp_path):
    t = np.arange(800) * 5e-5
    qd = 2e-6 * np.sin(2 * np.pi * 100 * t)
    good_y = qd + 1e-8 * np.sin(t)
    bad_y = qd + 1e-6 * np.exp(t / 0.004)  # ~ 20 mm by the end
    def series(y, u, w):
        return {"/cs": {"t": t, "qd": qd, "y": y, "e1": qd - y, "u": u, "weights": w,
                        "weight_norm": np.linalg.norm(w, axis=1) if w.size else np.zeros(t.size)}}
    good = Trace("pd", "paper", series(good_y, 0.5 * np.sin(t), np.zeros((t.size, 0))))
    bad = Trace("rise_nn", "paper", series(bad_y, np.full(t.size, 3.0), np.ones((t.size, 3))))
    assert not is_unstable(good_y - qd, qd) and is_unstable(qd - bad_y, qd)
    assert saturated_fraction(np.full(10, 3.0), 3.0) == 1.0 and saturated_fraction(np.zeros(10), 3.0) == 0.0
    out = tmp_path / "sine.png"
    lo, hi = plot_scenario([good, bad], out, "sine", step=False, u_max=3.0)
    assert out.stat().st_size > 10_000
    assert -3.0 < lo < -2.0 and 2.0 < hi < 3.0  # the axis is the stable run's, not the 2e4 um divergence
