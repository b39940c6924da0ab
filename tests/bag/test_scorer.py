"""Scoring synthetic runs: step, disturbance, sine; Markdown and JSON output."""

from __future__ import annotations

import json
import os
import math
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from hdd_tools.analysis import metrics
from hdd_tools.bag import BagWriter, message_definition, qos_profile
from hdd_tools.analysis.scorer import PAPER_TABLE2, main, score_bag, to_markdown

CS = "/hdd/controller_state"


def test_step_scores_match_metrics(run_bag: tuple[Path, dict]) -> None:
    bag_dir, truth = run_bag
    score = score_bag(bag_dir)
    assert score["scenario"] == "step" and score["controller"] == "rise_nn"
    expected = 100 * math.exp(-math.pi * 0.5 / math.sqrt(0.75))
    assert score["overshoot_pct"] == pytest.approx(expected, abs=0.2)
    t, y = truth["t"], truth["y"]
    assert score["settling_5pct_ms"] == pytest.approx(
        1e3 * metrics.settling_time(t, y, 1e-6, 0.05, 0.0, 0.0))
    assert score["settling_2pct_ms"] >= score["settling_5pct_ms"]
    assert score["energy"] == pytest.approx(np.abs(truth["u"]).sum())
    assert score["energy_window_ms"] == [0.0, pytest.approx(39.9)]
    assert score["max_abs_u"] == pytest.approx(np.abs(truth["u"]).max())
    assert "recovery_ms" not in score


def _disturbed_bag(tmp_path: Path, synth: SimpleNamespace) -> Path:
    """Step already settled, then an output disturbance at 20 ms that decays in 3 ms."""
    types = synth.TYPES
    enc = synth.encoders()
    bag_dir = tmp_path / "dist"
    n, te = 400, 1e-4
    t = np.arange(n) * te
    y = np.full(n, 1e-6)
    y[0] = 0.0  # an ideal step at t = 0 from y0 = 0
    after = t >= 0.020
    y[after] += 0.3e-6 * np.exp(-(t[after] - 0.020) / 0.0005)
    custom = {"scenario": "disturbance", "controller_type": "pd",
              "controller.reference.type": "step", "controller.reference.target": "1e-06",
              "plant.output_disturbance.time": "0.02",
              "plant.output_disturbance.amplitude": "3e-07", "seed": "7"}
    with BagWriter(bag_dir) as bag:
        bag.add_topic(CS, types[CS], [qos_profile()], "",
                      message_definition(types[CS], synth.MSG_PATHS))
        for key, value in custom.items():
            bag.set_custom_data(key, value)
        for i in range(n):
            msg = {f: 0.0 for f in ("qd_dot", "qd_ddot", "e1_dot", "e2", "mu", "nn_output",
                                    "weight_norm", "u_raw")}
            msg.update(stamp={"sec": 0, "nanosec": int(round(t[i] * 1e9))}, sample=i,
                       controller_type="pd", qd=1e-6, y=y[i], e1=1e-6 - y[i], weights=[],
                       u=-1.0 if after[i] and t[i] < 0.021 else 0.0)
            bag.write(CS, enc[types[CS]](msg), i, i)
    return bag_dir


def test_disturbance_recovery(tmp_path: Path, synth: SimpleNamespace) -> None:
    score = score_bag(_disturbed_bag(tmp_path, synth))
    # back within 5 % of the 1 um step once 0.3 exp(-s/0.5 ms) < 0.05: s > 0.5 ln 6 ms
    expected_ms = math.ceil(0.5 * math.log(6) / 0.1) * 0.1
    assert score["recovery_ms"] == pytest.approx(expected_ms, abs=1e-6)
    assert score["disturbance_peak_pct"] == pytest.approx(30.0)
    assert score["energy"] == pytest.approx(10.0)
    assert score["seed"] == "7"
    md = to_markdown([score], paper=True)
    assert f"(paper {PAPER_TABLE2['disturbance']['pd']['recovery_ms']:g})" in md


def test_sine_reading(tmp_path: Path, synth: SimpleNamespace) -> None:
    types = synth.TYPES
    enc = synth.encoders()[types[CS]]
    n, te, amp, freq = 600, 1e-4, 2e-6, 250.0  # 4 ms period, 60 ms run
    t = np.arange(n) * te
    qd = amp * np.sin(2 * np.pi * freq * t)
    e1 = 0.5 * amp * np.exp(-t / 0.002) * np.cos(2 * np.pi * freq * t)
    with BagWriter(tmp_path / "sine", msg_search_paths=synth.MSG_PATHS) as bag:
        bag.add_topic(CS, types[CS], [qos_profile()])
        for key, value in {"scenario": "sine", "controller.reference.type": "sine",
                           "controller.reference.amplitude": str(amp),
                           "controller.reference.frequency": str(freq)}.items():
            bag.set_custom_data(key, value)
        for i in range(n):
            msg = {f: 0.0 for f in ("qd_dot", "qd_ddot", "e1_dot", "e2", "mu", "nn_output",
                                    "weight_norm", "u_raw", "u")}
            msg.update(stamp={"sec": 0, "nanosec": int(round(t[i] * 1e9))}, sample=i,
                       controller_type="rise_nn", qd=qd[i], y=qd[i] - e1[i], e1=e1[i],
                       weights=[1.0, 2.0])
            bag.write(CS, enc(msg), i, i)
    score = score_bag(tmp_path / "sine")
    assert score["settling_ms"] == pytest.approx(
        1e3 * metrics.band_entry_time(t, e1, 0.05 * amp, 0.0))
    # peak |e1| after the first 4 ms period is at t = 4 ms: 0.5 exp(-2) of A
    assert score["overshoot_pct"] == pytest.approx(50 * math.exp(-2), rel=1e-3)


def test_cli_side_by_side_and_json(tmp_path: Path, synth: SimpleNamespace,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    a, b = tmp_path / "rise", tmp_path / "pd"
    synth.write_run(a, custom={"scenario": "step", "controller_type": "rise_nn"})
    synth.write_run(b, controller="pd", n_weights=0, zeta=0.3,
                    custom={"scenario": "step", "controller_type": "pd"})
    out_md = tmp_path / "table.md"
    assert main([str(a), str(b), "--paper", "--markdown", str(out_md)]) == 0
    table = capsys.readouterr().out
    assert table == out_md.read_text()
    header = table.splitlines()[0]
    assert header == "| metric | rise | pd |"
    settling = next(line for line in table.splitlines() if line.startswith("| settling time (band)"))
    assert "(paper 2.33)" in settling and "(paper 5.55)" in settling
    assert main([str(a), "--json", "--band", "0.02"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["band"] == 0.02 and data["settling_ms"] == data["settling_2pct_ms"]


def test_cli_module_runs(run_bag: tuple[Path, dict]) -> None:
    bag_dir, _ = run_bag
    env_path = os.pathsep.join(str(Path(__file__).resolve().parents[2] / p) for p in
                               ("hdd_tools", "hdd_plant_pkg", "hdd_common"))
    result = subprocess.run([sys.executable, "-m", "hdd_tools.analysis.scorer", str(bag_dir), "--json"],
                            capture_output=True, text=True, env={"PYTHONPATH": env_path},
                            timeout=120)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["samples"] == 400
